"""Validation of the default glass-bead material against measurements (docs/validation.md).

For the default material and the seed's set (glass_beads_seed): every calibration target
(gsh_fem.calibration.targets.GLASS_BEADS: measured value, source, GSH value, residual), the
critical friction with the full and the reduced stress, Bagnold's e2/e1, the Lambda/Lambda1
bound of the full-stress [3b-5], the xi scan of the two static stability gaps, which of the
closed-form targets conflict (the calibration tool's pair test), and the Janssen K of the silo
filled by the GSH dynamics between rough walls (FEM, problems/silo.py). Writes
results/benchmarks/validation.csv, validation_conflicts.txt and validation.png (mu(I) at given
pressure and density against Jop et al., loose and dense triaxial curves, e - ln p, wave speeds
against pressure, the xi scan, K of the filled silo and of one depth at rest against
Lambda/Lambda1).

    python -m benchmarks.validation [--no-fem] [--robustness-fem]
        (about 6 minutes; --no-fem: 2 minutes; --robustness-fem adds the rough silo for the
        robustness scan's materials)
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.common import RESULTS, markdown, write_csv
from gsh_fem.calibration import Free, conflicts, with_parameters
from gsh_fem.calibration import targets as tg
from gsh_fem.calibration.fit import critical_design, evaluate, material_toml
from gsh_fem.homogeneous.soil_tests import drained_triaxial
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import load_material

ROOT = Path(__file__).resolve().parents[1]
MATERIALS = {"new": "glass_beads", "seed": "glass_beads_seed"}
SILO = ("--method", "dynamic", "--overload", "3000", "--h", "0.04")  # D/5: a coarse mesh
WALLS = ("frictionless", "rough")
K_MEASURED = (0.4, 0.8)  # Vanel & Clement 1999; Ovarlez, Fond & Clement 2003 (the range)


def materials() -> dict:
    return {k: load_material(v).with_(d=5e-4) for k, v in MATERIALS.items()}


def target_rows(mats: dict) -> list[dict]:
    vals = {k: evaluate(m, tg.GLASS_BEADS) for k, m in mats.items()}
    rows = []
    for i, t in enumerate(tg.GLASS_BEADS):
        x_new, x_old = vals["new"][i], vals["seed"][i]
        rows.append(
            {
                "target": t.name,
                "quantity": t.quantity,
                "measured": t.wanted(),
                "source": t.source,
                "gsh_new": x_new,
                "gsh_seed": x_old,
                "residual_new": t.residual(x_new),
                "residual_seed": t.residual(x_old),
                "met_new": t.met(x_new),
                "fitted": t.fit,
                "note": t.note,
            }
        )
    return rows


def table_markdown(rows: list[dict]) -> str:
    """The docs/validation.md table: target, quantity, measured (the value taken), source, GSH
    (default), GSH (seed's set), residual of the default."""
    out = [
        "| target | quantity | measured | GSH default | GSH seed | residual | source |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        flag = "" if r["met_new"] else " **x**"
        fit = "" if r["fitted"] else " (not fitted)"
        note = f" ({r['note']})" if r["note"] else ""
        quantity = r["quantity"].replace("|", "\\|")
        out.append(
            f"| {r['target']}{fit} | {quantity} | {r['measured']}{note} | {r['gsh_new']:.4g} | "
            f"{r['gsh_seed']:.4g} | {r['residual_new']:+.2f}{flag} | {r['source']} |"
        )
    return "\n".join(out)


def extra_rows(mats: dict) -> list[dict]:
    """Numbers the table quotes beside the targets: the two forms of the critical friction,
    e2/e1, K0, the jamming and stability angles, the Lambda/Lambda1 bound."""
    rows = []
    for k, m in mats.items():
        s = tg.critical_simple_shear(m)
        r = tg.critical_simple_shear(m, stress="reduced")
        e1, e2 = cf.bagnold_coefficients(m, s.rho)
        rows.append(
            {
                "material": k,
                "mu_full": s.mu,
                "mu_reduced": r.mu,
                "phi_R_deg": tg.repose_angle_deg(m),
                "phi_S_one_go_deg": cf.incline_stability_deg(m),
                "phi_S_left_deg": tg.left_layer_stability_deg(m),
                "K0": cf.K0(m),
                "e2_over_e1": e2 / e1,
                "Lambda_over_Lambda1": tg.relaxation_ratio(m),
                "u_c_over_Delta_c": critical_design(m)["r_c"],
                "rho_c_100kPa": s.rho,
            }
        )
    return rows


def lambda_ratio_bound() -> float:
    """Smallest Lambda/Lambda1 for which some critical strain ratio puts the full-stress critical
    state inside the static cone: 2 s/(1 + s^2/2) + 1/(k s) < sqrt 2 for some s < sqrt 2
    (r = s sqrt(xi); independent of xi)."""
    s = np.linspace(1e-4, math.sqrt(2), 200001)[:-1]
    lo, hi = 1.0, 100.0
    for _ in range(60):
        k = 0.5 * (lo + hi)
        lo, hi = (lo, k) if np.min(2 * s / (1 + s * s / 2) + 1 / (k * s)) < math.sqrt(2) else (k, hi)
    return hi


def xi_scan(mat, xis=(2.5, 3.0, 3.46, 4.0, 4.5, 5.0, 5.5, 6.0)) -> list[dict]:
    """phi_S of the one-go and of the left layer against xi, with u_c/Delta_c scaled as sqrt(xi)
    (the same place in the cone) and Lambda/Lambda1 re-fitted so that tau/sigma_n stays at the
    default's: the two gaps cannot both lie in 1-5 deg."""
    mu0, r0 = tg.mu_critical(mat), critical_design(mat)["r_c"]
    rows = []
    for xi in xis:
        r = r0 * math.sqrt(xi / mat.xi)
        elastic = 2 * r / (xi + r * r / 2)
        if elastic >= math.sqrt(2) * mu0:
            continue  # the elastic part alone exceeds the friction
        k = 1 / (r * (math.sqrt(2) * mu0 - elastic))
        m = with_parameters(mat, {"xi": xi, "r_c": r, "k_relax": k})
        rows.append(
            {
                "xi": xi,
                "Lambda_over_Lambda1": k,
                "phi_R": tg.repose_angle_deg(m),
                "phi_S_one_go": cf.incline_stability_deg(m),
                "phi_S_left": tg.left_layer_stability_deg(m),
                "vp_over_vs": math.sqrt(1.5 * xi + 4 / 3),
            }
        )
    return rows


def conflict_report(mat) -> str:
    """The calibration tool's conflict test on the targets that are closed forms (all but the
    triaxial element tests), all parameters free."""
    from gsh_fem.calibration.__main__ import DEFAULT_BOUNDS

    element = (
        "triaxial_runs",
        "dense_softening",
        "loose_contracts",
        "loose_half_strain",
        "loose_stable",
        "dense_stable",
    )
    cheap = [t for t in tg.GLASS_BEADS if t.fit and t.name not in element]
    free: list[Free] = list(DEFAULT_BOUNDS.values())
    out = conflicts(mat, cheap, free)
    lines = ["cannot be met alone: " + (", ".join(out["alone"]) or "none")]
    lines += [
        f"cannot be met together: {a} and {b} (best residuals {r[0]:+.2f}, {r[1]:+.2f})"
        for a, b, r in out["pairs"]
    ]
    return "\n".join(lines)


def robustness_scan(mat, ratios=(0.454, 0.6, 0.8, 1.0), b0s=(None, 1e-8), fem: bool = True) -> list[dict]:
    """u_c/Delta_c and the heat capacity b0 against the loose sample's contraction and stability
    and the FEM scenes' robustness (Lambda/Lambda1 re-fitted so that tau/sigma_n stays at the
    default's). A gentle, stable contraction needs the critical strain near the yield ray and
    T_g with memory; the rough-wall silo filling (problems/silo.py) survives its free-surface
    corners only with the opposite. ``fem``: run the silo for the smallest and largest ratio."""
    mu0, xi = tg.mu_critical(mat), mat.xi
    rows = []
    for b0 in b0s:
        for r in ratios:
            k = 1 / (r * (math.sqrt(2) * mu0 - 2 * r / (xi + r * r / 2)))
            values = {"r_c": r, "k_relax": k, **({} if b0 is None else {"b0": b0})}
            m = with_parameters(mat, values)
            row = {
                "u_c_over_Delta_c": r,
                "b0": m.b0,
                "strain_margin": tg.strain_margin(m),
                "start_lag_3kPa": tg.start_lag(m),
                "Lambda_over_Lambda1": k,
                "loose_half_strain": tg.loose_half_strain(m),
                "loose_growth_over_rate": tg.path_growth(m, tg.LOOSE) / tg.TRIAXIAL_RATE,
                "silo": "not run",
            }
            if fem and r in (ratios[0], ratios[-1]):
                tag = f"r_{r:g}_b0_{m.b0:g}"
                path = RESULTS / "validation_silo" / f"{tag}.toml"
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(material_toml(m))
                row["silo"] = silo_K(str(path), tag=tag)["status"]  # rough walls
            rows.append(row)
    return rows


def janssen_scan(mat, ratios=(2.0, 3.3, 3.707, 5.0, 6.5, 8.98, 15.0)) -> list[dict]:
    """K of a confined column filled by the dynamics and left at rest (targets.rest_K, the
    element test of one silo depth) against Lambda/Lambda1 (u_c/Delta_c and the critical
    pressure held): K falls into the measured 0.4-0.8 only where the critical state leaves the
    static cone (tau/sigma_n up, phi_S - phi_R < 0)."""
    rows = []
    for k in ratios:
        m = with_parameters(mat, {"k_relax": k})
        rows.append(
            {
                "Lambda_over_Lambda1": k,
                "rest_K": tg.rest_K(m),
                "mu_critical": tg.mu_critical(m),
                "gap_one_go_deg": cf.incline_stability_deg(m) - tg.repose_angle_deg(m),
            }
        )
    return rows


def silo_K(material: str, walls: str = "rough", tag: str | None = None) -> dict:
    """The silo filled by the GSH dynamics (problems/silo.py, 1 rank): K at the wall, status, time."""
    out = RESULTS / "validation_silo" / (tag or f"{material}_{walls}")
    t0 = time.perf_counter()
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "problems" / "silo.py"),
            *SILO,
            "--walls",
            walls,
            "--material",
            material,
            "--results",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
    )
    s = json.loads((out / "silo" / "summary.json").read_text())
    res = s["results"]
    return {
        "material": material,
        "walls": walls,
        "status": s["status"],
        "message": s.get("message", ""),
        "K_wall_mean": res.get("K_wall_mean"),
        "base_fraction": res.get("base_fraction_of_weight"),
        "seconds": time.perf_counter() - t0,
        "returncode": r.returncode,
    }


def figure(mats: dict, scan: list[dict], silos: list[dict], janssen: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 4, figsize=(16, 7.6))
    I = np.logspace(-3, 0, 40)
    new, seed = mats["new"], mats["seed"]
    # (a) mu(I) at given pressure
    a = ax[0, 0]
    a.plot(I, tg.jop_mu(I), "k-", lw=2, label="Jop et al. 2006 (0.5 mm beads)")
    for p, c in ((1e3, "C0"), (1e4, "C1"), (1e5, "C2")):
        mu = []
        for x in I:
            try:
                mu.append(tg.mu_of_I(new, x, p))
            except ValueError:
                mu.append(np.nan)
        a.plot(I, mu, color=c, label=f"GSH, p = {p / 1e3:g} kPa")
    a.set(
        xscale="log",
        xlabel="I",
        ylabel="tau / sigma_n",
        title="steady shear at given pressure",
        ylim=(0.3, 0.8),
    )
    a.legend(fontsize=7)
    # (b) mu(I) at given density
    a = ax[0, 1]
    a.plot(I, tg.jop_mu(I), "k-", lw=2, label="Jop et al. 2006")
    for rho, c in ((1450.0, "C0"), (1500.0, "C1"), (1550.0, "C2")):
        g = np.logspace(-2, 4, 60)
        pts = [cf.critical_state(new, rho, cf.rate_tensor("simple_shear", x)) for x in g]
        a.plot(
            [cf.inertial_number(new, x, s.sigma[1, 1]) for x, s in zip(g, pts, strict=True)],
            [s.mu for s in pts],
            color=c,
            label=f"GSH, rho = {rho:g} (phi {rho / new.rho_g:.2f})",
        )
    a.set(
        xscale="log",
        xlabel="I",
        ylabel="tau / sigma_n",
        title="steady shear at given density",
        xlim=(1e-3, 1),
    )
    a.legend(fontsize=7)
    # (c, d) triaxial curves
    for m, ls, name in ((new, "-", "new"), (seed, "--", "seed")):
        for rho, c in ((tg.LOOSE, "C0"), (tg.DENSE, "C3")):
            cur = drained_triaxial(m, rho, 1e5, 1e-3, 0.3, allow_loss=True)
            e = 100 * cur["axial_strain"]
            ax[0, 2].plot(e, cur["q"] / cur["p"], ls, color=c, label=f"{name}, phi0 = {rho / m.rho_g:.3f}")
            ax[0, 3].plot(
                e, 100 * cur["volumetric_strain"], ls, color=c, label=f"{name}, phi0 = {rho / m.rho_g:.3f}"
            )
            if m is new:
                ax[1, 0].plot(np.log(cur["p"]), cur["void_ratio"], color=c, lw=0.8)
    ax[0, 2].set(xlabel="axial strain (%)", ylabel="q / p", title="drained triaxial, 100 kPa")
    ax[0, 3].set(
        xlabel="axial strain (%)",
        ylabel="volumetric strain (%, compaction > 0)",
        title="drained triaxial, 100 kPa",
    )
    ax[0, 2].legend(fontsize=7)
    # (e) critical line
    a = ax[1, 0]
    ps = np.logspace(3, 6, 30)
    for m, ls, name in ((new, "-", "new"), (seed, "--", "seed")):
        rho = [tg.critical_simple_shear(m, p).rho for p in ps]
        a.plot(np.log(ps), m.rho_g / np.array(rho) - 1, "k" + ls, label=f"critical line, {name}")
    a.axhspan(1 / 0.61 - 1, 1 / 0.59 - 1, color="0.85", label="phi = 0.59-0.61 (MiDi, slow flows)")
    a.set(xlabel="ln(p / Pa)", ylabel="void ratio e", title="critical line and triaxial paths (new)")
    a.legend(fontsize=7)
    # (f) wave speeds
    a = ax[1, 1]
    ps = np.logspace(4, 6, 20)
    for m, ls, name in ((new, "-", "new"), (seed, "--", "seed")):
        rho = tg.critical_simple_shear(m).rho
        c = np.array([cf.isotropic_wave_speeds(m, rho, p) for p in ps])
        a.loglog(ps / 1e3, c[:, 0], "C0" + ls, label=f"c_p, {name}")
        a.loglog(ps / 1e3, c[:, 1], "C1" + ls, label=f"c_s, {name}")
    a.loglog(ps / 1e3, 250 * (ps / 1e5) ** 0.25, "k:", label="c_s Hardin & Richart, ~p^(1/4)")
    a.loglog(ps / 1e3, 420 * (ps / 1e5) ** 0.25, "k-.", lw=0.8, label="c_p at v_p/v_s = 1.7")
    a.set(xlabel="p (kPa)", ylabel="wave speed (m/s)", title="elastic waves, isotropic, T_g = 0")
    a.legend(fontsize=7)
    # (g) xi scan
    a = ax[1, 2]
    xi = [r["xi"] for r in scan]
    phi_R = np.array([r["phi_R"] for r in scan])
    a.fill_between(xi, phi_R + 1, phi_R + 5, color="0.85", label="phi_R + 1..5 deg (measured gap)")
    a.plot(xi, phi_R, "k-", label="phi_R (jamming)")
    a.plot(xi, [r["phi_S_one_go"] for r in scan], "C0o-", label="phi_S, layer built in one go")
    a.plot(xi, [r["phi_S_left"] for r in scan], "C3s-", label="phi_S, layer left by a flow")
    a.axvline(new.xi, color="k", lw=0.6, ls=":")
    a.set(xlabel="xi = B/A", ylabel="angle (deg)", title="static stability against jamming")
    a.legend(fontsize=7)
    # (h) silo K: FEM fillings (bars) and the element test of one depth against Lambda/Lambda1
    a = ax[1, 3]
    a.axhspan(*K_MEASURED, color="0.85", label="measured K (Vanel & Clement 1999; Ovarlez et al. 2003)")
    k = [r["Lambda_over_Lambda1"] for r in janssen]
    a.plot(k, [r["rest_K"] for r in janssen], "k.-", label="one depth left at rest (element test)")
    a.axvline(tg.relaxation_ratio(new), color="k", lw=0.6, ls=":")
    a.axvline(lambda_ratio_bound(), color="C3", lw=0.8, ls="--", label="phi_R < phi_S needs more")
    for s in silos:
        if s["status"] == "ok" and s["K_wall_mean"] is not None:
            a.plot(
                tg.relaxation_ratio(new if s["material"] == MATERIALS["new"] else seed),
                s["K_wall_mean"],
                "o" if s["walls"] == "frictionless" else "s",
                color="C0" if s["material"] == MATERIALS["new"] else "C7",
                label=f"FEM silo, {s['material']}, {s['walls']} walls",
            )
    a.set(
        xlim=(1.5, 16),
        ylim=(0.3, 1.3),
        xlabel="Lambda/Lambda1",
        ylabel="K = sigma_h / sigma_v",
        title="silo filled by the GSH dynamics, at rest",
    )
    a.legend(fontsize=6)
    for a in ax.flat:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(RESULTS / "validation.png", dpi=100)


def main(argv: list[str]) -> None:
    t0 = time.perf_counter()
    RESULTS.mkdir(parents=True, exist_ok=True)
    mats = materials()
    rows = target_rows(mats)
    write_csv(RESULTS / "validation.csv", rows)
    (RESULTS / "validation_table.md").write_text(table_markdown(rows) + "\n")
    print(
        markdown(
            rows,
            ["target", "measured", "gsh_new", "gsh_seed", "residual_new", "met_new"],
            {"gsh_new": ".4g", "gsh_seed": ".4g", "residual_new": ".2f"},
        )
    )
    extra = extra_rows(mats)
    write_csv(RESULTS / "validation_extra.csv", extra)
    print(markdown(extra, list(extra[0]), {k: ".4g" for k in extra[0] if k != "material"}))
    print(f"full-stress critical state inside the cone needs Lambda/Lambda1 > {lambda_ratio_bound():.3f}")
    scan = xi_scan(mats["new"])
    write_csv(RESULTS / "validation_xi_scan.csv", scan)
    print(markdown(scan, list(scan[0]), {k: ".3f" for k in scan[0]}))
    janssen = janssen_scan(mats["new"])
    write_csv(RESULTS / "validation_janssen_scan.csv", janssen)
    print(markdown(janssen, list(janssen[0]), {k: ".4g" for k in janssen[0]}))
    rs = robustness_scan(load_material(), fem="--robustness-fem" in argv)
    write_csv(RESULTS / "validation_robustness.csv", rs)
    print(markdown(rs, list(rs[0]), {k: ".3g" for k in rs[0] if k != "silo"}))
    report = conflict_report(mats["new"])
    (RESULTS / "validation_conflicts.txt").write_text(report + "\n")
    print(report)
    silos = [] if "--no-fem" in argv else [silo_K(v, w) for v in MATERIALS.values() for w in WALLS]
    if silos:
        write_csv(RESULTS / "validation_silo.csv", silos)
        print(
            markdown(
                [{k: v for k, v in r.items() if k != "message"} for r in silos],
                [k for k in silos[0] if k != "message"],
                {"K_wall_mean": ".3f", "base_fraction": ".3f", "seconds": ".1f"},
            )
        )
    figure(
        mats,
        scan,
        silos,
        janssen,
    )
    print(f"wrote {RESULTS}/validation.csv, validation.png ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main(sys.argv[1:])
