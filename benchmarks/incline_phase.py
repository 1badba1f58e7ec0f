"""Phase diagram of inclined layers: flowing, localized, decelerating, ... against slope and
thickness, with an adiabatic, a cold (T_g = 0) and an absorbing base (T_g + l dT_g/dn = 0,
l = 1 grain diameter: a wall that takes up part of the agitation).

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
ANGLES, THICKNESSES = "22.5,22.9,23.1,23.5,24.5", "0.002,0.003,0.005,0.01,0.02"
MARKS = {"steady": "go", "localized": "m^", "accelerating": "r>", "decelerating": "b<", "stopped": "ks"}
MARKS |= {"diverged": "kx", "rho_bar": "c*"}
BASES = ("adiabatic", "cold", "absorbing")
WHAT = {"adiabatic": "T_g no flux", "cold": "T_g = 0", "absorbing": "T_g + d dT_g/dn = 0"}


def start(base: str) -> subprocess.Popen:
    """One sweep over ANGLES x THICKNESSES with this base condition (one rank, 8 cells, 1 s)."""
    cmd = [sys.executable, str(ROOT / "problems" / "incline_flow.py"), "--angles", ANGLES]
    cmd += ["--thicknesses", THICKNESSES, "--ny", "8", "--time", "1", "--write-every", "0"]
    cmd += ["--base-T", base, "--wall-length", "1", "--results", str(RESULTS / f"incline_phase_{base}")]
    return subprocess.Popen(cmd + ["--quiet", "--no-pictures"])


def read(base: str) -> tuple[list[dict], dict]:
    summary = json.loads((RESULTS / f"incline_phase_{base}" / "incline_flow" / "summary.json").read_text())
    return summary["results"]["runs"], summary["results"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reuse", action="store_true")
    a = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not a.reuse:  # two sweeps at a time (two cores)
        running: list[subprocess.Popen] = []
        for base in BASES:
            if len(running) == 2:
                running.pop(0).wait()
            running.append(start(base))
        for p in running:
            p.wait()
    fig, axes = plt.subplots(1, len(BASES), figsize=(16, 4.2), sharey=True)
    rows = []
    for ax, base in zip(axes, BASES, strict=True):
        runs, res = read(base)
        for r in runs:
            rows.append(
                {"base": base}
                | {
                    k: r.get(k)
                    for k in ("theta_deg", "h", "outcome", "u_surface", "rate_spread", "t", "seconds")
                }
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
        ax.set_title(f"{base} base ({WHAT[base]}), after 1 s", fontsize=10)
        ax.set_xlabel("slope (deg)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("layer thickness h (mm)")
    axes[-1].legend(fontsize=7)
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
