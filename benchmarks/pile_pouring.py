"""Piles poured layer by layer by the GSH dynamics: is there a dip under the apex?

Runs ``problems/pile.py --method dynamic`` with the seed's set (``--material glass_beads_seed``,
as every study in docs/static_scenes.md; 2D wedge, rigid rough base) in one go and poured
in horizontal or surface-parallel layers (``--construction``), at 30 deg with 1000 Pa on the
slope and 25 deg with 500 Pa; then, for the surface-poured 30 deg pile, the mesh size, the
number of layers (at 1 s per layer, and at a fixed total pouring time of 8 s), the pouring time
per layer, the core's size and the two numerical parameters of the cells not yet poured
(``--void-viscosity``, ``--void-capacity``). Records dip_ratio, the radius of the maximum and
the pressure under the apex, read off the base's nodal reactions (the scene's headline,
summing to the base force), beside the cells' dip ratio, p(0) and sum over the base force
(docs/static_scenes.md, "The read-off"), and the run. Writes results/benchmarks/pile_pouring.csv
and pile_pouring.png (base pressure profiles, nodal).

    python -m benchmarks.pile_pouring
"""

from __future__ import annotations

import math

import numpy as np

from benchmarks.common import RESULTS, finish_png, markdown, write_csv
from benchmarks.scene_convergence import run
from gsh_fem.constants import G

CASES = [  # (label, slope, surface pressure, extra arguments)
    *[(c, 30, 1000, ["--construction", c]) for c in ("one-go", "horizontal", "surface")],
    *[(c, 25, 500, ["--construction", c]) for c in ("one-go", "horizontal", "surface")],
    ("surface", 30, 500, ["--construction", "surface"]),
    *[(f"surface h=R/{n}", 30, 1000, ["--construction", "surface", "--h", str(1 / n)]) for n in (15, 60)],
    *[
        (
            f"surface {n} layers x {t} s",
            30,
            1000,
            ["--construction", "surface", "--layers", str(n), "--fill-time", str(t)],
        )
        for n, t in (
            (4, 1.0),
            (16, 1.0),
            (32, 1.0),
            (16, 0.5),
            (32, 0.25),
            (8, 0.5),
            (8, 2.0),
            (8, 8.0),
            (16, 4.0),
        )
    ],
    *[(f"surface core {c} R", 30, 1000, ["--construction", "surface", "--core", str(c)]) for c in (0.2, 0.6)],
    *[
        (f"surface {k} {v}", 30, 1000, ["--construction", "surface", f"--{k}", str(v)])
        for k in ("void-viscosity", "void-capacity")
        for v in (1e-4, 1e-8)
    ],
]


def main() -> None:
    rows, profiles = [], {}
    for label, slope, p, extra in CASES:
        s, sec = run(
            "pile",
            [
                "--material",
                "glass_beads_seed",
                "--method",
                "dynamic",
                "--slope",
                str(slope),
                "--surface-pressure",
                str(p),
                *extra,
            ],
            1,
        )
        res = s.get("results", {})
        y, cells = res.get("yield", {}), res.get("base_pressure_cells", {})
        rows.append(
            {
                "case": label,
                "slope": slope,
                "p_surface": p,
                "status": s["status"],
                "dip_ratio": res.get("dip_ratio", math.nan),
                "r_max_over_R": res.get("r_max_over_R", math.nan),
                "p_apex_over_rho_g_H": res.get("p_apex_over_rho_g_H", math.nan),
                "cells_dip_ratio": cells.get("dip_ratio", math.nan),
                "cells_p_apex_over_rho_g_H": cells.get("p_apex_over_rho_g_H", math.nan),
                "cells_sum_over_base_force": cells.get("base_pressure_integral", math.nan)
                / res.get("base_force", math.nan),
                "max_Y_end": y.get("max_Y_end", float("nan")),
                "t_end": y.get("t_end", float("nan")),
                "steps": y.get("steps", 0),
                "seconds": sec,
            }
        )
        print(rows[-1], flush=True)
        if s["status"] == "ok" and label in ("one-go", "horizontal", "surface"):
            profiles[(label, slope)] = res["profile"]
    write_csv(RESULTS / "pile_pouring.csv", rows)
    fmt = {
        "dip_ratio": ".4f",
        "r_max_over_R": ".3f",
        "p_apex_over_rho_g_H": ".4f",
        "cells_dip_ratio": ".4f",
        "cells_p_apex_over_rho_g_H": ".4f",
        "cells_sum_over_base_force": ".4f",
        "max_Y_end": ".3f",
        "t_end": ".1f",
        "seconds": ".1f",
    }
    print(markdown(rows, list(rows[0]), fmt))
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for (label, slope), prof in sorted(profiles.items(), key=lambda kv: (-kv[0][1], kv[0][0])):
        r, pb = np.asarray(prof["r"]), np.asarray(prof["p_base"])
        H = np.tan(np.radians(slope))
        ax.plot(r, pb / (1500 * G * H), "-" if slope == 30 else "--", label=f"{slope} deg, {label}")
    finish_png(
        fig,
        ax,
        RESULTS / "pile_pouring.png",
        "r / R",
        "base pressure / (rho g H)",
        "GSH piles poured on a rigid rough base (dynamics; nodal reactions, pairs of nodes)",
        8,
    )


if __name__ == "__main__":
    main()
