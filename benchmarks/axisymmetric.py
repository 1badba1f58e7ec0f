"""Axisymmetric (r, z) scenes against their 3D models: the cylindrical silo (Janssen lambda, K),
the conical pile (base pressure profile, p(0); static, and poured by the dynamics), the
triaxial cylinder (the whole curve, against the element test), each on a sequence of meshes,
with the wall time of each run.

    python -m benchmarks.axisymmetric [--quick] [--ranks 2] [--groups silo pile poured_cone triaxial]

Every run is the scene itself (``mpirun -n RANKS python problems/<scene>.py --dim axi|3``, no
pictures), timed from outside (start-up, meshing, JIT and solve: what a user waits for) and
from its summary.json (``timings.total``, or the samples' stepping seconds for the triaxial).
Writes results/benchmarks/axisymmetric.csv and .md. The 3D silo and pile are quarter or whole
bodies meshed with tetrahedra, so their discretisation error is larger at equal cost: the table
gives each 3D figure's distance to the finest axisymmetric one.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "benchmarks"


def scene(name: str, ranks: int, *args: str) -> tuple[dict, float]:
    """Run a scene; (its summary.json, wall seconds)."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = ["mpirun", "-n", str(ranks), sys.executable, str(ROOT / "problems" / f"{name}.py")]
        cmd += ["--results", tmp, "--quiet", "--no-pictures", *args]
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        path = Path(tmp) / name / "summary.json"
        if not path.is_file():
            raise RuntimeError(f"{' '.join(cmd)} wrote no summary (rc {r.returncode}): {r.stderr[-2000:]}")
        return json.loads(path.read_text()), wall


def silo_rows(ranks: int, quick: bool) -> list[dict]:
    """Coulomb walls (mu_w = 0.4), D = 0.2 m, H = 1 m: lambda, K_janssen, wall stress ratio."""
    D = 0.2
    runs = [("axi", D / n) for n in ((10, 20) if quick else (10, 20, 40))]
    runs += [("3", D / n) for n in ((5,) if quick else (5, 7))]
    rows = []
    for dim, h in runs:
        s, wall = scene("silo", ranks, "--dim", dim, "--h", f"{h:g}", "--height", "1.0")
        r = s["results"]
        rows.append(
            {
                "scene": "silo",
                "dim": dim,
                "h": h,
                "dofs": s["problem"].get("dofs"),
                "status": s["status"],
                "lambda_m": r["lambda_fit"],
                "K_janssen": r["K_janssen"],
                "K_wall": r["K_wall_mean"],
                "base_share": r["base_fraction_of_weight"],
                "solve_s": s["timings"]["total"],
                "wall_s": wall,
            }
        )
        print(rows[-1], flush=True)
    return rows


def pile_rows(ranks: int, quick: bool) -> tuple[list[dict], dict]:
    """Static pile, slope 8 deg, R = 1 m (one elastic solve): p(0)/(rho g H), the base share,
    the base pressure profile (kept for the distance between profiles)."""
    runs = [("axi", 1 / n) for n in ((15, 30) if quick else (15, 30, 60))]
    runs += [("3", 1 / n) for n in ((8,) if quick else (8, 12))]
    rows, profiles = [], {}
    for dim, h in runs:
        s, wall = scene("pile", ranks, "--method", "static", "--slope", "8", "--dim", dim, "--h", f"{h:g}")
        r = s["results"]
        profiles[(dim, h)] = np.asarray(r["profile"]["p_base"])
        rows.append(
            {
                "scene": "pile",
                "dim": dim,
                "h": h,
                "dofs": s["problem"].get("dofs"),
                "status": s["status"],
                "p0_over_rho_g_H": r["p_apex_over_rho_g_H"],
                "base_share": r["base_pressure_integral"] / r["weight"],
                "yielded_volume": r["yield"]["yielded_volume_fraction"],
                "solve_s": s["timings"]["total"],
                "wall_s": wall,
            }
        )
        print(rows[-1], flush=True)
    return rows, profiles


RING = 0.25  # the poured cones' common ring width, in units of R (2h of the 3D default, R/8)
# the seed's set (the calibrated default's 20 deg cone fails on coarse meshes: at h = R/8 and
# R/12 in 3D within 2.5 s, axisymmetric after 800-3300 s, yield inside near the axis)
CONE = ("--material", "glass_beads_seed")


def poured_cone_rows(ranks: int, quick: bool) -> list[dict]:
    """The default 20 deg cone (``CONE``) built in one go by the dynamics on a rough base, 500
    Pa on its slope: the base's nodal reactions
    gathered in the same rings 0.25 R wide in both models (``exports.nodal_rings``: ring force
    over ring area, exact in sum), so that the axisymmetric and the 3D profiles are the same
    quantity; the scene's own headline (pairs of nodes axisymmetric, rings 2h wide in 3D)
    beside them."""
    from gsh_fem.io.exports import nodal_rings

    runs = [("axi", 1 / n) for n in ((30,) if quick else (30, 60))]
    runs += [("3", 1 / n) for n in ((8,) if quick else (8, 12, 16))]
    rows = []
    for dim, h in runs:
        s, wall = scene("pile", ranks, "--dim", dim, "--h", f"{h:g}", *CONE)
        r = s["results"]
        nodes = r["base_pressure_nodes"]
        _, p = nodal_rings(*(np.asarray(nodes[k]) for k in ("r", "force", "share")), RING)
        p_scale = r["profile"]["p_base"][0] / r["p_apex_over_rho_g_H"]  # rho g H
        row = {
            "scene": "poured cone",
            "dim": dim,
            "h": h,
            "dofs": s["mesh"].get("dofs"),
            "status": s["status"],
            "headline_p0_over_rho_g_H": r["p_apex_over_rho_g_H"],
            "base_force_over_load": r["base_force"] / (r["weight"] + r["surface_load"]),
        }
        row |= {f"ring{i}_over_rho_g_H": float(v / p_scale) for i, v in enumerate(p)}
        row |= {"solve_s": s["timings"]["total"], "wall_s": wall}
        rows.append(row)
        print(rows[-1], flush=True)
    return rows


def triaxial_rows(ranks: int, quick: bool) -> list[dict]:
    """Loose (1440) and dense (1560) drained triaxial to 30% (the scene's defaults)."""
    runs = [("axi", 0.0125), ("3", 0.0125)] + ([] if quick else [("axi", 0.00625)])
    rows = []
    for dim, h in runs:
        s, wall = scene("triaxial", ranks, "--dim", dim, "--h", f"{h:g}")
        for rho, r in s["results"].items():
            rows.append(
                {
                    "scene": f"triaxial {rho}",
                    "dim": dim,
                    "h": h,
                    "dofs": s["mesh"].get("dofs"),
                    "status": s["status"],
                    "q_over_p_peak": r["q_over_p_peak"],
                    "q_over_p_end": r["q_over_p_end"],
                    "rho_end": r["rho_end"],
                    "q_dev_vs_element_over_p0": r["element_test_q_deviation_over_p0"],
                    "solve_s": r["seconds"],
                    "wall_s": wall,
                }
            )
            print(rows[-1], flush=True)
    return rows


def markdown(rows: list[dict], profiles: dict) -> str:
    """The table: each quantity per run, with the 3D runs' distance to the finest axi run."""
    lines = []
    for name in dict.fromkeys(r["scene"] for r in rows):
        group = [r for r in rows if r["scene"] == name]
        keys = [k for k in group[0] if k not in ("scene", "dim", "h", "dofs", "status", "solve_s", "wall_s")]
        lines += [
            f"### {name}",
            "",
            "| dim | h | dofs | status | " + " | ".join(keys) + " | solve s | wall s |",
        ]
        lines.append("|" + "---|" * (len(keys) + 6))
        for r in group:
            vals = " | ".join(f"{r[k]:.5g}" for k in keys)
            row = f"| {r['dim']} | {r['h']:.4g} | {r['dofs']} | {r['status']} | {vals} | {r['solve_s']:.3g} |"
            lines.append(row + f" {r['wall_s']:.3g} |")
        axi = [r for r in group if r["dim"] == "axi"]
        finest = ([r for r in axi if r["status"] == "ok"] or axi)[-1]  # the finest that solved
        for r in group:
            if r["dim"] != "axi":
                diffs = ", ".join(f"{k} {r[k] / finest[k] - 1:+.2%}" for k in keys if finest[k])
                lines.append(f"\n3D h = {r['h']:.4g} against axi h = {finest['h']:.4g}: {diffs}")
        if name == "pile" and ("axi", finest["h"]) in profiles:
            ref = profiles[("axi", finest["h"])]
            for (dim, h), p in profiles.items():
                if dim != "axi":
                    lines.append(
                        f"\nbase pressure, 3D h = {h:.4g}: max |p - p_axi| / max p_axi = "
                        f"{np.nanmax(np.abs(p - ref)) / np.nanmax(ref):.3%}"
                    )
        lines.append("")
    return "\n".join(lines)


def _number(text: str):
    """A CSV cell back to a number where it is one."""
    try:
        return int(text) if text.isdigit() else float(text)
    except ValueError:
        return text


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="fewer meshes (a few minutes)")
    p.add_argument("--ranks", type=int, default=2)
    p.add_argument("--table", action="store_true", help="only redraw the table from the CSV of a run")
    p.add_argument(
        "--groups", nargs="+", default=["silo", "pile", "poured_cone", "triaxial"], help="which scenes to run"
    )
    a = p.parse_args()
    if a.table:  # (the pile's profiles are not in the CSV: their distances are left out)
        with open(OUT / "axisymmetric.csv") as f:
            rows = [{k: _number(v) for k, v in r.items() if v != ""} for r in csv.DictReader(f)]
        text = markdown(rows, {})
        (OUT / "axisymmetric.md").write_text(text)
        print(text)
        return
    rows, profiles = [], {}
    if "silo" in a.groups:
        rows += silo_rows(a.ranks, a.quick)
    if "pile" in a.groups:
        prow, profiles = pile_rows(a.ranks, a.quick)
        rows += prow
    if "poured_cone" in a.groups:
        rows += poured_cone_rows(a.ranks, a.quick)
    if "triaxial" in a.groups:
        rows += triaxial_rows(a.ranks, a.quick)
    OUT.mkdir(parents=True, exist_ok=True)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    name = "axisymmetric" if len(a.groups) == 4 else "axisymmetric_" + "_".join(a.groups)
    with open(OUT / f"{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, keys)
        w.writeheader()
        w.writerows(rows)
    text = markdown(rows, profiles)
    (OUT / f"{name}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
