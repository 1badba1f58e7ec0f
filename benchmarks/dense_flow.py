"""Uniform dense flow, mesh-free: the Bagnold regime at fixed density and the friction at fixed
pressure [3b-17, 3b-17a, 3b-18, 3b-18a, "Shear Stress Minimum"].

Steady simple shear (``closed_forms.critical_state``: stationary T_g, critical elastic strain,
the code's full stress [2c-2]) at the rate gamma_dot, v_s = |v*| = gamma_dot/sqrt(2).

1. Fixed density (the critical densities at 1, 10 and 100 kPa of each material): P and sigma_s
   against v_s = 1e-2 .. 1e3 /s; fits of P = P_c + e1 v_s^n and sigma_s = sigma_c + e2 v_s^n over
   the top decade (P_c, e, n free; and n = 2 fixed), compared with ``bagnold_coefficients`` and
   with the seed's reduced stress (1 - alpha) pi [3b-4a], whose sigma_c lacks the alpha1 P_Delta
   u* term; the ratio sigma_s/P from sigma_c/P_c to e2/e1 [3b-18].
2. Fixed pressure, 100 Pa .. 100 kPa, two controls: the normal stress N = sigma_yy (friction
   mu = sigma_xy/N, ``simple_shear_at_normal_stress``) and the mean stress P_0 (sigma_s/P_0
   [3b-18a], ``steady_state_at_pressure``): density and friction against gamma_dot, their
   extrema (refined), the rate where the density crosses rho_lp, the largest rate with a state
   (density at rho_bar), and at the friction maximum the split of d mu/d ln(gamma_dot) at fixed
   N into the density derivatives of the elastic (P_c, sigma_c) and Bagnold (e1, e2) parts.
3. The seed's prescription P_c = sigma_c = 0 below rho_lp (only P_T and the viscous stress
   there), against the code (elastic part kept down to rho_bar), at fixed N.

    python -m benchmarks.dense_flow   -> results/benchmarks/dense_flow_*.csv, dense_flow_*.png
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, curve_fit, minimize_scalar

from benchmarks.common import RESULTS, markdown, write_csv
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import law
from gsh_fem.material.parameters import Material, load_material

MATERIALS = ("glass_beads", "glass_beads_seed")
DENSITY_PRESSURES = (1e3, 1e4, 1e5)  # Pa: the densities of part 1 are rho_c(p) at LOW_RATE
PRESSURES = (1e2, 1e3, 1e4, 1e5)  # Pa: the controls of part 2
LOW_RATE = 1e-2  # 1/s (gamma_dot): rate-independent (hypoplastic) range of both materials
FIT_RANGE = (1e2, 1e3)  # 1/s (v_s): the top decade, where the fits are made
SQRT2 = math.sqrt(2.0)


def deg(mu: float) -> float:
    return math.degrees(math.atan(mu))


# --- the stress of one steady simple shear, split ---------------------------------------------


@dataclass(frozen=True)
class Split:
    """Steady simple shear at (rho, gamma_dot), full stress: P, sigma_s, N = sigma_yy,
    S = |sigma_xy|, and their Bagnold parts (P_T; eta_g v_s, eta_g gamma_dot/2); the rest is the
    elastic part (1 - alpha) pi - alpha1 P_Delta u*. ``sigma_s_red`` is |dev| of the seed's
    reduced stress (1 - alpha) pi, whose P equals the elastic P."""

    rho: float
    gamma_dot: float
    T_g: float
    P: float
    sigma_s: float
    N: float
    S: float
    P_T: float
    visc_s: float
    sigma_s_red: float

    @property
    def v_s(self) -> float:
        return self.gamma_dot / SQRT2

    @property
    def P_el(self) -> float:
        return self.P - self.P_T

    @property
    def sigma_s_el(self) -> float:
        return self.sigma_s - self.visc_s

    @property
    def N_el(self) -> float:
        return self.N - self.P_T

    @property
    def S_el(self) -> float:
        return self.S - self.visc_s / SQRT2

    @property
    def mu(self) -> float:
        return self.S / self.N


def split(mat: Material, rho: float, gamma_dot: float) -> Split:
    """The steady simple shear of density rho at gamma_dot, its stress split (see Split)."""
    v = cf.rate_tensor("simple_shear", gamma_dot)
    s = cf.critical_state(mat, rho, v)
    red = cf.critical_state(mat, rho, v, stress="reduced")
    P_T = float(law.seismic_pressure(rho, s.T_g, mat))
    eta = float(law.viscosities(rho, s.T_g, mat)[0])
    return Split(
        rho,
        gamma_dot,
        s.T_g,
        s.P,
        s.sigma_s,
        float(s.sigma[1, 1]),
        float(abs(s.sigma[0, 1])),
        P_T,
        eta * gamma_dot / SQRT2,
        red.sigma_s,
    )


def bagnold_only(mat: Material, rho: float, gamma_dot: float) -> Split:
    """The seed's prescription below rho_lp: P_c = sigma_c = 0, only P_T I - eta_g v*."""
    v_s = gamma_dot / SQRT2
    T = float(law.stationary_T_g(rho, v_s, 0.0, mat))
    P_T = float(law.seismic_pressure(rho, T, mat))
    eta = float(law.viscosities(rho, T, mat)[0])
    return Split(rho, gamma_dot, T, P_T, eta * v_s, P_T, eta * gamma_dot / 2, P_T, eta * v_s, 0.0)


# --- part 1: fixed density ----------------------------------------------------------------


def fit_power(v_s: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """(y_c, e, n) of y = y_c + e v_s^n, least squares relative to y."""
    e0 = (y[-1] - y[0]) / (v_s[-1] ** 2 - v_s[0] ** 2)
    p0 = (y[0] - e0 * v_s[0] ** 2, e0, 2.0)
    popt, _ = curve_fit(
        lambda x, c, e, n: c + e * x**n, v_s, y, p0=p0, sigma=y, xtol=1e-14, ftol=1e-14, maxfev=20000
    )
    return float(popt[0]), float(popt[1]), float(popt[2])


def fit_quadratic(v_s: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(y_c, e) of y = y_c + e v_s^2 (n = 2 fixed), least squares relative to y."""
    A = np.stack([np.ones_like(v_s), v_s**2], axis=1) / y[:, None]
    c, e = np.linalg.lstsq(A, np.ones_like(y), rcond=None)[0]
    return float(c), float(e)


def fixed_density_fit(mat: Material, rho: float, n: int = 21) -> dict[str, float]:
    """Fits of P and sigma_s over FIT_RANGE at density rho against ``bagnold_coefficients``,
    and the low-rate (sigma_c/P_c) and high-rate (e2/e1) limits of sigma_s/P [3b-18]."""
    v_s = np.logspace(math.log10(FIT_RANGE[0]), math.log10(FIT_RANGE[1]), n)
    sp = [split(mat, rho, SQRT2 * x) for x in v_s]
    P = np.array([s.P for s in sp])
    ss = np.array([s.sigma_s for s in sp])
    Pc, e1, n1 = fit_power(v_s, P)
    sc, e2, n2 = fit_power(v_s, ss)
    Pc2, e1q = fit_quadratic(v_s, P)
    sc2, e2q = fit_quadratic(v_s, ss)
    E1, E2 = cf.bagnold_coefficients(mat, rho)
    low = split(mat, rho, LOW_RATE)
    return {
        "rho": rho,
        "below_rho_lp": rho < mat.rho_lp,
        "n_P": n1,
        "n_sigma_s": n2,
        "e1_fit": e1,
        "e1_fit_n2": e1q,
        "e1_closed": E1,
        "e1_relerr": e1q / E1 - 1,
        "e2_fit": e2,
        "e2_fit_n2": e2q,
        "e2_closed": E2,
        "e2_relerr": e2q / E2 - 1,
        "P_c_fit": Pc2,
        "sigma_c_fit": sc2,
        "P_c_lowrate": low.P,
        "sigma_c_lowrate": low.sigma_s,
        "sigma_c_reduced_lowrate": low.sigma_s_red,
        "ratio_lowrate": low.sigma_s / low.P,
        "ratio_lowrate_reduced": low.sigma_s_red / low.P,
        "ratio_top": ss[-1] / P[-1],
        "ratio_vs_1e5": split(mat, rho, SQRT2 * 1e5).sigma_s / split(mat, rho, SQRT2 * 1e5).P,
        "e2_over_e1": E2 / E1,
    }


def fixed_density_sweep(mat: Material, rho: float, v_s: np.ndarray) -> list[dict[str, float]]:
    rows = []
    for x in v_s:
        s = split(mat, rho, SQRT2 * float(x))
        rows.append(
            {
                "rho": rho,
                "v_s": float(x),
                "T_g": s.T_g,
                "P": s.P,
                "sigma_s": s.sigma_s,
                "P_T": s.P_T,
                "visc_s": s.visc_s,
                "P_el": s.P_el,
                "sigma_s_el": s.sigma_s_el,
                "sigma_s_reduced": s.sigma_s_red,
                "ratio": s.sigma_s / s.P,
                "mu": s.mu,
            }
        )
    return rows


# --- part 2: fixed pressure ---------------------------------------------------------------


def _lo_hi(mat: Material) -> tuple[float, float]:
    return mat.rho_bar + 1e-9 * mat.rho_cp, mat.rho_cp * (1 - 1e-9)


def state_at(mat: Material, control: str, p: float, gamma_dot: float) -> Split:
    """Steady simple shear whose N = sigma_yy (``control='N'``) or P (``'P'``) is p."""
    if control == "N":
        rho = cf.simple_shear_at_normal_stress(mat, p, gamma_dot).rho
    elif control == "P":
        rho = cf.critical_density(mat, p, cf.rate_tensor("simple_shear", gamma_dot))
    else:
        raise ValueError(control)
    return split(mat, rho, gamma_dot)


def friction(s: Split, control: str) -> float:
    """mu = sigma_xy/sigma_yy under N control; sigma_s/P_0 under P control [3b-18a]."""
    return s.mu if control == "N" else s.sigma_s / s.P


def largest_rate(mat: Material, control: str, p: float) -> float:
    """The rate beyond which no density reaches p (the flow has dilated to rho_bar)."""
    lo = _lo_hi(mat)[0]

    def f(x: float) -> float:
        s = split(mat, lo, math.exp(x))
        return math.log((s.N if control == "N" else s.P) / p)

    a, b = math.log(LOW_RATE), math.log(1e7)
    if f(a) > 0:
        return 0.0
    return math.exp(brentq(f, a, b, xtol=1e-10))


def rate_of_density(mat: Material, control: str, p: float, rho: float, hi: float) -> float:
    """gamma_dot where the steady density at pressure p is rho (nan: never in (LOW_RATE, hi))."""

    def f(x: float) -> float:
        return state_at(mat, control, p, math.exp(x)).rho - rho

    a, b = math.log(LOW_RATE), math.log(hi * (1 - 1e-9))
    if f(a) <= 0 or f(b) >= 0:
        return float("nan")
    return math.exp(brentq(f, a, b, xtol=1e-10))


def extrema(g: Callable[[float], float], x: np.ndarray, y: np.ndarray) -> list[tuple[str, float, float]]:
    """Interior local extrema of g(ln rate) from the samples (x = ln rate, y), refined."""
    out = []
    for k in range(1, len(y) - 1):
        kind = "max" if y[k] > y[k - 1] and y[k] >= y[k + 1] else None
        kind = "min" if y[k] < y[k - 1] and y[k] <= y[k + 1] else kind
        if kind is None:
            continue
        sign = -1.0 if kind == "max" else 1.0
        r = minimize_scalar(
            lambda t: sign * g(t), bounds=(x[k - 1], x[k + 1]), method="bounded", options={"xatol": 1e-7}
        )
        out.append((kind, math.exp(float(r.x)), g(float(r.x))))
    return out


def bagnold_friction(mat: Material, rho: float, gamma_dot: float) -> float:
    """mu_B = |sigma_xy|/sigma_yy of the Bagnold part alone (P_T, eta_g v*): (e2/e1)/sqrt(2) in
    the hypoplastic limit."""
    return bagnold_only(mat, rho, gamma_dot).mu


def mixture(s: Split) -> dict[str, float]:
    """mu = mu_el (1 - x) + mu_B x: the friction of the flow is the mean of the elastic part's
    (mu_el = S_el/N_el, the critical friction) and the Bagnold part's (mu_B), weighted by the
    seismic share x = P_T/N of the normal stress."""
    x = s.P_T / s.N
    return {"x": x, "mu_el": s.S_el / s.N_el, "mu_B": (s.S - s.S_el) / s.P_T}


def attribution(mat: Material, s: Split, h: float = 1e-4) -> dict[str, float]:
    """d mu/d ln(gamma_dot) at fixed N, times N dN/drho / 2: S_B dN/drho - N_B dS/drho, each
    density derivative split into its elastic (P_c, sigma_c) and Bagnold (e1, e2) parts:
    S_B N_c' (elastic stiffness), S_B N_B' (e1(rho)), -N_B S_c' (sigma_c(rho)), -N_B S_B'
    (e2(rho)); they sum to zero at an extremum."""
    dr = h * (mat.rho_cp - mat.rho_bar)
    a, b = split(mat, s.rho + dr, s.gamma_dot), split(mat, s.rho - dr, s.gamma_dot)
    dNc, dNB = (a.N_el - b.N_el) / (2 * dr), (a.P_T - b.P_T) / (2 * dr)
    dSc, dSB = (a.S_el - b.S_el) / (2 * dr), ((a.S - a.S_el) - (b.S - b.S_el)) / (2 * dr)
    NB, SB = s.P_T, s.S - s.S_el
    terms = {"elastic_N": SB * dNc, "e1": SB * dNB, "elastic_S": -NB * dSc, "e2": -NB * dSB}
    scale = sum(abs(t) for t in terms.values())
    return {f"term_{k}": t / scale for k, t in terms.items()}


def pressure_sweep(mat: Material, control: str, p: float, n: int) -> tuple[list[dict], dict]:
    """Density and friction against gamma_dot at pressure p (log grid from LOW_RATE up to the
    largest rate with a state), and a summary: extrema, rho_lp crossing, largest rate."""
    hi = largest_rate(mat, control, p)
    summary: dict = {"control": control, "p": p, "rate_max": hi}
    if hi <= LOW_RATE:
        return [], {**summary, "note": "no steady state at LOW_RATE"}
    x = np.linspace(math.log(LOW_RATE), math.log(hi * (1 - 1e-6)), n)
    states = [state_at(mat, control, p, math.exp(t)) for t in x]
    y = np.array([friction(s, control) for s in states])
    rows = [
        {
            "control": control,
            "p": p,
            "gamma_dot": s.gamma_dot,
            "v_s": s.v_s,
            "rho": s.rho,
            "T_g": s.T_g,
            "P": s.P,
            "N": s.N,
            "sigma_s": s.sigma_s,
            "sigma_xy": s.S,
            "friction": f,
            "friction_deg": math.degrees(math.atan(f)),
            "P_T_share": s.P_T / (s.N if control == "N" else s.P),
        }
        for s, f in zip(states, y, strict=True)
    ]
    ext = extrema(lambda t: friction(state_at(mat, control, p, math.exp(t)), control), x, y)
    summary.update(
        {
            "rho_low": states[0].rho,
            "friction_low": y[0],
            "rho_at_rate_max": states[-1].rho,
            "friction_at_rate_max": y[-1],
            "rate_at_rho_lp": rate_of_density(mat, control, p, mat.rho_lp, hi),
            "extrema": ext,
        }
    )
    summary["below_rho_lp_at_low_rate"] = states[0].rho < mat.rho_lp
    for kind, r, _ in ext:
        if kind == "max" and control == "N":
            s = state_at(mat, control, p, r)
            summary["attribution_at_max"] = {
                **attribution(mat, s),
                **{f"{k}_at_max": v for k, v in mixture(s).items()},
            }
            summary["rho_at_max"] = s.rho
    return rows, summary


# --- part 3: the seed's prescription P_c = sigma_c = 0 below rho_lp -----------------------------


def seed_prescription(mat: Material, N: float, gamma_dot: float) -> list[Split]:
    """Steady simple shears at sigma_yy = N when the elastic part is dropped below rho_lp: the
    branch above rho_lp (the code's full stress) and the Bagnold-only branch below it; none,
    one or both exist (the stress jumps at rho_lp)."""
    out = []
    lo, hi = _lo_hi(mat)
    rho_lp = mat.rho_lp

    def f_full(r: float) -> float:
        return math.log(split(mat, r, gamma_dot).N / N)

    def f_bag(r: float) -> float:
        return math.log(bagnold_only(mat, r, gamma_dot).N / N)

    if f_full(rho_lp) <= 0 <= f_full(hi):
        out.append(split(mat, brentq(f_full, rho_lp, hi, xtol=1e-12 * mat.rho_cp), gamma_dot))
    if f_bag(lo) <= 0 < f_bag(rho_lp):
        out.append(bagnold_only(mat, brentq(f_bag, lo, rho_lp, xtol=1e-12 * mat.rho_cp), gamma_dot))
    return out


def seed_window(mat: Material, N: float) -> tuple[float, float]:
    """(lowest, highest) gamma_dot of the Bagnold-only branch at N: P_T(rho, T) = N between
    rho_lp and rho_bar."""
    lo = _lo_hi(mat)[0]

    def rate(r: float) -> float:
        return math.exp(
            brentq(lambda x: math.log(bagnold_only(mat, r, math.exp(x)).N / N), math.log(1e-6), math.log(1e8))
        )

    return rate(mat.rho_lp), rate(lo)


def seed_summary(mat: Material, N: float, summary: dict) -> dict[str, float | str]:
    """Where the seed's prescription has states at sigma_yy = N: the elastic branch (rho >=
    rho_lp) up to the rate where the code's density reaches rho_lp, the Bagnold-only window,
    the gap (no steady state) or overlap (two) between them, and the frictions at the window's
    ends (mu_B at rho_lp and at rho_bar)."""
    lo_rate, hi_rate = seed_window(mat, N)
    if summary.get("below_rho_lp_at_low_rate", True):
        elastic_end = 0.0  # no elastic branch at all: rho_c(N) < rho_lp already
    else:
        r = summary["rate_at_rho_lp"]
        elastic_end = r if math.isfinite(r) else summary["rate_max"]
    kind = "gap" if elastic_end < lo_rate else "overlap"
    lo = _lo_hi(mat)[0]
    return {
        "N": N,
        "elastic_branch_up_to": elastic_end,
        "bagnold_window_lo": lo_rate,
        "bagnold_window_hi": hi_rate,
        "between": kind,
        "mu_B_at_rho_lp_deg": deg(bagnold_friction(mat, mat.rho_lp, lo_rate)),
        "mu_B_at_rho_bar_deg": deg(bagnold_friction(mat, lo, hi_rate)),
        "code_mu_deg_at_window_lo": deg(state_at(mat, "N", N, lo_rate).mu)
        if lo_rate < summary["rate_max"]
        else float("nan"),
        "code_rate_max": summary["rate_max"],
    }


# --- driver ---------------------------------------------------------------------------------


def run_material(name: str, n_rates: int) -> tuple[list, list, list, list, list, dict]:
    mat = load_material(name)
    v_lo = cf.rate_tensor("simple_shear", LOW_RATE)
    rhos = [cf.critical_density(mat, p, v_lo) for p in DENSITY_PRESSURES]
    v_s = np.logspace(-2, 3, n_rates)
    dens, fits = [], []
    for p, rho in zip(DENSITY_PRESSURES, rhos, strict=True):
        dens += [{"material": name, "p_label": p, **r} for r in fixed_density_sweep(mat, rho, v_s)]
        fits.append({"material": name, "p_label": p, **fixed_density_fit(mat, rho)})
    press, summ = [], []
    for control in ("N", "P"):
        for p in PRESSURES:
            rows, s = pressure_sweep(mat, control, p, 2 * n_rates)
            press += [{"material": name, **r} for r in rows]
            summ.append({"material": name, **s})
    seed = []
    window = seed_window(mat, PRESSURES[0])
    grid = np.logspace(-2, math.log10(300.0), 3 * n_rates)
    grid = np.union1d(grid, np.linspace(window[0] * (1 + 1e-9), window[1] * (1 - 1e-9), 21))
    for g in grid:
        branches = seed_prescription(mat, PRESSURES[0], float(g))
        try:
            code = split(mat, cf.simple_shear_at_normal_stress(mat, PRESSURES[0], float(g)).rho, float(g))
        except ValueError:
            code = None
        row = {
            "material": name,
            "N": PRESSURES[0],
            "gamma_dot": float(g),
            "code_rho": code.rho if code else float("nan"),
            "code_mu": code.mu if code else float("nan"),
            "code_P_T_share": code.P_T / code.N if code else float("nan"),
        }
        for s in branches:
            tag = "seed_elastic" if s.rho >= mat.rho_lp else "seed_bagnold"
            row[f"{tag}_rho"], row[f"{tag}_mu"] = s.rho, s.mu
        seed.append(row)
    seed_sum = [{"material": name, **seed_summary(mat, s["p"], s)} for s in summ if s["control"] == "N"]
    return dens, fits, press, summ, seed, {"mat": mat, "rhos": rhos, "window": window, "seed_sum": seed_sum}


def plot(name: str, dens: list, fits: list, press: list, seed: list, info: dict) -> None:
    import matplotlib.pyplot as plt

    mat = info["mat"]
    fig, axs = plt.subplots(2, 2, figsize=(11, 8))
    ax = axs[0, 0]
    for k, (rho, fit) in enumerate(zip(info["rhos"], fits, strict=True)):
        sel = [r for r in dens if r["rho"] == rho]
        vs = np.array([r["v_s"] for r in sel])
        c = f"C{k}"
        ax.loglog(vs, [r["P"] for r in sel], "-", color=c, label=f"P, rho = {rho:.1f}")
        ax.loglog(vs, [r["sigma_s"] for r in sel], "--", color=c, label="sigma_s")
        ax.loglog(vs, fit["P_c_fit"] + fit["e1_closed"] * vs**2, ":", color="k", lw=0.8)
        ax.loglog(vs, fit["sigma_c_fit"] + fit["e2_closed"] * vs**2, ":", color="k", lw=0.8)
    ax.set(xlabel="v_s (1/s)", ylabel="stress (Pa)", title="fixed density; dotted: P_c + e1 v_s^2 (closed e)")
    ax.legend(fontsize=7)
    ax = axs[0, 1]
    for k, (rho, fit) in enumerate(zip(info["rhos"], fits, strict=True)):
        sel = [r for r in dens if r["rho"] == rho]
        ax.semilogx(
            [r["v_s"] for r in sel], [r["ratio"] for r in sel], color=f"C{k}", label=f"rho = {rho:.1f}"
        )
        ax.axhline(fit["e2_over_e1"], color=f"C{k}", ls=":", lw=0.8)
    ax.set(xlabel="v_s (1/s)", ylabel="sigma_s / P", title="[3b-18]: sigma_c/P_c -> e2/e1 (dotted)")
    ax.legend(fontsize=7)
    ax = axs[1, 0]
    for k, p in enumerate(PRESSURES):
        for control, ls in (("N", "-"), ("P", "--")):
            sel = [r for r in press if r["control"] == control and r["p"] == p]
            if sel:
                ax.semilogx(
                    [r["gamma_dot"] for r in sel],
                    [r["friction_deg"] for r in sel],
                    ls,
                    color=f"C{k}",
                    label=f"{control} = {p:g} Pa" + (" (sigma_xy/N)" if control == "N" else " (sigma_s/P0)"),
                )
    g = np.array([r["gamma_dot"] for r in seed])
    for tag, mk in (("seed_bagnold", "x"), ("seed_elastic", "+")):
        mu = np.array([r.get(f"{tag}_mu", np.nan) for r in seed])
        if np.isfinite(mu).any():
            ax.semilogx(
                g,
                np.degrees(np.arctan(mu)),
                mk,
                color="k",
                ms=4,
                label=f"seed P_c=0 < rho_lp, N=100: {tag[5:]}",
            )
    ax.set(xlabel="gamma_dot (1/s)", ylabel="friction angle (deg)", title="fixed pressure")
    ax.legend(fontsize=6)
    ax = axs[1, 1]
    for k, p in enumerate(PRESSURES):
        for control, ls in (("N", "-"), ("P", "--")):
            sel = [r for r in press if r["control"] == control and r["p"] == p]
            if sel:
                ax.semilogx([r["gamma_dot"] for r in sel], [r["rho"] for r in sel], ls, color=f"C{k}")
    rho_b = np.array([r.get("seed_bagnold_rho", np.nan) for r in seed])
    ax.semilogx(g, rho_b, "x", color="k", ms=4, label="seed prescription, N = 100 Pa")
    ax.axhline(mat.rho_lp, color="k", lw=0.8, ls=":", label="rho_lp")
    ax.axhline(mat.rho_bar, color="k", lw=0.8, ls="-.", label="rho_bar")
    ax.set(
        xlabel="gamma_dot (1/s)", ylabel="density (kg/m^3)", title="density at fixed pressure (-- N, - - P0)"
    )
    ax.legend(fontsize=7)
    fig.suptitle(f"GSH uniform dense flow, {name}", fontsize=10)
    fig.tight_layout()
    fig.savefig(RESULTS / f"dense_flow_{name}.png", dpi=110)
    plt.close(fig)


def print_summary(name: str, fits: list, summ: list, seed: list, info: dict) -> None:
    mat = info["mat"]
    print(f"\n=== {name}: rho_bar {mat.rho_bar:.2f}, rho_lp {mat.rho_lp:.1f}, rho_cp {mat.rho_cp:.1f}")
    keys = ["p_label", "rho", "below_rho_lp", "n_P", "n_sigma_s", "e1_fit_n2", "e1_closed", "e1_relerr"]
    keys += ["e2_fit_n2", "e2_closed", "e2_relerr", "ratio_lowrate", "ratio_lowrate_reduced", "e2_over_e1"]
    print(markdown(fits, keys, {k: ".6g" for k in keys if k not in ("below_rho_lp",)}))
    for s in summ:
        ext = ", ".join(f"{k} {deg(f):.4f} deg ({f:.6f}) at {r:.4g}/s" for k, r, f in s.get("extrema", []))
        print(
            f"{s['control']} = {s['p']:g} Pa: rate_max {s['rate_max']:.4g}/s; "
            + (
                f"rho {s['rho_low']:.2f} -> {s['rho_at_rate_max']:.2f}, friction "
                f"{deg(s['friction_low']):.4f} deg -> {deg(s['friction_at_rate_max']):.4f} deg at rate_max; "
                f"rho_lp crossed at "
                f"{s['rate_at_rho_lp']:.4g}/s; extrema: {ext or 'none'}"
                if "rho_low" in s
                else s.get("note", "")
            )
        )
        if "attribution_at_max" in s:
            a = s["attribution_at_max"]
            print(
                f"    at the max (rho {s['rho_at_max']:.2f}): "
                + ", ".join(f"{k} {v:+.4f}" for k, v in a.items())
            )
    keys = list(info["seed_sum"][0])[1:]
    print("seed's prescription (P_c = sigma_c = 0 below rho_lp) at fixed N:")
    print(markdown(info["seed_sum"], keys, {k: ".5g" for k in keys if k != "between"}))
    w = info["window"]
    print(
        f"seed's prescription at N = 100 Pa: Bagnold-only states for gamma_dot in [{w[0]:.4g}, {w[1]:.4g}] /s"
    )
    nan = float("nan")
    for r in seed[:: max(1, len(seed) // 12)]:
        el = r.get("seed_elastic_rho", nan), deg(r.get("seed_elastic_mu", nan))
        bag = r.get("seed_bagnold_rho", nan), deg(r.get("seed_bagnold_mu", nan))
        print(
            f"  {r['gamma_dot']:9.4g}/s  code rho {r['code_rho']:8.2f} {deg(r['code_mu']):7.3f} deg"
            f" | seed elastic {el[0]:8.2f} {el[1]:7.3f} | bagnold {bag[0]:8.2f} {bag[1]:7.3f}"
        )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--materials", nargs="+", default=list(MATERIALS))
    p.add_argument("--rates", type=int, default=61, help="points of the log rate grids")
    p.add_argument("--no-plot", action="store_true")
    args = p.parse_args()
    t0 = time.perf_counter()
    all_d, all_f, all_p, all_s, all_seed, all_ss = [], [], [], [], [], []
    for name in args.materials:
        t1 = time.perf_counter()
        dens, fits, press, summ, seed, info = run_material(name, args.rates)
        print_summary(name, fits, summ, seed, info)
        print(f"{name}: {time.perf_counter() - t1:.1f} s")
        RESULTS.mkdir(parents=True, exist_ok=True)
        if not args.no_plot:
            plot(name, dens, fits, press, seed, info)
        all_d, all_f, all_p, all_seed = all_d + dens, all_f + fits, all_p + press, all_seed + seed
        all_ss += info["seed_sum"]
        for s in summ:
            row = {k: v for k, v in s.items() if k not in ("extrema", "attribution_at_max")}
            row["extrema"] = "; ".join(
                f"{k} {deg(f):.4f} deg at {r:.4g}/s" for k, r, f in s.get("extrema", [])
            )
            row.update(s.get("attribution_at_max", {}))
            all_s.append(row)
    keys_s = sorted(
        {k for r in all_s for k in r}, key=lambda k: [*all_s[0], k].index(k) if k in all_s[0] else 99
    )
    all_s = [{k: r.get(k, "") for k in keys_s} for r in all_s]
    keys_seed = ["material", "N", "gamma_dot", "code_rho", "code_mu", "code_P_T_share"]
    keys_seed += ["seed_elastic_rho", "seed_elastic_mu", "seed_bagnold_rho", "seed_bagnold_mu"]
    all_seed = [{k: r.get(k, float("nan")) for k in keys_seed} for r in all_seed]
    for stem, rows in (
        ("fixed_density", all_d),
        ("fits", all_f),
        ("fixed_pressure", all_p),
        ("extrema", all_s),
        ("seed_prescription", all_seed),
        ("seed_summary", all_ss),
    ):
        write_csv(RESULTS / f"dense_flow_{stem}.csv", rows)
    print(f"\nwrote {RESULTS}/dense_flow_*.csv and .png in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
