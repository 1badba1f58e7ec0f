"""Linear stability of steady simple shear at fixed normal stress N (waves.modes, no mesh).

For each material, on a grid of N (10 Pa .. 100 kPa) and shear rates gamma_dot (1e-2 .. 1e3 /s):
the steady uniform simple shear whose sigma_yy is N (closed_forms.simple_shear_at_normal_stress;
density adjusts; skipped where none exists), its friction mu, inertial number I and density, and
the largest real growth rate of plane waves with q along y (normal to the flow) (a) quasi-static
(inertia=False, wavelength 1 cm: each depth under stress control, sigma_xy and sigma_yy held)
and (b) with inertia at wavelengths 2 cm and 2 mm, reported as growth / gamma_dot. Also (c) the
same stress control with the viscous stress eta_g dV kept (which inertia=False drops), from a
local linearisation of the element-test equations that also gives the eigenvectors.

Per N: the smallest rate above which steady shear stays stable, mu and I there, and the largest
steady friction mu_max(N) (closed_forms.largest_steady_friction): the window of stable steady
flow in mu (slope angle atan(mu) of an inclined layer at the depth of normal stress N). Then the
mechanism: eigenvectors of the unstable mode at (100 Pa, 22 /s) and (100 kPa, 1 /s), growth
with parameters switched (mat.with_), with density or T_g frozen, the slope d sigma_xy /
d gamma_dot of the steady curve at fixed N, and the finite-difference step dependence.

    python -m benchmarks.shear_stability [--material NAME ...] [--out DIR]
        -> results/benchmarks/shear_stability.{csv,png}, shear_stability_window.csv,
           shear_stability_mechanism.csv
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gsh_fem.homogeneous import waves
from gsh_fem.homogeneous.element_test import ElementState, ElementTest, tensor, voigt
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import law
from gsh_fem.material.parameters import Material, load_material

RESULTS = Path(__file__).resolve().parents[1] / "results" / "benchmarks"
N_GRID = np.logspace(1, 5, 13)  # Pa
RATE_GRID = np.logspace(-2, 3, 16)  # 1/s
WAVELENGTHS = {"qs": 1e-2, "in_2cm": 2e-2, "in_2mm": 2e-3}  # m
CASES = ((100.0, 22.0), (1e5, 1.0))  # (N, gamma_dot) of the mechanism analysis
D_GRAIN = 5e-4  # m, for a material file without d
LABELS = ("u_xx", "u_yy", "u_zz", "u_yz", "u_xz", "u_xy", "rho", "T_g")


def steady(mat: Material, N: float, rate: float) -> cf.UniformState | None:
    """The steady simple shear at normal stress N and rate ``rate``, None where none exists."""
    try:
        return cf.simple_shear_at_normal_stress(mat, N, rate)
    except ValueError:
        return None


def inertial_number(mat: Material, N: float, rate: float) -> float:
    return rate * mat.required("d") / math.sqrt(N / mat.rho_g)


def growth(mat: Material, st: cf.UniformState, wavelength: float, inertia: bool, **kw) -> float:
    """Largest Re s (1/s) of waves.modes with q along y (normal to the flow)."""
    q = np.array([0.0, 2 * math.pi / wavelength, 0.0])
    return float(waves.modes(mat, st.u, st.rho, st.T_g, q, rate=st.v, inertia=inertia, **kw)[0].real)


def with_transport(mat: Material, **changes: float) -> Material:
    """A copy of ``mat`` with transport coefficients changed (nested dataclass)."""
    return mat.with_(transport=replace(mat.require_transport(), **changes))


# --- local stress-controlled linearisation (eigenvectors, viscous term, FD steps) --------------


def linearisation(
    mat: Material, st: cf.UniformState, step: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Finite-difference Jacobians about the steady state, y = (u Voigt, rho, s_g = b rho T_g) as
    in waves.modes, and w = (dV_xy * 2, dV_yy, dV_yz * 2) the rate amplitudes i q v of a wave
    with q along y: (Fy 8x8, Fw 8x3, Sy 3x8 traction sigma_.y from y, Sw 3x3 from w, y0).
    ``step`` scales every difference step (convergence check)."""
    et = ElementTest(mat, [("rate", 0.0)] * 6)

    def b(r: float) -> float:
        return float(law.b_of_rho(r, mat))

    def state(y: np.ndarray) -> ElementState:
        return ElementState(tensor(y[:6]), y[6], y[7] / (b(y[6]) * y[6]))

    def rhs(y: np.ndarray, V: np.ndarray) -> np.ndarray:
        du, drho, ds = et.derivatives(state(y), V)
        return np.r_[voigt(du), drho, ds]

    def traction(y: np.ndarray, V: np.ndarray) -> np.ndarray:
        return et.stress(state(y), V)[:, 1]

    y0 = np.r_[voigt(st.u), st.rho, b(st.rho) * st.rho * st.T_g]
    scale = np.r_[np.full(6, abs(np.trace(st.u))), st.rho, abs(y0[7])]
    Fy, Sy = np.empty((8, 8)), np.empty((3, 8))
    for k in range(8):
        h = 1e-6 * step * scale[k]
        if k == 6:  # keep rho - h inside the energy's domain (rho > rho_bar)
            h = min(h, 0.1 * (st.rho - mat.rho_bar))
        e = np.zeros(8)
        e[k] = h
        Fy[:, k] = (rhs(y0 + e, st.v) - rhs(y0 - e, st.v)) / (2 * h)
        Sy[:, k] = (traction(y0 + e, st.v) - traction(y0 - e, st.v)) / (2 * h)
    Fw, Sw = np.empty((8, 3)), np.empty((3, 3))
    hv = 1e-4 * step * abs(2 * st.v[0, 1])  # rhs: quadratic in V (shear heating)
    eta, zeta = law.viscosities(st.rho, st.T_g, mat)  # stress: linear in V, a step that moves
    hs = 1e-3 * step * float(np.abs(st.sigma).max()) / float(eta + zeta)  # it by 1e-3 (round-off)
    for k, (i, j) in enumerate(((0, 1), (1, 1), (1, 2))):
        E = np.zeros((3, 3))
        E[i, j] = E[j, i] = 1.0 if i == j else 0.5
        Fw[:, k] = (rhs(y0, st.v + hv * E) - rhs(y0, st.v - hv * E)) / (2 * hv)
        Sw[:, k] = (traction(y0, st.v + hs * E) - traction(y0, st.v - hs * E)) / (2 * hs)
    return Fy, Fw, Sy, Sw, y0


def stress_controlled(
    mat: Material,
    st: cf.UniformState,
    wavelength: float = 1e-2,
    viscous: bool = True,
    controlled: tuple[int, ...] = (0, 1, 2),
    step: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Growth rates and eigenvectors (8 x m, in y) of the local stress-controlled problem with q
    along y: the tractions sigma_{a y}, a in ``controlled`` (0 = xy, 1 = yy, 2 = zy), held by the
    matching rate amplitudes (the others zero: controlled = (0, 2) keeps the density fixed),
    T_g diffusion kappa q^2 at ``wavelength``. ``viscous``: keep eta_g dV in the traction (index-1:
    w = -Sw^-1 Sy y); without it the traction's elastic part is held (index 2, as waves.modes)."""
    Fy, Fw, Sy, Sw, y0 = linearisation(mat, st, step)
    c = list(controlled)
    Fw, Sy, Sw = Fw[:, c], Sy[c], Sw[np.ix_(c, c)]
    q2 = (2 * math.pi / wavelength) ** 2
    brho, dbrho = _b_rho(mat, st.rho)
    kappa = float(law.conductivity(st.rho, st.T_g, mat))
    Fy[7, 7] -= kappa * q2 / brho
    Fy[7, 6] += kappa * q2 * st.T_g * dbrho / brho
    idx = np.arange(8) if 1 in c else np.r_[0:6, 7]  # density fixed: delta rho = 0
    D = np.r_[np.full(6, abs(np.trace(st.u))), st.rho, abs(y0[7])][idx]  # y = D z: balanced units
    Fy, Fw, Sy = Fy[np.ix_(idx, idx)] * D / D[:, None], Fw[idx] / D[:, None], Sy[:, idx] * D
    if viscous:
        s, vec = np.linalg.eig(Fy - Fw @ np.linalg.solve(Sw, Sy))
    else:
        A = Fy - Fw @ np.linalg.solve(Sy @ Fw, Sy @ Fy)
        Nb = np.linalg.svd(Sy)[2][len(c) :].T  # orthonormal basis of ker(Sy)
        s, vec = np.linalg.eig(Nb.T @ A @ Nb)
        vec = Nb @ vec
    full = np.zeros((8, vec.shape[1]), dtype=complex)
    full[idx] = D[:, None] * vec
    vec = full
    order = np.argsort(-s.real)
    return s[order], vec[:, order]


def _b_rho(mat: Material, rho: float) -> tuple[float, float]:
    """(b rho, d(b rho)/d rho) at rho."""
    h = 1e-7 * rho

    def f(r: float) -> float:
        return float(law.b_of_rho(r, mat)) * r

    return f(rho), (f(rho + h) - f(rho - h)) / (2 * h)


def physical_vector(mat: Material, st: cf.UniformState, vec: np.ndarray) -> dict[str, float]:
    """An eigenvector (in y) as relative perturbations: strain components over Delta, drho/rho,
    dT_g/T_g, normalised so that the largest is 1 (real part after a phase that makes it real)."""
    v = vec / vec[np.argmax(np.abs(vec))]
    v = v.real
    brho, dbrho = _b_rho(mat, st.rho)
    dT = (v[7] - st.T_g * dbrho * v[6]) / brho
    Delta = -float(np.trace(st.u))
    rel = np.r_[v[:6] / Delta, v[6] / st.rho, dT / st.T_g]
    rel = rel / np.abs(rel).max()
    return {f"ev_{k}": x for k, x in zip(LABELS, rel.tolist(), strict=True)}


# --- the map ---------------------------------------------------------------------------------


def friction_slope(mat: Material, N: float, rate: float, f: float = 1.02) -> float:
    """d ln sigma_xy / d ln gamma_dot of the steady curve at fixed N (= d ln mu / d ln rate),
    central difference; nan where a neighbour has no steady state."""
    lo, hi = steady(mat, N, rate / f), steady(mat, N, rate * f)
    if lo is None or hi is None:
        return math.nan
    return math.log(hi.mu / lo.mu) / (2 * math.log(f))


def point(mat: Material, name: str, N: float, rate: float) -> dict | None:
    """One grid point: steady state, slope, growth rates (1/s) and growth / gamma_dot."""
    st = steady(mat, N, rate)
    if st is None:
        return None
    g_qs = growth(mat, st, WAVELENGTHS["qs"], inertia=False)
    g_local = stress_controlled(mat, st, WAVELENGTHS["qs"], viscous=False)[0][0].real
    s_long = stress_controlled(mat, st, 1e2, viscous=True)[0]
    row = {
        "material": name,
        "N_Pa": N,
        "gamma_dot": rate,
        "I": inertial_number(mat, N, rate),
        "rho": st.rho,
        "phi": st.rho / mat.rho_g,
        "T_g": st.T_g,
        "mu": st.mu,
        "angle_deg": math.degrees(math.atan(st.mu)),
        "dlnmu_dlnrate": friction_slope(mat, N, rate),
        "growth_qs": g_qs,
        "qs_per_rate": g_qs / rate,
        "in_2cm_per_rate": growth(mat, st, WAVELENGTHS["in_2cm"], inertia=True) / rate,
        "in_2mm_per_rate": growth(mat, st, WAVELENGTHS["in_2mm"], inertia=True) / rate,
        "visc_per_rate": stress_controlled(mat, st, WAVELENGTHS["qs"], viscous=True)[0][0].real / rate,
        "visc_long_per_rate": s_long[0].real / rate,
        "visc_long_n_unstable": int(np.sum(s_long.real > 0)),
        "qs_local_mismatch": abs(g_local - g_qs) / max(abs(g_qs), rate),
    }
    return row


def scan(mat: Material, name: str) -> list[dict]:
    rows = []
    for N in N_GRID:
        for rate in RATE_GRID:
            r = point(mat, name, float(N), float(rate))
            if r is not None:
                rows.append(r)
    return rows


GROWTH = {  # criterion -> growth (1/s) of a steady state
    "qs": lambda m, st: growth(m, st, WAVELENGTHS["qs"], inertia=False),
    "visc": lambda m, st: stress_controlled(m, st, WAVELENGTHS["qs"], viscous=True)[0][0].real,
    "in_2mm": lambda m, st: growth(m, st, WAVELENGTHS["in_2mm"], inertia=True),
}


def rate_limit(mat: Material, N: float) -> float:
    """The largest rate (1/s) with a steady state at N (bisection in log rate, 1e-2 .. 1e4)."""
    lo, hi = math.log(RATE_GRID[0]), math.log(1e4)
    if steady(mat, N, math.exp(hi)) is not None:
        return math.exp(hi)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if steady(mat, N, math.exp(mid)) is not None else (lo, mid)
    return math.exp(lo)


def threshold(mat: Material, N: float, criterion: str, r_end: float, per_decade: int = 8) -> float | None:
    """Smallest rate above which steady shear at N is stable up to ``r_end`` (the rate of
    mu_max: the rising branch of mu(gamma_dot), where a layer can settle) on a scan of
    ``per_decade`` rates a decade, refined by bisection in log rate; None if the state at r_end
    is unstable (no stable window)."""
    n = int(per_decade * math.log10(r_end / RATE_GRID[0])) + 1
    rates = np.r_[np.geomspace(RATE_GRID[0], r_end, n)]
    g = []
    for r in rates:
        st = steady(mat, N, float(r))
        g.append(-math.inf if st is None else GROWTH[criterion](mat, st))
    unstable = [k for k, x in enumerate(g) if x > 0]
    if not unstable:
        return float(rates[0])
    k = unstable[-1]
    if k == len(rates) - 1:
        return None
    lo, hi = math.log(rates[k]), math.log(rates[k + 1])
    for _ in range(30):  # bisection on the last crossing from unstable to stable
        mid = 0.5 * (lo + hi)
        st = steady(mat, N, math.exp(mid))
        if st is None or GROWTH[criterion](mat, st) <= 0:
            hi = mid
        else:
            lo = mid
    return math.exp(hi)


def windows(mat: Material, name: str, rows: list[dict]) -> list[dict]:
    """Per N: the stability threshold of each criterion, mu, angle and I there, and mu_max."""
    out = []
    for N in N_GRID:
        N = float(N)
        if not any(r["N_Pa"] == N for r in rows):
            continue
        mu_max, rate_max = cf.largest_steady_friction(mat, N)
        row = {
            "material": name,
            "N_Pa": N,
            "mu_max": mu_max,
            "angle_max_deg": math.degrees(math.atan(mu_max)),
            "rate_at_mu_max": rate_max,
            "rate_limit": rate_limit(mat, N),
        }
        for c in GROWTH:
            r = threshold(mat, N, c, min(rate_max, row["rate_limit"] * (1 - 1e-6)))
            st = None if r is None else steady(mat, N, r)
            row[f"{c}_rate"] = math.nan if st is None else r
            row[f"{c}_I"] = math.nan if st is None else inertial_number(mat, N, r)
            row[f"{c}_mu"] = math.nan if st is None else st.mu
            row[f"{c}_angle_deg"] = math.nan if st is None else math.degrees(math.atan(st.mu))
        out.append(row)
    return out


# --- mechanism -------------------------------------------------------------------------------


def switches(mat: Material) -> dict[str, Material]:
    """The material and copies with one ingredient changed (the steady state is recomputed)."""
    t = mat.require_transport()
    out = {
        "as is": mat,
        "alpha_bar 0.5": with_transport(mat, alpha_bar=0.5),
        "alpha_bar 0.9": with_transport(mat, alpha_bar=0.9),
        "T_alpha x 1e-6": with_transport(mat, T_alpha=t.T_alpha * 1e-6),
        "T_alpha x 1e3": with_transport(mat, T_alpha=t.T_alpha * 1e3),
        "n_lambda = 0": with_transport(mat, n_lambda=0.0),
        "n_lambda1 = 0": with_transport(mat, n_lambda1=0.0),
        "n_alpha1_bar = 0": with_transport(mat, n_alpha1_bar=0.0),
        "n_lambda = n_lambda1 = n_alpha1_bar = 0": with_transport(
            mat, n_lambda=0.0, n_lambda1=0.0, n_alpha1_bar=0.0
        ),
        "n_lambda = 1": with_transport(mat, n_lambda=1.0),
        "n_lambda1 = 4": with_transport(mat, n_lambda1=4.0),
        "lambda_ x 0.316": with_transport(mat, lambda_=t.lambda_ * 0.316),
        "lambda_, lambda1 x 0.316": with_transport(mat, lambda_=t.lambda_ * 0.316, lambda1=t.lambda1 * 0.316),
        "lambda_, lambda1, alpha1_bar x 0.316": with_transport(
            mat, lambda_=t.lambda_ * 0.316, lambda1=t.lambda1 * 0.316, alpha1_bar=t.alpha1_bar * 0.316
        ),
        "n_eta1 = n_gamma1 = 0": with_transport(mat, n_eta1=0.0, n_gamma1=0.0),
        "eta1 x 0.1": with_transport(mat, eta1=t.eta1 * 0.1),
        "eta1 x 10": with_transport(mat, eta1=t.eta1 * 10),
        "eta1, gamma1 x 0.1": with_transport(mat, eta1=t.eta1 * 0.1, gamma1=t.gamma1 * 0.1),
        "b0 x 0.1": mat.with_(b0=mat.required("b0") * 0.1),
        "b0 x 10": mat.with_(b0=mat.required("b0") * 10),
        "zeta1 = 0": with_transport(mat, zeta1=0.0),
        "kappa1 = 0": with_transport(mat, kappa1=0.0),
    }
    return out


def mechanism(mat: Material, name: str) -> list[dict]:
    """At each CASES state: growth / gamma_dot of the switched materials (qs, viscous local,
    inertial 2 mm), with the density fixed, with T_g prescribed; the unstable eigenvector; the
    finite-difference step dependence."""
    rows = []
    for N, rate in CASES:
        for label, m in switches(mat).items():
            st = steady(m, N, rate)
            row = {"material": name, "N_Pa": N, "gamma_dot": rate, "variant": label}
            if st is None:
                rows.append(row | {"note": "no steady state"})
                continue
            s_v, vec = stress_controlled(m, st, WAVELENGTHS["qs"], viscous=True)
            row |= {
                "rho": st.rho,
                "T_g": st.T_g,
                "mu": st.mu,
                "dlnmu_dlnrate": friction_slope(m, N, rate),
                "qs_per_rate": growth(m, st, WAVELENGTHS["qs"], inertia=False) / rate,
                "visc_per_rate": s_v[0].real / rate,
                "in_2mm_per_rate": growth(m, st, WAVELENGTHS["in_2mm"], inertia=True) / rate,
                "fixed_rho_per_rate": stress_controlled(m, st, WAVELENGTHS["qs"], True, (0, 2))[0][0].real
                / rate,
                "T_prescribed_per_rate": growth(m, st, WAVELENGTHS["qs"], False, temperature="prescribed")
                / rate,
            }
            if label == "as is":
                row |= physical_vector(m, st, vec[:, 0])
                for step in (1e-2, 1e2):
                    for visc in (False, True):
                        g = stress_controlled(m, st, WAVELENGTHS["qs"], visc, step=step)[0][0].real
                        row[f"{'visc' if visc else 'qs'}_step_{step:g}_per_rate"] = g / rate
            rows.append(row)
    return rows


# --- output ----------------------------------------------------------------------------------


def write_csv(path: Path, rows: list[dict]) -> None:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows({k: (float(v) if isinstance(v, np.floating) else v) for k, v in r.items()} for r in rows)


def plot(path: Path, maps: dict[str, list[dict]], wins: dict[str, list[dict]]) -> None:
    """Per material (columns) and criterion (rows: quasi-static as waves.modes, stress control
    with the viscous stress): growth / gamma_dot over (gamma_dot, N), angle contours, mu_max."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import SymLogNorm

    crit = (
        ("qs_per_rate", "quasi-static (inertia=False)"),
        ("visc_per_rate", "stress control + viscous stress"),
    )
    fig, axes = plt.subplots(2, len(maps), figsize=(5.6 * len(maps), 8.4), squeeze=False)
    norm = SymLogNorm(linthresh=0.1, vmin=-10, vmax=10)
    for j, (name, rows) in enumerate(maps.items()):
        R, Nn = np.meshgrid(RATE_GRID, N_GRID)
        lookup = {(r["N_Pa"], r["gamma_dot"]): r for r in rows}
        for i, (key, title) in enumerate(crit):
            ax = axes[i, j]
            Z = np.full(R.shape, np.nan)
            A = np.full(R.shape, np.nan)
            for a, N in enumerate(N_GRID):
                for b, rate in enumerate(RATE_GRID):
                    r = lookup.get((float(N), float(rate)))
                    if r is not None:
                        Z[a, b], A[a, b] = r[key], r["angle_deg"]
            pc = ax.pcolormesh(R, Nn, np.clip(Z, -10, 10), cmap="RdBu_r", norm=norm, shading="nearest")
            cs = ax.contour(
                R, Nn, A, levels=[23, 24, 25, 27, 30, 35, 40, 45, 50, 60, 70, 80], colors="k", linewidths=0.6
            )
            ax.clabel(cs, fmt="%g deg", fontsize=6)
            w = wins[name]
            ax.plot([x["rate_at_mu_max"] for x in w], [x["N_Pa"] for x in w], "g-", lw=2, label="mu_max(N)")
            thr = "qs_rate" if key == "qs_per_rate" else "visc_rate"
            ax.plot([x[thr] for x in w], [x["N_Pa"] for x in w], "m--o", ms=3, label="stable above")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("gamma_dot (1/s)")
            ax.set_ylabel("N = sigma_yy (Pa)")
            ax.set_title(f"{name}: {title}\ngrowth / gamma_dot, q along y, 1 cm", fontsize=8)
            ax.legend(fontsize=7, loc="lower left")
            fig.colorbar(pc, ax=ax, label="Re s / gamma_dot (red: unstable)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def window_line(w: dict) -> str:
    crit = "; ".join(
        f"{c} {w[f'{c}_rate']:.3g} /s (I {w[f'{c}_I']:.3g}, {w[f'{c}_angle_deg']:.1f} deg)" for c in GROWTH
    )
    return (
        f"  N {w['N_Pa']:9.3g} Pa: mu_max {w['mu_max']:.3f} ({w['angle_max_deg']:.1f} deg at "
        f"{w['rate_at_mu_max']:.3g} /s); stable above: {crit}"
    )


def mechanism_line(r: dict) -> str:
    head = f"{r['material']} N {r['N_Pa']:g} {r['gamma_dot']:g}/s {r['variant']:40s}"
    if "qs_per_rate" not in r:
        return f"{head} no steady state"
    keys = ("qs", "visc", "in_2mm", "fixed_rho", "T_prescribed")
    growths = " ".join(f"{k} {r[k + '_per_rate']:+.3g}" for k in keys)
    return f"{head} rho {r['rho']:7.1f} mu {r['mu']:.4f} slope {r['dlnmu_dlnrate']:+.2e} | s/rate {growths}"


def eigen_lines(r: dict) -> str:
    vec = ", ".join(f"{k} {r['ev_' + k]:+.3f}" for k in LABELS)
    steps = ", ".join(f"{k} {v:+.4g}" for k, v in r.items() if "_step_" in k)
    return f"{r['material']} N {r['N_Pa']:g} {r['gamma_dot']:g}/s eigenvector: {vec}\n    FD steps: {steps}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--material", nargs="+", default=["glass_beads", "glass_beads_seed"])
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    t0 = time.perf_counter()
    maps, wins, mech = {}, {}, []
    for name in args.material:
        mat = load_material(name)
        if mat.d is None:  # grain size only for I: the glass beads' 0.5 mm
            mat = mat.with_(d=D_GRAIN)
            print(f"{name}: no grain diameter in the file, d = {D_GRAIN} m for I")
        maps[name] = scan(mat, name)
        wins[name] = windows(mat, name, maps[name])
        mech += mechanism(mat, name)
        print(f"{name}: {len(maps[name])} steady states, {time.perf_counter() - t0:.1f} s")
        for w in wins[name]:
            print(window_line(w))
    out = args.out
    write_csv(out / "shear_stability.csv", [r for rows in maps.values() for r in rows])
    write_csv(out / "shear_stability_window.csv", [r for w in wins.values() for r in w])
    write_csv(out / "shear_stability_mechanism.csv", mech)
    plot(out / "shear_stability.png", maps, wins)
    for r in mech:
        print(mechanism_line(r))
    for r in mech:
        if r.get("variant") == "as is" and "ev_u_xy" in r:
            print(eigen_lines(r))
    print(f"wrote {out}/shear_stability*.csv, .png in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
