"""Time per step of the GSH dynamics against the number of unknowns, 1 and 2 ranks, with and
without Jacobian reuse: the triaxial scene (3D, dense 1560, smooth platens, 100 kPa, 1e-3 /s)
through its peak region (to ``--strain``), at several mesh sizes h. Each run's milliseconds
per accepted step are its dynamics' seconds (summary.json, start-up and meshing excluded)
over its steps; Newton iterations per step beside them.

    python -m benchmarks.dynamics_scaling [--h 0.0125,0.00625,0.004] [--strain 0.005]
    -> results/benchmarks/dynamics_scaling.csv and dynamics_scaling.png (log-log)
"""

from __future__ import annotations

import argparse
import sys

from benchmarks.common import RESULTS, dense_triaxial, markdown, write_csv


def run(h: float, ranks: int, reuse: float, strain: float) -> dict:
    s = dense_triaxial(ranks, h, strain, ["--jacobian-reuse", str(reuse)])
    res = s["results"]["1560"]
    steps = res["steps"]
    return {
        "h": h,
        "dofs": s["mesh"]["dofs"],
        "ranks": ranks,
        "reuse": reuse,
        "steps": steps,
        "rejected": res["rejected_steps"],
        "newton_per_step": res["newton_iterations"] / steps,
        "seconds": res["seconds"],
        "ms_per_step": 1e3 * res["seconds"] / steps,
        "q_over_p_end": res["q_over_p_end"],
    }


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--h", default="0.0125,0.00625,0.004,0.003", help="mesh sizes, m")
    p.add_argument("--strain", type=float, default=0.005, help="final axial strain")
    a = p.parse_args(argv)
    rows = []
    for h in (float(x) for x in a.h.split(",")):
        for ranks in (1, 2):
            for reuse in (0.0, 0.1):
                rows.append(run(h, ranks, reuse, a.strain))
                r = rows[-1]
                print(
                    f"h {h:g}: {r['dofs']} dofs, {ranks} rank(s), reuse {reuse:g}: {r['steps']} steps, "
                    f"{r['newton_per_step']:.2f} Newton/step, {r['ms_per_step']:.0f} ms/step",
                    flush=True,
                )
    RESULTS.mkdir(parents=True, exist_ok=True)
    write_csv(RESULTS / "dynamics_scaling.csv", rows)
    keys = ["h", "dofs", "ranks", "reuse", "steps", "newton_per_step", "ms_per_step", "q_over_p_end"]
    print(markdown(rows, keys, {"newton_per_step": ".2f", "ms_per_step": ".0f", "q_over_p_end": ".7f"}))
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4))
    for ranks in (1, 2):
        for reuse in (0.0, 0.1):
            sel = [r for r in rows if r["ranks"] == ranks and r["reuse"] == reuse]
            ax.loglog(
                [r["dofs"] for r in sel],
                [r["ms_per_step"] for r in sel],
                "o-" if reuse else "s--",
                label=f"{ranks} rank{'s' if ranks > 1 else ''}, reuse {reuse:g}",
            )
    ax.set_xlabel("unknowns")
    ax.set_ylabel("ms per accepted step")
    ax.set_title("GSH dynamics, 3D triaxial (dense, through the peak)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(RESULTS / "dynamics_scaling.png", dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
