"""Calibration targets: a measured number, its source, and how GSH computes it.

A ``Target`` compares one GSH number with one measurement. Its residual is

    value:  (x - value) / tol           (log scale: ln(x / value) / ln(tol), tol a factor)
    max:    max(0, x - value) / tol      (x must not exceed value)
    min:    max(0, value - x) / tol

so |residual| <= 1 means "met". Where a measurement is a range, ``value`` is its centre and
``tol`` its half-width (``note`` says so). ``fit=False`` targets are computed and reported but
not used by the least squares (element tests, or numbers the equations fix, such as the
pressure exponent of the wave speed).

``GLASS_BEADS`` is the list the default material is fitted to (docs/validation.md).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gsh_fem.material import closed_forms as cf
from gsh_fem.material import law
from gsh_fem.material.parameters import Material


@dataclass(frozen=True)
class Target:
    """One measured number against its GSH counterpart (see the module docstring)."""

    name: str
    quantity: str
    value: float
    tol: float
    unit: str
    source: str
    evaluate: Callable[[Material], float]
    kind: str = "value"  # value | max | min
    scale: str = "linear"  # linear | log
    fit: bool = True
    note: str = ""

    def residual(self, x: float) -> float:
        if not math.isfinite(x):
            return 1e3
        if self.scale == "log":
            if x <= 0:
                return 1e3
            d = math.log(x / self.value) / math.log(self.tol)
        else:
            d = (x - self.value) / self.tol
        if self.kind == "max":
            return max(0.0, d)
        if self.kind == "min":
            return min(0.0, d)
        return d

    def met(self, x: float) -> bool:
        return abs(self.residual(x)) <= 1.0 + 1e-9

    def wanted(self) -> str:
        """The measured value as text, with its tolerance."""
        if self.scale == "log":
            band = f"x/÷ {self.tol:g}"
        else:
            band = f"± {self.tol:g}"
        sign = {"value": "", "max": "<= ", "min": ">= "}[self.kind]
        return f"{sign}{self.value:g} {band} {self.unit}".strip()


# --- reference conditions -------------------------------------------------------------------

P_REF = 1e5  # Pa: the pressure of the lab tests (triaxial, simple shear, waves)
P_FLOW = 1e3  # Pa: a dense surface flow (a layer of ~7 cm of beads)
GAMMA_DOT_QS = 1e-2  # 1/s: a hypoplastic (rate-independent) shear rate


@functools.lru_cache(maxsize=256)
def critical_simple_shear(
    mat: Material, p: float = P_REF, gamma_dot: float = GAMMA_DOT_QS, stress: str = "full"
) -> cf.UniformState:
    """Steady simple shear at normal stress p (the critical state at low rates)."""
    return cf.steady_state_at_pressure(mat, p, cf.rate_tensor("simple_shear", gamma_dot), stress)


def mu_critical(mat: Material, stress: str = "full") -> float:
    """tau/sigma_n of the critical state in simple shear at 100 kPa (full stress [2c-2])."""
    return critical_simple_shear(mat, stress=stress).mu


def repose_angle_deg(mat: Material) -> float:
    """phi_R = atan(sigma_c / (sqrt 2 P_c)) [seed, "Jamming"]: the angle at which a flowing
    layer jams, here with the full critical stress."""
    return math.degrees(math.atan(mu_critical(mat)))


def cone_margin(mat: Material) -> float:
    """max over the lab paths of (sigma_s/P of the critical state) / sqrt(2/xi): below 1 the
    critical state lies inside the static yield cone (phi_R < phi_S, [3b-5] with the full
    stress)."""
    cone = math.sqrt(2 / mat.xi)
    worst = 0.0
    for path in cf.PATHS:
        v = cf.rate_tensor(path, GAMMA_DOT_QS)
        worst = max(worst, cf.steady_state_at_pressure(mat, P_REF, v).ratio / cone)
    return worst


def critical_packing(mat: Material, p: float) -> float:
    """Packing fraction rho_c(p)/rho_g of the critical state in slow simple shear at p."""
    return critical_simple_shear(mat, p).rho / mat.rho_g


def wave_speeds(mat: Material, p: float = P_REF) -> tuple[float, float]:
    """(c_p, c_s) at T_g = 0, isotropic p, at the critical density of p."""
    return cf.isotropic_wave_speeds(mat, critical_simple_shear(mat, p).rho, p)


def relaxation_time_dense_flow(mat: Material, gamma_dot: float = 100.0) -> float:
    """T_g relaxation time b rho/(gamma0 + 2 gamma1 T_g) in steady shear at gamma_dot = 100 /s
    (where the seed puts the onset of rapid dense flow) at the flow's density at P_FLOW."""
    rho = critical_simple_shear(mat, P_FLOW, gamma_dot).rho
    return cf.T_g_relaxation_time(mat, rho, gamma_dot / math.sqrt(2))


def start_lag(mat: Material, p: float = 3e3) -> float:
    """Shear strain over which T_g builds up, eps_T = b rho/(2 sqrt(eta1 gamma1)) (T_g relaxation
    time times v_s in the hypoplastic regime: rate independent), over the elastic shear strain
    that reaches the static yield surface from an isotropic state, sqrt(2 xi) Delta, at pressure
    p: well below 1, a body sheared from rest becomes hypoplastic before it yields."""
    rho = critical_simple_shear(mat, p).rho
    eta1, gamma1 = law.eta1_gamma1(rho, mat)
    eps_T = float(law.b_of_rho(rho, mat)) * rho / (2 * math.sqrt(eta1 * gamma1))
    Delta = (p / float(law.B_of_rho(rho, mat))) ** (2 / 3)
    return eps_T / (math.sqrt(2 * mat.xi) * Delta)


def strain_margin(mat: Material) -> float:
    """u_c/Delta_c of the critical state over the static yield ray sqrt(2 xi) [3b-5]: how far
    inside the convex region the hypoplastic motion keeps the elastic strain."""
    from gsh_fem.calibration.fit import critical_design

    return critical_design(mat)["r_c"] / math.sqrt(2 * mat.xi)


def rate_dependence(mat: Material, rates=(1e-3, 1e-2, 1e-1, 1.0)) -> float:
    """Largest relative change over the hypoplastic range of shear rates (gamma_dot 1e-3 .. 1 /s)
    of the stresses of steady simple shear at fixed density (the critical density of 100 kPa
    at 1e-2 /s), against their values at 1e-2 /s: the pressure and tau/sigma_n."""
    ref = critical_simple_shear(mat, P_REF, 1e-2)
    worst = 0.0
    for g in rates:
        s = cf.critical_state(mat, ref.rho, cf.rate_tensor("simple_shear", g))
        worst = max(worst, abs(s.P / ref.P - 1), abs(s.mu / ref.mu - 1))
    return worst


def bagnold_onset(mat: Material, p: float = P_REF, rise: float = 0.05) -> float:
    """Shear rate gamma_dot at which tau/sigma_n at pressure p exceeds its rate-independent
    value by ``rise`` (5%): where Bagnold's v_s^2 terms become visible [3b-17, 3b-18a]."""
    base = critical_simple_shear(mat, p, 1e-2).mu

    def excess(log_g: float) -> float:
        return critical_simple_shear(mat, p, math.exp(log_g)).mu / base - 1 - rise

    lo = math.log(1e-2)
    hi = lo
    while True:  # bracket by decades, then bisect in ln(gamma_dot)
        hi += math.log(10.0)
        try:
            if excess(hi) >= 0:
                break
        except ValueError:  # no steady state at this rate and pressure: the shear stress fell
            return math.inf
        if hi > math.log(1e7):
            return math.inf
        lo = hi
    from scipy.optimize import brentq

    return math.exp(brentq(excess, lo, hi, xtol=1e-6))


def mu_of_I(mat: Material, I: float, p: float = P_FLOW) -> float:
    """tau/sigma_n of steady simple shear at inertial number I and pressure p."""
    return critical_simple_shear(mat, p, cf.shear_rate_of_I(mat, I, p)).mu


# Jop, Forterre & Pouliquen (2006), 0.5 mm glass beads: (mu_s, mu_2, I_0)
JOP_2006 = (math.tan(math.radians(20.9)), math.tan(math.radians(32.76)), 0.279)


def jop_mu(I: float | np.ndarray) -> float | np.ndarray:
    """Jop, Forterre & Pouliquen (2006), 0.5 mm glass beads: mu = mu_s + (mu_2 - mu_s)/(I_0/I + 1),
    mu_s = tan 20.9 deg, mu_2 = tan 32.76 deg, I_0 = 0.279."""
    mu_s, mu_2, I0 = JOP_2006
    return mu_s + (mu_2 - mu_s) / (I0 / np.asarray(I) + 1)


def jop_inertial_number(mu: float) -> float:
    """The inverse of ``jop_mu``: I = I_0 (mu - mu_s)/(mu_2 - mu); nan at or below mu_s (no
    flow), inf at or above mu_2 (no steady flow)."""
    mu_s, mu_2, I0 = JOP_2006
    if mu <= mu_s:
        return math.nan
    return I0 * (mu - mu_s) / (mu_2 - mu) if mu < mu_2 else math.inf


def wave_exponent(mat: Material) -> float:
    """d ln c_s / d ln p between 10 kPa and 1 MPa at fixed density (1/6 for the degree-2.5
    energy)."""
    rho = critical_simple_shear(mat, P_REF).rho
    c1 = cf.isotropic_wave_speeds(mat, rho, 1e4)[1]
    c2 = cf.isotropic_wave_speeds(mat, rho, 1e6)[1]
    return math.log(c2 / c1) / math.log(100.0)


def relaxation_ratio(mat: Material) -> float:
    """Lambda/Lambda1 = lambda/lambda1 [3b-4] (the seed takes 3.3; compressional relaxation
    slower than shear relaxation means > 1)."""
    lam, lam1 = law.relaxation_rates(mat.require_transport().rho_ref, mat)
    return lam / lam1


def quasi_elastic_rate(mat: Material) -> float:
    """Engineering shear rate below which the motion is quasi-elastic: where the stationary T_g
    [2c-6] falls to T_alpha, so that alpha = alpha_bar/2 [2c-3] (below it the softening and the
    relaxation vanish with T_g ~ gamma_dot^2)."""
    from scipy.optimize import brentq

    rho = critical_simple_shear(mat, P_REF).rho
    T_a = mat.require_transport().T_alpha

    def f(log_v: float) -> float:
        return math.log(float(law.stationary_T_g(rho, math.exp(log_v), 0.0, mat)) / T_a)

    return math.sqrt(2) * math.exp(brentq(f, math.log(1e-20), math.log(1e6)))


def creep_length(mat: Material) -> float:
    """sqrt(kappa1/gamma1) in grain diameters: the length over which T_g (and creep) decays
    next to a flowing region [creep motion], far below the critical stress."""
    d = mat.required("d")
    rho = critical_simple_shear(mat, P_REF).rho
    kappa1 = float(law.conductivity(rho, 1.0, mat))
    return math.sqrt(kappa1 / law.eta1_gamma1(rho, mat)[1]) / d


# --- a layer left at rest by a flow ---------------------------------------------------------


def _below_critical(mat: Material, p: float, below: float):
    """The critical state of simple shear at normal stress p with its shear strain lowered to
    ``below`` u_c, moving at the rate that keeps u* steady: (state, rate, total stress)."""
    from gsh_fem.homogeneous.element_test import ElementState, ElementTest

    crit = critical_simple_shear(mat, p)
    a, _ = law.softening(crit.rho, crit.T_g, mat)
    lam, _ = law.relaxation_rates(crit.rho, mat)
    u = crit.u.copy()
    u[0, 1] = u[1, 0] = below * crit.u[0, 1]
    v = np.zeros((3, 3))
    v[0, 1] = v[1, 0] = lam * crit.T_g * u[0, 1] / (1 - a)
    start = ElementState(u, crit.rho, crit.T_g)
    return start, v, ElementTest(mat, [("rate", 0.0)] * 6).stress(start, v)


def _elastic_layer_strain(u0: np.ndarray, rho: float, want: np.ndarray, mat: Material) -> np.ndarray | None:
    """u0 plus the uniaxial and shear increments (u_22, u_12; u_11 = u_33 fixed) whose elastic
    stress has (sigma_22, sigma_12) = want; None where Newton finds none (beyond the yield
    surface the energy is not convex and the tangent turns singular)."""
    from gsh_fem.material import pointwise

    def strained(d: np.ndarray) -> np.ndarray:
        u = u0.copy()
        u[1, 1] += d[0]
        u[0, 1] += d[1]
        u[1, 0] += d[1]
        return u

    def res(d: np.ndarray) -> np.ndarray:
        s = pointwise.stress_one(strained(d), rho, mat)
        return np.array([s[1, 1], s[0, 1]]) - want

    d, scale = np.zeros(2), float(-np.trace(u0))
    for _ in range(60):
        r = res(d)
        if np.max(np.abs(r)) < 1e-10 * abs(want[0]):
            return strained(d)
        J = np.empty((2, 2))
        for k in range(2):
            e = np.zeros(2)
            e[k] = 1e-7 * scale
            J[:, k] = (res(d + e) - r) / e[k]
        try:
            step = np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            return None
        d = d - step * min(1.0, 0.1 * scale / max(float(np.max(np.abs(step))), 1e-300))
    return None


@functools.lru_cache(maxsize=64)
def jammed_layer(mat: Material, p: float = P_REF, below: float = 0.98) -> tuple[np.ndarray, float]:
    """(elastic strain, density) of a deep layer that was flowing and stopped at once: the
    critical state of simple shear at normal stress p, its shear strain at ``below`` u_c, and
    the elastic (T_g = 0: alpha = 0) increment that carries the same normal and shear stress
    once the softening has switched off. This is the limit of a small heat capacity b; with a
    larger one the layer creeps to rest and relaxes further (``crept_layer``)."""
    start, _, sig = _below_critical(mat, p, below)
    u = _elastic_layer_strain(start.u, start.rho, np.array([sig[1, 1], sig[0, 1]]), mat)
    if u is None:
        raise ValueError("jammed_layer: no elastic state carries the flow's stress")
    return u, start.rho


@functools.lru_cache(maxsize=64)
def crept_layer(mat: Material, p: float = P_REF, below: float = 0.98) -> tuple[np.ndarray, float]:
    """(elastic strain, density) of a deep layer that was flowing and has crept to rest (element test,
    as the creep test [3b-9, 3b-10]): the critical state of simple shear at normal stress p with
    its shear strain lowered to ``below`` u_c, moving at the rate that keeps u* steady, then its
    normal and shear stresses held with no lateral strain (v_11 = v_33 = 0) until T_g has
    decayed to 1e-2 T_alpha: the layer creeps to rest. (At the critical state itself stress
    control is singular: the stress does not depend on the rate.)"""
    from gsh_fem.homogeneous.element_test import ElementTest

    start, _, sig = _below_critical(mat, p, below)
    controls = [
        ("rate", 0.0),
        ("stress", sig[1, 1]),
        ("rate", 0.0),
        ("rate", 0.0),
        ("rate", 0.0),
        ("stress", sig[0, 1]),
    ]
    lam, _ = law.relaxation_rates(start.rho, mat)
    state = _hold_until_cool(ElementTest(mat, controls, rtol=1e-5), start, 10.0 / (lam * start.T_g))
    return state.u, state.rho


def _hold_until_cool(test, state, first_span: float):
    """Run the element test on, 10x longer each time (T_g(t) ~ 1/t [3b-10]), until T_g is below
    1e-2 T_alpha (alpha down to 1% of alpha_bar): the state it comes to rest in."""
    T_end, span, total = 1e-2 * test.mat.require_transport().T_alpha, first_span, 0.0
    while state.T_g > T_end:
        state = test.run(state, span, 1e-6 * span)
        total += span
        span = 9 * total
        if total > 1e14:
            raise RuntimeError("the element test's T_g did not decay")
    return state


def left_layer_stability_deg(mat: Material, p: float = P_REF, crept: bool = False) -> float:
    """Stability angle of a layer left at rest by a flow (``jammed_layer``, or ``crept_layer``),
    tilted up slowly: elastic (T_g = 0) increments of uniaxial strain and simple shear (u_11,
    u_33 fixed) that keep sigma_22 = s cos(theta)/cos(theta0), sigma_12 = s sin(theta)/cos(theta0)
    (s the normal stress the layer was left with), up to the static yield surface (Y = 1 [2b-3])."""
    from scipy.optimize import brentq

    from gsh_fem.material import pointwise

    u0, rho = (crept_layer if crept else jammed_layer)(mat, p)
    pi0 = pointwise.stress_one(u0, rho, mat)
    sign = math.copysign(1.0, pi0[0, 1])
    th0 = math.atan(abs(pi0[0, 1]) / pi0[1, 1])

    def excess(theta: float) -> float:
        want = pi0[1, 1] / math.cos(th0) * np.array([math.cos(theta), sign * math.sin(theta)])
        u = _elastic_layer_strain(u0, rho, want, mat)
        return 1.0 if u is None else float(pointwise.yield_ratio(u, rho, mat)) - 1

    hi = th0
    while excess(hi) < 0:
        hi += math.radians(0.5)
        if hi > math.radians(60):
            return math.inf
    return math.degrees(brentq(excess, hi - math.radians(0.5), hi, xtol=1e-8))


# --- triaxial element tests ----------------------------------------------------------------

LOOSE, DENSE = 1440.0, 1560.0  # kg/m^3: packing fractions 0.576 and 0.624 with rho_g = 2500
TRIAXIAL_RATE, TRIAXIAL_END = 1e-3, 0.3


@functools.lru_cache(maxsize=64)
def triaxial(mat: Material, rho0: float) -> dict:
    """Drained triaxial compression at 100 kPa, 1e-3 /s, to 30% axial strain."""
    from gsh_fem.homogeneous.soil_tests import drained_triaxial

    return drained_triaxial(mat, rho0, P_REF, TRIAXIAL_RATE, TRIAXIAL_END, allow_loss=True)


def triaxial_reach(mat: Material) -> float:
    """Axial strain both samples reach before the control is lost, over the 30% asked for."""
    return min(float(triaxial(mat, r)["axial_strain"][-1]) for r in (LOOSE, DENSE)) / TRIAXIAL_END


def path_growth(
    mat: Material, rho0: float, strains=(0.0, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2), q: float = 100.0
) -> float:
    """Largest growth rate (1/s) of plane-wave perturbations (wavelength 6 cm, quasi-static,
    waves.modes) about the uniform drained triaxial state of rho0 at the given axial strains:
    > 0 means the uniform test is unstable (a FEM sample localises or stalls)."""
    from gsh_fem.homogeneous import waves

    c = triaxial(mat, rho0)
    worst = -math.inf
    for e in strains:
        if e > c["axial_strain"][-1]:
            break
        k = int(np.searchsorted(c["axial_strain"], e))
        g, _ = waves.max_growth(
            mat, c["u"][k], float(c["rho"][k]), float(c["T_g"][k]), c["rate"][k], q, angles=7
        )
        worst = max(worst, g)
    return worst


def coulomb_angle_deg(q_over_p: float | np.ndarray) -> float | np.ndarray:
    """Friction angle of triaxial compression from M = q/p: sin(phi) = 3 M/(6 + M)."""
    M = np.asarray(q_over_p)
    return np.degrees(np.arcsin(np.clip(3 * M / (6 + M), -1.0, 1.0)))


def dense_peak_strain(mat: Material) -> float:
    c = triaxial(mat, DENSE)
    return float(c["axial_strain"][np.argmax(c["q"] / c["p"])])


def dense_peak_excess_deg(mat: Material) -> float:
    """Peak friction angle of the dense sample over its value at the end (critical)."""
    M = triaxial(mat, DENSE)["q"] / triaxial(mat, DENSE)["p"]
    return float(coulomb_angle_deg(M.max()) - coulomb_angle_deg(M[-1]))


def dense_softening_deg(mat: Material) -> float:
    """Friction angle of the dense sample at 3% axial strain minus at the end (a smooth measure
    of the peak: > 0 when it softens after a peak near 3%, < 0 while it still hardens)."""
    c = triaxial(mat, DENSE)
    M = c["q"] / c["p"]
    return float(coulomb_angle_deg(np.interp(0.03, c["axial_strain"], M)) - coulomb_angle_deg(M[-1]))


def loose_dilation(mat: Material) -> float:
    """Largest loss of density of the loose sample from its running maximum (relative): 0 for
    monotonic contraction."""
    rho = triaxial(mat, LOOSE)["rho"]
    return float(np.max(1 - rho / np.maximum.accumulate(rho)))


def loose_half_strain(mat: Material) -> float:
    """Axial strain at which the loose sample has made half of its density change."""
    c = triaxial(mat, LOOSE)
    rho = c["rho"]
    half = rho[0] + 0.5 * (rho[-1] - rho[0])
    k = int(np.argmax((rho - half) * np.sign(rho[-1] - rho[0]) >= 0))
    return float(c["axial_strain"][k])


def dense_dilation(mat: Material) -> float:
    """(rho_max - rho_end)/rho0 of the dense sample: > 0 when it ends looser than its densest."""
    rho = triaxial(mat, DENSE)["rho"]
    return float((rho.max() - rho[-1]) / rho[0])


def critical_line_gap(mat: Material) -> float:
    """|rho_end(loose) - rho_end(dense)| / rho at 30% strain: 0 on one critical line."""
    a, b = triaxial(mat, LOOSE)["rho"][-1], triaxial(mat, DENSE)["rho"][-1]
    return float(abs(a - b) / (0.5 * (a + b)))


# --- a confined column left at rest (Janssen's K) ----------------------------------------------

RHO_SILO = 1500.0  # kg/m^3: problems/silo.py's density


@functools.lru_cache(maxsize=64)
def rest_K(
    mat: Material, p0: float = 3e3, sigma1: float = 1e4, fill_time: float = 1.0, T0: float = 1e-3
) -> float:
    """K = sigma_11/sigma_33 of one depth of a silo filled by the dynamics and left at rest
    (element test, what problems/silo.py --method dynamic does at each depth away from the
    walls): no lateral strain, sigma_33 ramped from p0 (isotropic start, T_g = T0 of pouring) to
    sigma1 over fill_time, then held until T_g < 1e-2 T_alpha. While T_g decays the relaxation
    lambda T_g u* [2c-7xx] takes the shear strain out of the confined grains: K -> 1 when
    lambda times the integral of T_g over the rest is >> 1 (a long T_g memory, large b)."""
    from gsh_fem.homogeneous.element_test import ElementState, ElementTest
    from gsh_fem.material import pointwise

    Delta0 = law.isotropic_compression(RHO_SILO, p0, T0, mat)
    state = ElementState(-Delta0 / 3 * np.eye(3), RHO_SILO, T0)

    def ramp(t: float) -> float:
        return p0 + (sigma1 - p0) * min(t / fill_time, 1.0)

    lateral = [("rate", 0.0), ("rate", 0.0)]
    shear = [("rate", 0.0)] * 3
    state = ElementTest(mat, [*lateral, ("stress", ramp), *shear], rtol=1e-6).run(
        state, fill_time, 1e-4 * fill_time
    )
    hold = ElementTest(mat, [*lateral, ("stress", sigma1), *shear], rtol=1e-6)
    state = _hold_until_cool(hold, state, 10 * fill_time)
    sig = pointwise.total_stress(state.u, state.rho, state.T_g, np.zeros((3, 3)), mat)
    return float(sig[0, 0] / sig[2, 2])


# --- the glass-bead list -------------------------------------------------------------------

JOP = "Jop, Forterre & Pouliquen, Nature 441, 727 (2006), 0.5 mm glass beads"
MIDI = "GDR MiDi, Eur. Phys. J. E 14, 341 (2004); Forterre & Pouliquen, Annu. Rev. Fluid Mech. 40, 1 (2008)"
SEED = "Jiang & Liu, GSH (the seed paper), section 'Quasi-Elastic versus Hypoplastic Regime'"

GLASS_BEADS: tuple[Target, ...] = (
    Target(
        "mu_critical",
        "tau/sigma_n, steady simple shear at 100 kPa, 1e-2 /s (critical state)",
        0.38,
        0.03,
        "",
        JOP + ": mu_s = tan 20.9 deg",
        mu_critical,
    ),
    Target(
        "static_gap_one_go",
        "phi_S - phi_R: deep layer built in one go (elastic) against the jamming angle",
        3.0,
        2.0,
        "deg",
        "issue 11 (Daerr & Douady, Nature 399, 241 (1999): phi_start - phi_stop "
        "of a few degrees for glass beads)",
        lambda m: cf.incline_stability_deg(m) - repose_angle_deg(m),
        note="the range 1-5 deg, centre taken",
    ),
    Target(
        "one_go_stands",
        "phi_S - phi_R of the one-go layer: a layer built at the jamming angle stands",
        0.5,
        0.1,
        "deg",
        "seed, 'Jamming': phi_R < phi_S",
        lambda m: cf.incline_stability_deg(m) - repose_angle_deg(m),
        kind="min",
        note="the seed's inequality with a 0.5 deg margin",
    ),
    Target(
        "static_gap_left",
        "phi_S - phi_R: a layer left at rest by a flow that stopped at once, tilted up again",
        3.0,
        2.0,
        "deg",
        "issue 11 (as above)",
        lambda m: left_layer_stability_deg(m) - repose_angle_deg(m),
        note="the flow stops at 0.98 of its critical stress",
    ),
    Target(
        "static_gap_crept",
        "phi_S - phi_R: a layer that crept to rest (element test), tilted up",
        3.0,
        2.0,
        "deg",
        "issue 11 (as above)",
        lambda m: left_layer_stability_deg(m, crept=True) - repose_angle_deg(m),
        fit=False,
        note="needs T_g memory: the element test loses control for small b",
    ),
    Target(
        "cone_margin",
        "critical stress ratio / static cone sqrt(2/xi), worst of four lab paths",
        0.97,
        0.01,
        "",
        "seed [3b-5] with the full stress: the critical state inside the static yield cone (phi_R < phi_S)",
        cone_margin,
        kind="max",
    ),
    Target(
        "relaxation_ratio",
        "Lambda/Lambda1",
        1.0,
        0.05,
        "",
        "seed below [3b-4]: compressional relaxation slower than shear relaxation",
        relaxation_ratio,
        kind="min",
    ),
    Target(
        "phi_c_100kPa",
        "critical packing fraction at 100 kPa",
        0.60,
        0.02,
        "",
        MIDI + ": phi ~ 0.6 in slow flows of glass beads",
        lambda m: critical_packing(m, P_REF),
        note="range 0.58-0.62",
    ),
    Target(
        "phi_c_1kPa",
        "critical packing fraction at 1 kPa",
        0.59,
        0.02,
        "",
        MIDI + ": rigid grains: phi depends on I, not on p",
        lambda m: critical_packing(m, P_FLOW),
        note="range 0.57-0.61",
    ),
    Target(
        "c_s_100kPa",
        "shear-wave speed at 100 kPa (isotropic)",
        250.0,
        1.25,
        "m/s",
        "Hardin & Richart, J. Soil Mech. Found. Div. 89, 33 (1963): G = 6908 (2.17 - e)^2/(1 + e) "
        "sqrt(p/kPa) kPa, round grains, e = 0.67",
        lambda m: wave_speeds(m)[1],
        scale="log",
        note="200-310 m/s",
    ),
    Target(
        "vp_over_vs",
        "v_p/v_s at 100 kPa (isotropic)",
        1.7,
        0.15,
        "",
        "dry glass bead and sand packs: Poisson ratio 0.1-0.25 (Bachrach, Dvorkin & Nur, Geophysics 65, "
        "559 (2000): 0.15 for dry sand)",
        lambda m: wave_speeds(m)[0] / wave_speeds(m)[1],
        note="GSH: sqrt(1.5 xi + 4/3), fixed by xi",
    ),
    Target(
        "wave_exponent",
        "d ln c / d ln p, 10 kPa - 1 MPa",
        0.25,
        0.03,
        "",
        "Hardin & Richart 1963 (sands, ~1/4); Makse et al., PRL 83, 5070 (1999), glass beads",
        wave_exponent,
        fit=False,
        note="GSH's degree-2.5 energy gives 1/6 whatever the parameters",
    ),
    Target(
        "tau_T_dense_flow",
        "T_g relaxation time in a rapid dense flow (100 /s, 1 kPa)",
        1e-3,
        1.5,
        "s",
        "the seed below [2c-5]: the stationary T_g 'is quickly arrived at, say within 1e-3 s in dense "
        "granular media'",
        relaxation_time_dense_flow,
        kind="max",
        scale="log",
        note="an upper bound in the seed's words",
    ),
    Target(
        "start_lag",
        "strain for T_g to build up / elastic strain to the yield surface, at 3 kPa",
        1.0,
        1.5,
        "",
        "the seed's hypoplastic regime: T_g 'quickly becomes a dependent quantity' (section "
        "'Long-Lived Temperature'); a robustness indicator for bodies sheared from rest, not a measurement",
        start_lag,
        kind="max",
        fit=False,
        scale="log",
        note="b also gives T_g its memory: creep [3b-10, 3b-11] needs it",
    ),
    Target(
        "strain_margin",
        "u_c/Delta_c over the static yield ray sqrt(2 xi)",
        0.2,
        0.02,
        "",
        "a robustness indicator (how far inside the cone hypoplastic motion keeps the elastic strain), "
        "not a measurement",
        strain_margin,
        kind="max",
        fit=False,
        note="reported, not fitted",
    ),
    Target(
        "rate_independence",
        "largest change of tau/sigma_n, 1e-3 .. 1 /s at 100 kPa",
        0.01,
        0.002,
        "",
        SEED + ": hypoplastic (rate-independent) between 1e-3 and 1 /s",
        rate_dependence,
        kind="max",
    ),
    Target(
        "quasi_elastic_rate",
        "shear rate below which the motion is quasi-elastic (alpha < alpha_bar/2)",
        1e-5,
        3.0,
        "1/s",
        SEED + ": 'quasi-elastic regime lies possibly below 1e-5 Hz'",
        quasi_elastic_rate,
        scale="log",
    ),
    Target(
        "bagnold_onset",
        "shear rate where tau/sigma_n at 100 kPa exceeds its static value by 5%",
        150.0,
        3.0,
        "1/s",
        SEED + ": 'the Bagnold regime starts at one or two hundred Hz'",
        bagnold_onset,
        scale="log",
    ),
    Target(
        "mu_I_0.1",
        "tau/sigma_n at I = 0.1, 1 kPa",
        float(jop_mu(0.1)),
        0.03,
        "",
        JOP,
        lambda m: mu_of_I(m, 0.1),
    ),
    Target(
        "creep_length",
        "T_g decay length next to a flow, sqrt(kappa1/gamma1)",
        5.0,
        2.0,
        "d",
        "Komatsu et al., PRL 86, 1757 (2001): creep decays over a few grain diameters; Nichol et al., "
        "PRL 104, 078302 (2010)",
        creep_length,
        scale="log",
        note="2.5-10 d",
    ),
    Target(
        "janssen_rest_K",
        "K = sigma_h/sigma_v of a confined column filled by the dynamics, left at rest (10 kPa)",
        0.6,
        0.2,
        "",
        "Vanel & Clement, Eur. Phys. J. B 11, 525 (1999); Ovarlez, Fond & Clement, PRE 67, "
        "060302 (2003): Janssen fits of glass-bead columns, K 0.4-0.8",
        rest_K,
        fit=False,
        note="range 0.4-0.8; not in the fit (added after it): set by Lambda/Lambda1 (docs, item 6)",
    ),
    Target(
        "lambda_ratio_seed",
        "Lambda/Lambda1",
        3.3,
        3.0,
        "",
        "seed below [3b-4]: 'we take Lambda ~ 3.3 Lambda1'",
        relaxation_ratio,
        scale="log",
        note="the seed's choice, not a measurement",
    ),
    Target(
        "triaxial_runs",
        "share of the 30% axial strain both samples reach (the uniform test is controllable)",
        1.0,
        0.02,
        "",
        "seed Fig. 3: both reach the critical state",
        triaxial_reach,
        kind="min",
    ),
    Target(
        "loose_stable",
        "largest growth rate of the loose triaxial state (0-1% strain), over the strain rate",
        0.0,
        1.0,
        "",
        "well-posedness: a uniform sample must stay uniform (waves.modes); the FEM triaxial stalls where not",
        lambda m: path_growth(m, LOOSE) / TRIAXIAL_RATE,
        kind="max",
    ),
    Target(
        "dense_stable",
        "largest growth rate of the dense triaxial state (0-1% strain), over the strain rate",
        0.0,
        1.0,
        "",
        "as above",
        lambda m: path_growth(m, DENSE) / TRIAXIAL_RATE,
        kind="max",
    ),
    Target(
        "dense_softening",
        "friction angle at 3% minus at 30% axial strain, dense sample (phi0 0.624)",
        4.0,
        3.0,
        "deg",
        "Bolton, Geotechnique 36, 65 (1986): dense sands peak at a few % strain, "
        "phi_peak - phi_crit up to 5-10 deg; smaller for smooth beads",
        dense_softening_deg,
        note="range 1-7 deg",
    ),
    Target(
        "dense_peak_strain",
        "axial strain at the peak of q/p, dense sample, 100 kPa",
        0.03,
        0.02,
        "",
        "dense granular soils in drained triaxial compression: peak at 1-5% axial strain",
        dense_peak_strain,
        fit=False,
        note="range 1-5%",
    ),
    Target(
        "dense_peak_excess",
        "peak minus critical friction angle, dense sample",
        4.0,
        3.0,
        "deg",
        "Bolton 1986 (as above)",
        dense_peak_excess_deg,
        fit=False,
        note="range 1-7 deg",
    ),
    Target(
        "loose_contracts",
        "largest dilation of the loose sample (phi0 0.576)",
        0.0,
        1e-4,
        "",
        "seed Fig. 3: loose samples contract monotonically",
        loose_dilation,
        kind="max",
    ),
    Target(
        "loose_half_strain",
        "axial strain at half the loose sample's compaction",
        0.04,
        3.0,
        "",
        "loose granular soils contract over 10-20% axial strain in drained triaxial compression",
        loose_half_strain,
        scale="log",
        note="1.3-12%: a collapse within a fraction of a percent is far off",
    ),
    Target(
        "dense_dilates",
        "dilation of the dense sample after its densest state",
        0.005,
        0.004,
        "",
        "seed Fig. 3: dense samples contract, then dilate",
        dense_dilation,
        kind="min",
        fit=False,
    ),
    Target(
        "one_critical_line",
        "|rho_end(loose) - rho_end(dense)|/rho at 30%",
        0.0,
        2e-3,
        "",
        "seed Fig. 3: both end on the same critical line",
        critical_line_gap,
        kind="max",
        fit=False,
    ),
)
