"""The seed's stable shear band in simple shear at given pressure (problems/shear_cell.py).

Default material, a 20 mm periodic layer of dense grains (rho0 1570) under N = 100 kPa between
rough plates, P2 / DG1, sheared to a strain of 2; the band is seeded by a layer at mid-height
whose initial T_g is twice the rest (``--hot-layer 1``: T_g barely enters the stress at rest,
so the start is in equilibrium). With the lengths (``--strain-gradient``: l_g = 4 d, c_rho =
10, and the plastic continuation) and without. Reported: the band's half-maximum width in the
shear rate (grain diameters), its density against the outside's and the seed's rho_F =
rho_cp/(1 + a) [5-8], the plate's shear stress, steps and wall time; (1) against the mesh (16,
32, 64 cells across at 1 /s), (2) against the plate speed (0.1 to 1000 /s on 32 cells).

    python -m benchmarks.shear_band [--rates 0.1 1 10 100 300 1000]
        -> results/benchmarks/shear_band.csv
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from benchmarks.common import RESULTS, write_csv

ROOT = Path(__file__).resolve().parents[1]
LAYER = ["--degree", "2", "--height", "0.02", "--length", "0.00125", "--normal-stress", "1e5"]
LAYER += ["--rho0", "1570", "--hot-layer", "1", "--strain", "2"]
LENGTHS = ["--strain-gradient", "--yield-treatment", "plastic"]


def sweep(ny: int, rates: list[float], lengths: bool, out: Path) -> list[dict]:
    folder = out / f"ny{ny}_{'lengths' if lengths else 'local'}_{len(rates)}rates"
    cmd = [sys.executable, str(ROOT / "problems" / "shear_cell.py"), *LAYER, "--ny", str(ny)]
    cmd += ["--rates", ",".join(f"{r:g}" for r in rates), "--results", str(folder), "--quiet"]
    cmd += LENGTHS if lengths else []
    t0 = time.perf_counter()
    subprocess.run(cmd, check=False)
    wall = time.perf_counter() - t0
    s = json.loads((folder / "shear_cell" / "summary.json").read_text())
    rows = []
    for r in s["results"]["runs"]:
        b = r.get("band") or {}
        rows.append(
            {
                "ny": ny,
                "lengths": lengths,
                "shear_rate": r["shear_rate"],
                "status": r["status"],
                "tau": r["tau"],
                "mu": r["mu"],
                "width_d": b.get("width_d"),
                "rho_band": b.get("rho_band"),
                "rho_outside": b.get("rho_outside"),
                "rho_F_seed": b.get("rho_F_seed_5_8"),
                "steps": r["steps"],
                "seconds": r["seconds"],
                "sweep_wall_s": wall,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rates", type=float, nargs="+", default=[0.1, 1, 10, 100, 300, 1000])
    p.add_argument("--out", type=Path, default=RESULTS / "shear_band")
    args = p.parse_args()
    rows = sweep(16, [1.0], False, args.out)
    for ny in (16, 32, 64):
        rows += sweep(ny, [1.0], True, args.out)
    rows += sweep(32, args.rates, True, args.out)
    write_csv(RESULTS / "shear_band.csv", rows)


if __name__ == "__main__":
    main()
