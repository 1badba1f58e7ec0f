"""What a DynamicProblem shows: cell and nodal fields for files and pictures, and the yield
ratio of the elastic strain, kept apart from the stepping so a scene takes only what it needs.

The yield ratio Y is the static solver's (``material.pointwise.yield_ratio`` [2b-3]): the one
definition for both, with the cap terms (C/B, D1, D2, D3) of the energy the stress derives from.
"""

from __future__ import annotations

import math
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from gsh_fem.dynamic.problem import DynamicProblem
from gsh_fem.material import pointwise


def yield_ratio(problem: DynamicProblem) -> float:
    """max over the sample of the yield ratio Y (pointwise.yield_ratio; Drucker-Prager: Y =
    (u_s/Delta)/sqrt(2 xi)): Y > 1 means the elastic strain lies beyond the static yield surface
    [2b-3] (no stable elastic state there; the paper expects shear bands), Y = inf in tension.
    At the nodes of the strain (DG: its dofs)."""
    u, rho = problem.observe.strain_at_nodes()
    local = float(pointwise.yield_ratio(u, rho, problem.mat).max()) if len(u) else 0.0
    return float(problem.comm.allreduce(local, op=MPI.MAX))


def contact_extremes(problem: DynamicProblem) -> dict[str, Any]:
    """The largest yield ratio Y and the smallest compression Delta = -tr u (at the strain's
    nodes), each with the midpoint of its cell: ``{"Y", "at_Y", "Delta", "at_Delta"}``.
    Collective."""
    from dolfinx.mesh import compute_midpoints

    u, rho = problem.observe.strain_at_nodes()
    msh = problem.domain.mesh
    n_cells = msh.topology.index_map(msh.topology.dim).size_local
    per_cell = len(rho) // n_cells if n_cells else 1

    def extreme(values: np.ndarray, largest: bool) -> tuple[float, list[float]]:
        """The global extreme and the midpoint of its cell."""
        if len(values):
            k = int(np.argmax(values) if largest else np.argmin(values))
            cell = np.array([k // per_cell], dtype=np.int32)
            here = (float(values[k]), compute_midpoints(msh, msh.topology.dim, cell)[0].tolist())
        else:
            here = (-math.inf if largest else math.inf, [math.nan] * 3)
        every = problem.comm.allgather(here)
        return max(every) if largest else min(every)

    Y, at_Y = extreme(np.asarray(pointwise.yield_ratio(u, rho, problem.mat)), True)
    D, at_D = extreme(-np.trace(u, axis1=1, axis2=2), False)
    return {"Y": Y, "at_Y": at_Y, "Delta": D, "at_Delta": at_D}


def state_report(problem: DynamicProblem) -> str:
    """Where the state is extreme, for a failure message: ``contact_extremes`` (Y and Delta),
    the smallest density (against rho_bar) and T_g. Collective."""
    c, gdim = contact_extremes(problem), problem.gdim

    def where(x: list[float]) -> str:
        return "(" + ", ".join(f"{v:.4g}" for v in x[:gdim]) + ")"

    parts = [f"largest Y {c['Y']:.3g} at {where(c['at_Y'])}"]
    parts.append(f"smallest Delta {c['Delta']:.3g} at {where(c['at_Delta'])}")
    parts.append(f"smallest rho {problem.field_range(2)[0]:.5g} kg/m^3 (rho_bar {problem.mat.rho_bar:g})")
    if problem.n_fields == 4:
        parts.append(f"smallest T_g {problem.field_range(3)[0]:.3g} /s")
    return "state: " + ", ".join(parts)


class DynamicFields:
    """Velocity and displacement (P1) and cell values (DG0) of the total stress P = tr(sigma)/3
    and sigma_s = |dev sigma| [2c-2] (the local law's: without a gradient energy's stress),
    Delta, Y (at the cell midpoints: ``yield_ratio``'s definition), rho, T_g and the shear rate
    v_s = |v*| (a shear band); ``update()`` refreshes them. The cell values are one compiled
    expression (a vector of the scalars and the strain's nine components): one module to build
    per problem, one pass over the cells."""

    SCALARS = ("P", "sigma_s", "Delta", "rho", "T_g", "v_s")

    def __init__(self, problem: DynamicProblem):
        self.problem = pb = problem
        msh = pb.domain.mesh
        Q = fem.functionspace(msh, ("DG", 0))
        V1 = fem.functionspace(msh, ("Lagrange", 1, (pb.vdim,)))
        sig, u = pb.sigma, pb.u_ufl
        zero = 0 * pb.rho_ufl
        scalars = {
            "P": ufl.tr(sig) / 3,
            "sigma_s": ufl.sqrt(ufl.inner(ufl.dev(sig), ufl.dev(sig))),
            "Delta": -ufl.tr(u),
            "rho": pb.rho_ufl,
            "T_g": pb.T_ufl + zero,
            "v_s": ufl.sqrt(ufl.inner(ufl.dev(pb.vrate), ufl.dev(pb.vrate))),
        }
        components = [scalars[k] for k in self.SCALARS] + [u[i, j] for i in range(3) for j in range(3)]
        self._expr = fem.Expression(ufl.as_vector(components), Q.element.interpolation_points)
        tdim = msh.topology.dim
        imap = msh.topology.index_map(tdim)
        self._cells = np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32)
        self._cell_dofs = Q.dofmap.list[self._cells, 0]
        self.functions = {"velocity": fem.Function(V1, name="velocity")}
        if pb.opts.lagrangian:
            self.functions["displacement"] = fem.Function(V1, name="displacement")
            self._X0 = V1.tabulate_dof_coordinates()[:, : pb.gdim].copy()
        for k in ("P", "sigma_s", "Delta", "Y", "rho", "T_g", "v_s"):
            self.functions[k] = fem.Function(Q, name=k)

    def update(self) -> dict[str, fem.Function]:
        pb, f = self.problem, self.functions
        f["velocity"].interpolate(pb.velocity())
        if "displacement" in f:
            x = f["displacement"].function_space.tabulate_dof_coordinates()[:, : pb.gdim]
            disp = np.zeros((len(x), pb.vdim))  # (no hoop displacement is tracked)
            disp[:, : pb.gdim] = x - self._X0
            f["displacement"].x.array[:] = disp.reshape(-1)
        values = self._expr.eval(pb.domain.mesh, self._cells).reshape(len(self._cells), -1)
        for i, k in enumerate(self.SCALARS):
            f[k].x.array[self._cell_dofs] = values[:, i]
        n = len(self.SCALARS)
        u = values[:, n : n + 9].reshape(-1, 3, 3)
        rho = values[:, self.SCALARS.index("rho")]
        f["Y"].x.array[self._cell_dofs] = pointwise.yield_ratio(u, rho, pb.mat)
        return f
