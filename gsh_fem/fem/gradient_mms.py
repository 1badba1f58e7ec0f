"""Manufactured solution for the strain-gradient operator (tests, benchmarks/gradient_mms.py).

On the unit square (plane strain: u_13 = u_23 = 0) the elastic strain u solves

    k_0 u - div(K_g grad u) - 1/2 K_g' |grad u|^2 I = f      (natural flux K_g d_n u = g on the boundary)

with K_g(Delta) = ``law.gradient_stiffness`` and k_0 = 2 B sqrt(Delta0)/xi (the shear
stiffness), so that l_g sets the ratio of the two terms. u is sought in DG_k components, the
gradient part discretised by ``strain_gradient.gradient_work`` (the time stepper's operator);
f and g are derived by UFL from the exact u_e = -Delta0/3 I + a Delta0 S(x), S smooth with
non-zero normal derivatives on the boundary (the flux term is exercised) and Delta within
Delta0 (1 +- 3a). Expected orders for SIPG: L2 error h^(k+1), broken H1 error h^k.
"""

from __future__ import annotations

import math
import time
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem.petsc import NonlinearProblem
from mpi4py import MPI

from gsh_fem.dynamic.forms import COMPONENTS, strain_from_components
from gsh_fem.fem import geometry
from gsh_fem.fem.domain import axisymmetric as axisymmetric_domain
from gsh_fem.fem.domain import box
from gsh_fem.fem.strain_gradient import gradient_work, stiffness_and_slope, strain_direction
from gsh_fem.material import law
from gsh_fem.material.parameters import Material

RHO = 1550.0  # kg/m^3: B(rho) of the stiffness (a constant density here)


def exact_strain(x: Any, Delta0: float = 1e-3, a: float = 0.1) -> Any:
    """u_e (3x3 UFL) at the SpatialCoordinate x: isotropic compression Delta0 plus a smooth
    pattern in every plane-strain component."""
    px, py = math.pi * x[0], math.pi * x[1]
    s = [
        ufl.cos(px) * ufl.cos(py),
        ufl.sin(px + 0.3) * ufl.cos(2 * py),
        ufl.cos(2 * px) * ufl.sin(py),
        ufl.sin(px * py),
    ]
    c = [-Delta0 / 3 + a * Delta0 * s[0], -Delta0 / 3 + a * Delta0 * s[1], -Delta0 / 3 + a * Delta0 * s[2]]
    return strain_from_components([*c, a * Delta0 * s[3]], 2)


def solve(
    mat: Material,
    n: int,
    degree: int = 1,
    penalty: float = 10.0,
    comm: MPI.Comm = MPI.COMM_WORLD,
    axisymmetric: bool = False,
) -> dict:
    """Errors of the discrete u on an n x n mesh (triangles): L2 and broken H1 (relative to the
    exact field's norms), the dofs and the wall time of the solve. ``axisymmetric``: the square
    is the section r in [1, 2], z in [0, 1] of a ring, the measures weighted by 2 pi r and the
    gradient with its hoop part (``geometry.gradient``); the strong form is then that of the
    ring (module docstring of ``geometry``)."""
    dom = box(comm, (1.0, 1.0), (n, n))
    if axisymmetric:
        dom.mesh.geometry.x[:, 0] += 1.0
        dom = axisymmetric_domain(dom)
    msh = dom.mesh
    V = fem.functionspace(msh, basix.ufl.element("DG", msh.basix_cell(), degree, shape=(len(COMPONENTS[2]),)))
    c = fem.Function(V)
    q = strain_from_components(ufl.TestFunction(V), 2)
    u = strain_from_components(c, 2)
    x = ufl.SpatialCoordinate(msh)
    u_e = exact_strain(x)
    Delta0 = 1e-3
    B = law.B_of_rho(RHO, mat)
    k0 = 2 * B * math.sqrt(Delta0) / mat.xi
    qdeg = 2 * degree + 4 + int(axisymmetric)
    dx, dS = dom.dx(qdeg), dom.dS(qdeg)
    ds = geometry.measure(msh, "ds", axisymmetric, metadata={"quadrature_degree": qdeg})
    grad = dom.gradient
    K, dK = stiffness_and_slope(u, RHO, mat)
    Ke, dKe = stiffness_and_slope(u_e, RHO, mat)
    Ge = grad(u_e)
    if axisymmetric:  # -(1/r) d_r (r K d_r u) - d_z (K d_z u) - K C(C(u))/r^2, C(u) = r (hoop part)
        r = x[0]
        hoop = Ge[:, :, 2]
        turn = ufl.as_matrix(geometry.HOOP_TURN)
        flux_div = (r * Ke * Ge[:, :, 0]).dx(0) / r + (Ke * Ge[:, :, 1]).dx(1)
        flux_div += Ke * (turn * hoop - hoop * turn) / r
    else:
        flux_div = ufl.div(Ke * Ge)
    f = k0 * u_e - flux_div - 0.5 * dKe * ufl.inner(Ge, Ge) * ufl.Identity(3)
    n_out = ufl.FacetNormal(msh)
    flux = Ke * (Ge[:, :, 0] * n_out[0] + Ge[:, :, 1] * n_out[1])  # K d_n u
    F = k0 * ufl.inner(u, q) * dx + gradient_work(u, q, K, strain_direction(dK, q), dx, dS, penalty, grad)
    F -= ufl.inner(f, q) * dx + ufl.inner(flux, q) * ds
    scale = 1.0 / (k0 * Delta0)  # a dimensionless residual
    c.interpolate(
        lambda X: np.tile(np.array([[-Delta0 / 3], [-Delta0 / 3], [-Delta0 / 3], [0.0]]), X.shape[1])
    )
    opts = {
        "snes_type": "newtonls",
        "snes_rtol": 1e-12,
        "snes_atol": 1e-14,
        "ksp_type": "preonly",
        "pc_type": "lu",
    }
    problem = NonlinearProblem(scale * F, c, petsc_options_prefix=f"gmms{n}_", petsc_options=opts)
    t0 = time.perf_counter()
    problem.solve()
    seconds = time.perf_counter() - t0
    its = problem.solver.getIterationNumber()
    reason: int = problem.solver.getConvergedReason()  # type: ignore[assignment]
    e = u - u_e

    def norm(expr: Any) -> float:
        return math.sqrt(comm.allreduce(fem.assemble_scalar(fem.form(expr * dx)), op=MPI.SUM))

    return {
        "n": n,
        "degree": degree,
        "penalty": penalty,
        "dofs": V.dofmap.index_map.size_global * V.dofmap.index_map_bs,
        "newton": its,
        "converged": reason > 0,
        "L2": norm(ufl.inner(e, e)) / norm(ufl.inner(u_e, u_e)),
        "H1": norm(ufl.inner(grad(e), grad(e))) / norm(ufl.inner(Ge, Ge)),
        "seconds": seconds,
    }


def orders(rows: list[dict], key: str) -> list[float]:
    """Observed orders log2(e_n/e_2n) between successive meshes (n doubling)."""
    return [
        math.log(a[key] / b[key]) / math.log(b["n"] / a["n"]) for a, b in zip(rows, rows[1:], strict=False)
    ]
