"""Laboratory programs on the uniform element test (element.py): what a soil lab runs.

Each function sets the six controls of an ElementTest, integrates and returns curves as arrays
(one entry per accepted step, the initial state first): time ``t``, stresses (compression
positive) ``p``, ``q`` or ``tau``, ``rho``, ``volumetric_strain`` = ln(rho/rho0) (compaction
> 0), ``void_ratio`` = rho_g/rho - 1, ``T_g``, and the states ``u`` and strain rates ``rate``
((n, 3, 3), e.g. for waves.modes), ``steps``. Samples start "already shearing" where a rate is
given (T_g at the stationary value of the strain rate the controls impose at the start,
``consistent_T_g``) so that the curve shows the material, not the start-up of T_g.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from gsh_fem.errors import InputError
from gsh_fem.homogeneous.element_test import Control, ControlLostError, ElementState, ElementTest, tensor
from gsh_fem.material import law
from gsh_fem.material.parameters import Material

Curves = dict[str, np.ndarray]


def _check(mat: Material, rho0: float, **positive: float) -> None:
    if not mat.rho_lp < rho0 < mat.rho_cp:
        raise InputError(f"rho0 = {rho0} must lie in (rho_lp, rho_cp) = ({mat.rho_lp}, {mat.rho_cp})")
    for name, value in positive.items():
        if not (value > 0 and math.isfinite(value)):
            raise InputError(f"{name} = {value} must be > 0")


def _record(
    mat: Material,
    controls: Sequence[Control],
    state: ElementState,
    t_end: float,
    rtol: float,
    v_T: float = 0.0,
    dt0: float | None = None,
    allow_loss: bool = False,
) -> tuple[Curves, ElementTest]:
    """Run an element test and collect its curves. ``allow_loss``: where the control is lost
    (ControlLostError) return the curves up to there, with ``lost_at`` (the time; inf when
    the run ends normally), instead of raising."""
    test = ElementTest(mat, controls, v_T=v_T, rtol=rtol)
    lost_at = np.inf
    try:
        test.run(state, t_end, dt0 or 1e-3 * t_end)
    except ControlLostError as lost:
        if not allow_loss:
            raise
        lost_at = lost.t
    path = test.trajectory
    nf = len(test.free)
    v0 = test.rates(np.zeros(nf), 0.0)
    t = np.r_[0.0, path["t"]]
    z = path["z"]
    u = np.concatenate((state.u[None], tensor(z[:, :6])))
    rho = np.r_[state.rho, z[:, 6]]
    T = np.r_[state.T_g, z[:, 7]]
    v = np.concatenate((v0[None], test.rates_along(path["t"], z[:, 8:])))
    sig = np.concatenate((test.stress(state, v0)[None], tensor(path["sigma"])))
    return {
        "t": t,
        "u": u,
        "rho": rho,
        "T_g": T,
        "rate": v,
        "sigma": sig,
        "p": np.trace(sig, axis1=1, axis2=2) / 3,
        "volumetric_strain": np.log(rho / rho[0]),
        "void_ratio": mat.rho_g / rho - 1,
        "steps": np.array(getattr(test, "steps", 0)),
        "lost_at": np.array(lost_at),
    }, test


def _isotropic(mat: Material, rho0: float, p0: float, T0: float) -> ElementState:
    """The isotropic elastic state whose total stress is p0 at T_g = T0."""
    return ElementState(-law.isotropic_compression(rho0, p0, T0, mat) / 3 * np.eye(3), rho0, T0)


def consistent_T_g(
    mat: Material, controls: Sequence[Control], state: ElementState, iterations: int = 30
) -> float:
    """T_g of a sample that is already deforming as the controls make it deform: the stationary
    T_g [2c-6] of the strain rate whose free components keep the controlled stresses (or
    strains) steady at ``state``. A fixed point T_g -> free rates -> T_g (solved by secant
    steps), the free rates from the time derivative of the controlled quantities, which is
    linear in them."""
    test = ElementTest(mat, controls)
    return _fixed_point(lambda T: _stationary_T_g(test, state, T), max(state.T_g, 0.0), 1e-10, iterations)


def _stationary_T_g(test: ElementTest, state: ElementState, T: float) -> float:
    """The stationary T_g of the rate that keeps the controlled quantities steady at (state, T)."""
    n = len(test.free)
    s = ElementState(state.u, state.rho, T)
    if n == 0:
        v = test.rates(np.zeros(0), 0.0)
    else:
        b = test.rate_of_controlled(s, test.rates(np.zeros(n), 0.0))
        J = np.column_stack([test.rate_of_controlled(s, test.rates(np.eye(n)[j], 0.0)) - b for j in range(n)])
        v = test.rates(np.linalg.solve(J, -b), 0.0)
    return float(law.stationary_T_g(state.rho, _v_s(v), float(np.trace(v)), test.mat))


def _fixed_point(F: Callable[[float], float], T: float, rtol: float, iterations: int) -> float:
    """T = F(T) by secant steps on F(T) - T (a plain step where the secant is not usable)."""
    prev: tuple[float, float] | None = None
    for _ in range(iterations):
        T_new = F(T)
        if abs(T_new - T) <= rtol * T_new:
            return T_new
        g = T_new - T
        nxt = T_new
        if prev is not None and g != prev[1]:
            guess = T - g * (T - prev[0]) / (g - prev[1])
            nxt = guess if math.isfinite(guess) and guess > 0 else T_new
        prev, T = (T, g), nxt
    return T


def _v_s(v: np.ndarray) -> float:
    vstar = v - np.trace(v) / 3 * np.eye(3)
    return float(np.sqrt(np.sum(vstar * vstar)))


def shearing_start(mat: Material, rho0: float, p0: float, controls: Sequence[Control]) -> ElementState:
    """The isotropic state at p0 with the T_g of the motion the controls start (consistent_T_g):
    T_g and the stress of the isotropic strain are found together (one fixed point in T_g)."""
    test = ElementTest(mat, controls)
    T = _fixed_point(lambda T: _stationary_T_g(test, _isotropic(mat, rho0, p0, T), T), 0.0, 1e-10, 40)
    return _isotropic(mat, rho0, p0, T)


def triaxial_T_g(
    mat: Material, rho0: float, p0: float, rate: float, extension: bool = False, plane_strain: bool = False
) -> float:
    """The start T_g of ``drained_triaxial`` (the FEM triaxial scene starts the same way)."""
    return shearing_start(mat, rho0, p0, triaxial_controls(p0, rate, extension, plane_strain)).T_g


def triaxial_controls(p0: float, rate: float, extension: bool, plane_strain: bool) -> list[Control]:
    """The six controls of a drained triaxial test along x3 at lateral stress p0 (x2 held at
    zero rate instead where ``plane_strain``)."""
    second: Control = ("rate", 0.0) if plane_strain else ("stress", p0)
    out: list[Control] = [("stress", p0), second, ("rate", rate if extension else -rate)]
    return out + [("rate", 0.0)] * 3


def drained_triaxial(
    mat: Material,
    rho0: float,
    p0: float,
    rate: float,
    eps_end: float,
    extension: bool = False,
    rtol: float = 1e-4,
    plane_strain: bool = False,
    allow_loss: bool = False,
) -> Curves:
    """Drained triaxial compression (or extension) at lateral stress p0, axial strain rate
    ``rate`` (> 0) along x3. ``plane_strain``: no strain rate along x2 and no stress control
    there (problems/triaxial.py --dim 2). Adds ``axial_strain`` (compression > 0) and ``q``."""
    _check(mat, rho0, p0=p0, rate=rate, eps_end=eps_end)
    controls = triaxial_controls(p0, rate, extension, plane_strain)
    c, _ = _record(
        mat, controls, shearing_start(mat, rho0, p0, controls), eps_end / rate, rtol, allow_loss=allow_loss
    )
    c["axial_strain"] = rate * c["t"]
    c["q"] = c["sigma"][:, 2, 2] - c["sigma"][:, 0, 0]
    return c


def undrained_triaxial(
    mat: Material, rho0: float, p0: float, rate: float, eps_end: float, rtol: float = 1e-5
) -> Curves:
    """Isochoric (undrained, dry-sample analogue) triaxial compression: v = rate diag(1/2, 1/2,
    -1); the pressure moves toward the critical pressure of rho0 [3b-3a]."""
    _check(mat, rho0, p0=p0, rate=rate, eps_end=eps_end)
    controls = [("rate", rate / 2), ("rate", rate / 2), ("rate", -rate)] + [("rate", 0.0)] * 3
    c, _ = _record(mat, controls, shearing_start(mat, rho0, p0, controls), eps_end / rate, rtol)
    c["axial_strain"] = rate * c["t"]
    c["q"] = c["sigma"][:, 2, 2] - c["sigma"][:, 0, 0]
    return c


def isotropic_compression(
    mat: Material,
    rho0: float,
    p0: float,
    p1: float,
    duration: float,
    unload: bool = True,
    T0: float | None = None,
    rtol: float = 1e-5,
) -> Curves:
    """Isotropic stress ramped from p0 to p1 (log-linear in time over ``duration``) and, with
    ``unload``, back to p0 over the same time; no shear. T_g is produced by compaction
    (zeta1 v_ll^2), so the e-ln p curve leaves the elastic line. T0: initial T_g; None = the
    stationary value of the initial loading rate (a sample already being loaded), 0 = at rest
    (then only slow ramps run: the sudden softening alpha(T_g) as T_g appears cannot be
    followed). Returns the curves against time with the target pressure ``p_target``."""
    _check(mat, rho0, p0=p0, p1=p1, duration=duration)
    if T0 is None:
        t = mat.require_transport()
        D0 = law.isotropic_compression(rho0, p0, 0.0, mat)
        v_ll = 2 / 3 * math.log(p1 / p0) / duration * D0 / (1 - t.alpha_bar)  # d ln p/dt = 1.5 dD/D
        T0 = float(law.stationary_T_g(rho0, 0.0, v_ll, mat))

    def target(t: float) -> float:
        s = t / duration if t <= duration or not unload else 2.0 - t / duration
        return p0 * (p1 / p0) ** min(max(s, 0.0), 1.0)

    state = _isotropic(mat, rho0, p0, T0)
    controls = [("stress", target)] * 3 + [("rate", 0.0)] * 3
    c, _ = _record(mat, controls, state, duration * (2 if unload else 1), rtol, dt0=1e-4 * duration)
    c["p_target"] = np.array([target(t) for t in c["t"]])
    return c


def oedometric(
    mat: Material,
    rho0: float,
    p0: float,
    sigma: Callable[[float], float],
    t_end: float,
    T0: float,
    rtol: float = 1e-6,
) -> Curves:
    """Confined (oedometric) compression: no lateral strain, the vertical stress sigma_33
    following ``sigma(t)`` from an isotropic start at p0 with T_g = T0 (what each depth of a
    silo between frictionless walls goes through). Adds ``K`` = sigma_11/sigma_33."""
    _check(mat, rho0, p0=p0, t_end=t_end, T0=T0)
    state = _isotropic(mat, rho0, p0, T0)
    controls: list[Control] = [("rate", 0.0), ("rate", 0.0), ("stress", sigma)]
    c, _ = _record(mat, controls + [("rate", 0.0)] * 3, state, t_end, rtol, dt0=1e-4 * t_end)
    c["K"] = c["sigma"][:, 0, 0] / c["sigma"][:, 2, 2]
    return c


def simple_shear(
    mat: Material,
    rho0: float,
    p0: float,
    shear_rate: float,
    gamma_end: float,
    constant_volume: bool = False,
    rtol: float = 1e-5,
) -> Curves:
    """Simple shear v_12 = shear_rate/2 (engineering rate gamma_dot = shear_rate) at constant
    normal stress sigma_22 = p0 (the layer may dilate) or at constant volume; the other rates
    are zero (no Jaumann terms, as in the paper). Adds ``shear_strain`` and ``tau`` = sigma_12."""
    _check(mat, rho0, p0=p0, shear_rate=shear_rate, gamma_end=gamma_end)
    T0 = float(law.stationary_T_g(rho0, shear_rate / math.sqrt(2), 0.0, mat))
    state = _isotropic(mat, rho0, p0, T0)
    normal = ("rate", 0.0) if constant_volume else ("stress", p0)
    controls = [("rate", 0.0), normal] + [("rate", 0.0)] * 3 + [("rate", shear_rate / 2)]
    c, _ = _record(mat, controls, state, gamma_end / shear_rate, rtol)
    c["shear_strain"] = shear_rate * c["t"]
    c["tau"] = c["sigma"][:, 0, 1]
    return c


def creep(
    mat: Material,
    rho0: float,
    p0: float,
    fraction: float,
    T0: float,
    t_end: float,
    hold: str = "stress",
    rtol: float = 1e-6,
) -> Curves:
    """Creep below the critical state [3b-9..3b-11]: a sample with elastic shear strain u_12 =
    ``fraction`` u_c/sqrt(2) (u_s = fraction u_c, u_c = (1 - alpha)/lambda) and T_g = T0, moving
    at the rate that keeps u* steady (v_12 = lambda T0 u_12/(1 - alpha)), is held: ``hold`` =
    "stress" keeps its normal and shear stresses (the lab test), "strain" keeps u_12 with every
    other rate zero (the paper's setting). T_g decays as T0/(1 + A T0 t) and the shear strain
    creeps logarithmically. Adds ``shear_strain`` gamma (the integral of 2 v_12; eps_s of
    [3b-11] is gamma/sqrt(2)), ``tau`` and the initial creep rate ``v0`` of v_s = sqrt(2) v_12."""
    _check(mat, rho0, p0=p0, fraction=fraction, T0=T0, t_end=t_end)
    if hold not in ("stress", "strain"):
        raise InputError(f"creep: hold '{hold}' must be 'stress' or 'strain'")
    a, _ = law.softening(rho0, T0, mat)
    lam, _ = law.relaxation_rates(rho0, mat)
    u12 = fraction * (1 - a) / lam / math.sqrt(2)
    state = _isotropic(mat, rho0, p0, T0)
    state.u[0, 1] = state.u[1, 0] = u12
    v = np.zeros((3, 3))
    v[0, 1] = v[1, 0] = lam * T0 * u12 / (1 - a)
    sig = ElementTest(mat, [("rate", 0.0)] * 6).stress(state, v)
    if hold == "stress":
        controls: list[Control] = [
            ("stress", sig[0, 0]),
            ("stress", sig[1, 1]),
            ("stress", sig[2, 2]),
            ("rate", 0.0),
            ("rate", 0.0),
            ("stress", sig[0, 1]),
        ]
    else:
        controls = [("rate", 0.0)] * 5 + [("strain", u12)]
    c, _ = _record(mat, controls, state, t_end, rtol, dt0=1e-6 * t_end)
    c["rate"][0], c["sigma"][0] = v, sig  # the motion and stress before the hold
    c["p"][0] = np.trace(sig) / 3
    g = 2 * c["rate"][:, 0, 1]
    c["shear_strain"] = np.r_[0.0, np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(c["t"]))]
    c["tau"] = c["sigma"][:, 0, 1]
    c["v0"] = np.array(math.sqrt(2) * v[0, 1])
    return c


def tapping(mat: Material, rho0: float, p0: float, v_T: float, t_end: float, rtol: float = 1e-4) -> Curves:
    """Constant ambient agitation v_T (an equivalent shear rate [v_T]) under a held isotropic
    pressure: the elastic strain relaxes and the grains compact toward random close packing."""
    _check(mat, rho0, p0=p0, t_end=t_end, v_T=v_T)
    T = float(law.stationary_T_g(rho0, v_T, 0.0, mat))
    state = _isotropic(mat, rho0, p0, T)
    c, _ = _record(
        mat, [("stress", p0)] * 3 + [("rate", 0.0)] * 3, state, t_end, rtol, v_T=v_T, dt0=1e-4 * t_end
    )
    return c


def describe(c: Curves, axial: bool) -> str:
    """One line on the end of a program's curves (with the yield ratio ``Y`` added): density,
    pressure, for ``axial`` (triaxial) tests q/p and the friction angle (Coulomb and the paper's
    Drucker-Prager form), tau and shear strain where given, and where Y first passes 1."""
    from gsh_fem.material.friction import friction_angle_coulomb, friction_angle_drucker_prager

    r = c["q"][-1] / c["p"][-1] if "q" in c else None
    text = f"end rho {c['rho'][-1]:.1f}, p {c['p'][-1]:.4g} Pa"
    if axial and r is not None:
        text += (
            f", q/p {r:.3f} (peak {np.max(np.abs(c['q'] / c['p'])):.3f}), friction angle "
            f"{np.degrees(friction_angle_coulomb(c['sigma'][-1])):.1f} deg (Coulomb; "
            f"{np.degrees(friction_angle_drucker_prager(abs(r) * np.sqrt(2 / 3))):.1f} deg in the "
            f"paper's Drucker-Prager form)"
        )
    if "tau" in c:
        text += f", tau {c['tau'][-1]:.4g} Pa"
    if "shear_strain" in c:
        text += f", shear strain {c['shear_strain'][-1]:.4g}"
    Y = c["Y"]
    where = (
        f"crosses the static yield surface at t = {c['t'][np.argmax(Y > 1)]:.3g} s"
        if np.any(Y > 1)
        else "inside the static yield surface"
    )
    return text + f", Y_max {Y.max():.2f} ({where})"


def triaxial_summary(c: Curves) -> dict[str, float | bool]:
    """What a triaxial curve shows (``c``: q, p, rho, axial_strain, volumetric_strain, as from
    ``drained_triaxial`` or a FEM sample): the end density and q/p, the peak of q/p and where,
    the friction angle of the end state (Coulomb, principal stresses p + 2q/3, p - q/3), the
    largest compaction, the end volumetric strain and whether the sample dilates after it."""
    from gsh_fem.material.friction import friction_angle_coulomb

    ratio = c["q"] / c["p"]
    ipk = int(np.argmax(ratio))
    s1, s3 = c["p"][-1] + 2 * c["q"][-1] / 3, c["p"][-1] - c["q"][-1] / 3
    return {
        "rho_end": float(c["rho"][-1]),
        "q_over_p_end": float(ratio[-1]),
        "q_over_p_peak": float(ratio[ipk]),
        "peak_axial_strain": float(c["axial_strain"][ipk]),
        "critical_friction_angle_deg": float(np.degrees(friction_angle_coulomb(np.diag([s3, s3, s1])))),
        "max_compaction": float(c["volumetric_strain"].max()),
        "volumetric_strain_end": float(c["volumetric_strain"][-1]),
        "dilates_after_compaction": bool(c["volumetric_strain"][-1] < c["volumetric_strain"].max() - 1e-4),
    }


def yield_crossing(axial_strain: np.ndarray, Y: np.ndarray) -> tuple[float, float | None]:
    """(largest yield ratio Y along a curve, the axial strain where Y first passes 1, or None)."""
    crossing = np.nonzero(Y > 1)[0]
    return float(Y.max()), float(axial_strain[crossing[0]]) if len(crossing) else None


def against_element_test(c: Curves, ref: Curves, mat: Material, p0: float) -> dict[str, float | None]:
    """A FEM triaxial curve (``c``: axial_strain, q, Y_max, T_spread) against the element test's
    (``ref``, from ``drained_triaxial``): the largest yield ratio of each and the axial strain
    where it first passes 1, the largest deviation of q over p0, the largest T_g spread."""
    from gsh_fem.material import pointwise

    Y_max, crossed = yield_crossing(c["axial_strain"], c["Y_max"])
    Y_ref, crossed_ref = yield_crossing(ref["axial_strain"], pointwise.yield_ratio(ref["u"], ref["rho"], mat))
    e_ref = np.interp(c["axial_strain"], ref["axial_strain"], ref["q"])
    return {
        "Y_max": Y_max,
        "static_yield_crossed_at_axial_strain": crossed,
        "element_test_q_deviation_over_p0": float(np.max(np.abs(c["q"] - e_ref)) / p0),
        "T_spread_max": float(c["T_spread"].max()),
        "element_test_Y_max": Y_ref,
        "element_test_static_yield_crossed_at_axial_strain": crossed_ref,
    }


def band_angles(c: Curves, p0: float) -> dict[str, float]:
    """Shear-band angles from the vertical (the major compression axis) of a drained biaxial
    (plane-strain) curve at its peak of q: Coulomb 45 - phi/2, Roscoe 45 - psi/2 and Arthur's
    mean 45 - (phi + psi)/4, with sin phi = (sigma_1 - sigma_3)/(sigma_1 + sigma_3), sigma_3 =
    p0, sigma_1 = p0 + q, and sin psi = -d eps_v/(d eps_1 - d eps_3) (eps_2 = 0, so eps_3 =
    eps_v - eps_1; compression positive: dilation makes psi > 0), from the slope over the 5% of
    the curve's points around the peak."""
    e, q, ev = (np.asarray(c[k], dtype=float) for k in ("axial_strain", "q", "volumetric_strain"))
    k = int(np.argmax(q))
    span = max(2, len(e) // 40)
    lo, hi = max(0, k - span), min(len(e) - 1, k + span)
    dev = (ev[hi] - ev[lo]) / (e[hi] - e[lo])
    phi = math.degrees(math.asin(q[k] / (q[k] + 2 * p0)))
    psi = math.degrees(math.asin(max(-1.0, min(1.0, -dev / (2 - dev)))))
    return {
        "phi_peak": phi,
        "psi_peak": psi,
        "coulomb": 45 - phi / 2,
        "roscoe": 45 - psi / 2,
        "arthur": 45 - (phi + psi) / 4,
    }
