"""h_stop(theta) set by the gradient energies, on an adiabatic base, against Pouliquen's law.

A layer of ``glass_beads_loose_bound`` (``problems/incline_flow.py``: P2 with the strain- and
density-gradient energies, l_g = 4 d = 2 mm, c_rho = 10; 16 cells; 10 d of surface load; one
rank; 2 s from the local rheology's steady layer; base and surface adiabatic for T_g) stops
(surface below 1 mm/s at 2 s) or does not (it flows, or breaks up where its shear is
unstable). The local rheology has no h_stop: its steady layer exists at every thickness above
the jamming angle 22.71 deg. For each slope h_stop is bracketed by bisection in log h between a
layer that stops and one that does not (BISECTIONS halvings of [H_LO, H_HI]). Against
h_stop = L d (tan theta2 - tan theta)/(tan theta - tan theta1), theta1 = 20.9 deg, theta2 = 32.8
deg, L = 1-2 (0.5 mm glass beads: Pouliquen 1999; GDR MiDi 2004). Nothing is fitted: l_g is the
value the biaxial band set. ``--natural-walls``: the gradient energies' natural condition at
base and surface (no double traction) instead of the held gradients of the starting layer.

    python -m benchmarks.incline_hstop_lengths [--natural-walls] [--gradient-length 2] [--reuse]
        (about 8 minutes on two cores) -> results/benchmarks/incline_hstop_lengths[_natural].csv
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

from benchmarks.common import RESULTS, ROOT, markdown, write_csv

MATERIAL = "glass_beads_loose_bound"
ANGLES = (23.0, 23.5, 24.0, 25.0, 26.0)  # deg: above the jamming angle 22.71
H_LO, H_HI, BISECTIONS = 0.0005, 0.004, 3  # m: one grain diameter to 8 d; brackets 1.3 wide
D = 0.0005  # m, the material's grain diameter
THETA1, THETA2 = 20.9, 32.8  # Pouliquen (1999)


REUSE = False  # --reuse: read the runs of an earlier call
LENGTH: float | None = None  # --gradient-length: l_g in grain diameters (default: the material's)


def stops(theta: float, h: float, natural: bool) -> tuple[bool, dict]:
    """One run: has the layer stopped at 2 s?"""
    out = RESULTS / run_name(natural) / f"t{theta:g}_h{h:.6f}"
    summary = out / "incline_flow" / "summary.json"
    cmd = [sys.executable, str(ROOT / "problems" / "incline_flow.py"), "--material", MATERIAL]
    cmd += ["--strain-gradient", "--degree", "2", "--surface-load", "10", "--time", "2"]
    cmd += ["--jacobian-reuse", "0.3", "--angles", str(theta), "--thicknesses", f"{h:.6f}"]
    cmd += ["--gradient-walls", "natural" if natural else "held"]
    cmd += [] if LENGTH is None else ["--set", f"gradient_length={LENGTH:g}"]
    cmd += ["--write-every", "0", "--results", str(out), "--quiet", "--no-pictures"]
    if not (REUSE and summary.is_file()):
        subprocess.run(cmd, check=False, capture_output=True)
    run = json.loads(summary.read_text())["results"]["runs"][0]
    return run["outcome"] == "stopped", run


def run_name(natural: bool) -> str:
    length = "" if LENGTH is None else f"_lg{LENGTH:g}"
    return "incline_hstop_lengths" + ("_natural" if natural else "") + length


def pouliquen_mm(theta: float, L: float) -> float:
    t1, t2, t = (math.tan(math.radians(a)) for a in (THETA1, THETA2, theta))
    return 1e3 * L * D * (t2 - t) / (t - t1)


def bracket(theta: float, natural: bool) -> dict:
    """h_stop between the thickest layer that stops and the thinnest that does not, with the
    outcome of the latter."""
    row = {"theta_deg": theta, "pouliquen_L1_mm": pouliquen_mm(theta, 1.0)}
    row["pouliquen_L2_mm"] = pouliquen_mm(theta, 2.0)
    lo, hi = H_LO, H_HI
    s_lo, r_lo = stops(theta, lo, natural)
    s_hi, r_hi = stops(theta, hi, natural)
    if not s_lo or s_hi:  # not bracketed: say which end
        row["note"] = f"{'flows' if not s_lo else 'stops'} at {1e3 * (lo if not s_lo else hi):g} mm"
        row |= dict.fromkeys(("h_stop_lo_mm", "h_stop_hi_mm", "h_stop_d", "Fr_above"), math.nan)
        row["above"] = (r_lo if not s_lo else r_hi)["outcome"]
        return row
    for _ in range(BISECTIONS):
        mid = math.sqrt(lo * hi)
        s, r = stops(theta, mid, natural)
        if s:
            lo = mid
        else:
            hi, r_hi = mid, r
    row |= {"h_stop_lo_mm": 1e3 * lo, "h_stop_hi_mm": 1e3 * hi, "h_stop_d": math.sqrt(lo * hi) / D}
    row |= {"above": r_hi["outcome"], "Fr_above": r_hi["Fr"], "note": ""}
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--natural-walls", action="store_true", help="no double traction at base and surface")
    ap.add_argument("--reuse", action="store_true", help="read the runs of an earlier call")
    ap.add_argument("--gradient-length", type=float, help="l_g in grain diameters (default: 4)")
    args = ap.parse_args()
    global REUSE, LENGTH
    REUSE, LENGTH = args.reuse, args.gradient_length
    with ThreadPoolExecutor(max_workers=2) as pool:  # two cores
        rows = list(pool.map(lambda th: bracket(th, args.natural_walls), ANGLES))
    write_csv(RESULTS / f"{run_name(args.natural_walls)}.csv", rows)
    keys = list(rows[0])
    print(markdown(rows, keys, {k: ".3g" for k in keys}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
