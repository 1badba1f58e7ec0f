"""Run time of the uniform element test: one drained triaxial curve (p0 = 100 kPa, 1e-3 /s, to
30% axial strain), loose and dense, at two tolerances; best of five after a warm-up (the sympy
compilation of the law, ~0.5 s, is paid once per process).

    python -m benchmarks.element_speed      -> results/benchmarks/element_speed.csv
"""

from __future__ import annotations

import csv
import time

from benchmarks.common import RESULTS
from gsh_fem.homogeneous.soil_tests import drained_triaxial
from gsh_fem.material import load_material


def main() -> None:
    mat = load_material()
    t0 = time.perf_counter()
    drained_triaxial(mat, 1500.0, 1e5, 1e-3, 0.01)
    print(f"warm-up (compiling the law): {time.perf_counter() - t0:.2f} s")
    rows = []
    for rho in (1440.0, 1560.0):  # the triaxial scene's loose and dense samples
        for rtol in (1e-4, 1e-6):
            best = float("inf")
            for _ in range(5):
                t0 = time.perf_counter()
                c = drained_triaxial(mat, rho, 1e5, 1e-3, 0.3, rtol=rtol)
                best = min(best, time.perf_counter() - t0)
            rows.append(
                {
                    "rho0": rho,
                    "rtol": rtol,
                    "steps": int(c["steps"]),
                    "ms": 1e3 * best,
                    "q_over_p_end": float(c["q"][-1] / c["p"][-1]),
                }
            )
            print(
                f"rho0 {rho:.0f} rtol {rtol:g}: {int(c['steps'])} steps, {1e3 * best:.1f} ms, "
                f"q/p end {rows[-1]['q_over_p_end']:.5f}"
            )
    RESULTS.mkdir(parents=True, exist_ok=True)
    with open(RESULTS / "element_speed.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
