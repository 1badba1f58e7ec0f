"""Evaluate the law at the quadrature points of a mesh: the thin layer between the mesh-free
``material.pointwise`` and the FEM fields.

The static yield (convexity) test, the tension indicator and their locations are computed at
the quadrature points of the energy integral, where the energy's convexity matters.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import gsh_fem.dolfinx_env  # noqa: F401

import basix
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from gsh_fem.material import pointwise
from gsh_fem.material.parameters import Material


@dataclass
class QuadratureSample:
    """Strain, density, volume weight (of the body of revolution when axisymmetric) and
    coordinates at owned quadrature points."""

    strain: np.ndarray  # (ncells, nq, 3, 3)
    rho: np.ndarray  # (ncells, nq)
    dV: np.ndarray  # (ncells, nq)
    x: np.ndarray  # (ncells, nq, 3)


class QuadratureProbe:
    """Compiled expressions for the strain (and density) at the points of a quadrature rule."""

    def __init__(self, msh: Any, strain: Any, rho: Any, degree: int, axisymmetric: bool = False):
        cell = msh.basix_cell()
        self.axisymmetric = axisymmetric  # volume weights 2 pi r dA
        # basix annotates the points and weights as ArrayLike; they are arrays
        pts, wts = cast(tuple[np.ndarray, np.ndarray], basix.make_quadrature(cell, max(degree, 1)))
        self.msh, self.weights = msh, wts
        self._strain = fem.Expression(strain, pts)
        self._detJ = fem.Expression(abs(ufl.JacobianDeterminant(msh)), pts)  # type: ignore[arg-type]
        x = ufl.SpatialCoordinate(msh)
        self._x = fem.Expression(x, pts)
        self._rho = None if isinstance(rho, (int, float)) else fem.Expression(rho, pts)
        self._rho_value = float(rho) if isinstance(rho, (int, float)) else None
        tdim = msh.topology.dim
        self.cells = np.arange(msh.topology.index_map(tdim).size_local, dtype=np.int32)

    def sample(self) -> QuadratureSample:
        c, msh = self.cells, self.msh
        nq = len(self.weights)
        u = self._strain.eval(msh, c).reshape(len(c), nq, 3, 3)
        dV = self._detJ.eval(msh, c).reshape(len(c), nq) * self.weights
        x = np.zeros((len(c), nq, 3))
        xv = self._x.eval(msh, c).reshape(len(c), nq, msh.geometry.dim)  # (a rank may own no cell)
        x[..., : xv.shape[-1]] = xv
        if self.axisymmetric:
            dV = dV * 2 * np.pi * x[..., 0]
        if self._rho is None:
            rho = np.full((len(c), nq), self._rho_value)
        else:
            rho = self._rho.eval(msh, c).reshape(len(c), nq)
        return QuadratureSample(u, rho, dV, x)


def _where_max(comm: MPI.Comm, values: np.ndarray, x: np.ndarray) -> tuple[float, list[float]]:
    """Global maximum of values and the coordinates where it occurs."""
    local = float(values.max()) if values.size else -np.inf
    best, owner = comm.allreduce((local, comm.rank), op=MPI.MAXLOC)
    where = x.reshape(-1, 3)[int(np.argmax(values))].tolist() if comm.rank == owner else None
    return best, comm.bcast(where, root=owner)


def yield_and_tension(
    sample: QuadratureSample, mat: Material, comm: MPI.Comm, tension_strain: float
) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    """Report on the static yield surface and tension; also per-cell max Y and min Delta.

    A point is in tension when Delta < -tension_strain (a named tolerance, so that round-off
    at a free surface where Delta -> 0 is not called tension). Y is evaluated only where
    Delta > tension_strain; a point with |Delta| below it is 'loose' (neither).
    """
    Delta = -np.trace(sample.strain, axis1=-2, axis2=-1)
    Y = pointwise.yield_ratio(sample.strain, sample.rho, mat)
    contact = Delta > tension_strain
    Yc = np.where(contact, Y, 0.0)
    tension = Delta < -tension_strain
    vol = comm.allreduce(float(sample.dV.sum()), op=MPI.SUM)
    yielded_vol = comm.allreduce(float(sample.dV[contact & (Y > 1)].sum()), op=MPI.SUM)
    tension_vol = comm.allreduce(float(sample.dV[tension].sum()), op=MPI.SUM)
    max_Y, where_Y = _where_max(comm, Yc, sample.x)
    min_D, where_D = _where_max(comm, -Delta, sample.x)
    report = {
        "max_Y": max_Y,
        "max_Y_at": where_Y,
        "yielded_volume_fraction": yielded_vol / vol,
        "tension_volume_fraction": tension_vol / vol,
        "min_Delta": -min_D,
        "min_Delta_at": where_D,
        "tension_strain": tension_strain,
    }
    cell_Y = Yc.max(axis=1) if Yc.size else np.zeros(0)
    cell_D = Delta.min(axis=1) if Delta.size else np.zeros(0)
    return report, cell_Y, cell_D
