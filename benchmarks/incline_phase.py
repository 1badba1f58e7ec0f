"""Phase diagram of inclined layers: flowing, localized, decelerating, ... against slope and
thickness, with an adiabatic and a cold (T_g = 0) base.

Runs problems/incline_flow.py (as a user does: one rank, 8 cells across the layer, 1 s from
the local rheology's steady layer) over slopes 22.5-24.5 deg and thicknesses 3-20 mm for each
base condition, and draws the outcomes in the (slope, thickness) plane with the jamming angle,
the angle where a layer at rest starts and the steepest local steady flow.
Writes results/benchmarks/incline_phase.{csv,png}.

    python -m benchmarks.incline_phase [--reuse]   # --reuse: read the runs of an earlier call
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

from benchmarks.common import RESULTS

ROOT = Path(__file__).resolve().parents[1]
ANGLES, THICKNESSES = "22.5,22.9,23.1,23.5,24.5", "0.003,0.005,0.01,0.02"
MARKS = {"steady": "go", "localized": "m^", "accelerating": "r>", "decelerating": "b<", "stopped": "ks"}
MARKS["diverged"] = "kx"


def sweep(base: str, reuse: bool) -> tuple[list[dict], dict]:
    out = RESULTS / f"incline_phase_{base}"
    if not reuse:
        cmd = [sys.executable, str(ROOT / "problems" / "incline_flow.py"), "--angles", ANGLES]
        cmd += ["--thicknesses", THICKNESSES, "--ny", "8", "--time", "1", "--write-every", "0"]
        cmd += ["--base-T", base, "--results", str(out), "--quiet"]
        subprocess.run(cmd, check=False)
    summary = json.loads((out / "incline_flow" / "summary.json").read_text())
    return summary["results"]["runs"], summary["results"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reuse", action="store_true")
    a = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    rows = []
    for ax, base in zip(axes, ("adiabatic", "cold"), strict=True):
        runs, res = sweep(base, a.reuse)
        for r in runs:
            rows.append(
                {"base": base}
                | {k: r.get(k) for k in ("theta_deg", "h", "outcome", "u_surface", "rate_spread", "t")}
            )
        for name, fmt in MARKS.items():
            sel = [r for r in runs if r["outcome"] == name]
            if sel:
                ax.plot([r["theta_deg"] for r in sel], [r["h"] * 1e3 for r in sel], fmt, ms=8, label=name)
        for key, c, lab in (
            ("jamming_angle_deg", "k", "jamming angle"),
            ("start_angle_closed_form_deg", "r", "a layer at rest starts"),
            ("steepest_local_flow_deg", "g", "steepest local steady flow"),
        ):
            ax.axvline(res[key], color=c, ls=":", label=lab)
        ax.set_title(f"{base} base (T_g {'no flux' if base == 'adiabatic' else '= 0'}), after 1 s")
        ax.set_xlabel("slope (deg)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("layer thickness h (mm)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    RESULTS.mkdir(parents=True, exist_ok=True)
    fig.savefig(RESULTS / "incline_phase.png", dpi=110)
    with open(RESULTS / "incline_phase.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    for r in rows:
        print(r)


if __name__ == "__main__":
    main()
