"""h_stop(theta) of GSH layers on a base that takes up agitation, against Pouliquen's law.

An inclined layer (``problems/incline_flow.py``, one rank, 8 cells, 1 s from the local
rheology's steady layer) on an absorbing base (T_g + l_w dT_g/dn = 0, ``AbsorbingWall``)
stops, or flows, after 1 s. For each wall length l_w (grain diameters) and slope, h_stop is
bracketed by bisection in log h between a layer that stops (surface below 1 mm/s) and one that
does not (BISECTIONS halvings of [H_LO, H_HI]). Against h_stop = L d (tan theta2 - tan theta) /
(tan theta - tan theta1) with theta1 = 20.9 deg, theta2 = 32.8 deg, L = 1-2 (0.5 mm glass beads:
Pouliquen 1999; GDR MiDi 2004; Forterre & Pouliquen 2003). l_w is not fitted: 1 d is the
guess of a grain-sized wall length, 0.3 and 3 d show how h_stop depends on it. The adiabatic
base gives h_stop = 0 above the jamming angle (docs/dynamics.md).

    python -m benchmarks.incline_hstop   -> results/benchmarks/incline_hstop.csv
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from benchmarks.common import RESULTS, markdown, write_csv

ROOT = Path(__file__).resolve().parents[1]
WALL_LENGTHS = (0.3, 1.0, 3.0)  # grain diameters
ANGLES = (22.8, 22.9, 23.0, 23.1)  # deg: above the jamming angle 22.71, below the steepest local flow
H_LO, H_HI, BISECTIONS = 0.001, 0.016, 4  # m
D = 0.0005  # m, the default material's grain diameter
COLUMNS = ("h_stop_lo_mm", "h_stop_hi_mm", "h_stop_d", "pouliquen_L1_mm", "pouliquen_L2_mm")


def stops(theta: float, h: float, l_w: float) -> tuple[bool, dict]:
    """One run: does the layer stop within 1 s?"""
    out = RESULTS / "incline_hstop" / f"l{l_w:g}_t{theta:g}_h{h:.6f}"
    cmd = [sys.executable, str(ROOT / "problems" / "incline_flow.py"), "--angles", str(theta)]
    cmd += ["--thicknesses", f"{h:.6f}", "--ny", "8", "--time", "1", "--write-every", "0"]
    cmd += ["--base-T", "absorbing", "--wall-length", str(l_w), "--results", str(out)]
    subprocess.run(cmd + ["--quiet", "--no-pictures"], check=False, capture_output=True)
    run = json.loads((out / "incline_flow" / "summary.json").read_text())["results"]["runs"][0]
    return run["outcome"] == "stopped", run


def bracket(theta: float, l_w: float) -> dict:
    """h_stop between the thickest layer that stops and the thinnest that does not."""
    lo, hi = H_LO, H_HI  # stops at lo, flows at hi (checked)
    s_lo, _ = stops(theta, lo, l_w)
    s_hi, r_hi = stops(theta, hi, l_w)
    if not s_lo or s_hi:  # not bracketed: say which end failed
        why = "flows at H_LO" if not s_lo else "stops at H_HI"
        return {"l_w_d": l_w, "theta_deg": theta} | dict.fromkeys(COLUMNS, why)
    for _ in range(BISECTIONS):
        mid = math.sqrt(lo * hi)
        s, _ = stops(theta, mid, l_w)
        lo, hi = (mid, hi) if s else (lo, mid)
    t1, t2 = math.tan(math.radians(20.9)), math.tan(math.radians(32.8))
    t = math.tan(math.radians(theta))
    pouliquen = D * (t2 - t) / (t - t1)  # L = 1
    return {
        "l_w_d": l_w,
        "theta_deg": theta,
        "h_stop_lo_mm": 1e3 * lo,
        "h_stop_hi_mm": 1e3 * hi,
        "h_stop_d": math.sqrt(lo * hi) / D,
        "pouliquen_L1_mm": 1e3 * pouliquen,
        "pouliquen_L2_mm": 2e3 * pouliquen,
    }


def main() -> None:
    cases = [(theta, l_w) for l_w in WALL_LENGTHS for theta in ANGLES]
    with ThreadPoolExecutor(max_workers=2) as pool:  # two cores
        rows = list(pool.map(lambda c: bracket(*c), cases))
    write_csv(RESULTS / "incline_hstop.csv", rows)
    keys = list(rows[0])
    print(markdown(rows, keys, {k: ".3g" for k in keys}))


if __name__ == "__main__":
    main()
