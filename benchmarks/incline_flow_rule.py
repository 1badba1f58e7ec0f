"""The flow rule of GSH layers on an absorbing base: Fr = u/sqrt(g h) against h/h_stop.

Pouliquen (1999; 0.5 mm glass beads; also GDR MiDi 2004, Forterre & Pouliquen 2003) found that
the depth-averaged velocity of steady flows collapses onto Fr = beta h/h_stop(theta), beta
about 0.14, for every slope and thickness. Here, for each slope of ANGLES, h_stop is bracketed
as in ``benchmarks/incline_hstop.py`` (absorbing base, l_w = 1 d, a layer "stops" when its
surface is below 1 mm/s after 1 s), then layers of FACTORS times the bracket's geometric
middle run for 1 s from the local rheology's steady layer (``problems/incline_flow.py``, one
rank, 8 cells, P1). Each run's Fr at 1 s and its outcome (steady, accelerating, localized,
...) is drawn against h/h_stop over Pouliquen's line; a run that is not steady has no place on
that line, and the picture says so by its marker. The local rheology's steady layer (no T_g
diffusion, h_stop = 0) is drawn too.

    python -m benchmarks.incline_flow_rule   -> results/benchmarks/incline_flow_rule.{csv,png}
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

from benchmarks.common import RESULTS, ROOT, markdown, write_csv
from benchmarks.incline_hstop import bracket
from benchmarks.incline_phase import MARKS

ANGLES = (22.8, 22.9, 23.0, 23.1)  # deg: where h_stop is finite and a local steady layer exists
FACTORS = (1.5, 2.0, 3.0, 4.0)  # h / h_stop
WALL_LENGTH = 1.0  # grain diameters
BETA = 0.136  # Pouliquen (1999), Fr = beta h / h_stop


def flows(theta: float, h_stop: float) -> list[dict]:
    """The layers of FACTORS x h_stop at this slope (one scene call), a row each."""
    out = RESULTS / "incline_flow_rule" / f"t{theta:g}"
    hs = ",".join(f"{f * h_stop:.6f}" for f in FACTORS)
    cmd = [sys.executable, str(ROOT / "problems" / "incline_flow.py"), "--angles", str(theta)]
    cmd += ["--thicknesses", hs, "--ny", "8", "--time", "1", "--write-every", "0"]
    cmd += ["--base-T", "absorbing", "--wall-length", str(WALL_LENGTH), "--results", str(out)]
    subprocess.run(cmd + ["--quiet", "--no-pictures"], check=False, capture_output=True)
    runs = json.loads((out / "incline_flow" / "summary.json").read_text())["results"]["runs"]
    rows = []
    for r in runs:
        rows.append(
            {
                "theta_deg": theta,
                "h_mm": 1e3 * r["h"],
                "h_stop_mm": 1e3 * h_stop,
                "h_over_h_stop": r["h"] / h_stop,
                "outcome": r["outcome"],
                "Fr": r["Fr"],
                "u_surface": r["u_surface"],
                "local_Fr": r.get("local_Fr"),
                "pouliquen_Fr": BETA * r["h"] / h_stop,
            }
        )
    return rows


def one_slope(theta: float) -> list[dict]:
    b = bracket(theta, WALL_LENGTH)
    if isinstance(b["h_stop_lo_mm"], str):  # not bracketed: no h_stop to scale by
        print(f"theta {theta}: {b['h_stop_lo_mm']}", flush=True)
        return []
    return flows(theta, 1e-3 * math.sqrt(b["h_stop_lo_mm"] * b["h_stop_hi_mm"]))


def draw(rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    x = [0.0, 1.1 * max(FACTORS)]
    ax.plot(x, [BETA * v for v in x], "k-", lw=1, label=f"Pouliquen 1999: Fr = {BETA} h/h_stop")
    seen: set[str] = set()
    for r in rows:
        o = r["outcome"]
        ax.plot(r["h_over_h_stop"], r["Fr"], MARKS.get(o, "k."), label=None if o in seen else f"GSH: {o}")
        seen.add(o)
    ax.plot(
        [r["h_over_h_stop"] for r in rows],
        [r["local_Fr"] for r in rows],
        "o",
        mfc="none",
        mec="0.5",
        label="local rheology's steady layer",
    )
    ax.set_xlabel("h / h_stop(theta)")
    ax.set_ylabel("Fr = u_mean / sqrt(g h cos theta) at 1 s")
    ax.set_title("GSH on an absorbing base (22.8-23.1 deg) against the flow rule")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(RESULTS / "incline_flow_rule.png", dpi=110)


def main() -> None:
    with ThreadPoolExecutor(max_workers=2) as pool:  # two cores
        rows = [r for part in pool.map(one_slope, ANGLES) for r in part]
    RESULTS.mkdir(parents=True, exist_ok=True)
    write_csv(RESULTS / "incline_flow_rule.csv", rows)
    print(markdown(rows, list(rows[0]), {k: ".3g" for k in rows[0] if k != "outcome"}))
    draw(rows)


if __name__ == "__main__":
    main()
