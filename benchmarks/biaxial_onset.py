"""When the biaxial band forms: the plane waves' growth along the uniform path against the FEM.

The dense biaxial sample (problems/biaxial.py: default material, rho0 1570, 100 kPa, 1e-3 /s,
the gradient energies and the plastic continuation) peaks at 2.1% strain, but half of its
shearing gathers in the 20% of the area that shears most only at 8.1%. The uniform path tells
why. Along the element test's plane-strain path, a plane wave of wavelength lambda grows at the
largest rate s over the directions (``waves.max_growth``, inertia, gradient energies), and

    ln A(eps) = int max(s, 0) dt = int max(s, 0) d eps / rate   (``waves.path_amplification``)

is how many e-folds a small non-uniformity has grown by at the strain eps. The band shows once
the dent's seed has grown by some A0. That A0 is read off the run with the default dent
(0.4 mm): ln A0 = ln A(eps_0.4). A dent k times deeper needs ln A0 - ln k, which fixes its
onset strain before it runs. The FEM runs with 3x shallower and 3x deeper dents test that
(h = 2 mm, ``--ranks`` ranks, `--jacobian-reuse 0.1`; the recorded runs: 1 rank). lambda: 2,
1.4 and 1 times the band's 5.67 mm (11.3, 7.9 and 5.7 mm; the longest grows fastest). Per
dent and wavelength: the level ln A0 - ln k its onset needs (``lnA0_*``), the strain where
ln A reaches it (``onset_predicted_*``) and ln A at the FEM's onset (``lnA_at_fem_onset_*``).

    python -m benchmarks.biaxial_onset [--dents 0.000133 0.0004 0.0012] [--ranks 1] [--replot]
        -> results/benchmarks/biaxial_onset.{csv,md,png}
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.common import RESULTS, ROOT, finish_png, markdown, write_csv
from gsh_fem.homogeneous import soil_tests, waves
from gsh_fem.material import load_material

RHO0, P0, RATE, STRAIN = 1570.0, 1e5, 1e-3, 0.15
DEFAULT_DENT = 4e-4
DENTS = (DEFAULT_DENT / 3, DEFAULT_DENT, 3 * DEFAULT_DENT)
BAND_WIDTH = 5.67e-3  # the band's half-maximum width on h = 2 mm (docs/dynamics.md)
WAVELENGTHS = (2 * BAND_WIDTH, 1.4 * BAND_WIDTH, BAND_WIDTH)
OPTIONS = ["--strain-gradient", "--yield-treatment", "plastic", "--jacobian-reuse", "0.1"]


def amplification() -> tuple[dict, dict[float, np.ndarray]]:
    """The uniform plane-strain path and ln A along it for each wavelength."""
    mat = load_material()
    path = soil_tests.drained_triaxial(mat, RHO0, P0, RATE, STRAIN, plane_strain=True, rtol=1e-6)
    return path, {lam: waves.path_amplification(mat, path, lam) for lam in WAVELENGTHS}


def fem_onset(dent: float, out: Path, ranks: int, replot: bool) -> dict:
    """The scene with this dent: the strain where the share first reaches 0.5, the peak, wall."""
    folder = out / f"dent{dent * 1e3:.3f}mm"
    if not replot:
        cmd = ["mpirun", "-n", str(ranks), sys.executable, str(ROOT / "problems" / "biaxial.py")]
        cmd += [*OPTIONS, "--dent", str(dent), "--results", str(folder), "--quiet", "--no-pictures"]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=False)
        (folder / "wall.json").write_text(json.dumps({"wall_s": time.perf_counter() - t0, "ranks": ranks}))
    s = json.loads((folder / "biaxial" / "summary.json").read_text())
    r = s["results"]
    band = r.get("band") or {}
    return {
        "status": s["status"],
        "peak_strain": r["peak"]["axial_strain"],
        "onset_fem": r["strain_at_v_s_share_0.5"],
        "share_end": r["v_s_share_of_top_20pc_area"],
        "band_angle_deg": band.get("angle_deg"),
        "band_width_d": band.get("width_d"),
        "wall_s": json.loads((folder / "wall.json").read_text())["wall_s"],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--dents", type=float, nargs="+", default=list(DENTS))
    p.add_argument("--ranks", type=int, default=2)
    p.add_argument("--out", type=Path, default=RESULTS / "biaxial_onset")
    p.add_argument("--replot", action="store_true", help="read the runs already in --out, run nothing")
    args = p.parse_args()
    if DEFAULT_DENT not in args.dents:
        raise SystemExit(f"--dents must include the default dent {DEFAULT_DENT} (it fixes A0)")
    path, lnA = amplification()
    eps = path["axial_strain"]
    fem = {dent: fem_onset(dent, args.out, args.ranks, args.replot) for dent in args.dents}
    ref = fem[DEFAULT_DENT]["onset_fem"]
    if ref is None:
        raise SystemExit(f"the {DEFAULT_DENT} m dent's run formed no band (share 0.5): nothing to scale")
    rows = []
    for dent in args.dents:
        row = {"dent_mm": dent * 1e3, **fem[dent]}
        for lam, a in lnA.items():
            level = float(np.interp(ref, eps, a)) - math.log(dent / DEFAULT_DENT)
            onset = float(np.interp(level, a, eps)) if a[0] < level < a[-1] else None
            row[f"lnA0_{lam * 1e3:.1f}mm"] = level
            row[f"onset_predicted_{lam * 1e3:.1f}mm"] = onset
            seen = fem[dent]["onset_fem"]
            row[f"lnA_at_fem_onset_{lam * 1e3:.1f}mm"] = (
                None if seen is None else float(np.interp(seen, eps, a))
            )
        rows.append(row)
        print(json.dumps(row), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(RESULTS / "biaxial_onset.csv", rows)
    shown = [{k: f"{v:.4g}" if isinstance(v, float) else str(v) for k, v in r.items()} for r in rows]
    (RESULTS / "biaxial_onset.md").write_text(markdown(shown, list(rows[0])))
    draw(eps, lnA, rows, RESULTS / "biaxial_onset.png")


def draw(eps: np.ndarray, lnA: dict[float, np.ndarray], rows: list[dict], path: Path) -> None:
    """ln A against strain per wavelength; each dent's needed level and its FEM onset."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    for k, (lam, a) in enumerate(lnA.items()):
        ax.plot(eps, a, color=f"C{k}", label=f"ln A, lambda = {lam * 1e3:.1f} mm")
        for r in rows:
            ax.axhline(r[f"lnA0_{lam * 1e3:.1f}mm"], color=f"C{k}", lw=0.5, ls=":")
    for r in rows:
        if r["onset_fem"] is not None:
            ax.axvline(r["onset_fem"], color="k", lw=0.8, ls="--")
            ax.text(r["onset_fem"], 0.2, f" dent {r['dent_mm']:.2f} mm", rotation=90, fontsize=8)
    title = "biaxial, rho0 1570: plane-wave growth along the uniform path; FEM onsets (dashed)"
    finish_png(fig, ax, path, "axial strain", "ln A (e-folds grown since the start)", title)


if __name__ == "__main__":
    main()
