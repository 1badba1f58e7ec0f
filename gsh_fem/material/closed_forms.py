"""Closed forms of GSH for uniform states (no mesh): the numbers a calibration compares.

Each function evaluates the law (``law``, ``pointwise``) at a uniform state that the paper
solves in closed form. Strain rates are tensors (3, 3), tension positive; stresses are
compression positive; T_g is in 1/s.

Critical state, tensorial [3b-3a]: at a steady isochoric rate v the strain equations [2c-7xx,
2c-8] are stationary when

    u* = (1 - alpha) v* / (lambda T_g),     Delta = alpha1 u*:v* / (lambda1 T_g),

with T_g the stationary temperature of v [2c-6]. Its stress is the total stress [2c-2]
(``stress="full"``, what the code integrates) or the seed's reduced form [3b-4a], sigma =
(1 - alpha) pi, derived without the alpha1 P_Delta u* term, the seismic pressure and the viscous
stress (``stress="reduced"``). The two differ by the term alpha1 P_Delta u_c ~ (alpha1/Lambda)
(1 - alpha) P_Delta, which is not small (docs/theory.md, "Regimes and closed forms").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gsh_fem.constants import G
from gsh_fem.material import law, pointwise
from gsh_fem.material.parameters import Material

PATHS = ("simple_shear", "triaxial_compression", "triaxial_extension", "plane_strain")


def rate_tensor(path: str, rate: float) -> np.ndarray:
    """Isochoric strain rate of a lab path: ``simple_shear`` (v_12 = rate/2, rate = gamma_dot),
    ``triaxial_compression`` (rate diag(1/2, 1/2, -1)), ``triaxial_extension`` (the opposite),
    ``plane_strain`` (rate diag(1, 0, -1): compression along x3, no strain along x2)."""
    v = np.zeros((3, 3))
    if path == "simple_shear":
        v[0, 1] = v[1, 0] = rate / 2
    elif path == "triaxial_compression":
        v[:] = rate * np.diag([0.5, 0.5, -1.0])
    elif path == "triaxial_extension":
        v[:] = rate * np.diag([-0.5, -0.5, 1.0])
    elif path == "plane_strain":
        v[:] = rate * np.diag([1.0, 0.0, -1.0])
    else:
        raise ValueError(f"unknown path '{path}' (one of {', '.join(PATHS)})")
    return v


def _dev_norm(t: np.ndarray) -> float:
    dev = t - np.trace(t) / 3 * np.eye(3)
    return float(np.sqrt(np.sum(dev * dev)))


@dataclass(frozen=True)
class UniformState:
    """A steady uniform state: density, T_g, elastic strain u, rate v, stress sigma."""

    rho: float
    T_g: float
    u: np.ndarray
    v: np.ndarray
    sigma: np.ndarray

    @property
    def P(self) -> float:
        return float(np.trace(self.sigma)) / 3

    @property
    def sigma_s(self) -> float:
        """|dev sigma| (the paper's sigma_s)."""
        return _dev_norm(self.sigma)

    @property
    def ratio(self) -> float:
        """sigma_s / P: compare with the static cone's sqrt(2/xi) [2b-3]."""
        return self.sigma_s / self.P

    @property
    def mu(self) -> float:
        """sigma_12 / sigma_22: the friction coefficient of simple shear."""
        return float(abs(self.sigma[0, 1]) / self.sigma[1, 1])

    @property
    def strain_ratio(self) -> float:
        """u_s / Delta of the elastic strain (the static yield ray is sqrt(2 xi) [3b-5])."""
        return _dev_norm(self.u) / float(-np.trace(self.u))


def critical_state(mat: Material, rho: float, v: np.ndarray, stress: str = "full") -> UniformState:
    """The critical state of density rho at the isochoric rate v [3b-3a] (see the module)."""
    vstar = v - np.trace(v) / 3 * np.eye(3)
    v_s = float(np.sqrt(np.sum(vstar * vstar)))
    T = float(law.stationary_T_g(rho, v_s, 0.0, mat))
    a, a1 = law.softening(rho, T, mat)
    lam, lam1 = law.relaxation_rates(rho, mat)
    ustar = (1 - a) * vstar / (lam * T)
    Delta = a1 * float(np.sum(ustar * vstar)) / (lam1 * T)
    u = ustar - Delta / 3 * np.eye(3)
    if stress == "full":
        sigma = pointwise.total_stress(u, rho, T, v, mat)
    elif stress == "reduced":
        sigma = (1 - a) * pointwise.stress_one(u, rho, mat)
    else:
        raise ValueError(f"stress must be 'full' or 'reduced', not '{stress}'")
    return UniformState(rho, T, u, v, sigma)


def critical_density(mat: Material, p: float, v: np.ndarray, stress: str = "full") -> float:
    """Density whose steady state at the rate v has the pressure p (the critical line
    rho_c(p) at low rates; with the Bagnold terms at high ones). ValueError when p lies
    outside what the densities (rho_bar, rho_cp) reach."""
    lo, hi = mat.rho_bar + 1e-9 * mat.rho_cp, mat.rho_cp * (1 - 1e-9)

    def f(r: float) -> float:
        return math.log(critical_state(mat, r, v, stress).P / p)

    f_lo, f_hi = f(lo), f(hi)
    if f_lo > 0 or f_hi < 0:
        raise ValueError(
            f"no steady state at p = {p:.4g} Pa between rho_bar and rho_cp "
            f"(pressures {critical_state(mat, lo, v, stress).P:.3g} .. "
            f"{critical_state(mat, hi, v, stress).P:.3g} Pa)"
        )
    from scipy.optimize import brentq

    return float(brentq(f, lo, hi, xtol=1e-12 * mat.rho_cp, rtol=1e-14))


def steady_state_at_pressure(mat: Material, p: float, v: np.ndarray, stress: str = "full") -> UniformState:
    """The steady uniform state at the rate v whose pressure is p (density adjusts)."""
    return critical_state(mat, critical_density(mat, p, v, stress), v, stress)


def inertial_number(mat: Material, gamma_dot: float, p: float) -> float:
    """I = gamma_dot d / sqrt(p / rho_g) (GDR MiDi 2004); needs the grain diameter d."""
    return gamma_dot * mat.required("d") / math.sqrt(p / mat.rho_g)


def shear_rate_of_I(mat: Material, I: float, p: float) -> float:
    """gamma_dot = I sqrt(p / rho_g) / d (inverse of ``inertial_number``)."""
    return I * math.sqrt(p / mat.rho_g) / mat.required("d")


# --- static, elastic (T_g = 0) ---------------------------------------------------------------


def incline_stability_deg(mat: Material, strict: bool = True) -> float:
    """Stability angle of a deep layer built in one go on a rough plane: the layer is in
    uniaxial strain plus simple shear (u_xx = u_zz = 0), and yields [2b-3] where
    tan(theta_S) = sqrt(4 xi - 4/3)/(2 xi + 4/3) (Drucker-Prager energy). The seed's
    estimate [sb12] tan(theta_S) = sqrt(A/B) assumes an isotropic pressure instead.
    ``strict=False`` gives the formula's value for any energy (the scenes' reference line)."""
    if strict and not pointwise.is_drucker_prager(mat):
        raise ValueError("incline_stability_deg: closed form only for the Drucker-Prager energy")
    xi = mat.xi
    return math.degrees(math.atan(math.sqrt(4 * xi - 4 / 3) / (2 * xi + 4 / 3)))


def K0(mat: Material) -> float:
    """sigma_xx/sigma_zz of uniaxial strain: (1 - 1/(3 xi))/(1 + 5/(3 xi)) (Drucker-Prager)."""
    xi = mat.xi
    return (1 - 1 / (3 * xi)) / (1 + 5 / (3 * xi))


def uniaxial_column(
    mat: Material, rho: float, H: float, q: float, z: np.ndarray, g: float = G
) -> tuple[np.ndarray, float]:
    """Column of height H in uniaxial strain (frictionless walls) under its weight and a
    surcharge q: (sigma_zz(z) = q + rho g (H - z), settlement of the top). On this strain path
    pi_zz = c0 Delta^1.5, so Delta(z) follows from sigma_zz and the settlement is its integral."""
    up = np.zeros((3, 3))
    up[2, 2] = -1.0
    c0 = pointwise.stress(up, rho, mat)[2, 2]
    sigma = q + rho * g * (H - z)
    zz = np.linspace(0.0, H, 4001)
    Delta = ((q + rho * g * (H - zz)) / c0) ** (2.0 / 3.0)
    settlement = float(np.sum(0.5 * (Delta[1:] + Delta[:-1]) * np.diff(zz)))
    return sigma, settlement


def isotropic_wave_speeds(mat: Material, rho: float, p: float) -> tuple[float, float]:
    """(c_p, c_s) of elastic waves at T_g = 0 in an isotropic state of pressure p: c^2 from
    the Hessian of w [ew4] (c ~ p^(1/6): w is homogeneous of degree 2.5 in u)."""
    Delta = (p / float(law.B_of_rho(rho, mat))) ** (2 / 3)
    H = pointwise.tangent(-Delta / 3 * np.eye(3), rho, mat)
    return math.sqrt(H[2, 2] / rho), math.sqrt(H[4, 4] / 2 / rho)


# --- rate regimes -----------------------------------------------------------------------------


def T_g_relaxation_time(mat: Material, rho: float, v_s: float) -> float:
    """Relaxation time of T_g about its stationary value at the shear rate v_s: the T_g balance
    b rho d_t T_g = eta1 v_s^2 - gamma0 T_g - gamma1 T_g^2 [2c-4] linearised, b rho/(gamma0 +
    2 gamma1 T_g)."""
    T = float(law.stationary_T_g(rho, v_s, 0.0, mat))
    gamma1 = law.eta1_gamma1(rho, mat)[1]
    return float(law.b_of_rho(rho, mat)) * rho / (mat.require_transport().gamma0 + 2 * gamma1 * T)


def bagnold_coefficients(mat: Material, rho: float) -> tuple[float, float]:
    """(e1, e2) of P = P_c + e1 v_s^2, sigma_s = sigma_c + e2 v_s^2 at fixed density [3b-17a],
    hypoplastic T_g = v_s sqrt(eta1/gamma1): e1 = a b rho^2 (eta1/gamma1)/(2 (rho_cp - rho)),
    e2 = eta1 sqrt(eta1/gamma1)."""
    eta1, gamma1 = law.eta1_gamma1(rho, mat)
    c2 = eta1 / gamma1
    e1 = mat.required("a") * float(law.b_of_rho(rho, mat)) * rho**2 * c2 / (2 * (mat.rho_cp - rho))
    return e1, eta1 * math.sqrt(c2)


def quasi_elastic_crossover(mat: Material, rho: float) -> float:
    """Shear rate v_s where gamma1 T_g = gamma0 (h^2 = 2 [2c-5a]): below it T_g ~ v_s^2 (quasi-
    elastic [TgVs2]), above it T_g ~ v_s (hypoplastic [TgVs])."""
    eta1, gamma1 = law.eta1_gamma1(rho, mat)
    return mat.require_transport().gamma0 * math.sqrt(2) / math.sqrt(eta1 * gamma1)


# --- inclined layers --------------------------------------------------------------------------
#
# An infinite layer on a plane tilted by theta (x downhill, y normal to the plane): equilibrium
# gives, at every depth, the normal stress sigma_yy = N and the shear stress |sigma_xy| = N tan
# theta, whatever the law, when the free surface carries only the weight of what lies above.


def layer_strain_at_rest(mat: Material, rho: float, theta_deg: float, N: float) -> np.ndarray:
    """Elastic strain (3, 3) of a layer built in one go at rest (u_xx = u_zz = 0: uniaxial
    strain plus simple shear) with sigma_yy = N and sigma_xy = -N tan(theta) (the downhill
    traction on a plane y = const from above): the state of ``incline_stability_deg``.
    ValueError past that angle (no elastic state)."""
    from scipy.optimize import brentq

    target = math.tan(math.radians(theta_deg))

    def ray(g: float) -> np.ndarray:  # unit uniaxial compression plus the shear g
        return np.array([[0.0, g / 2, 0.0], [g / 2, -1.0, 0.0], [0.0, 0.0, 0.0]])

    def ratio(g: float) -> float:
        s = pointwise.stress_one(ray(g), rho, mat)
        return -s[0, 1] / s[1, 1]

    g_max = math.sqrt(4 * mat.xi - 4 / 3)  # the static yield ray [2b-3]
    if not 0 <= target < ratio(g_max * (1 - 1e-12)):
        raise ValueError(
            f"no layer at rest at {theta_deg} deg: the static yield surface is reached at "
            f"{math.degrees(math.atan(ratio(g_max))):.4f} deg"
        )
    g = 0.0 if target == 0 else brentq(lambda x: ratio(x) - target, 0.0, g_max, xtol=1e-14)
    s_unit = pointwise.stress_one(ray(g), rho, mat)[1, 1]  # the stress is of degree 1.5 in u
    return ray(g) * (N / s_unit) ** (2.0 / 3.0)


def uniaxial_strain_at_rest(mat: Material, rho: float, T_g: float, N: float) -> np.ndarray:
    """Elastic strain (3, 3) of grains at rest compressed along y only (u = -e e_y e_y, the
    lateral strains zero: a layer or a column between smooth walls) whose total vertical stress
    [2c-2] at T_g is N: (1 - alpha) pi_yy + P_T - alpha1 P_Delta u*_yy = N. At T_g > T_alpha
    alpha is near alpha_bar, so the elastic stress alone (``layer_strain_at_rest``, T_g = 0)
    is far from it (0.3 N with the default)."""
    from scipy.optimize import brentq

    PT = float(law.seismic_pressure(rho, T_g, mat))
    if not (N > PT and math.isfinite(N)):
        raise ValueError(f"N = {N} Pa must exceed the seismic pressure {PT:.3g} Pa at T_g = {T_g} /s")
    ray, at_rest = np.diag([0.0, -1.0, 0.0]), np.zeros((3, 3))

    def excess(e: float) -> float:
        return float(pointwise.total_stress(e * ray, rho, T_g, at_rest, mat)[1, 1]) - N

    hi = 1e-9
    while excess(hi) < 0:
        hi *= 2
    return brentq(excess, 0.0, hi, xtol=1e-18, rtol=1e-14) * ray


def layer_start_deg(mat: Material, rho: float = 1400.0) -> float:
    """The slope where a layer built in one go loses its elastic state: the largest friction
    -sigma_xy/sigma_yy along its strain ray (u_xx = u_zz = 0), reached past the yield ray of
    ``incline_stability_deg`` (Y = 1), where the energy is no longer convex but the layer's
    own shear stiffness (at u_xx = u_zz = 0) is still positive. Independent of rho and of the
    pressure (the stress is homogeneous in u)."""
    from scipy.optimize import minimize_scalar

    def ratio(g: float) -> float:
        s = pointwise.stress_one(np.array([[0.0, g / 2, 0.0], [g / 2, -1.0, 0.0], [0.0, 0.0, 0.0]]), rho, mat)
        return -s[0, 1] / s[1, 1]

    g_max = math.sqrt(4 * mat.xi - 4 / 3)
    res = minimize_scalar(
        lambda g: -ratio(g), bounds=(0.5 * g_max, 4 * g_max), method="bounded", options={"xatol": 1e-10}
    )
    return math.degrees(math.atan(-float(res.fun)))


def simple_shear_at_normal_stress(mat: Material, N: float, gamma_dot: float) -> UniformState:
    """The steady uniform simple shear (the critical state, with the Bagnold terms at high
    rate) whose normal stress sigma_yy is N: the density adjusts. ValueError where no density
    in (rho_bar, rho_cp) reaches N at this rate."""
    from scipy.optimize import brentq

    v = rate_tensor("simple_shear", gamma_dot)
    lo, hi = mat.rho_bar + 1e-9 * mat.rho_cp, mat.rho_cp * (1 - 1e-9)

    def f(r: float) -> float:
        return math.log(critical_state(mat, r, v).sigma[1, 1] / N)

    if f(lo) > 0 or f(hi) < 0:
        raise ValueError(f"no steady simple shear at sigma_yy = {N:.4g} Pa and {gamma_dot:.4g} /s")
    return critical_state(mat, float(brentq(f, lo, hi, xtol=1e-12 * mat.rho_cp)), v)


def _branch_end(valid: float, invalid: float, exists) -> float:
    """The largest log rate with a steady state, between a valid and an invalid one (bisection)."""
    while invalid - valid > 1e-10:
        mid = 0.5 * (valid + invalid)
        valid, invalid = (mid, invalid) if exists(mid) else (valid, mid)
    return valid


def local_rate_of_friction(mat: Material, N: float, mu: float, guess: float = 1e-3) -> UniformState:
    """The steady simple shear at normal stress N whose friction sigma_xy/sigma_yy is mu, the
    slowest one (the local rheology inverted). Rates are scanned by factors of sqrt 2 from
    ``guess`` (down first, to 1e-3 /s at least, the rate-independent range, until mu is not
    reached), then up until mu is passed or the steady states end; at low pressure mu(rate)
    can fall and rise again before the density reaches rho_bar, so the end of the branch and
    the best local maximum are checked before giving up (a bump of mu narrower than the scan's
    factor can be missed: the rate returned is then a faster one with the same friction).
    ValueError below the critical friction (no flow) or above the largest friction the
    densities reach at N."""
    from scipy.optimize import brentq, minimize_scalar

    def f(log_rate: float) -> float:
        try:
            return simple_shear_at_normal_stress(mat, N, math.exp(log_rate)).mu - mu
        except ValueError:  # no steady state at this rate (the density would pass rho_bar)
            return -math.inf

    def solution(a: float, b: float) -> UniformState:
        return simple_shear_at_normal_stress(mat, N, math.exp(brentq(f, a, b, xtol=1e-12)))

    step, floor = 0.5 * math.log(2.0), math.log(1e-3)
    x = max(math.log(guess), floor)
    fx = f(x)
    while fx >= 0 and x > floor:
        x = max(x - step, floor)
        fx = f(x)
    if fx >= 0:
        raise ValueError(f"mu = {mu:.4f} is at or below the critical friction: no steady flow")
    xs, fs = [x], [fx]
    while xs[-1] < math.log(1e7):
        x = xs[-1] + step
        fx = f(x)
        if fx >= 0:
            return solution(xs[-1], x)
        if fx == -math.inf:  # the branch ends: its end, then the best local maximum
            end = _branch_end(xs[-1], x, lambda t: f(t) > -math.inf)
            if f(end) >= 0:
                return solution(xs[-1], end)
            k = int(np.argmax(fs))
            lo, hi = xs[max(k - 1, 0)], xs[min(k + 1, len(xs) - 1)]
            res = minimize_scalar(lambda t: -max(f(t), -1.0), bounds=(lo, hi), method="bounded")
            if -float(res.fun) >= 0:
                return solution(lo, float(res.x))
            raise ValueError(f"mu = {mu:.4f} is above what steady shear reaches at N = {N:.4g} Pa")
        xs.append(x)
        fs.append(fx)
    raise ValueError(f"mu = {mu:.4f} is not reached below 1e7 /s at N = {N:.4g} Pa")


@dataclass(frozen=True)
class LayerFlow:
    """Steady flow of an infinite layer under the local rheology: depth below the free
    surface (m), and at each depth the shear rate (1/s), velocity (m/s, zero at the base),
    density, T_g, normal stress N, the inertial number I and the elastic strain u (n, 3, 3)."""

    depth: np.ndarray
    shear_rate: np.ndarray
    velocity: np.ndarray
    rho: np.ndarray
    T_g: np.ndarray
    N: np.ndarray
    I: np.ndarray
    u: np.ndarray


def local_layer_flow(
    mat: Material, theta_deg: float, h: float, overburden: float = 0.0, n: int = 41, g: float = G
) -> LayerFlow:
    """The steady flow down a rough incline of a layer of thickness h (m) under GSH's local
    rheology (no T_g diffusion): at every depth the steady simple shear whose friction is tan
    theta at the normal stress N(depth), with dN/ddepth = rho g cos theta (rho of the flow
    there) and N = ``overburden`` (Pa) at the surface; the velocity integrates the shear rate up
    from the base. The reference of the FEM's steady profile away from its boundary layers."""
    mu, c = math.tan(math.radians(theta_deg)), math.cos(math.radians(theta_deg))
    depth = np.linspace(0.0, h, n)
    N = np.empty(n)
    states: list[UniformState] = []
    N[0] = overburden
    for k in range(n):  # march down: N from the weight of the flowing layer above (trapezoid,
        # the density at depth k found with N there: a fixed point, a few iterations)
        guess = 2 * states[-1].v[0, 1] if states else 1e-3
        floor = 1e-3 * g * c * mat.rho_cp * h  # the normal stress the local state is taken at, at least
        s = None
        if k:
            dz, rho_above = depth[k] - depth[k - 1], states[-1].rho
            N[k] = N[k - 1] + g * c * rho_above * dz
            for _ in range(8):
                s = local_rate_of_friction(mat, N[k], mu, guess)
                N_new = N[k - 1] + g * c * 0.5 * (rho_above + s.rho) * dz
                converged = abs(N_new - N[k]) <= 1e-10 * N_new
                N[k] = N_new
                if converged:  # s was found at this N (to 1e-10)
                    break
                s = None
        if s is None or N[k] < floor:
            s = local_rate_of_friction(mat, max(N[k], floor), mu, guess)
        states.append(s)
    rate = np.array([2 * s.v[0, 1] for s in states])
    # velocity: zero at the base (depth h), integrated upwards (trapezoid)
    inc = 0.5 * (rate[1:] + rate[:-1]) * np.diff(depth)
    velocity = np.concatenate([np.cumsum(inc[::-1])[::-1], [0.0]])
    rho = np.array([s.rho for s in states])
    d = mat.required("d")
    I = rate * d / np.sqrt(np.maximum(N, 1e-300) / mat.rho_g)
    T = np.array([s.T_g for s in states])
    return LayerFlow(depth, rate, velocity, rho, T, N, I, np.array([s.u for s in states]))


def largest_steady_friction(mat: Material, N: float, n: int = 61) -> tuple[float, float]:
    """(mu_max, shear rate) of the steady simple shear at normal stress N over the rates 1e-2 ..
    1e4 /s: the best of a log grid of n refined by a bounded search, and the end of the steady
    branch. As the rate grows the flow dilates and the friction passes a maximum; at low
    pressure it falls and rises again up to the end of the branch, where the density reaches
    rho_bar. A layer steeper than atan(mu_max(N)) at a depth with normal stress N has no
    steady local state."""
    from scipy.optimize import minimize_scalar

    def mu_of(log_rate: float) -> float | None:
        try:
            return simple_shear_at_normal_stress(mat, N, math.exp(log_rate)).mu
        except ValueError:
            return None

    x = np.log(np.logspace(-2, 4, n))
    mus = [mu_of(float(v)) for v in x]
    valid = [k for k, m in enumerate(mus) if m is not None]
    k = max(valid, key=lambda i: mus[i] or 0.0)
    lo, hi = float(x[max(k - 1, 0)]), float(x[min(k + 1, n - 1)])
    res = minimize_scalar(
        lambda t: -(mu_of(t) or 0.0), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12}
    )
    best = max((float(mus[k] or 0.0), float(x[k])), (-float(res.fun), float(res.x)))
    last = valid[-1]
    if last < n - 1:  # the branch ends inside the grid: its end
        end = _branch_end(float(x[last]), float(x[last + 1]), lambda t: mu_of(t) is not None)
        best = max(best, (mu_of(end) or 0.0, end))
    return best[0], math.exp(best[1])


def steepest_layer_flow_deg(mat: Material, N_top: float, N_base: float, n: int = 5) -> float:
    """The steepest slope (deg) with a steady local layer whose normal stress runs from N_top
    at its surface to N_base at its base: the smallest atan(mu_max(N)) over n pressures
    (log-spaced; mu_max is not monotonic in N at a few Pa)."""
    return min(
        math.degrees(math.atan(largest_steady_friction(mat, float(N))[0]))
        for N in np.geomspace(N_top, N_base, n)
    )


def largest_inertial_number(mat: Material, rho: float) -> float:
    """The largest I = gamma_dot d/sqrt(sigma_yy/rho_g) of steady simple shear at density rho:
    sigma_yy holds the T_g pressure e1 v_s^2 = e1 gamma_dot^2/2 [3b-17a] and an elastic part
    that is not negative, so I <= d sqrt(2 rho_g/e1(rho)) (to gamma0/(gamma1 T_g), ~1e-8, where
    T_g falls short of its hypoplastic v_s sqrt(eta1/gamma1)). It is reached where the grains lose
    elastic contact: the loose end of the steady states at a given normal stress (0.30-0.35 at
    30-1000 Pa for glass beads), where mu(I) of Jop et al. still rises (their I_0 = 0.279)."""
    e1 = bagnold_coefficients(mat, rho)[0]
    return mat.required("d") * math.sqrt(2 * mat.rho_g / e1)


def bagnold_layer_froude(I: float, phi: float, h: float, h_s: float, d: float, g: float = G) -> float:
    """Fr = u_mean/sqrt(g h cos theta) of a layer of thickness h whose every depth flows at the
    inertial number I (a local rheology mu(I) on a plane at tan theta = mu): gamma_dot =
    (I/d) sqrt(phi g cos theta (z + h_s)) at depth z under a surcharge of h_s of grains at the
    packing phi, so u(z) = (2/3)(I/d) sqrt(phi g cos theta) ((h + h_s)^1.5 - (z + h_s)^1.5)
    (Bagnold's profile). Without surcharge Fr = (2/5) I sqrt(phi) h/d: Pouliquen's flow rule
    Fr = beta h/h_stop(theta) is this with Jop et al.'s I(theta) (Forterre & Pouliquen 2008);
    cos theta cancels."""
    H = h + h_s
    mean = (2.0 / 3.0) * (I / d) * math.sqrt(phi * g) * (H**1.5 - 0.4 * (H**2.5 - h_s**2.5) / h)
    return mean / math.sqrt(g * h)


def creep_decay_lengths(mat: Material, u: np.ndarray, rho: float, T: float) -> dict[str, float]:
    """Decay length of T_g (and of the creep rate) into a solid held below its critical stress
    next to a shear band ("Creep Motion"): the stationary balance div(kappa1 T grad T) =
    gamma1 h^2 (1 - u_s^2/u_c^2) T^2 at the elastic strain u (3x3), density rho and T_g T.
    ``B_seed`` is the seed's linearised B = sqrt(kappa1 / (gamma1 h^2 (1 - u_s^2/u_c^2)));
    with the flux as the code has it, an exponential decays over ``B_flux`` = sqrt(2) B.
    (The seed writes B ~ 1/sqrt(1 - sigma_s/sigma_c); its equation has u_s^2/u_c^2.)"""
    us = float(np.linalg.norm(u - np.trace(u) / 3 * np.eye(3)))
    a, _ = law.softening(rho, T, mat)
    Lam, _ = law.hypoplastic_Lambdas(rho, T, mat)
    u_c = float((1 - a) / Lam)
    _, gamma1 = law.eta1_gamma1(rho, mat)
    h = float(law.h_factor(rho, T, mat))
    kappa1 = mat.require_transport().kappa1
    ratio = us / u_c
    if not ratio < 1:
        return {"us_over_uc": ratio, "B_seed": math.inf, "B_flux": math.inf, "h": h}
    B = math.sqrt(kappa1 / (float(gamma1) * h * h * (1 - ratio**2)))
    return {"us_over_uc": ratio, "B_seed": B, "B_flux": math.sqrt(2) * B, "h": h}
