"""Uniform dense flow from the FEM shear cell, against the mesh-free steady states [3b-17a, 3b-18a].

The incline issue's item 5 measured in the finite-element shear cell (``problems/shear_cell.py``,
rough plates, periodic, inertia off), not only mesh-free (``benchmarks.dense_flow``):

1. Fixed density (``--constant-volume``) at the critical densities rho_c of 1, 10 and 100 kPa:
   the cell's mean P and sigma_s = |dev sigma| after a shear strain of 2 at gamma_dot = 0.01 and
   v_s = 100 .. 1000 /s; fits P - P_c = e1 v_s^n, sigma_s - sigma_c = e2 v_s^n over the fastest
   half (exponent n; e1, e2 at n = 2) against ``closed_forms.bagnold_coefficients``; every run
   against ``closed_forms.critical_state`` of its density and rate.
2. Fixed normal stress (the top plate under N; the seed's [3b-18a] holds P_0, the mean stress:
   in steady simple shear here P = N to 1e-8) at 1, 10 and 100 kPa, at 0.01 and 1 /s and at
   0.1 .. 0.9 of the rate where the steady friction at N is largest
   (``closed_forms.largest_steady_friction``): the density and sigma_s/P against the rate,
   against ``closed_forms.simple_shear_at_normal_stress``.

    python -m benchmarks.dense_flow_fem [--ranks 2]   -> results/benchmarks/dense_flow_fem.csv
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

from benchmarks.common import RESULTS, markdown, write_csv
from gsh_fem.material import closed_forms as cf
from gsh_fem.material.parameters import load_material

ROOT = Path(__file__).resolve().parents[1]
PRESSURES = (1e3, 1e4, 1e5)  # Pa
FIXED_DENSITY_RATES = (0.01, 141.4, 424.3, 1414.2)  # gamma_dot, 1/s (v_s = 0.007, 100, 300, 1000)
FIXED_STRESS_FRACTIONS = (0.1, 0.3, 0.6, 0.9)  # of the rate of the largest steady friction at N


def shear_cell(options: list[str], ranks: int, where: Path) -> tuple[dict, float]:
    """One shear-cell sweep: its summary's results and the wall time (start-up included)."""
    t0 = time.perf_counter()
    cmd = ["mpirun", "-n", str(ranks), sys.executable, str(ROOT / "problems" / "shear_cell.py")]
    cmd += options + ["--no-pictures", "--quiet", "--results", str(where)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=os.environ)
    if r.returncode != 0:
        raise RuntimeError(f"shear_cell {' '.join(options)} failed:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}")
    summary = json.loads((where / "shear_cell" / "summary.json").read_text())
    return summary["results"], time.perf_counter() - t0


def relative(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


COMPARED = ("rho", "P", "sigma_s", "mu")


def row(control: str, value: float, r: dict) -> dict:
    """One run of a sweep: its steady numbers and their relative distance to the mesh-free state."""
    out = {"control": control, "value": value, "rate": r["shear_rate"], "rho": r["rho"], "P": r["P"]}
    out |= {"sigma_s/P": r["sigma_s"] / r["P"], "mu": r["mu"]}
    return out | {f"{k}_vs_uniform": relative(r[k], r["uniform"][k]) for k in COMPARED}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ranks", type=int, default=2)
    args = ap.parse_args()
    mat = load_material()
    slow = cf.rate_tensor("simple_shear", 1e-2)
    rows, fits = [], []
    for p in PRESSURES:
        rho = cf.critical_density(mat, p, slow)
        rates = ",".join(f"{r:g}" for r in FIXED_DENSITY_RATES)
        opts = ["--constant-volume", "--rho0", f"{rho:.10g}", "--normal-stress", f"{p:g}", "--rates", rates]
        res, wall = shear_cell(opts, args.ranks, RESULTS / "dense_flow_fem" / f"rho_{p:g}")
        b = res["bagnold_fixed_density"]
        fits.append(
            {
                "rho": rho,
                "p_c": p,
                "exponent_P": b["exponent_P"],
                "exponent_sigma_s": b["exponent_sigma_s"],
                "e1": b["e1"],
                "e1_closed_form": b["e1_closed_form"],
                "e2": b["e2"],
                "e2_closed_form": b["e2_closed_form"],
                "seconds": wall,
            }
        )
        rows += [row("density", rho, r) for r in res["runs"]]
    for p in PRESSURES:
        top = cf.largest_steady_friction(mat, p)[1]  # the rate of the largest steady friction
        rates = ",".join(f"{r:.4g}" for r in (0.01, 1.0) + tuple(f * top for f in FIXED_STRESS_FRACTIONS))
        rho0 = cf.critical_density(mat, p, slow)
        opts = ["--normal-stress", f"{p:g}", "--rho0", f"{rho0:.10g}", "--rates", rates]
        res, wall = shear_cell(opts, args.ranks, RESULTS / "dense_flow_fem" / f"N_{p:g}")
        rows += [row("normal stress", p, r) for r in res["runs"]]
        fits.append({"p_c": p, "control": "normal stress", "seconds": wall})
    write_csv(RESULTS / "dense_flow_fem.csv", rows)
    fixed = [f for f in fits if "e1" in f]
    print(markdown(fixed, list(fixed[0]), {k: ".6g" for k in fixed[0]}))
    print(markdown(rows, list(rows[0]), {k: ".6g" for k in rows[0]}))
    walls = ", ".join(f"{f['seconds']:.0f}" for f in fits)
    print(f"wall seconds per sweep ({args.ranks} ranks, start-up included): {walls}")
    worst = max(r[f"{k}_vs_uniform"] for r in rows for k in COMPARED)
    print(f"largest FEM - mesh-free difference, relative: {worst:.2e}")
    print(f"v_s = gamma_dot / sqrt 2; fastest v_s {FIXED_DENSITY_RATES[-1] / math.sqrt(2):.0f} /s")


if __name__ == "__main__":
    main()
