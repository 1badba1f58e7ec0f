"""The stress dip under a pile against the sinking of its base (the dip study of the README).

Runs ``problems/pile.py`` (25 deg wedge, rough base) on a rigid base and with the base sinking
by w0 over r < a (``--base-sag w0 --sag-radius a``), and records dip_ratio, the radius of the
maximum and w0 over the pile's own compression on the axis (rigid base). Writes
results/benchmarks/pile_dip.csv and pile_dip.png (base pressure profiles) and prints a table.

    python -m benchmarks.pile_dip [--slope 25] [--dim 2]
"""

from __future__ import annotations

import argparse

import numpy as np

from benchmarks.common import RESULTS, finish_png, markdown, write_csv
from benchmarks.scene_convergence import run

SAGS = (0.0, 2.5e-6, 5e-6, 7.5e-6, 1e-5, 1.5e-5)
RADII = (0.3, 0.5, 1.0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--slope", type=float, default=25.0)
    p.add_argument("--dim", type=int, default=2, choices=(2, 3))
    args = p.parse_args()
    common = ["--slope", str(args.slope), "--dim", str(args.dim)]
    rigid, _ = run("pile", common, 1)
    compression = rigid["results"]["axis_compression"]
    rows, profiles = [], {}
    for a in RADII:
        for w0 in SAGS[1:]:
            s, sec = run("pile", [*common, "--base-sag", str(w0), "--sag-radius", str(a)], 1)
            res = s.get("results", {})
            rows.append(
                {
                    "sag_radius_over_R": a,
                    "base_sag_m": w0,
                    "sag_over_compression": w0 / compression,
                    "status": s["status"],
                    "dip_ratio": res.get("dip_ratio", float("nan")),
                    "r_max_over_R": res.get("r_max_over_R", float("nan")),
                    "yielded_volume": res.get("yield", {}).get("yielded_volume_fraction", float("nan")),
                    "seconds": sec,
                }
            )
            print(rows[-1], flush=True)
            if s["status"] == "ok" and a == RADII[0]:
                profiles[w0] = res["profile"]
    profiles[0.0] = rigid["results"]["profile"]
    write_csv(RESULTS / "pile_dip.csv", rows)
    print(f"axis compression on a rigid base: {compression:.4g} m")
    print(
        markdown(
            rows,
            list(rows[0]),
            {
                "sag_over_compression": ".3f",
                "dip_ratio": ".4f",
                "r_max_over_R": ".3f",
                "yielded_volume": ".4f",
                "seconds": ".1f",
            },
        )
    )
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for w0 in sorted(profiles):
        r, pb = np.asarray(profiles[w0]["r"]), np.asarray(profiles[w0]["p_base"])
        ax.plot(r, pb / pb.max(), label=f"w0 = {w0 * 1e6:.1f} um ({w0 / compression:.2f} of the compression)")
    finish_png(
        fig,
        ax,
        RESULTS / "pile_dip.png",
        "r / R",
        "base pressure / its maximum",
        f"GSH pile {args.dim}D, {args.slope} deg: base sinking by w0 over r < {RADII[0]} R",
        7,
    )


if __name__ == "__main__":
    main()
