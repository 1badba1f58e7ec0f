"""Wall time of every scene at its defaults on 1 and 2 ranks (start-up, meshing, solves,
exports and pictures included: what a user waits for), the two runs of a scene one after the
other; the 2-rank snapshot is written in the format of ``scene_regression`` so that it can be
compared with an earlier one (``scene_regression --reuse --out two.json --compare ...``).

    python -m benchmarks.scene_times [--only silo,pile]
    -> results/benchmarks/scene_times.csv, results/benchmarks/scene_times_2ranks.json
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from benchmarks.common import RESULTS, markdown, write_csv
from benchmarks.scene_regression import SCENES, run_scene


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--only", default=None, help="comma-separated scene names")
    a = p.parse_args(argv)
    rows, snapshot = [], {}
    for name in a.only.split(",") if a.only else SCENES:
        seconds = {}
        for ranks in (1, 2):
            with tempfile.TemporaryDirectory() as tmp:
                run = run_scene(name, Path(tmp) / name, ranks)
            seconds[ranks] = run["seconds"] if run["returncode"] == 0 else float("nan")
            if ranks == 2:
                snapshot[name] = run
            print(f"{name} on {ranks} rank(s): rc {run['returncode']}, {run['seconds']:.1f} s", flush=True)
        rows.append(
            {
                "scene": name,
                "1 rank (s)": seconds[1],
                "2 ranks (s)": seconds[2],
                "speedup": seconds[1] / seconds[2],
            }
        )
    RESULTS.mkdir(parents=True, exist_ok=True)
    write_csv(RESULTS / "scene_times.csv", rows)
    (RESULTS / "scene_times_2ranks.json").write_text(json.dumps(snapshot, indent=1))
    print(markdown(rows, list(rows[0]), {"1 rank (s)": ".1f", "2 ranks (s)": ".1f", "speedup": ".2f"}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
