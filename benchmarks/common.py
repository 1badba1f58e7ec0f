"""Shared pieces of the benchmarks: the gravity column with its closed form, a timed
linear-elastic solve on the same mesh with the same solver settings, and a dense triaxial run
of the scene in a subprocess."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem.petsc import LinearProblem
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem.constants import G
from gsh_fem.fem import solvers
from gsh_fem.fem.domain import box
from gsh_fem.material import pointwise
from gsh_fem.material import ufl_law as forms
from gsh_fem.static.problem import StaticOptions, StaticProblem, roller

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results" / "benchmarks"


def dense_triaxial(ranks: int, h: float, strain: float, options: list[str]) -> dict:
    """summary.json of the triaxial scene (3D, dense 1560 only, mesh size ``h``, to ``strain``,
    no pictures, no field series) run by ``mpirun -n ranks`` with ``options``."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = ["mpirun", "-n", str(ranks), sys.executable, str(ROOT / "problems" / "triaxial.py")]
        cmd += ["--h", str(h), "--densities", "1560", "--strain", str(strain), *options]
        cmd += ["--no-pictures", "-q", "--results", tmp, "--write-every", "100000"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed: {r.stderr[-2000:]}")
        return json.loads((Path(tmp) / "triaxial" / "summary.json").read_text())


def column_problem(
    comm, mat, nx: int, ny: int, width=0.25, height=1.0, rho=1500.0, dim: int = 2, **options
) -> StaticProblem:
    """Gravity column between frictionless walls on a rigid base (uniaxial closed form); in 3D
    a square column of nx x nx x ny cells, the height along z."""
    if dim == 2:
        dom = box(comm, [width, height], [nx, ny])
        supports = [roller("y0", 1), roller("x0", 0), roller("x1", 0)]
    else:
        dom = box(comm, [width, width, height], [nx, nx, ny])
        supports = [roller("z0", 2)] + [roller(f"{a}{e}", i) for i, a in enumerate("xy") for e in "01"]
    options.setdefault("verbose", False)
    return StaticProblem(dom, mat, rho, supports=supports, options=StaticOptions(**options))


def column_error(problem: StaticProblem, mat, rho=1500.0, height=1.0) -> float:
    """Relative L2 error of the displacement against the uniaxial closed form
    u_y = 3/5 k ((H - y)^(5/3) - H^(5/3)), k = (rho g / c0)^(2/3), u_x = 0."""
    up = np.zeros((3, 3))
    up[2, 2] = -1.0
    c0 = pointwise.stress(up, rho, mat)[2, 2]
    k = (rho * G / c0) ** (2.0 / 3.0)
    x = ufl.SpatialCoordinate(problem.domain.mesh)
    dim = problem.domain.gdim
    uy = 0.6 * k * ((height - x[dim - 1]) ** (5.0 / 3.0) - height ** (5.0 / 3.0))
    exact = ufl.as_vector([0.0] * (dim - 1) + [uy])
    e = problem.disp - exact
    dx = ufl.dx(metadata={"quadrature_degree": 8})
    comm = problem.comm
    num = comm.allreduce(fem.assemble_scalar(fem.form(ufl.inner(e, e) * dx)), op=MPI.SUM)
    den = comm.allreduce(fem.assemble_scalar(fem.form(ufl.inner(exact, exact) * dx)), op=MPI.SUM)
    return float(np.sqrt(num / den))


def elastic_stiffness(problem: StaticProblem) -> ufl.Form:
    """The linear-elastic bilinear form at the problem's reference moduli K_ref, G_ref."""
    V = problem.V
    du, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    e_du, e_v = forms.strain_tensor(du), forms.strain_tensor(v)
    K, Gm = problem.K_ref, problem.G_ref
    return (K * ufl.tr(e_du) * ufl.tr(e_v) + 2 * Gm * ufl.inner(ufl.dev(e_du), ufl.dev(e_v))) * ufl.dx


def linear_elastic_seconds(problem: StaticProblem) -> float:
    """One linear-elastic solve (set-up of the linear problem, assembly, factorisation or
    iterations, solve) on the problem's mesh, space, supports, loads and linear solver."""
    V = problem.V
    a = elastic_stiffness(problem)
    L = ufl.derivative(problem.work_ufl, problem.disp, ufl.TestFunction(V))
    u = fem.Function(V)
    problem.comm.Barrier()
    t0 = time.perf_counter()
    opts = solvers.linear_solver_options(problem.opts.linear_solver, problem.domain.gdim)
    prefix = solvers.unique_prefix("bench_le")
    lp = LinearProblem(a, L, bcs=problem.bcs, u=u, petsc_options_prefix=prefix, petsc_options=opts)
    keep = solvers.SetupOptions(prefix, opts, {})  # the factorisation's options wait for it
    lp.A.setOption(PETSc.Mat.Option.SYMMETRIC, True)
    if problem.opts.linear_solver == "iterative":
        lp.A.setNearNullSpace(solvers.rigid_body_modes(V))
    lp.solve()
    keep.settle(problem.comm)
    problem.comm.Barrier()
    return time.perf_counter() - t0


def write_csv(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = list(rows[0])
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def markdown(rows: list[dict], keys: list[str], fmt: dict[str, str] | None = None) -> str:
    fmt = fmt or {}
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        out.append(
            "| "
            + " | ".join(format(r[k], fmt.get(k, "")) if not isinstance(r[k], str) else r[k] for k in keys)
            + " |"
        )
    return "\n".join(out)


def finish_png(fig, ax, path: Path, xlabel: str, ylabel: str, title: str, legend_size: int = 8) -> None:
    """Label, legend, grid and save a one-axes benchmark figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=legend_size)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
