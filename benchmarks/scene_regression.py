"""Regression check of the scenes: every scene at its defaults on 2 ranks, the numbers of its
summary.json ``results`` block collected into one JSON; ``--compare FILE`` reports every number
that moved against an earlier snapshot (the check a restructure must pass: nothing moves).

    python -m benchmarks.scene_regression --out before.json          (about 5 minutes)
    python -m benchmarks.scene_regression --out after.json --compare before.json [--noise again.json]

Two runs of the same code differ in a few numbers (round-off of parallel reductions such as
spreads of 1e-14, and iterates of solves that did not converge, e.g. the incline's probes above
its stability angle): ``--noise`` takes a second snapshot of the code that made the
``--compare`` one, and a number that moved between those two is reported as noise, not as a
change. ``--atol`` is the absolute change below which nothing counts (round-off).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("column", "silo", "sheet", "incline", "pile", "triaxial", "shear_cell", "element_tests")
SKIP = ("seconds", "time", "timers", "wall")  # run times differ from run to run


def numbers(tree, prefix: str = "") -> dict[str, float]:
    """Flatten a summary block to {dotted.key: number} (lists by index; run times left out)."""
    out: dict[str, float] = {}
    if isinstance(tree, dict):
        items = tree.items()
    elif isinstance(tree, list):
        items = enumerate(tree)
    else:
        if isinstance(tree, bool) or not isinstance(tree, int | float):
            return out
        return {prefix: float(tree)}
    for k, v in items:
        if any(s in str(k) for s in SKIP):
            continue
        out.update(numbers(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def run_scene(name: str, results: Path, ranks: int = 2) -> dict:
    """Run one scene at its defaults: return code, wall seconds (start-up included) and the
    numbers of every summary.json it wrote under ``results``."""
    t0 = time.perf_counter()
    cmd = ["mpirun", "-n", str(ranks), sys.executable, str(ROOT / "problems" / f"{name}.py")]
    env = {**os.environ, "GSH_RESULTS": str(results)}  # every scene's output root
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    files = sorted(results.glob("**/summary.json"))
    found = {}
    for f in files:
        s = json.loads(f.read_text())
        found[str(f.relative_to(results))] = {"status": s.get("status"), **numbers(s.get("results", {}))}
    return {"returncode": r.returncode, "seconds": time.perf_counter() - t0, "summaries": found}


def compare(now: dict, before: dict, rtol: float, atol: float = 0.0) -> list[tuple[str, str]]:
    """(where, what) of every number or status of ``before`` that ``now`` does not reproduce."""
    moved = []
    for scene, b in before.items():
        n = now.get(scene)
        if n is None:
            moved.append((scene, "not run now"))
            continue
        for f, bv in b["summaries"].items():
            nv = n["summaries"].get(f)
            if nv is None:
                moved.append((f"{scene}/{f}", "missing"))
                continue
            for k, x in bv.items():
                y, where = nv.get(k), f"{scene}/{f}: {k}"
                if k == "status":
                    if y != x:
                        moved.append((where, f"{x} -> {y}"))
                elif y is None:
                    moved.append((where, "missing"))
                elif not (math.isnan(x) and math.isnan(y)) and abs(y - x) > max(rtol * abs(x), atol):
                    moved.append((where, f"{x:.10g} -> {y:.10g}"))
    return moved


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True)
    p.add_argument("--compare", default=None)
    p.add_argument("--only", default=None, help="comma-separated scene names")
    p.add_argument("--rtol", type=float, default=1e-9, help="relative change counted as moved")
    p.add_argument("--atol", type=float, default=1e-12, help="absolute change below which none counts")
    p.add_argument("--noise", default=None, help="a second snapshot of the --compare code")
    p.add_argument("--reuse", action="store_true", help="do not run: compare the snapshot --out")
    a = p.parse_args(argv)
    scenes = a.only.split(",") if a.only else SCENES
    if a.reuse:  # compare a snapshot already made
        snap = json.loads(Path(a.out).read_text())
    else:
        snap = {}
        with tempfile.TemporaryDirectory() as tmp:
            for name in scenes:
                snap[name] = run_scene(name, Path(tmp) / name)
                print(f"{name}: rc {snap[name]['returncode']}, {snap[name]['seconds']:.0f} s", flush=True)
        Path(a.out).write_text(json.dumps(snap, indent=1))
    if a.compare:
        before = {k: v for k, v in json.loads(Path(a.compare).read_text()).items() if k in scenes}
        moved = compare(snap, before, a.rtol, a.atol)
        noisy = set()
        if a.noise:
            again = json.loads(Path(a.noise).read_text())
            noisy = {where for where, _ in compare(again, before, a.rtol, a.atol)}
        real = [m for m in moved if m[0] not in noisy]
        for where, what in moved:
            print(f"{'noise' if where in noisy else 'MOVED'}  {where}: {what}")
        print(
            f"{len(real)} moved, {len(moved) - len(real)} within the noise (rtol {a.rtol:g}, atol {a.atol:g})"
        )
        return 1 if real else 0
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
