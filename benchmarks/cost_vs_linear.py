"""Cost of one GSH static solve relative to one linear-elastic solve on the same mesh.

2D (or 3D) gravity column (P2, frictionless walls: uniaxial closed form), same linear solver for both.
Levers, each varied alone from the default: the quadrature degree of the energy, the predictor
of the first Newton iterate, the Newton tolerance (how many steps), and the nonlinear method
(L-BFGS on one factorisation, the default, or Newton: the cases named after it). Reported per case:
Newton and linear iterations, GSH solve seconds, one LE solve's seconds, their ratio, and the
L2 error of the displacement against the closed form.

    mpirun -n 1 python -m benchmarks.cost_vs_linear [--ny 208] [--solver direct] [--dim 3]
    mpirun -n 2 python -m benchmarks.cost_vs_linear --ny 208
    python -m benchmarks.cost_vs_linear --ny 240 --cases "reuse 0.1, rtol=1e-6" --profile
Writes results/benchmarks/cost_vs_linear_<ranks>.csv and prints a markdown table.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import gsh_fem.dolfinx_env  # noqa: F401

from mpi4py import MPI

from benchmarks.common import (
    RESULTS,
    column_error,
    column_problem,
    linear_elastic_seconds,
    markdown,
    write_csv,
)
from gsh_fem.material import load_material

# Newton's method, the static default until 2026-12-25 (each case as measured then)
NEWTON_CASES = {
    "newton": {},
    "qdeg=3": {"quadrature_degree": 3},
    "qdeg=4": {"quadrature_degree": 4},
    "qdeg=6": {"quadrature_degree": 6},
    "predictor=unscaled LE": {"predictor_scaling": False},
    "rtol=1e-6": {"rtol": 1e-6},
    "rtol=1e-12": {"rtol": 1e-12},
    "no P1 start": {"degree_sequencing": False},
    "no P1 start, rtol=1e-6": {"degree_sequencing": False, "rtol": 1e-6},
    "AMF ordering": {"petsc_options": {"mat_mumps_icntl_7": 2}},
    "METIS ordering": {"petsc_options": {"mat_mumps_icntl_7": 5}},
    "Jacobian lag 2": {"petsc_options": {"snes_lag_jacobian": 2}},
    "P1 start rtol=1e-3": {"p1_start_rtol": 1e-3},
    "AMF, P1 rtol=1e-3": {"p1_start_rtol": 1e-3, "petsc_options": {"mat_mumps_icntl_7": 2}},
    "AMF, P1 rtol=1e-3, lag 2": {
        "p1_start_rtol": 1e-3,
        "petsc_options": {"mat_mumps_icntl_7": 2, "snes_lag_jacobian": 2},
    },
    "AMF, P1 rtol=1e-3, lag 2, rtol=1e-6": {
        "rtol": 1e-6,
        "p1_start_rtol": 1e-3,
        "petsc_options": {"mat_mumps_icntl_7": 2, "snes_lag_jacobian": 2},
    },
    "AMF, P1 rtol=1e-3, P2 lag 2": {
        "p1_start_rtol": 1e-3,
        "jacobian_lag": 2,
        "petsc_options": {"mat_mumps_icntl_7": 2},
    },
    "AMF, P1 rtol=1e-3, P2 lag 2, rtol=1e-6": {
        "rtol": 1e-6,
        "p1_start_rtol": 1e-3,
        "jacobian_lag": 2,
        "petsc_options": {"mat_mumps_icntl_7": 2},
    },
    "AMF, P1 rtol=1e-3, P2 lag 3": {
        "p1_start_rtol": 1e-3,
        "jacobian_lag": 3,
        "petsc_options": {"mat_mumps_icntl_7": 2},
    },
    "reuse 0.1": {"jacobian_reuse": 0.1},
    "reuse 0.3": {"jacobian_reuse": 0.3},
    "reuse 0.1, rtol=1e-6": {"jacobian_reuse": 0.1, "rtol": 1e-6},
    "P1 1e-6, reuse 0.5, rtol=1e-6": {"p1_start_rtol": 1e-6, "jacobian_reuse": 0.5, "rtol": 1e-6},
    "frozen LU, gmres 1e-8": {
        "petsc_options": {"ksp_type": "gmres", "ksp_rtol": 1e-8, "snes_lag_preconditioner": -2}
    },
    "frozen LU, gmres 1e-4": {
        "petsc_options": {"ksp_type": "gmres", "ksp_rtol": 1e-4, "snes_lag_preconditioner": -2}
    },
    "frozen LU(-1), gmres 1e-4": {
        "petsc_options": {"ksp_type": "gmres", "ksp_rtol": 1e-4, "snes_lag_preconditioner": -1}
    },
    "frozen LU(-1), gmres 1e-2": {
        "petsc_options": {"ksp_type": "gmres", "ksp_rtol": 1e-2, "snes_lag_preconditioner": -1}
    },
    "frozen LU, gmres EW": {
        "petsc_options": {"ksp_type": "gmres", "snes_ksp_ew": True, "snes_lag_preconditioner": -2}
    },
    "P2 lag 3, rtol=1e-6": {"jacobian_lag": 3, "rtol": 1e-6},
    "no P1 start, frozen LU, gmres 1e-4": {
        "degree_sequencing": False,
        "petsc_options": {"ksp_type": "gmres", "ksp_rtol": 1e-4, "snes_lag_preconditioner": -2},
    },
    "frozen LU, gmres 1e-4, rtol=1e-6": {
        "rtol": 1e-6,
        "petsc_options": {"ksp_type": "gmres", "ksp_rtol": 1e-4, "snes_lag_preconditioner": -2},
    },
    "lagged-PC cg": {"petsc_options": {"ksp_type": "cg", "ksp_rtol": 1e-10, "snes_lag_preconditioner": -2}},
    "lagged-PC cg-1e-4": {
        "petsc_options": {"ksp_type": "cg", "ksp_rtol": 1e-4, "snes_lag_preconditioner": -2}
    },
}
CASES = {
    # the default since 2026-12-25: L-BFGS on the factorised Jacobian of the P1 start
    "default": {},
    "default, rtol=1e-6": {"rtol": 1e-6},
    "default, P1 rtol=1e-6": {"p1_start_rtol": 1e-6},
    "default, basic line search": {"linesearch": "basic"},
    **{name: {"method": "newton", **case} for name, case in NEWTON_CASES.items()},
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--ny", type=int, default=208, help="cells along the height (nx = ny/4)")
    p.add_argument("--dim", type=int, default=2, choices=(2, 3), help="3: a square column, nx x nx x ny")
    p.add_argument("--solver", default="direct", choices=("direct", "iterative"))
    p.add_argument("--cases", default=";".join(CASES), help="case names separated by ;")
    p.add_argument("--profile", action="store_true", help="print where each GSH solve's time goes (cProfile)")
    args = p.parse_args()
    comm = MPI.COMM_WORLD
    mat = load_material()
    # warm the JIT caches so that compile time is not counted
    for name in args.cases.split(";"):
        warm = column_problem(comm, mat, 2, 8, dim=args.dim, linear_solver=args.solver, **CASES[name])
        warm.solve()
        linear_elastic_seconds(warm)
    rows = []
    for name in args.cases.split(";"):
        pb = column_problem(
            comm, mat, args.ny // 4, args.ny, dim=args.dim, linear_solver=args.solver, **CASES[name]
        )
        t_le = min(linear_elastic_seconds(pb) for _ in range(2))
        comm.Barrier()
        prof = cProfile.Profile() if args.profile else None
        t0 = time.perf_counter()
        if prof is not None:
            prof.enable()
        res = pb.solve()
        if prof is not None:
            prof.disable()
        comm.Barrier()
        t_gsh = time.perf_counter() - t0
        if prof is not None and comm.rank == 0:
            pstats.Stats(prof).sort_stats("cumulative").print_stats(25)
        rows.append(
            {
                "case": name,
                "ranks": comm.size,
                "dofs": pb.num_dofs(),
                "solver": args.solver,
                "status": res.status,
                "newton": res.newton_iterations,
                "jacobians": res.jacobians,
                "p1_newton": res.snes_summary()["p1_start_newton_iterations"],
                "linear": res.linear_iterations,
                "gsh_seconds": t_gsh,
                "le_seconds": t_le,
                "ratio": t_gsh / t_le,
                "assembly_seconds": res.timings["assembly"],
                "L2_error": column_error(pb, mat),
            }
        )
        if comm.rank == 0:
            print(rows[-1], flush=True)
    if comm.rank == 0:
        write_csv(RESULTS / f"cost_vs_linear_{args.dim}d_{args.solver}_{comm.size}.csv", rows)
        print(
            markdown(
                rows,
                [
                    "case",
                    "ranks",
                    "dofs",
                    "p1_newton",
                    "newton",
                    "jacobians",
                    "gsh_seconds",
                    "le_seconds",
                    "ratio",
                    "L2_error",
                ],
                {"gsh_seconds": ".2f", "le_seconds": ".2f", "ratio": ".1f", "L2_error": ".2e"},
            )
        )


if __name__ == "__main__":
    main()
