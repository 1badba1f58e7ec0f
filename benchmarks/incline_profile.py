"""Error of the inclined layer's flowing profile against mesh, time step and run time.

The layer of problems/incline_flow.py (22.9 deg, h = 1 cm, default material) starts on the
local rheology's steady state and runs for 0.05 s, before its instability (growth 6 /s) has
grown by more than a few per cent. At the end: the velocity profile's error (RMS over the
layer, relative to the surface speed) against the finest run (the discretisation error of
space and time), and its difference from the local rheology's closed form (what T_g diffusion,
absent from the closed form, changes), with the wall time of each run (one rank, in process,
set-up included). Mesh: --ny cells across the layer at the velocity degree 1 and 2; time:
rtol of the step-size control. Writes results/benchmarks/incline_profile.csv and .png and
prints a markdown table.

    python -m benchmarks.incline_profile [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.common import RESULTS, markdown, write_csv

ROOT = Path(__file__).resolve().parents[1]
THETA, H, T_END = 22.9, 0.01, 0.05


def one_run(ny: int, degree: int, rtol: float) -> dict:
    """Run the layer; its velocity at 201 heights (the P_k field probed; exact at the nodes)."""
    sys.path.insert(0, str(ROOT / "problems"))
    import incline_flow as scene_module

    from gsh_fem.dynamic import inclined_layer as il
    from gsh_fem.dynamic.stepping import run
    from gsh_fem.io import scene
    from gsh_fem.io.exports import Profile
    from gsh_fem.material import closed_forms as cf

    argv = ["--ny", str(ny), "--degree", str(degree), "--rtol", str(rtol), "--quiet"]
    args, petsc = scene.parse(scene_module.arguments(), argv)
    mat = scene.material_from_args(args)
    t0 = time.perf_counter()
    layer = scene_module.layer_of(args, H)
    dom, L = layer.domain(), layer.period
    N_s = layer.surface_load(mat, THETA)
    local = cf.local_layer_flow(mat, THETA, H, N_s, n=41)
    pb = layer.problem(dom, mat, lambda t: THETA, scene_module.options(args, petsc), N_s)
    il.start_flowing(pb, local)
    res = run(pb, T_END, 1e-6)
    top = float(dom.mesh.geometry.x[:, 1].max())
    y = np.linspace(0.0, top * (1 - 1e-9), 201)
    v = Profile(dom.mesh, y, 1, [0.1237 * L])(pb.velocity())[:, 0]
    wall = time.perf_counter() - t0
    v_local = np.interp(y / top, (H - local.depth[::-1]) / H, local.velocity[::-1])
    return {
        "ny": ny,
        "degree": degree,
        "rtol": rtol,
        "steps": res.steps,
        "seconds": res.seconds,
        "wall": wall,
        "y": y / top,
        "v": v,
        "v_local": v_local,
        "dofs": pb.num_dofs(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer runs (a smoke test)")
    a = ap.parse_args()
    meshes = [4, 8, 16] if a.quick else [4, 8, 16, 32]
    rtols = [1e-3, 1e-4] if a.quick else [1e-3, 1e-4, 1e-5, 1e-6]
    ref = one_run(64 if not a.quick else 32, 2, 1e-7)
    scale = float(ref["v"][-1])
    runs = [one_run(n, k, 1e-5) for k in (1, 2) for n in meshes] + [one_run(16, 2, r) for r in rtols]
    rows = []
    for r in runs:
        err = float(np.sqrt(np.mean((r["v"] - ref["v"]) ** 2))) / scale
        diff = float(np.sqrt(np.mean((r["v"] - r["v_local"]) ** 2))) / scale
        rows.append(
            {k: r[k] for k in ("ny", "degree", "rtol", "dofs", "steps", "seconds", "wall")}
            | {"error": err, "vs_local": diff}
        )
    ref_diff = float(np.sqrt(np.mean((ref["v"] - ref["v_local"]) ** 2))) / scale
    RESULTS.mkdir(parents=True, exist_ok=True)
    write_csv(RESULTS / "incline_profile.csv", rows)
    print(markdown(rows, ["ny", "degree", "rtol", "dofs", "steps", "seconds", "wall", "error", "vs_local"]))
    print(
        f"reference (ny {ref['ny']}, P2, rtol 1e-7, {ref['seconds']:.1f} s): "
        f"differs from the local rheology by {ref_diff:.3g}"
    )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for k, mark in ((1, "o-"), (2, "s-")):
        sel = [r for r in rows if r["degree"] == k and r["rtol"] == 1e-5 and r["ny"] in meshes]
        ax.loglog(
            [r["seconds"] for r in sel],
            [r["error"] for r in sel],
            mark,
            label=f"mesh ny = {meshes}, P{k}, rtol 1e-5",
        )
    sel = [r for r in rows if r["ny"] == 16 and r["degree"] == 2]
    sel = sorted({r["rtol"]: r for r in sel}.values(), key=lambda r: -r["rtol"])  # one per rtol
    ax.loglog([r["seconds"] for r in sel], [r["error"] for r in sel], "^--", label=f"rtol {rtols}, ny 16, P2")
    ax.axhline(ref_diff, color="k", ls=":", label="reference vs local rheology (T_g diffusion)")
    ax.set_xlabel("time stepping (s), one rank")
    ax.set_ylabel("RMS error of v_x / surface speed")
    ax.set_title(f"inclined layer {THETA} deg, h = {H * 100:g} cm, t = {T_END} s")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(RESULTS / "incline_profile.png", dpi=110)


if __name__ == "__main__":
    main()
