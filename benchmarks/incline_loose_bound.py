"""Flows down an incline of the loose-bound glass beads (``glass_beads_loose_bound``), FEM.

With the loose bound (docs/theory.md, "The loose bound") steady uniform shear exists from the
jamming angle 22.71 deg to 33.5-35.1 deg at 30-300 Pa, and is linearly stable from I = 0.117
(25.7-26.2 deg) up (``stability_window``, mesh-free; the default material: from I = 0.16-0.18,
within 0.2-1.3 deg of its steepest steady shear, 23.7-27.5 deg). Here layers of THICKNESSES
at ANGLES run for 4 s from the local rheology's steady layer (``problems/incline_flow.py``, one
rank, 16 cells, P2 with the gradient energies, a surface load of 10 grain diameters, adiabatic
base and surface whose double tractions hold the starting layer's gradients), as a user runs them.
Each run's outcome, Froude number, packing, Bagnold exponent (the shear rate against depth,
gamma_dot ~ N^beta, Bagnold: 0.5) and its local-rheology counterpart are tabulated; steady
runs give mu = |sigma_xy|/sigma_yy against I = gamma_dot d/sqrt(sigma_yy/rho_g) at every depth.
Each run also gets Bagnold's flow rule at GSH's inertial number of the slope and at Jop et
al.'s (``flow_rule``: columns I_gsh, bagnold_Fr, I_jop; mesh-free, also with --reuse).
Measured (0.5 mm glass beads): steady flows between theta1 = 20.9 and theta2 = 32.8 deg, Fr =
0.136 h/h_stop(theta) with h_stop = L d (tan theta2 - tan theta)/(tan theta - tan theta1),
L ~ 1-2 (Pouliquen 1999; GDR MiDi 2004), packing ~0.57-0.60, mu(I) of Jop et al. (2006).
Writes results/benchmarks/incline_loose_bound.{csv,png}.

    python -m benchmarks.incline_loose_bound [--reuse] [--local | --natural-walls] [--scan]
        [--material glass_beads_flow]   (results named incline_<material>[_local|_natural])
        (13 minutes on two cores; --local: P1 without the gradient energies, 4 minutes;
        --natural-walls: no double traction at base and surface, 13 minutes;
        --scan: the stable window against the bound's rho_l and w, mesh-free, 15 s)
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from benchmarks.common import RESULTS, ROOT, markdown, write_csv
from gsh_fem.calibration import targets as tg
from gsh_fem.constants import G
from gsh_fem.homogeneous import waves
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import load_material
from gsh_fem.material.parameters import Material

MATERIAL = "glass_beads_loose_bound"
ANGLES = (25.0, 26.0, 27.0, 28.0, 30.0, 32.0)  # deg
THICKNESSES = (0.001, 0.002, 0.003, 0.005, 0.01, 0.02)  # m
LOAD = 10.0  # grain diameters of surface load
BETA, THETA1, THETA2 = 0.136, 20.9, 32.8  # Pouliquen (1999)


@dataclass(frozen=True)
class Grid:
    """Which grid: the material, and P1 without the gradient energies (local) or their natural
    condition at the walls (natural); its name names its results."""

    material: str = MATERIAL
    local: bool = False
    natural: bool = False

    @property
    def name(self) -> str:
        base = "incline_loose_bound" if self.material == MATERIAL else f"incline_{self.material}"
        return base + ("_local" if self.local else ("_natural" if self.natural else ""))

    @property
    def out(self) -> Path:
        return RESULTS / self.name


KEYS = ("outcome", "t", "Fr", "local_Fr", "rho", "bagnold_beta", "local_bagnold_beta", "seconds")


def stability_window(
    N: float, points: int = 25, material: str | Material = MATERIAL
) -> tuple[float, float, float]:
    """(theta where steady shear at normal stress N becomes linearly stable, its inertial
    number, the steepest steady shear theta_max), deg: plane waves normal to the layer of 0.5-8
    cm (``waves.shear_layer_growth``), the first sign change of the largest growth rate in the
    shear rate, refined by bisection in log rate. ``material``: a bundled name or a Material."""

    mat = material if isinstance(material, Material) else load_material(material)
    mu_max, rate_max = cf.largest_steady_friction(mat, N)

    def growth(lg: float) -> float:
        s = cf.simple_shear_at_normal_stress(mat, N, 10**lg)
        return max(waves.shear_layer_growth(mat, s.u, s.rho, s.T_g, 10**lg, L) for L in (0.005, 0.02, 0.08))

    lgs = np.linspace(0.0, math.log10(rate_max), points)
    g = [growth(x) for x in lgs]
    k = next(i for i in range(points - 1) if g[i] > 0 >= g[i + 1])
    lg = brentq(growth, lgs[k], lgs[k + 1], xtol=1e-4)
    s = cf.simple_shear_at_normal_stress(mat, N, 10**lg)
    theta = math.degrees(math.atan(abs(s.sigma[0, 1]) / s.sigma[1, 1]))
    return theta, cf.inertial_number(mat, 10**lg, N), math.degrees(math.atan(mu_max))


BOUNDS = ((1440.0, 5.0), (1440.0, 10.0), (1440.0, 20.0), (1420.0, 10.0), (1420.0, 20.0), (1400.0, 20.0))


def window_scan() -> list[dict]:
    """The stable window at 100 Pa and the 10 Pa critical packing for loose bounds (rho_l, w)
    of BOUNDS on the default material: which end of the window the bound moves."""
    base, rows = load_material(), []
    for rho_l, w in BOUNDS:
        mat = base.with_(rho_loose=rho_l, loose_width=w)
        theta, I, theta_max = stability_window(100.0, material=mat)
        phi = cf.critical_density(mat, 10.0, cf.rate_tensor("simple_shear", 1e-2)) / mat.rho_g
        rows.append({"rho_l": rho_l, "w": w, "stable_from_deg": theta, "I_c": I, "theta_max_deg": theta_max})
        rows[-1]["phi_c_10Pa"] = phi
    return rows


def one(theta: float, h: float, reuse: bool, grid: Grid) -> dict:
    out = grid.out / f"t{theta:g}_h{h:g}"
    summary = out / "incline_flow" / "summary.json"
    if not (reuse and summary.is_file()):
        cmd = [sys.executable, str(ROOT / "problems" / "incline_flow.py"), "--material", grid.material]
        cmd += [] if grid.local else ["--strain-gradient", "--degree", "2"]
        cmd += ["--gradient-walls", "natural"] if grid.natural else []
        cmd += ["--surface-load", str(LOAD), "--time", "4"]
        cmd += ["--jacobian-reuse", "0.1", "--angles", str(theta), "--thicknesses", str(h)]
        cmd += ["--write-every", "0", "--results", str(out), "--quiet", "--no-pictures"]
        subprocess.run(cmd, check=False, capture_output=True)
    run = json.loads(summary.read_text())["results"]["runs"][0]
    row = {"theta_deg": theta, "h_mm": 1e3 * h} | {k: run.get(k, float("nan")) for k in KEYS}
    row["phi"] = row.pop("rho") / 2500.0
    t, t1, t2 = (math.tan(math.radians(a)) for a in (theta, THETA1, THETA2))
    row["pouliquen_Fr_L1"] = BETA * h / (0.0005 * (t2 - t) / (t - t1)) if theta < THETA2 else float("inf")
    y = run.get("lost_contact_at_y") if run["outcome"] == "diverged" else None
    row["lost_contact_at_y_mm"] = 1e3 * y if y is not None else float("nan")
    return row | flow_rule(theta, h, row["phi"], grid.material)


def flow_rule(theta: float, h: float, phi: float, material: str = MATERIAL) -> dict:
    """Bagnold's flow rule (``closed_forms.bagnold_layer_froude``) at GSH's inertial number of
    the slope (steady shear at the layer's mid-depth normal stress) and at Jop et al.'s: the
    Froude numbers the run's would have with either mu(I)."""
    mat, c = load_material(material), math.cos(math.radians(theta))
    d, mu = mat.required("d"), math.tan(math.radians(theta))
    N_s = LOAD * d * 1400.0 * G * c  # the scene's surface load (grains at its rho0)
    I_jop = tg.jop_inertial_number(mu)
    out = {"I_gsh": math.nan, "bagnold_Fr": math.nan, "I_jop": I_jop}
    if not math.isfinite(phi):
        return out
    N_mid, h_s = N_s + phi * mat.rho_g * G * c * h / 2, N_s / (phi * mat.rho_g * G * c)
    try:
        s = cf.local_rate_of_friction(mat, N_mid, mu)
    except ValueError:  # no steady shear at this slope and pressure
        return out
    I = cf.inertial_number(mat, 2 * s.v[0, 1], N_mid)
    return out | {"I_gsh": I, "bagnold_Fr": cf.bagnold_layer_froude(I, phi, h, h_s, d)}


def mu_of_I_points(rows: list[dict], grid: Grid) -> list[tuple[float, float]]:
    """(I, mu) at every depth of every steady run's profile (5% of the layer off each edge)."""
    pts = []
    for r in rows:
        if r["outcome"] != "steady":
            continue
        path = grid.out / f"t{r['theta_deg']:g}_h{r['h_mm'] / 1e3:g}" / "incline_flow" / "profiles.csv"
        p = np.genfromtxt(path, delimiter=",", names=True)
        y, v, s_xy, s_yy = p["y"], p["v_x"], p["sigma_xy"], p["sigma_yy"]
        rate = np.gradient(v, y)
        keep = (y > 0.05 * y.max()) & (y < 0.95 * y.max()) & (s_yy > 0)
        I_loc = rate[keep] * 0.0005 / np.sqrt(s_yy[keep] / 2500.0)
        pts += list(zip(I_loc, np.abs(s_xy[keep]) / s_yy[keep], strict=True))
    return pts


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reuse", action="store_true", help="read the runs of an earlier call")
    ap.add_argument("--local", action="store_true", help="P1 without the gradient energies")
    ap.add_argument(
        "--natural-walls",
        action="store_true",
        help="the gradient energies' natural condition at base and surface (no double traction)",
    )
    ap.add_argument(
        "--scan",
        action="store_true",
        help="only the loose bound's stable window against (rho_l, w), mesh-free",
    )
    ap.add_argument("--material", default=MATERIAL, help="a bundled material (e.g. glass_beads_flow)")
    args = ap.parse_args()
    grid = Grid(args.material, args.local, args.natural_walls)
    if args.scan:
        rows = window_scan()
        print(markdown(rows, list(rows[0]), {k: ".4g" for k in rows[0]}))
        return 0
    cases = [(a, h) for a in ANGLES for h in THICKNESSES]
    with ThreadPoolExecutor(max_workers=2) as pool:  # two cores
        rows = list(pool.map(lambda c: one(*c, args.reuse, grid), cases))
    write_csv(RESULTS / f"{grid.name}.csv", rows)
    print(markdown(rows, list(rows[0]), {k: ".4g" for k in rows[0]}))
    windows = {N: stability_window(N, material=grid.material) for N in (30.0, 100.0, 300.0)}
    for N, (th, I, th_max) in windows.items():
        print(
            f"steady shear at {N:g} Pa: stable from {th:.2f} deg (I = {I:.3f}) to theta_max {th_max:.2f} deg"
        )
    steady = [r for r in rows if r["outcome"] == "steady" and math.isfinite(r["bagnold_Fr"])]
    if steady:
        dev = [r["Fr"] / r["bagnold_Fr"] - 1 for r in steady]
        print(
            f"flow rule: Fr / Bagnold's at GSH's I, {len(dev)} steady runs: {min(dev):+.4f}..{max(dev):+.4f}"
        )
        for a in sorted({r["theta_deg"] for r in steady}):
            I = [r["I_gsh"] for r in steady if r["theta_deg"] == a]
            jop = next(r["I_jop"] for r in steady if r["theta_deg"] == a)
            of = f": {max(I) / jop:.2f} of it" if math.isfinite(jop) else ""
            print(f"  {a:g} deg: I {min(I):.3f}-{max(I):.3f}, Jop et al. {jop:.3f}{of}")
    pts = mu_of_I_points(rows, grid)
    if pts:
        I, mu = np.array(pts).T
        dev = mu - tg.jop_mu(I)
        span = f"{len(I)} depths, I {I.min():.3f}-{I.max():.3f}"
        print(f"mu(I) at {span}: mu - Jop {dev.mean():+.4f} (mean), {dev.min():+.4f}..{dev.max():+.4f}")
    draw(rows, windows, pts, grid)
    return 0


def draw(rows: list[dict], windows: dict, pts: list, grid: Grid) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    from benchmarks.incline_phase import MARKS

    fig, (a0, a1, a2) = plt.subplots(1, 3, figsize=(14, 4.2))
    for r in rows:
        a0.plot(r["theta_deg"], r["h_mm"], MARKS.get(r["outcome"], "k."), ms=7)
    for outcome, m in MARKS.items():
        if any(r["outcome"] == outcome for r in rows):
            a0.plot([], [], m, label=outcome)
    th, _, th_max = windows[100.0]
    a0.axvline(22.71, color="k", ls=":", label="jamming 22.71")
    a0.axvline(th, color="g", ls="--", label=f"stable from {th:.1f} (100 Pa)")
    a0.axvline(th_max, color="r", ls="--", label=f"theta_max {th_max:.1f} (100 Pa)")
    a0.axvspan(THETA1, THETA2, color="0.9", label="measured 20.9-32.8")
    a0.set_yscale("log")
    a0.set_xlabel("slope (deg)")
    a0.set_ylabel("h (mm)")
    a0.legend(fontsize=6)
    for theta in ANGLES:
        rr = [r for r in rows if r["theta_deg"] == theta and r["outcome"] == "steady"]
        if rr:
            (ln,) = a1.plot([r["h_mm"] for r in rr], [r["Fr"] for r in rr], "o-", label=f"{theta:g} deg")
            a1.plot(
                [r["h_mm"] for r in rr], [r["pouliquen_Fr_L1"] / 1.5 for r in rr], ":", color=ln.get_color()
            )
    a1.set_xscale("log")
    a1.set_yscale("log")
    a1.set_xlabel("h (mm)")
    a1.set_ylabel("Fr = u/sqrt(g h cos theta)")
    a1.set_title("steady runs (dotted: Pouliquen, L = 1.5)", fontsize=8)
    a1.legend(fontsize=7)
    if pts:
        I, mu = np.array(pts).T
        a2.plot(I, mu, ".", ms=2, label="FEM, every depth")
        Ig = np.geomspace(max(I.min(), 1e-3), I.max(), 50)
        a2.plot(Ig, tg.jop_mu(Ig), "k-", label="Jop et al. 2006")
        a2.set_xscale("log")
        a2.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        a2.set_xlabel("I")
        a2.set_ylabel("mu = |sigma_xy|/sigma_yy")
        a2.legend(fontsize=7)
    how = "P1, no gradient energies" if grid.local else "P2, gradient energies"
    fig.suptitle(f"{grid.material}: flows down an incline (4 s, 16 cells, {how})", fontsize=9)
    fig.tight_layout()
    fig.savefig(RESULTS / f"{grid.name}.png", dpi=110)
    print(f"wrote {RESULTS / grid.name}.csv and .png")


if __name__ == "__main__":
    raise SystemExit(main())
