"""The velocity Schur-complement preconditioner against MUMPS on the whole mixed system.

The triaxial scene (3D, dense 1560, smooth platens, 100 kPa, 1e-3 /s) to ``--strain`` (41
steps through the peak region at the default 0.5%), for each mesh size h and number of ranks:
``--linear-solver direct`` (MUMPS LU), ``schur`` (fem/block_preconditioner.py: ILU on the
state fields, GAMG on the velocity's Schur complement) and ``schur`` with MUMPS on the Schur
approximation S_p (``-fieldsplit_1_pc_type lu``). Per run: steps, Newton and Krylov iterations,
the dynamics' seconds (summary.json) and q/p at the end (equal to the Newton tolerance).

    python -m benchmarks.block_preconditioner [--h 0.00625,0.003] [--ranks 1,2] [--strain 0.005]
    -> results/benchmarks/block_preconditioner.csv and a markdown table
"""

from __future__ import annotations

import argparse
import sys

from benchmarks.common import RESULTS, dense_triaxial, markdown, write_csv

VARIANTS = {
    "MUMPS": ["--linear-solver", "direct"],
    "Schur, GAMG": ["--linear-solver", "schur"],
    "Schur, MUMPS on S_p": ["--linear-solver", "schur", "-fieldsplit_1_pc_type", "lu"],
    "MUMPS, reuse 0.1": ["--linear-solver", "direct", "--jacobian-reuse", "0.1"],
    "Schur, GAMG, reuse 0.1": ["--linear-solver", "schur", "--jacobian-reuse", "0.1"],
    **{
        f"Schur, GAMG, PC lag {lag}": [
            "--linear-solver",
            "schur",
            "-snes_lag_preconditioner",
            str(lag),
            "-snes_lag_preconditioner_persists",
        ]
        for lag in (3, 10)
    },
}


def run(h: float, ranks: int, variant: str, strain: float) -> dict:
    s = dense_triaxial(ranks, h, strain, VARIANTS[variant])
    res = s["results"]["1560"]
    return {
        "h": h,
        "dofs": s["mesh"]["dofs"],
        "ranks": ranks,
        "solver": variant,
        "steps": res["steps"],
        "newton": res["newton_iterations"],
        "krylov_per_newton": res["linear_iterations"] / res["newton_iterations"],
        "seconds": res["seconds"],
        "q_over_p_end": res["q_over_p_end"],
    }


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--h", default="0.00625,0.003", help="mesh sizes, m")
    p.add_argument("--ranks", default="1,2", help="numbers of MPI ranks")
    p.add_argument("--strain", type=float, default=0.005, help="final axial strain")
    p.add_argument("--variants", default=";".join(VARIANTS), help="names separated by ;")
    a = p.parse_args(argv)
    rows = []
    for h in (float(x) for x in a.h.split(",")):
        for ranks in (int(x) for x in a.ranks.split(",")):
            for variant in a.variants.split(";"):
                rows.append(run(h, ranks, variant, a.strain))
                print(rows[-1], flush=True)
    write_csv(RESULTS / "block_preconditioner.csv", rows)
    keys = ["dofs", "ranks", "solver", "steps", "newton", "krylov_per_newton", "seconds", "q_over_p_end"]
    print(markdown(rows, keys, {"krylov_per_newton": ".1f", "seconds": ".1f", "q_over_p_end": ".9f"}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
