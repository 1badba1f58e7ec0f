"""Convergence of the static scenes' key numbers under mesh refinement, with run times.

Runs each scene script (as a user does) at decreasing mesh sizes and records its key number:
silo lambda (Janssen fit), the dynamically filled rough silo's base load fraction, pile
dip_ratio (on a sinking base, and built in surface shells on a rigid one), the pressure under
the apex of a pile poured in surface layers by the dynamics, sheet response half
width / h, incline stability angle. Writes results/benchmarks/scene_convergence.csv and .png
and prints a markdown table.

    python -m benchmarks.scene_convergence [--ranks 1] [--quick]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import RESULTS, markdown, write_csv

ROOT = Path(__file__).resolve().parents[1]

CASES = {  # case: (scene, mesh argument values, extra arguments, key, label)
    "silo": ("silo", ["--h", ["0.04", "0.02", "0.01", "0.005"]], [], "lambda_fit", "Janssen lambda (m)"),
    "silo-rough": (
        "silo",
        ["--h", ["0.04", "0.02", "0.01", "0.005"]],
        ["--walls", "rough"],
        "lambda_fit",
        "Janssen lambda (m), rough walls (grain-limited)",
    ),
    "silo-dynamic": (
        "silo",
        ["--h", ["0.04", "0.02", "0.01"]],
        ["--method", "dynamic", "--walls", "rough", "--overload", "3000"],
        "base_fraction_of_weight",
        "base / weight (rough walls, GSH filling)",
    ),
    "pile": (
        "pile",
        ["--h", ["0.05", "0.033", "0.0167", "0.0111"]],
        ["--slope", "25", "--base-sag", "1e-5", "--sag-radius", "0.3"],
        "dip_ratio",
        "dip ratio (25 deg, base sinking 10 um over r < 0.3 R)",
    ),
    "pile-surface": (
        "pile",
        ["--h", ["0.1", "0.05", "0.033", "0.02"]],
        ["--slope", "15", "--construction", "surface"],
        "dip_ratio",
        "dip ratio (15 deg, 8 surface shells, rigid base)",
    ),
    "pile-poured": (
        "pile",
        ["--h", ["0.0667", "0.0333", "0.0167"]],
        ["--slope", "30", "--method", "dynamic", "--construction", "surface", "--surface-pressure", "1000"],
        "p_apex_over_rho_g_H",
        "p(0) / rho g H (30 deg, poured in 8 surface layers by the dynamics)",
    ),
    "sheet": ("sheet", ["--cells", ["4", "8", "12", "24"]], ["--thicknesses", "0.1"], None, "HWHM / h"),
    "incline": (
        "incline",
        ["--cells", ["3", "6", "12", "24"]],
        [],
        "stability_angle_deg",
        "stability angle (deg)",
    ),
}


def run(scene: str, args: list[str], ranks: int) -> tuple[dict, float]:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, str(ROOT / "problems" / f"{scene}.py"), "--quiet", "--results", tmp, *args]
        if ranks > 1:
            cmd = [str(Path(sys.executable).parent / "mpirun"), "-n", str(ranks), *cmd]
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
        seconds = time.perf_counter() - t0
        return json.loads((Path(tmp) / scene / "summary.json").read_text()), seconds


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--ranks", type=int, default=1)
    p.add_argument("--quick", action="store_true", help="the three coarsest meshes only")
    p.add_argument("--only", default=None, choices=list(CASES), help="one case")
    args = p.parse_args()
    rows = []
    cases = {args.only: CASES[args.only]} if args.only else CASES
    for case, (scene, (flag, values), extra, key, label) in cases.items():
        for v in values[:3] if args.quick else values:
            s, sec = run(scene, [flag, v, *extra], args.ranks)
            res = s.get("results", {})
            value = res["sheets"][0]["hwhm_over_h"] if scene == "sheet" else res.get(key, float("nan"))
            rows.append(
                {
                    "scene": case,
                    "quantity": label,
                    "mesh_value": f"{flag} {v}",
                    "dofs": s.get("mesh", {}).get("dofs", 0),
                    "status": s["status"],
                    "value": value,
                    "seconds": sec,
                }
            )
            print(rows[-1], flush=True)
    keys = ["scene", "quantity", "mesh_value", "dofs", "status", "value", "seconds"]
    tag = f"{args.ranks}" + ("_quick" if args.quick else "") + (f"_{args.only}" if args.only else "")
    write_csv(RESULTS / f"scene_convergence_{tag}.csv", rows)
    print(markdown(rows, keys, {"value": ".5g", "seconds": ".1f"}))
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(cases), figsize=(3.8 * len(cases), 3.5), squeeze=False)
    for ax, scene in zip(axes[0], cases, strict=True):
        sel = [r for r in rows if r["scene"] == scene]
        ax.plot([r["seconds"] for r in sel], [r["value"] for r in sel], "o-")
        for r in sel:
            ax.annotate(str(r["dofs"]), (r["seconds"], r["value"]), fontsize=7)
        ax.set_xscale("log")
        ax.set_xlabel("wall time (s)")
        ax.set_title(f"{scene}: {sel[0]['quantity']}", fontsize=9)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(RESULTS / f"scene_convergence_{tag}.png", dpi=110)


if __name__ == "__main__":
    main()
