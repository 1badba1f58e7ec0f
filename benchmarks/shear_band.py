"""The seed's stable shear band in simple shear at given pressure (problems/shear_cell.py).

Default material, a 20 mm periodic layer of dense grains (rho0 1570) under N = 100 kPa between
rough plates, P2 / DG1, sheared to a strain of 2; the band is seeded by a layer at mid-height
whose initial T_g is twice the rest (``--hot-layer 1``: T_g barely enters the stress at rest,
so the start is in equilibrium). With the lengths (``--strain-gradient``: l_g = 4 d, c_rho =
10, and the plastic continuation) and without. Reported: the band's half-maximum width in the
shear rate (grain diameters), its density against the outside's and the seed's rho_F =
rho_cp/(1 + a) [5-8], the plate's shear stress, steps and wall time; (1) against the mesh (16,
32, 64 cells across at 1 /s), (2) against the plate speed (0.1 to 1000 /s on 32 cells);
``--lengths-scan``: (3) against the gradient length l_g = 2, 4, 8 d (c_rho = 10; 64, 32, 32
cells: h <= l_g / 3) and the density-gradient coefficient c_rho = 5, 10, 20 (l_g = 4 d, 32 cells)
at 1 /s.

    python -m benchmarks.shear_band [--rates 0.1 1 10 100 300 1000]
        -> results/benchmarks/shear_band.csv
    python -m benchmarks.shear_band --lengths-scan -> results/benchmarks/shear_band_lengths.csv
    python -m benchmarks.shear_band --against-rate -> results/benchmarks/shear_band_rate.csv, .png

``--against-rate``: (4) the band's width and the shear stress against the plate rate at given
pressure and at given volume (``--constant-volume``: the band forms at a plate, read as its
mirror image; benchmarks/plate_dilation.py says why), 16 cells, 0.1 to 1000 /s.
"""

from __future__ import annotations

import argparse
import csv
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


D_GRAIN = 5e-4  # m, the default material's d


def profile_width(folder: Path) -> tuple[float, float]:
    """(half-maximum width of the shear rate dv_x/dy across the layer in grain diameters, peak
    over minimum rate) from the scene's last profiles.csv: a second reading of the band that
    also sees wide, weak bands, which the band reader (contrast >= 3 to the median) skips."""
    import numpy as np

    rows = list(csv.DictReader((folder / "shear_cell" / "profiles.csv").open()))
    y = np.array([float(r["y"]) for r in rows])
    rate = np.gradient(np.array([float(r["v_x"]) for r in rows]), y)
    above = y[rate >= 0.5 * rate.max()]
    return float(np.ptp(above)) / D_GRAIN, float(rate.max() / max(rate.min(), 1e-300))


def sweep(
    ny: int,
    rates: list[float],
    lengths: bool,
    out: Path,
    l_g: float = 4.0,
    c_rho: float = 10.0,
    constant_volume: bool = False,
) -> list[dict]:
    tag = "" if (l_g, c_rho) == (4.0, 10.0) else f"_lg{l_g:g}_crho{c_rho:g}"
    tag += "_volume" if constant_volume else ""
    folder = out / f"ny{ny}_{'lengths' if lengths else 'local'}_{len(rates)}rates{tag}"
    cmd = [sys.executable, str(ROOT / "problems" / "shear_cell.py"), *LAYER, "--ny", str(ny)]
    cmd += ["--rates", ",".join(f"{r:g}" for r in rates), "--results", str(folder), "--quiet"]
    cmd += LENGTHS if lengths else []
    cmd += ["--constant-volume", "--no-pictures"] if constant_volume else []
    if tag:
        cmd += ["--set", f"gradient_length={l_g:g}", "--set", f"density_gradient={c_rho:g}"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=False)
    wall = time.perf_counter() - t0
    s = json.loads((folder / "shear_cell" / "summary.json").read_text())
    rate_width, rate_contrast = profile_width(folder) if len(rates) == 1 else (None, None)
    rows = []
    for r in s["results"]["runs"]:
        b = r.get("band") or {}
        rows.append(
            {
                "ny": ny,
                "lengths": lengths,
                "gradient_length_d": l_g if lengths else 0.0,
                "density_gradient": c_rho if lengths else 0.0,
                "constant_volume": constant_volume,
                "shear_rate": r["shear_rate"],
                "status": r["status"],
                "tau": r["tau"],
                "mu": r["mu"],
                "sigma_s": r.get("sigma_s"),
                "P": r.get("P"),
                "band_at_plate": b.get("wall"),
                "width_d": b.get("width_d"),
                "rho_band": b.get("rho_band"),
                "rho_outside": b.get("rho_outside"),
                "rho_F_seed": b.get("rho_F_seed_5_8"),
                "rate_hm_width_d": rate_width,
                "rate_max_over_min": rate_contrast,
                "steps": r["steps"],
                "seconds": r["seconds"],
                "sweep_wall_s": wall,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    return rows


def draw_against_rate(rows: list[dict], path: Path) -> None:
    """Width and sigma_s against the plate rate, at given pressure and at given volume."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_w, ax_s) = plt.subplots(1, 2, figsize=(10, 4))
    for volume, colour, label in ((False, "C0", "given pressure (100 kPa)"), (True, "C3", "given volume")):
        runs = [r for r in rows if r["constant_volume"] == volume and r["status"] == "ok"]
        banded = [r for r in runs if r["width_d"] is not None]
        ax_w.semilogx(
            [r["shear_rate"] for r in banded], [r["width_d"] for r in banded], "o-", c=colour, label=label
        )
        filled = [r["shear_rate"] for r in runs if r["width_d"] is None]
        ax_w.semilogx(filled, [38.0 if volume else 40.0] * len(filled), "x", c=colour, ms=9)
        ax_s.loglog(
            [r["shear_rate"] for r in runs], [r["sigma_s"] / 1e3 for r in runs], "o-", c=colour, label=label
        )
    ax_w.axhline(40.0, c="grey", lw=0.5)
    ax_w.text(0.12, 34.0, "x: no band (the layer flows uniformly; 40 d = the layer)", fontsize=8)
    ax_w.set(xlabel="plate rate (1/s)", ylabel="band width (d)", ylim=(0, 42))
    ax_w.set_title("band width: fixed at given volume, widening at given pressure", fontsize=9)
    ax_s.set(xlabel="plate rate (1/s)", ylabel="sigma_s = |dev sigma| (kPa)")
    ax_s.set_title("shear stress: rate independent, then rising", fontsize=9)
    for ax in (ax_w, ax_s):
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle("dense layer 1570 kg/m^3, 20 mm, l_g = 4 d, c_rho = 10, 16 cells, strain 2", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rates", type=float, nargs="+", default=[0.1, 1, 10, 100, 300, 1000])
    p.add_argument("--out", type=Path, default=RESULTS / "shear_band")
    p.add_argument("--lengths-scan", action="store_true", help="(3): width against l_g and c_rho")
    p.add_argument("--against-rate", action="store_true", help="(4): given pressure and given volume")
    args = p.parse_args()
    if args.against_rate:
        rates = [0.1, 1, 10, 30, 100, 200, 300, 500, 1000]
        rows = sweep(16, rates, True, args.out) + sweep(16, rates, True, args.out, constant_volume=True)
        write_csv(RESULTS / "shear_band_rate.csv", rows)
        draw_against_rate(rows, RESULTS / "shear_band_rate.png")
        return
    if args.lengths_scan:
        rows = []
        for ny, l_g, c_rho in (
            (64, 2.0, 10.0),
            (32, 4.0, 10.0),
            (32, 8.0, 10.0),
            (32, 4.0, 5.0),
            (32, 4.0, 20.0),
        ):
            rows += sweep(ny, [1.0], True, args.out, l_g, c_rho)
        write_csv(RESULTS / "shear_band_lengths.csv", rows)
        return
    rows = sweep(16, [1.0], False, args.out)
    for ny in (16, 32, 64):
        rows += sweep(ny, [1.0], True, args.out)
    rows += sweep(32, args.rates, True, args.out)
    write_csv(RESULTS / "shear_band.csv", rows)


if __name__ == "__main__":
    main()
