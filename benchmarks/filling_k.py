"""Lateral stress ratio K left by a GSH filling, against its speed and the T_g of pouring.

Each depth of a silo between frictionless walls goes through the oedometric element test under
its own vertical stress ramp (a test checks the FEM against it), so the K a filling leaves is
mapped mesh-free: ``soil_tests.oedometric`` from an isotropic start at p0 = 3 kPa (the default
overload), the vertical stress ramped to 30 kPa (the base of the default 2 m silo) over the fill
time, then held until T_g has decayed (60 s after the ramp). Writes
results/benchmarks/filling_k.csv and .png and prints a table.

    python -m benchmarks.filling_k
"""

from __future__ import annotations

import time

import gsh_fem.dolfinx_env  # noqa: F401

from benchmarks.common import RESULTS, finish_png, markdown, write_csv
from gsh_fem.homogeneous import soil_tests
from gsh_fem.homogeneous.element_test import ControlLostError
from gsh_fem.material import load_material

P0, P1, RHO = 3000.0, 30000.0, 1500.0
FILL_TIMES = (1.0, 10.0, 100.0, 1000.0)
T0S = (1e-6, 1e-5, 1e-4, 1e-3)
HOLD = 60.0


def main() -> None:
    mat = load_material()
    rows = []
    for fill in FILL_TIMES:
        for T0 in T0S:
            t0 = time.perf_counter()
            try:
                c = soil_tests.oedometric(
                    mat, RHO, P0, lambda t, f=fill: P0 + (P1 - P0) * min(t / f, 1.0), fill + HOLD, T0
                )
                row = {
                    "fill_time_s": fill,
                    "T0": T0,
                    "status": "ok",
                    "K_end": float(c["K"][-1]),
                    "T_g_end": float(c["T_g"][-1]),
                }
            except ControlLostError as e:
                row = {
                    "fill_time_s": fill,
                    "T0": T0,
                    "status": "control lost",
                    "K_end": float("nan"),
                    "T_g_end": float("nan"),
                }
                print(f"fill {fill} s, T0 {T0}: {str(e)[:120]}")
            row["seconds"] = time.perf_counter() - t0
            rows.append(row)
            print(row, flush=True)
    write_csv(RESULTS / "filling_k.csv", rows)
    print(markdown(rows, list(rows[0]), {"K_end": ".3f", "T_g_end": ".2g", "seconds": ".2f"}))
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for T0 in T0S:
        sel = [r for r in rows if r["T0"] == T0]
        ax.plot([r["fill_time_s"] for r in sel], [r["K_end"] for r in sel], "o-", label=f"T0 = {T0:g} /s")
    ax.set_xscale("log")
    finish_png(
        fig,
        ax,
        RESULTS / "filling_k.png",
        "fill time (s)",
        "K = sigma_xx / sigma_zz after the filling",
        "GSH oedometric filling 3 -> 30 kPa, then held",
    )


if __name__ == "__main__":
    main()
