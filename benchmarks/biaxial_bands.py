"""Biaxial compression (problems/biaxial.py) on a sequence of meshes, with and without lengths.

Default material, rho0 1570, 100 kPa, 1e-3 /s, 16 x 32 mm with a 0.2 mm dent, P2 / DG1, to 8%
axial strain. Variants: ``local`` (no length; beyond the yield ray as the law has it),
``plastic`` (no length, the plastic continuation beyond Y = 1), ``strain_gradient`` (the seed's
energy alone, l_g = 4 d = 2 mm), ``regularised`` (it, the density-gradient energy with c_rho =
10 and the plastic continuation). For each mesh size h (default 2, 1.33, 1 mm:
l_g to l_g/2): the status, the strain reached, the peak (q/p, strain), q/p at 4, 6 and 8%, the
share of int v_s dA in the 20% of the area that shears most at the end, the band (if the band
reader finds one), steps and wall time. Each run is one scene call (a subprocess).

    python -m benchmarks.biaxial_bands [--h 0.002 0.00133 0.001] [--variants local regularised]
        -> results/benchmarks/biaxial_bands.{csv,png}
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.common import RESULTS

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = {
    "local": [],
    "plastic": ["--yield-treatment", "plastic"],
    "strain_gradient": ["--strain-gradient", "--set", "gradient_length=4", "--set", "density_gradient=0"],
    "regularised": [
        "--strain-gradient",
        "--yield-treatment",
        "plastic",
        "--set",
        "gradient_length=4",
        "--set",
        "density_gradient=10",
    ],
}


def one(h: float, variant: str, strain: float, out: Path) -> dict:
    folder = out / f"{variant}_h{h * 1e3:.2f}mm"
    cmd = [sys.executable, str(ROOT / "problems" / "biaxial.py"), "--h", str(h), "--strain", str(strain)]
    cmd += ["--results", str(folder), "--quiet", *VARIANTS[variant]]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=False)
    wall = time.perf_counter() - t0
    s = json.loads((folder / "biaxial" / "summary.json").read_text())
    r = s["results"]
    c = np.genfromtxt(folder / "biaxial" / "curves.csv", delimiter=",", names=True)
    qp = c["q"] / c["p"]
    at = {
        f"q_over_p_at_{e:g}": float(np.interp(e, c["axial_strain"], qp, right=np.nan))
        for e in (0.04, 0.06, 0.08)
    }
    band = r.get("band") or {}
    return {
        "variant": variant,
        "h_mm": h * 1e3,
        "dofs": s["mesh"]["dofs"],
        "status": s["status"],
        "strain_reached": float(c["axial_strain"][-1]),
        "peak_q_over_p": r["peak"]["q_over_p"],
        "peak_strain": r["peak"]["axial_strain"],
        **at,
        "v_s_share_top_20pc": r.get("v_s_share_of_top_20pc_area"),
        "band_angle_deg": band.get("angle_deg"),
        "band_width_d": band.get("width_d"),
        "steps": r["steps"],
        "wall_s": wall,
        "curve": (c["axial_strain"].tolist(), qp.tolist()),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--h", type=float, nargs="+", default=[0.002, 0.00133, 0.001])
    p.add_argument("--variants", nargs="+", default=["local", "regularised"], choices=list(VARIANTS))
    p.add_argument("--strain", type=float, default=0.08)
    p.add_argument("--out", type=Path, default=RESULTS / "biaxial_bands")
    args = p.parse_args()
    rows = []
    for variant in args.variants:
        for h in args.h:
            row = one(h, variant, args.strain, args.out)
            rows.append(row)
            shown = {k: v for k, v in row.items() if k != "curve"}
            print(json.dumps(shown), flush=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    name = (
        "biaxial_bands" if set(args.variants) == set(VARIANTS) else f"biaxial_bands_{'_'.join(args.variants)}"
    )
    with open(RESULTS / f"{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[k for k in rows[0] if k != "curve"])
        w.writeheader()
        w.writerows({k: v for k, v in r.items() if k != "curve"} for r in rows)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for r, c in zip(rows, [f"C{i}" for i in range(len(rows))], strict=True):
        e, qp = r["curve"]
        ax.plot(
            e,
            qp,
            color=c,
            ls="-" if r["variant"] == "regularised" else ":",
            label=f"{r['variant']}, h = {r['h_mm']:.2f} mm",
        )
    ax.set_xlabel("axial strain")
    ax.set_ylabel("q/p")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("GSH biaxial, rho0 1570, 100 kPa: mesh sequence")
    fig.tight_layout()
    fig.savefig(RESULTS / f"{name}.png", dpi=110)


if __name__ == "__main__":
    main()
