"""Where an agitated intruder would stop: its speed against its height in a stratified packing.

``problems/intruder.py --stratification S``: the packing's weight is 1 + S (H/2 - z)/H times
rho g (heavier below), the intruder's 1 + E (``--excess``). Above the level z_n = H/2 - E H/S it
is heavier than the grains around it, below it lighter: agitated by the remote band, it sinks
above z_n and rises below, and a stop where the buoyancy balances (Archimedes) is a zero of its
speed at z_n that attracts from both sides. The mesh is fixed, so the intruder is not carried
to z_n; its speed is read at each height of HEIGHTS (one run and its neutral twin each, 0.1
rad/s, the scene's 0.008 turns, 1 rank). Read off: the zero of the speed (linear between the
two heights around it) against z_n, and the speed over the local excess weight as the mesh
holds it (the mobility; cell by cell the intruder's weight differs from the exact ring's).
``--rigid`` does the same with a rigid ring.

    python -m benchmarks.intruder_buoyancy [--rigid] [--nr 20]
        [--reuse] -> results/benchmarks/intruder_buoyancy[_rigid].{csv,md,png}
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from benchmarks.common import RESULTS, ROOT, markdown, write_csv

S, EXCESS = 1.0, 0.1  # the packing's weight 1.5 rho g at the base to 0.5 at the lid; z_n = 4 mm
HEIGHTS = (0.0032, 0.0036, 0.004, 0.0044, 0.0048, 0.0056, 0.0064)  # m: its centre (H = 10 mm)


def one(z0: float, rigid: bool, nr: int, reuse: bool) -> dict:
    name = f"intruder_buoyancy{'_rigid' if rigid else ''}"
    out = RESULTS / name / f"z{1e3 * z0:.2f}mm"
    cmd = [sys.executable, str(ROOT / "problems" / "intruder.py"), "--stratification", str(S)]
    cmd += ["--excess", str(EXCESS), "--intruder-z", str(z0), "--nr", str(nr), "--results", str(out)]
    cmd += ["--rigid"] if rigid else []
    if not (reuse and (out / "intruder" / "summary.json").exists()):
        subprocess.run(cmd + ["--quiet", "--no-pictures"], check=False, capture_output=True)
    s = json.loads((out / "intruder" / "summary.json").read_text())
    r, run = s["results"], s["results"]["runs"][0]
    v, cells = run["excess_sinking_speed_late"], run["local_excess_cells"]
    return {
        "z_mm": 1e3 * z0,
        "local_excess": r["local_excess"],
        "local_excess_cells": cells,
        "status": s["status"],
        "sinking_speed": v,
        "speed_over_local_excess_cells": v / cells if cells else float("nan"),
        "T_g_intruder": run["T_g_intruder_end"],
        "neutral_level_mm": 1e3 * r["neutral_level_z"],
    }


def draw(rows: list[dict], zero: float, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.4))
    ax.plot(
        [r["sinking_speed"] for r in rows],
        [r["z_mm"] for r in rows],
        "o-",
        label="GSH (excess over the twin)",
    )
    ax.axhline(rows[0]["neutral_level_mm"], color="k", ls="--", lw=1, label="level of equal weight z_n")
    ax.axhline(zero, color="C1", ls=":", lw=1, label=f"zero of the speed, {zero:.3f} mm")
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("sinking speed (m/s; < 0: rising)")
    ax.set_ylabel("intruder height z (mm)")
    ax.set_title(f"stratified packing, S = {S:g}, intruder 1 + {EXCESS:g}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rigid", action="store_true", help="a rigid ring instead of heavier grains")
    p.add_argument("--nr", type=int, default=20, help="cells across the gap")
    p.add_argument("--reuse", action="store_true", help="read the runs of an earlier call where they exist")
    args = p.parse_args()
    with ThreadPoolExecutor(max_workers=2) as pool:  # two cores
        rows = list(pool.map(lambda z: one(z, args.rigid, args.nr, args.reuse), HEIGHTS))
    z = np.array([r["z_mm"] for r in rows])
    v = np.array([r["sinking_speed"] for r in rows])
    k = int(np.flatnonzero(np.diff(np.sign(v)) != 0)[0])  # the sign change nearest the base
    zero = float(z[k] - v[k] * (z[k + 1] - z[k]) / (v[k + 1] - v[k]))
    name = f"intruder_buoyancy{'_rigid' if args.rigid else ''}"
    RESULTS.mkdir(parents=True, exist_ok=True)
    write_csv(RESULTS / f"{name}.csv", rows)
    table = markdown(rows, list(rows[0]), {k: ".4g" for k in rows[0] if k != "status"})
    line = f"zero of the speed: {zero:.4f} mm (z_n = {rows[0]['neutral_level_mm']:.4f} mm)"
    (RESULTS / f"{name}.md").write_text(table + "\n\n" + line + "\n")
    print(table + "\n" + line)
    draw(rows, zero, RESULTS / f"{name}.png")


if __name__ == "__main__":
    main()
