"""The factorisation's flop rate against the machine's DGEMM rate: how far the direct solves of
the static solver (and of every Newton step) are from the physical limit of this machine.

DGEMM: NumPy's matrix product of two 2000 x 2000 matrices on one thread (``OMP_NUM_THREADS=1``,
as ``dev.sh`` runs everything), 2 n^3 flops. Factorisation: the linear-elastic stiffness
matrix of the benchmark column (2D, P2) and of a unit cube with a fixed base (3D, P2),
factorised by MUMPS with the default options of the static solver (Cholesky with the AMF
ordering in 2D, LU with MUMPS's automatic ordering in 3D); the analysis and the numeric
factorisation are timed apart (a second factorisation of the same pattern), the flops are
MUMPS's own count of the elimination (RINFOG(3)).

    mpirun -n 1 python -m benchmarks.flop_rate [--ny 240] [--n3 16]
    -> results/benchmarks/flop_rate_<ranks>.csv and a markdown table
"""

from __future__ import annotations

import argparse
import os
import time

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem
from dolfinx.fem.petsc import assemble_matrix
from mpi4py import MPI
from petsc4py import PETSc

from benchmarks.common import RESULTS, column_problem, elastic_stiffness, markdown, write_csv
from gsh_fem.fem import solvers
from gsh_fem.fem.domain import box
from gsh_fem.material import load_material
from gsh_fem.static.problem import StaticOptions, StaticProblem, fixed


def dgemm_gflops(n: int = 2000, repeat: int = 3) -> float:
    rng = np.random.default_rng(0)
    a, b = rng.random((n, n)), rng.random((n, n))
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - t0)
    return 2 * n**3 / best / 1e9


def factorisation(problem: StaticProblem) -> dict[str, float | int | str]:
    """Analysis and numeric factorisation of the problem's linear-elastic stiffness matrix."""
    V = problem.V
    a = fem.form(elastic_stiffness(problem))
    A = assemble_matrix(a, bcs=problem.bcs)
    A.assemble()
    A.setOption(PETSc.Mat.Option.SYMMETRIC, True)
    opts = solvers.linear_solver_options("direct", problem.domain.gdim)
    prefix = solvers.unique_prefix("bench_flops")
    db = PETSc.Options()
    for k, val in opts.items():
        db[f"{prefix}{k}"] = val
    ksp = PETSc.KSP().create(problem.comm)
    ksp.setOptionsPrefix(prefix)
    ksp.setOperators(A)
    ksp.setFromOptions()
    comm = problem.comm
    comm.Barrier()
    t0 = time.perf_counter()
    ksp.setUp()  # analysis + first numeric factorisation
    comm.Barrier()
    first = time.perf_counter() - t0
    A.scale(1.0 + 1e-12)  # the same pattern, a new state: a numeric factorisation only
    ksp.setOperators(A)
    comm.Barrier()
    t0 = time.perf_counter()
    ksp.setUp()
    comm.Barrier()
    numeric = time.perf_counter() - t0
    F = ksp.getPC().getFactorMatrix()
    flops = float(F.getMumpsRinfog(3))
    row = {
        "dim": problem.domain.gdim,
        "dofs": V.dofmap.index_map.size_global * V.dofmap.index_map_bs,
        "factor": str(opts["pc_type"]),
        "ordering": int(F.getMumpsInfog(7)),
        "analysis_s": first - numeric,
        "numeric_s": numeric,
        "gflop": flops / 1e9,
        "gflops_per_s": flops / numeric / 1e9,
    }
    for k in opts:
        del db[f"{prefix}{k}"]
    ksp.destroy()
    A.destroy()
    return row


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--ny", type=int, default=240, help="2D column: cells along the height (nx = ny/4)")
    p.add_argument("--n3", type=int, default=16, help="3D cube: cells along each edge")
    args = p.parse_args()
    comm = MPI.COMM_WORLD
    mat = load_material()
    peak = dgemm_gflops()
    rows = []
    two = column_problem(comm, mat, args.ny // 4, args.ny)
    three = StaticProblem(
        box(comm, [1.0, 1.0, 1.0], [args.n3] * 3),
        mat,
        1500.0,
        supports=[fixed("z0")],
        options=StaticOptions(verbose=False),
    )
    for pb in (two, three):
        row = factorisation(pb)
        row["ranks"] = comm.size
        row["dgemm_gflops_per_s"] = peak
        row["fraction_of_dgemm"] = row["gflops_per_s"] / (peak * comm.size)
        rows.append(row)
    if comm.rank == 0:
        threads = os.environ.get("OMP_NUM_THREADS", "unset")
        print(f"DGEMM (n = 2000, OMP_NUM_THREADS={threads}): {peak:.1f} GFLOP/s")
        write_csv(RESULTS / f"flop_rate_{comm.size}.csv", rows)
        keys = ["dim", "ranks", "dofs", "factor", "ordering", "analysis_s", "numeric_s", "gflop"]
        keys += ["gflops_per_s", "fraction_of_dgemm"]
        fmt = {"analysis_s": ".2f", "numeric_s": ".2f", "gflop": ".1f", "gflops_per_s": ".2f"}
        print(markdown(rows, keys, {**fmt, "fraction_of_dgemm": ".2f"}))


if __name__ == "__main__":
    main()
