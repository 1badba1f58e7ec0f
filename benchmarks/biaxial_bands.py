"""Biaxial compression (problems/biaxial.py) on a sequence of meshes, with and without lengths.

Default material, rho0 1570, 100 kPa, 1e-3 /s, the scene's 24 x 72 mm sample with a 0.4 mm
dent, P2 / DG1, to 15% axial strain, each run on ``--ranks`` ranks with the Jacobian kept while
Newton contracts by 10 (``--jacobian-reuse 0.1``). Variants: ``local`` (no length; beyond
the yield ray as the law has it), ``plastic`` (no length, the plastic continuation beyond
Y = 1), ``strain_gradient`` (the seed's energy alone, l_g = 4 d = 2 mm), ``regularised`` (it,
the density-gradient energy with c_rho = 10 and the plastic continuation). For each mesh size
h (default 2, 1.33, 1, 0.67 mm: l_g to l_g/3): the status, the strain reached, the peak (q/p,
strain), q/p at 4, 8 and 12%, the share of int v_s dA in the 20% of the area that shears most
at the end and the strain at which it first reaches 0.5, the band (if the band reader finds
one: angle, width), steps and wall time. Each run is one scene call (a subprocess);
``--jacobian-reuse`` sets the kept Jacobian's contraction bound (0.1 in the recorded runs; 0.3
gives the same band to 1e-6 in width at h = 2 mm in 0.78 of the time). The
picture: q/p against strain, the band width against h, and the distance from the finest
mesh's against run time (``--replot``: from the runs already in the results folder).

    python -m benchmarks.biaxial_bands [--h 0.002 0.00133] [--variants plastic regularised]
        -> results/benchmarks/biaxial_bands_<variants>.{csv,png}

The band width against the gradient length (``--lengths``): the regularised variant with
``gradient_length`` = L grain diameters (c_rho = 10 kept, so the density gradient's length
sqrt(c_rho) l_g follows), each on a sample scaled by s (``--sample-scales``, default L/4: the
24 x 72 mm sample, its dent and the mesh grown with l_g, so that only the lengths the
gradient energies do not set, T_g's diffusion and the grains' inertia, break the similarity)
and a mesh h = ``--h-over-lg`` l_g. A width proportional to L on the scaled samples, and the
same width for one L on two sample sizes, say that l_g sets the band.

    python -m benchmarks.biaxial_bands --lengths 4 4 6 8 --sample-scales 1 1.5 1.5 2
        -> results/benchmarks/biaxial_lengths.{csv,md}

The band on finer meshes (``--h-band``): the regularised variant with h = 2 mm outside and
h_band in a 14 mm strip along the band (the scene's ``--h-band``: the strip through the dent
at -39 deg in the sample as built, where the h = 2 mm band lies); the row's h is the strip's.

    python -m benchmarks.biaxial_bands --h-band 0.00133 0.001 0.00067 0.0005
        -> results/benchmarks/biaxial_bands_strip_h2.00mm.{csv,png}
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.common import RESULTS, markdown, write_csv

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = {
    "local": [],
    "plastic": ["--yield-treatment", "plastic"],
    "strain_gradient": ["--strain-gradient", "--set", "gradient_length=4", "--set", "density_gradient=0"],
    "regularised": [
        "--strain-gradient",
        "--yield-treatment",
        "plastic",
        "--set",
        "gradient_length=4",
        "--set",
        "density_gradient=10",
    ],
}


WIDTH, HEIGHT, DENT, D = 0.024, 0.072, 4e-4, 5e-4  # the scene's sample (m); the grain diameter


def folder_of(out: Path, variant: str, h: float) -> Path:
    return out / f"{variant}_h{h * 1e3:.2f}mm"


def run_one(
    h: float,
    variant: str,
    strain: float,
    out: Path,
    ranks: int,
    reuse: float,
    extra: tuple[str, ...] = (),
    label: str | None = None,
) -> None:
    """One scene call (its folder named by ``label``, default the variant); its wall time next
    to its results (wall.json)."""
    folder = folder_of(out, label or variant, h)
    cmd = ["mpirun", "-n", str(ranks), sys.executable, str(ROOT / "problems" / "biaxial.py")]
    cmd += ["--h", str(h), "--strain", str(strain), "--jacobian-reuse", str(reuse)]
    cmd += ["--results", str(folder), "--quiet", *VARIANTS[variant], *extra]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=False)
    wall = time.perf_counter() - t0
    (folder / "wall.json").write_text(json.dumps({"wall_s": wall, "ranks": ranks, "jacobian_reuse": reuse}))


def read_one(h: float, variant: str, out: Path) -> dict:
    """The row of one run from its result folder."""
    folder = folder_of(out, variant, h)
    s = json.loads((folder / "biaxial" / "summary.json").read_text())
    r = s["results"]
    c = np.genfromtxt(folder / "biaxial" / "curves.csv", delimiter=",", names=True)
    qp = c["q"] / c["p"]
    at = {
        f"q_over_p_at_{e:g}": float(np.interp(e, c["axial_strain"], qp, right=np.nan))
        for e in (0.04, 0.08, 0.12)
    }
    band = r.get("band") or {}
    at_12 = (r.get("bands_along", {}).get("0.12") or {}).get("band") or {}
    timing = folder / "wall.json"
    return {
        "variant": variant,
        "h_mm": h * 1e3,
        "dofs": s["mesh"]["dofs"],
        "status": s["status"],
        "strain_reached": float(c["axial_strain"][-1]),
        "peak_q_over_p": r["peak"]["q_over_p"],
        "peak_strain": r["peak"]["axial_strain"],
        **at,
        "v_s_share_top_20pc": r.get("v_s_share_of_top_20pc_area"),
        "strain_at_share_half": r.get("strain_at_v_s_share_0.5"),
        "band_angle_deg": band.get("angle_deg"),
        "band_width_d": band.get("width_d"),
        "band_angle_deg_at_0.12": at_12.get("angle_deg"),
        "band_width_d_at_0.12": at_12.get("width_d"),
        "steps": r["steps"],
        "dynamics_s": r["seconds"],
        "wall_s": json.loads(timing.read_text())["wall_s"] if timing.exists() else None,
        "curve": (c["axial_strain"].tolist(), qp.tolist()),
    }


def draw(
    rows: list[dict], variants: list[str], strain: float, path: Path, at_strain: float | None = None
) -> None:
    """q/p against strain; the band width against h; the width's and q/p's distance from the
    finest mesh's against the run time (error against run time). The width at the end, or as
    read along the run at ``at_strain``."""
    key = "band_width_d" if at_strain is None else f"band_width_d_at_{at_strain:g}"
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gsh_fem.homogeneous import soil_tests
    from gsh_fem.material import load_material

    fig, (ax, aw, at) = plt.subplots(1, 3, figsize=(15, 4.4))
    ref = soil_tests.drained_triaxial(load_material(), 1570.0, 1e5, 1e-3, strain, plane_strain=True)
    ax.plot(ref["axial_strain"], ref["q"] / ref["p"], "k--", lw=1, label="uniform element test")
    for k, r in enumerate(rows):
        e, qp = r["curve"]
        ls = "-" if r["variant"] == "regularised" else ":"
        ax.plot(e, qp, color=f"C{k}", ls=ls, label=f"{r['variant']}, h = {r['h_mm']:.2f} mm")
    ax.set_xlabel("axial strain")
    ax.set_ylabel("q/p")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("GSH biaxial, rho0 1570, 100 kPa: mesh sequence")
    for variant in variants:
        done = [r for r in rows if r["variant"] == variant and r[key] is not None]
        if not done:
            continue
        aw.plot([r["h_mm"] for r in done], [r[key] for r in done], "o-", label=variant)
        finest = min(done, key=lambda r: r["h_mm"])
        coarser = [r for r in done if r is not finest]
        if coarser:
            t = [r["wall_s"] or r["dynamics_s"] for r in coarser]
            w = [abs(r[key] / finest[key] - 1) for r in coarser]
            q = [abs(r["q_over_p_at_0.12"] / finest["q_over_p_at_0.12"] - 1) for r in coarser]
            at.loglog(t, w, "o-", label=f"{variant}: band width")
            at.loglog(t, q, "s--", label=f"{variant}: q/p at 12%")
    aw.set_xlabel("mesh size h (mm)")
    aw.set_ylabel("band width (grain diameters, half maximum of v_s)")
    aw.set_xlim(left=0)
    aw.set_ylim(bottom=0)
    aw.grid(True, alpha=0.3)
    aw.legend(fontsize=8)
    aw.set_title(f"band width at {strain if at_strain is None else at_strain:g} axial strain")
    at.set_xlabel("run time (s)")
    at.set_ylabel("relative distance from the finest mesh")
    at.grid(True, which="both", alpha=0.3)
    at.legend(fontsize=8)
    at.set_title("error against run time")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def length_run(length: float, scale: float, h_over_lg: float) -> tuple[str, float, tuple[str, ...]]:
    """The regularised run at gradient length ``length`` (grain diameters) on the sample scaled
    by ``scale``: its folder label, mesh size and extra scene options."""
    h = round(h_over_lg * length * D, 7)
    extra = ("--set", f"gradient_length={length:g}", "--width", f"{WIDTH * scale:.6g}")
    extra += ("--height", f"{HEIGHT * scale:.6g}", "--dent", f"{DENT * scale:.6g}")
    return f"lengths_L{length:g}_s{scale:g}", h, extra


def length_study(args: argparse.Namespace) -> None:
    """The band width against l_g (module docstring): a row per (L, scale)."""
    scales = args.sample_scales or [length / 4 for length in args.lengths]
    if len(scales) != len(args.lengths):
        raise SystemExit(f"--sample-scales: one scale per length ({len(args.lengths)}), got {len(scales)}")
    rows = []
    for length, scale in zip(args.lengths, scales, strict=True):
        label, h, extra = length_run(length, scale, args.h_over_lg)
        if not args.replot:
            run_one(h, "regularised", args.strain, args.out, args.ranks, args.jacobian_reuse, extra, label)
        row = read_one(h, label, args.out)
        width = row["band_width_d"]
        row = {
            "gradient_length_d": length,
            "sample_mm": f"{WIDTH * scale * 1e3:g} x {HEIGHT * scale * 1e3:g}",
            **{k: v for k, v in row.items() if k not in ("variant", "curve")},
            "width_over_l_g": None if width is None else width / length,
        }
        rows.append(row)
        print(json.dumps(row), flush=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    with open(RESULTS / "biaxial_lengths.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    cols = ["gradient_length_d", "sample_mm", "h_mm", "dofs", "status", "strain_reached", "peak_q_over_p"]
    cols += ["v_s_share_top_20pc", "band_angle_deg", "band_width_d", "width_over_l_g", "steps", "wall_s"]
    (RESULTS / "biaxial_lengths.md").write_text(markdown(rows, cols))


def write_rows(name: str, rows: list[dict]) -> None:
    """The rows (without their curves) as results/benchmarks/<name>.csv."""
    write_csv(RESULTS / f"{name}.csv", [{k: v for k, v in r.items() if k != "curve"} for r in rows])


def strip_study(args: argparse.Namespace) -> None:
    """The regularised band with h = ``--h`` (its first value) outside and each h_band in the
    strip along the band (module docstring); the uniform run at ``--h`` first."""
    coarse = args.h[0]
    rows = []
    for hb in [coarse, *args.h_band]:
        label = "regularised" if hb == coarse else f"strip{hb * 1e3:.2f}"
        extra: tuple[str, ...] = ("--band-strains", "0.08,0.12,0.14")
        extra += () if hb == coarse else ("--h-band", str(hb))
        if not args.replot:
            reuse = args.jacobian_reuse
            run_one(coarse, "regularised", args.strain, args.out, args.ranks, reuse, extra, label)
        row = read_one(coarse, label, args.out)
        row = {**row, "variant": "regularised", "h_mm": hb * 1e3, "h_outside_mm": coarse * 1e3}
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k != "curve"}), flush=True)
    name = f"biaxial_bands_strip_h{coarse * 1e3:.2f}mm"
    write_rows(name, rows)
    draw(rows, ["regularised"], args.strain, RESULTS / f"{name}.png", at_strain=0.12)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--h", type=float, nargs="+", default=[0.002, 0.00133, 0.001, 0.00067])
    p.add_argument("--variants", nargs="+", default=["plastic", "regularised"], choices=list(VARIANTS))
    p.add_argument("--strain", type=float, default=0.15)
    p.add_argument("--ranks", type=int, default=2)
    p.add_argument("--jacobian-reuse", type=float, default=0.1)
    p.add_argument("--out", type=Path, default=RESULTS / "biaxial_bands")
    p.add_argument("--replot", action="store_true", help="read the runs already in --out, run nothing")
    p.add_argument("--lengths", type=float, nargs="+", help="the length study: l_g values, grain diameters")
    p.add_argument("--sample-scales", type=float, nargs="+", help="its sample scales (default L/4 each)")
    p.add_argument("--h-over-lg", type=float, default=1.0, help="its mesh size over l_g")
    p.add_argument("--h-band", type=float, nargs="+", help="strip study: cell sizes in the strip, m")
    args = p.parse_args()
    if args.lengths:
        length_study(args)
        return
    if args.h_band:
        strip_study(args)
        return
    rows = []
    for variant in args.variants:
        for h in args.h:
            if not args.replot:
                run_one(h, variant, args.strain, args.out, args.ranks, args.jacobian_reuse)
            row = read_one(h, variant, args.out)
            rows.append(row)
            print(json.dumps({k: v for k, v in row.items() if k != "curve"}), flush=True)
    name = f"biaxial_bands_{'_'.join(args.variants)}"
    write_rows(name, rows)
    draw(rows, args.variants, args.strain, RESULTS / f"{name}.png")


if __name__ == "__main__":
    main()
