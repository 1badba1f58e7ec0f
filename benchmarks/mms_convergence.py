"""Manufactured-solution convergence: L2/H1 errors, observed orders and error against wall time
for P1 and P2, direct (MUMPS) and iterative (CG + GAMG) solvers, in 2D and 3D.

    python -m benchmarks.mms_convergence [--quick]
    mpirun -n 2 python -m benchmarks.mms_convergence
Writes results/benchmarks/mms_<ranks>.csv, mms_<ranks>.png and prints a markdown table.
"""

from __future__ import annotations

import argparse

import gsh_fem.dolfinx_env  # noqa: F401

from mpi4py import MPI

from benchmarks.common import RESULTS, markdown, write_csv
from gsh_fem.material import load_material
from gsh_fem.static import mms
from gsh_fem.static.problem import StaticOptions

SERIES = {  # (gdim, degree, solver): refinements n (cells per side)
    (2, 1, "direct"): [8, 16, 32, 64, 128],
    (2, 2, "direct"): [8, 16, 32, 64, 128],
    (2, 2, "iterative"): [8, 16, 32, 64, 128],
    (3, 1, "direct"): [4, 8, 12, 16, 24],
    (3, 2, "direct"): [2, 4, 8, 12],
    (3, 2, "iterative"): [2, 4, 8, 12, 16],
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="fewer, smaller meshes")
    p.add_argument("--qdeg", type=int, default=None, help="quadrature degree of the energy")
    args = p.parse_args()
    comm = MPI.COMM_WORLD
    mat = load_material()
    rows = []
    for (gdim, k, solver), ns in SERIES.items():
        ns = ns[:4] if args.quick else ns
        opts = dict(
            degree=k, linear_solver=solver, stiffness_floor=0.0, verbose=False, quadrature_degree=args.qdeg
        )
        mms.solve(comm, gdim, ns[0], mat, 1500.0, StaticOptions(**opts))  # JIT warm-up
        series = [mms.solve(comm, gdim, n, mat, 1500.0, StaticOptions(**opts)) for n in ns]
        l2o, h1o = mms.observed_orders(series, "L2"), mms.observed_orders(series, "H1")
        for i, r in enumerate(series):
            r.update(
                ranks=comm.size,
                L2_order=l2o[i - 1] if i else float("nan"),
                H1_order=h1o[i - 1] if i else float("nan"),
            )
            rows.append(r)
            if comm.rank == 0:
                print(
                    {
                        k2: r[k2]
                        for k2 in (
                            "gdim",
                            "degree",
                            "linear_solver",
                            "n",
                            "dofs",
                            "L2",
                            "H1",
                            "L2_order",
                            "H1_order",
                            "newton",
                            "solve_seconds",
                        )
                    },
                    flush=True,
                )
    if comm.rank != 0:
        return
    tag = f"{comm.size}" + ("_quick" if args.quick else "") + (f"_q{args.qdeg}" if args.qdeg else "")
    write_csv(RESULTS / f"mms_{tag}.csv", rows)
    print(
        markdown(
            rows,
            [
                "gdim",
                "degree",
                "linear_solver",
                "n",
                "dofs",
                "L2",
                "L2_order",
                "H1",
                "H1_order",
                "newton",
                "linear",
                "solve_seconds",
            ],
            {"L2": ".2e", "H1": ".2e", "L2_order": ".2f", "H1_order": ".2f", "solve_seconds": ".2f"},
        )
    )
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, gdim in zip(axes, (2, 3), strict=True):
        for g, k, solver in SERIES:
            if g != gdim:
                continue
            sel = [r for r in rows if r["gdim"] == g and r["degree"] == k and r["linear_solver"] == solver]
            ax.loglog([r["solve_seconds"] for r in sel], [r["L2"] for r in sel], "o-", label=f"P{k} {solver}")
        ax.set_xlabel("wall time of the solve (s)")
        ax.set_ylabel("relative L2 error")
        ax.set_title(f"{gdim}D manufactured solution, {comm.size} rank(s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(RESULTS / f"mms_{tag}.png", dpi=110)
    print(f"wrote {RESULTS / f'mms_{tag}.csv'} and .png")


if __name__ == "__main__":
    main()
