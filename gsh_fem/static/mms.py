"""Manufactured solution for the static solver (tests and benchmarks/mms_convergence.py).

On the unit square (plane strain) or cube, d_e = -(Delta0/n) x + a Delta0/pi * s(x) with
s = sin(pi x) sin(pi y) (sin(pi z)) in every component: compressive everywhere (Delta within
Delta0 (1 +- 2a) for a = 0.2 in 2D) and well inside the yield surface. The body force
f = div pi(eps(d_e)) is derived by UFL from the same energy the solver minimises; d = d_e is
prescribed on the whole boundary.
"""

from __future__ import annotations

import time
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from gsh_fem.fem.domain import box
from gsh_fem.material import ufl_law as forms
from gsh_fem.material.parameters import Material
from gsh_fem.static.problem import StaticOptions, StaticProblem, Support


def exact_displacement(x: Any, gdim: int, m: Any, Delta0: float = 1e-3, amp: float = 0.2) -> list:
    """Components of d_e at x (UFL SpatialCoordinate with m = ufl, or arrays with m = numpy)."""
    s = m.sin(np.pi * x[0]) * m.sin(np.pi * x[1])
    if gdim == 3:
        s = s * m.sin(np.pi * x[2])
    return [-(Delta0 / gdim) * x[i] + amp * Delta0 / np.pi * s for i in range(gdim)]


def body_force(x: Any, gdim: int, B: float, mat: Material) -> Any:
    """f = div pi(eps(d_e)) on the in-plane block (equilibrium div(Cauchy) + f = 0)."""
    d_e = ufl.as_vector(exact_displacement(x, gdim, ufl))
    pi = forms.elastic_stress(forms.strain_tensor(d_e), B, mat)
    return ufl.as_vector([sum(ufl.Dx(pi[i, j], j) for j in range(gdim)) for i in range(gdim)])


def solve(
    comm: MPI.Comm, gdim: int, n: int, mat: Material, rho: float, options: StaticOptions
) -> dict[str, Any]:
    """Solve the manufactured problem on an n^gdim mesh; errors relative to |d_e|."""
    from gsh_fem.material import law

    t0 = time.perf_counter()
    dom = box(comm, [1.0] * gdim, [n] * gdim)
    B = float(law.B_of_rho(rho, mat))
    names = [f"{a}{e}" for a in "xyz"[:gdim] for e in "01"]
    value = lambda x: np.array(exact_displacement(x, gdim, np))  # noqa: E731
    supports = [Support(b, None, value) for b in names]
    problem = StaticProblem(
        dom,
        mat,
        rho,
        gravity=[0.0] * gdim,
        supports=supports,
        body_force=lambda x: body_force(x, gdim, B, mat),
        options=options,
    )
    t_setup = time.perf_counter() - t0
    result = problem.solve()
    x = ufl.SpatialCoordinate(dom.mesh)
    d_e = ufl.as_vector(exact_displacement(x, gdim, ufl))
    e = problem.disp - d_e
    dxe = ufl.dx(metadata={"quadrature_degree": 2 * options.degree + 4})

    def integral(expr):
        return comm.allreduce(fem.assemble_scalar(fem.form(expr * dxe)), op=MPI.SUM)

    l2 = np.sqrt(integral(ufl.inner(e, e)) / integral(ufl.inner(d_e, d_e)))
    h1 = np.sqrt(
        integral(ufl.inner(ufl.grad(e), ufl.grad(e))) / integral(ufl.inner(ufl.grad(d_e), ufl.grad(d_e)))
    )
    return {
        "gdim": gdim,
        "degree": options.degree,
        "n": n,
        "h": 1.0 / n,
        "dofs": problem.num_dofs(),
        "status": result.status,
        "L2": float(l2),
        "H1": float(h1),
        "newton": result.newton_iterations,
        "linear": result.linear_iterations,
        "solve_seconds": result.timings["total_solve"],
        "setup_seconds": t_setup,
        "linear_solver": options.linear_solver,
        "quadrature_degree": options.qdeg,
    }


def observed_orders(rows: list[dict[str, Any]], key: str) -> list[float]:
    """log2-type orders between successive refinements: log(e_i/e_i+1)/log(h_i/h_i+1)."""
    pairs = zip(rows, rows[1:], strict=False)
    return [float(np.log(a[key] / b[key]) / np.log(a["h"] / b["h"])) for a, b in pairs]
