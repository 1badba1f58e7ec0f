"""Uniform element tests against the closed forms of the seed paper."""

import math

import numpy as np
import pytest

from gsh_fem.homogeneous.element_test import ElementState, ElementTest
from gsh_fem.homogeneous.soil_tests import triaxial_T_g
from gsh_fem.material import law, load_material
from gsh_fem.material.parameters import Transport

MAT = load_material("glass_beads_seed")  # the set most tests here were designed on; closed
# forms run on both sets (the ``both`` fixture)
RHO = 1500.0


def tg_critical_density(mat, p=1e5):
    """Critical density of slow simple shear at p (closed form)."""
    from gsh_fem.material import closed_forms as cf

    return cf.critical_density(mat, p, cf.rate_tensor("simple_shear", 1e-2))


def shear_controls(rate):
    """Isochoric pure shear: v = diag(rate, -rate, 0) (v_s = sqrt(2) rate)."""
    return [("rate", rate), ("rate", -rate), ("rate", 0.0), ("rate", 0.0), ("rate", 0.0), ("rate", 0.0)]


def invariants(u):
    D = -np.trace(u)
    us = np.linalg.norm(u + D / 3 * np.eye(3))
    return D, us


def test_approach_to_critical_state_closed_form(both):
    """Constant density and rate, T_g stationary from the start: u_s and Delta follow [3b-6]."""
    MAT = both
    rate = 1e-2
    vs = math.sqrt(2) * rate
    c = law.critical_state(RHO, vs, MAT)
    T, Lam, Lam1, u_c, D_c = c["T_g"], c["Lambda"], c["Lambda1"], c["u_c"], c["Delta_c"]
    D0 = 3 * D_c  # starts away from the critical state (Delta_c = 0.3e-3 .. 2e-3 for the two sets)
    rec = []
    test = ElementTest(MAT, shear_controls(rate), rtol=1e-7)
    test.run(
        ElementState(-D0 / 3 * np.eye(3), RHO, T),
        10 / (Lam1 * vs),
        1e-3 / (Lam * vs),
        record=lambda t, s, v, sig: rec.append((t, *invariants(s.u), s.T_g)),
    )
    t, D, us, Tg = (np.array(c) for c in zip(*rec, strict=True))
    eps = vs * t
    f1 = Lam1 / (Lam - Lam1)
    f2 = D0 / D_c - Lam / (Lam - Lam1)
    np.testing.assert_allclose(us, u_c * (1 - np.exp(-Lam * eps)), rtol=1e-4, atol=1e-4 * u_c)
    np.testing.assert_allclose(D, D_c * (1 + f1 * np.exp(-Lam * eps) + f2 * np.exp(-Lam1 * eps)), rtol=1e-4)
    np.testing.assert_allclose(Tg, T, rtol=1e-8)  # stays stationary
    assert us[-1] == pytest.approx(u_c, rel=1e-3) and D[-1] == pytest.approx(D_c, rel=1e-3)


@pytest.mark.parametrize("rate", [1e-7, 1e-2, 10.0])
def test_temperature_reaches_stationary_value(both, rate):
    """From T_g = 0 at a constant shear rate, T_g settles at the root of
    gamma1 T^2 + gamma0 T = eta1 v_s^2 [TgVs, TgVs2]."""
    MAT = both
    vs = math.sqrt(2) * rate
    T_s = float(law.stationary_T_g(RHO, vs, 0.0, MAT))
    test = ElementTest(MAT, shear_controls(rate), rtol=1e-6)
    b = law.b_of_rho(RHO, MAT)
    eta1, gamma1 = law.eta1_gamma1(RHO, MAT)
    tau = b * RHO / (MAT.transport.gamma0 + 2 * gamma1 * T_s)  # relaxation time
    s = test.run(ElementState(-1e-3 / 3 * np.eye(3), RHO, 0.0), 30 * tau, tau / 100)
    assert s.T_g == pytest.approx(T_s, rel=1e-5)
    if rate >= 1e-2:
        assert T_s == pytest.approx(vs * math.sqrt(eta1 / gamma1), rel=0.1)  # hypoplastic [TgVs]
    else:
        assert T_s == pytest.approx(vs**2 * eta1 / MAT.transport.gamma0, rel=0.05)  # quasi-elastic [TgVs2]


def test_held_elastic_shear_strain_temperature_decay(both):
    """Elastic shear strain held below critical: T_g = T0/(1 + A T0 t),
    A = (gamma1/(b rho))(1 - u_s^2/u_c^2) [3b-9, 3b-10] (gamma0 = 0, so h = 1)."""
    MAT = both
    mat = MAT.with_(transport=Transport(**{**MAT.transport.__dict__, "gamma0": 0.0}))
    T0 = 1.0
    a, _ = law.softening(RHO, T0, mat)
    lam, _ = law.relaxation_rates(RHO, mat)
    u_c = (1 - a) / lam  # Lambda = lambda (sqrt(eta1/gamma1) = 1, h = 1)
    u12 = 0.5 * u_c / math.sqrt(2)  # u_s = 0.5 u_c
    u = -1e-3 / 3 * np.eye(3)
    u[0, 1] = u[1, 0] = u12
    controls = [("rate", 0.0)] * 5 + [("strain", u12)]
    rec = []
    b = law.b_of_rho(RHO, mat)
    A = law.eta1_gamma1(RHO, mat)[1] / (b * RHO) * (1 - 0.25)
    t_end = 20 / (A * T0)
    ElementTest(mat, controls, rtol=1e-6).run(
        ElementState(u, RHO, T0),
        t_end,
        1e-5 * t_end,
        record=lambda t, s, v, sig: rec.append((t, s.T_g, s.u[0, 1])),
    )
    t, Tg, u12s = (np.array(c) for c in zip(*rec, strict=True))
    np.testing.assert_allclose(u12s, u12, rtol=1e-9)
    # alpha drifts with T_g/(T_alpha + T_g): compare while T_g >> T_alpha
    keep = Tg > 1e3 * mat.transport.T_alpha
    np.testing.assert_allclose(Tg[keep], T0 / (1 + A * T0 * t[keep]), rtol=2e-3)


def test_element_test_controls_are_checked():
    from gsh_fem.errors import InputError

    with pytest.raises(InputError, match="six controls"):
        ElementTest(MAT, [("rate", 0.0)] * 5)
    with pytest.raises(InputError, match="control kind"):
        ElementTest(MAT, [("rate", 0.0)] * 5 + [("force", 1.0)])


def test_triaxial_loose_contracts_dense_dilates_to_one_critical_state():
    """Pressure-controlled (drained) triaxial compression, paper Fig. 3: the loose sample
    contracts monotonically; the dense one contracts, then dilates, with a peak of q/p; both
    end on one critical state (density and stress ratio)."""
    from gsh_fem.homogeneous.soil_tests import drained_triaxial

    loose = drained_triaxial(MAT, 1420.0, 1e5, 1e-3, 0.4)
    dense = drained_triaxial(MAT, 1570.0, 1e5, 1e-3, 0.4)
    assert np.all(np.diff(loose["rho"]) >= -1e-9)  # contractant throughout
    k = int(np.argmax(dense["rho"]))
    assert 0 < k < len(dense["rho"]) - 1 and dense["rho"][-1] < dense["rho"][0]  # then dilatant
    ratio_l, ratio_d = loose["q"] / loose["p"], dense["q"] / dense["p"]
    i_peak = int(np.argmax(ratio_d))
    assert ratio_d[i_peak] > 1.15 * ratio_d[-1] and dense["axial_strain"][i_peak] < 0.1  # a peak
    assert loose["rho"][-1] == pytest.approx(dense["rho"][-1], abs=2.0)  # one critical density (1.2 apart)
    assert ratio_l[-1] == pytest.approx(ratio_d[-1], rel=0.05)  # one critical stress ratio


def test_ambient_temperature_lowers_the_critical_state(both):
    """With an ambient agitation v_T (gamma0 = 0): u_c'^2/u_c^2 = Delta_c'/Delta_c =
    1/(1 + v_T^2/v_s^2) [3b-7, 3b-8]."""
    MAT = both
    mat = MAT.with_(transport=Transport(**{**MAT.transport.__dict__, "gamma0": 0.0, "T_alpha": 1e-12}))
    rate = 1e-2
    vs = math.sqrt(2) * rate
    results = {}
    for vT in (0.0, vs):
        T = math.sqrt(mat.transport.eta1 / mat.transport.gamma1 * (vs**2 + vT**2))
        lam1 = law.relaxation_rates(RHO, mat)[1]
        t_end = 12 / (lam1 * T)
        s = ElementTest(mat, shear_controls(rate), v_T=vT, rtol=1e-5).run(
            ElementState(-1e-3 / 3 * np.eye(3), RHO, T), t_end, 1e-3 * t_end
        )
        results[vT] = invariants(s.u)
    (D0, u0), (D1, u1) = results[0.0], results[vs]
    factor = 1 / (1 + 1.0)
    assert u1**2 / u0**2 == pytest.approx(factor, rel=1e-3)
    assert D1 / D0 == pytest.approx(factor, rel=1e-3)


def test_tapping_compacts_at_constant_pressure():
    """Ambient agitation under a held isotropic pressure relaxes the elastic strain, which the
    grains make up by compacting: the density rises monotonically, ever more slowly as the
    relaxation rate lambda1 T_g ~ (rho_cp - rho) dies out near random close packing."""
    from gsh_fem.homogeneous.soil_tests import tapping

    p0 = 1e5
    c = tapping(MAT, RHO, p0, 0.1, 2.0)  # starts already agitated: (1 - alpha) pi + P_T = p0
    t, rho, P = c["t"], c["rho"], c["p"]
    np.testing.assert_allclose(P, p0, rtol=1e-6)
    assert np.all(np.diff(rho) > 0) and rho[-1] < MAT.rho_cp
    r = lambda tt: float(np.interp(tt, t, rho))  # noqa: E731
    rate_early = (r(0.2) - r(0.0)) / 0.2  # over the first 10% of the time
    rate_late = (r(2.0) - r(1.0)) / 1.0  # over the last half
    assert rate_late < 0.5 * rate_early  # compaction slows down


def test_triaxial_is_rate_independent_in_the_hypoplastic_regime():
    """Curves against strain coincide across two decades of rate (T_g ~ v_s)."""
    from gsh_fem.homogeneous.soil_tests import drained_triaxial

    slow = drained_triaxial(MAT, 1570.0, 1e5, 1e-3, 0.15)
    fast = drained_triaxial(MAT, 1570.0, 1e5, 1e-1, 0.15)
    e = np.linspace(0.01, 0.15, 15)
    qs = np.interp(e, slow["axial_strain"], slow["q"] / slow["p"])
    qf = np.interp(e, fast["axial_strain"], fast["q"] / fast["p"])
    np.testing.assert_allclose(qf, qs, rtol=0.03)


def test_incremental_nonlinearity_and_retracing():
    """Hypoplastic rate (1e-3 /s): unloading is stiffer than loading at the reversal point and
    the loop does not retrace (residual q); quasi-elastic rate (1e-7 /s, T_g ~ v_s^2 eta1/gamma0,
    alpha ~ 0): the unloading path retraces the loading path."""

    def loop(rate, eps_max):
        rho, p0 = 1420.0, 1e5
        T0 = triaxial_T_g(MAT, rho, p0, rate)
        D0 = law.isotropic_compression(rho, p0, T0, MAT)
        t1 = eps_max / rate
        rec = []
        state = ElementState(-D0 / 3 * np.eye(3), rho, T0)
        for leg, axial in enumerate((-rate, rate)):  # load, then unload (a fresh start at the reversal)
            test = ElementTest(
                MAT, [("stress", p0), ("stress", p0), ("rate", axial)] + [("rate", 0.0)] * 3, rtol=1e-6
            )
            state = test.run(
                state,
                t1,
                1e-4 * t1,
                record=lambda t, s, v, sig, leg=leg: rec.append((t + leg * t1, sig[2, 2] - sig[0, 0])),
            )
        t, q = (np.array(c) for c in zip(*rec, strict=True))
        eps = np.where(t <= t1, rate * t, rate * (2 * t1 - t))
        return t, eps, q, t1

    t, eps, q, t1 = loop(1e-3, 2e-3)
    load = (t < t1) & (t > 0.8 * t1)
    unload = (t > t1) & (t < 1.2 * t1)
    k_load = np.polyfit(eps[load], q[load], 1)[0]
    k_unload = np.polyfit(eps[unload], q[unload], 1)[0]
    assert k_unload > 1.5 * k_load > 0  # incremental nonlinearity
    assert abs(q[-1]) > 0.1 * q.max()  # no retracing in the hypoplastic regime
    t, eps, q, t1 = loop(1e-7, 2e-5)
    assert abs(q[-1]) < 0.02 * q.max()  # quasi-elastic: back to the start


def test_critical_state_is_lode_independent_for_drucker_prager():
    """With C = 0 the energy depends on u_s only, so loose samples in drained compression and
    extension end on the same critical ratio |q|/p (at different pressures and densities: the
    pressure rises in compression and falls in extension)."""
    from gsh_fem.homogeneous.soil_tests import drained_triaxial

    comp = drained_triaxial(MAT, 1420.0, 1e5, 1e-3, 0.4)
    ext = drained_triaxial(MAT, 1420.0, 1e5, 1e-3, 0.4, extension=True)
    r_c, r_e = comp["q"][-1] / comp["p"][-1], ext["q"][-1] / ext["p"][-1]
    assert r_e < 0 < r_c
    assert abs(r_e) == pytest.approx(r_c, rel=1e-2)
    assert ext["p"][-1] < 1e5 < comp["p"][-1]


def test_isochoric_shear_keeps_density_and_huge_relaxation_steps_are_stable(both):
    """Constant-volume shear keeps rho exactly; with T_g = 10 /s (lambda T_g = 1750 /s) and a
    first step of 1 s (lambda T_g dt ~ 2e3) the L-stable start relaxes u* without oscillation."""
    MAT = both
    s = ElementTest(MAT, shear_controls(10.0), rtol=1e-5).run(
        ElementState(-1e-3 / 3 * np.eye(3), RHO, 10.0), 5.0, 1.0
    )
    assert s.rho == pytest.approx(RHO, rel=1e-12)
    D, us = invariants(s.u)
    T = float(law.stationary_T_g(RHO, math.sqrt(2) * 10.0, 0.0, MAT))
    a, _ = law.softening(RHO, T, MAT)
    lam, _ = law.relaxation_rates(RHO, MAT)
    assert us == pytest.approx((1 - a) * math.sqrt(2) * 10.0 / (lam * T), rel=1e-3)  # u_s = (1-a) v_s/(lam T)


@pytest.mark.parametrize("rho", [1420.0, 1570.0, 1598.4])
def test_undrained_triaxial_goes_to_the_critical_pressure_of_its_density(rho):
    """Isochoric (undrained) triaxial compression keeps rho; the pressure moves to the critical
    value of that density, P_c = (1 - alpha) sqrt(D_c)(B D_c + A u_c^2/(2 D_c)) [3b-3a, 2b-2a]:
    down for the loose sample (static-liquefaction-like), up for the dense one. rho = 1598.4 is
    within 1e-3 of rho_cp: B diverges slowly, lambda1 ~ (rho_cp - rho) nearly vanishes, so the
    approach takes ~10/Lambda1 of strain and ends near 100 MPa (Delta ~ 0.1: the law's limit)."""
    rate, p0 = 1e-3, 1e5
    vs = math.sqrt(1.5) * rate
    c = law.critical_state(rho, vs, MAT)
    T, a, u_c, D_c = c["T_g"], c["alpha"], c["u_c"], c["Delta_c"]
    D0 = law.isotropic_compression(rho, p0, T, MAT)
    rec = []
    controls = [("rate", rate / 2), ("rate", rate / 2), ("rate", -rate)] + [("rate", 0.0)] * 3
    strain = max(0.6, 12 / c["Lambda1"])
    s = ElementTest(MAT, controls, rtol=1e-6).run(
        ElementState(-D0 / 3 * np.eye(3), rho, T),
        strain / rate,
        1e-3,
        record=lambda t, st, v, sig: rec.append(np.trace(sig) / 3),
    )
    assert s.rho == pytest.approx(rho, rel=1e-12)
    B = float(law.B_of_rho(rho, MAT))
    P_c = (1 - a) * math.sqrt(D_c) * (B * D_c + B / MAT.xi * u_c**2 / (2 * D_c))
    assert rec[-1] == pytest.approx(P_c, rel=1e-3)
    assert (rec[-1] < 0.5 * p0) if rho < 1500 else (rec[-1] > 2 * p0)  # loose loses, dense gains


@pytest.mark.parametrize("frac", [0.5, 0.8])
def test_logarithmic_creep(both, frac):
    """Shear held below critical (gamma0 = 0, alpha constant): T_g = T0/(1 + A T0 t) and the
    shear strain creeps logarithmically, eps_s = ln(1 + C v0 t)/C, C = A T0/v0 [3b-9..3b-11].
    Exact when the elastic shear strain is held (the paper's setting); with every stress held
    (the lab test) the sample also compacts, which changes A by a few per cent."""
    from gsh_fem.homogeneous.soil_tests import creep
    from gsh_fem.material import closed_forms as cf

    MAT = both
    mat = MAT.with_(transport=Transport(**{**MAT.transport.__dict__, "gamma0": 0.0, "T_alpha": 1e-12}))
    # at the critical density of 100 kPa, so that the stress-held sample compacts little
    rho = cf.critical_density(mat, 1e5, cf.rate_tensor("simple_shear", 1e-2))
    T0 = 1e-2
    A = law.eta1_gamma1(rho, mat)[1] / (law.b_of_rho(rho, mat) * rho) * (1 - frac**2)
    t_end = 100 / (A * T0)  # T_g falls a hundredfold
    # the lab test (every stress held) only for the seed's set: the default one's sample relaxes
    # its normal stresses more, and its creep departs from [3b-11] by tens of per cent
    seed = both.name == "glass_beads_seed"
    holds = (("strain", 2e-3), ("stress", 0.04)) if seed else (("strain", 2e-3),)
    for hold, tol in holds:
        c = creep(mat, rho, 1e5, frac, T0, t_end, hold=hold)
        v0 = float(c["v0"])
        C = A * T0 / v0
        ref = np.log(1 + C * v0 * c["t"]) / C
        eps_s = c["shear_strain"] / math.sqrt(2)  # gamma = 2 eps_12, eps_s = sqrt(2) eps_12
        assert np.abs(eps_s - ref).max() < tol * ref[-1]
        assert ref[-1] < 0.1 * v0 * t_end  # logarithmic: far below the initial rate continued
    if seed:
        np.testing.assert_allclose(c["tau"], c["tau"][0], rtol=1e-9)  # the lab test held the shear stress
        assert c["rho"][-1] > rho  # and compacted while creeping


def test_dense_drained_extension_loses_control_and_says_so():
    """Dense (rho = 1570) drained extension from the shearing isotropic state loses control at
    about 1.3% axial strain: past it no lateral strain rate holds the confining pressure (the
    probe: after a short step the lateral stress falls for every rate tried), and the element
    test stops with ControlLostError naming the controlled component. At rho = 1500 the test
    runs to 5%."""
    from gsh_fem.homogeneous.element_test import ControlLostError
    from gsh_fem.homogeneous.soil_tests import drained_triaxial

    p0, rate = 1e5, 1e-3
    assert drained_triaxial(MAT, 1500.0, p0, rate, 0.05, extension=True)["q"][-1] < 0
    with pytest.raises(ControlLostError, match="no strain rate keeps the controlled stress 11") as lost:
        drained_triaxial(MAT, 1570.0, p0, rate, 0.05, extension=True)
    assert 0.01 < rate * lost.value.t < 0.016
    c = drained_triaxial(MAT, 1570.0, p0, rate, 0.05, extension=True, allow_loss=True)
    # the run ends in a runaway (the lateral rate grows without bound at t -> lost_at): probe
    # where it has reached 100 times the axial rate (where the run ends along it varies)
    i = int(np.argmax(np.abs(c["rate"][:, 0, 0]) > 100 * rate))
    assert i > 0 and c["t"][i] > 0.999 * lost.value.t
    s0 = ElementState(c["u"][i], c["rho"][i], c["T_g"][i])
    controls = [("stress", p0), ("stress", p0), ("rate", rate)] + [("rate", 0.0)] * 3
    probe = ElementTest(MAT, controls)
    lateral = []
    for wk in np.linspace(-5e-3, 3e-3, 17):
        try:
            lateral.append(probe.probe(s0, np.array([wk, wk]), c["t"][i], 1e-4)[0, 0] - p0)
        except RuntimeError:  # no state at all after the step with this rate
            pass
    assert len(lateral) >= 15
    assert all(x < 0 for x in lateral)  # no lateral rate brings it back to p0 (or none has a state)


def test_densest_peak_crosses_the_static_yield_surface():
    """The peak of a denser sample (1580) lies beyond the static yield surface (Y > 1 before
    the peak of q/p: the paper expects shear bands there); the default dense sample (1570) stays
    inside it (Y_max 0.77)."""
    from gsh_fem.homogeneous.soil_tests import drained_triaxial
    from gsh_fem.material import pointwise

    Y_max = {}
    for rho in (1570.0, 1580.0):
        c = drained_triaxial(MAT, rho, 1e5, 1e-3, 0.1)
        Y = pointwise.yield_ratio(c["u"], c["rho"], MAT)
        Y_max[rho] = Y.max()
        if rho == 1580.0:
            assert c["axial_strain"][np.argmax(Y > 1)] < c["axial_strain"][np.argmax(c["q"] / c["p"])]
    assert Y_max[1570.0] < 0.9 and Y_max[1580.0] > 1.1


def test_isotropic_compression_elastic_closed_form_and_plastic_compaction():
    """Isotropic loading 100 kPa -> 1 MPa -> 100 kPa. From rest without compressional heating
    (zeta1 -> 0) T_g stays 0 and the response is elastic: p = B(rho)(Delta0 + ln(rho/rho0))^1.5
    at every step, the unloading retraces. With zeta1 = 0.5 Pa s^2 and a 1 s ramp the compaction
    heats the grains, Delta relaxes, and the sample ends denser: an open loop in e - ln p."""
    from gsh_fem.homogeneous.soil_tests import isotropic_compression

    cold = MAT.with_(transport=Transport(**{**MAT.transport.__dict__, "zeta1": 1e-12}))
    c = isotropic_compression(cold, RHO, 1e5, 1e6, 100.0, T0=0.0, rtol=1e-7)
    D0 = law.isotropic_compression(RHO, 1e5, 0.0, cold)
    closed = law.B_of_rho(c["rho"], cold) * (D0 + np.log(c["rho"] / RHO)) ** 1.5
    np.testing.assert_allclose(c["p"], closed, rtol=1e-6)  # the time error of Delta vs ln(rho)
    np.testing.assert_allclose(c["p"], c["p_target"], rtol=1e-8)
    assert c["rho"][-1] == pytest.approx(RHO, rel=1e-9) and np.abs(c["T_g"]).max() < 1e-12
    hot = isotropic_compression(MAT, RHO, 1e5, 1e6, 1.0)  # T_g ~ 1e-3 /s: hypoplastic
    assert hot["rho"][-1] > 1.01 * RHO  # compacted for good (1520)
    assert hot["rho"].max() > c["rho"].max() + 10  # far softer on loading than the elastic sample


def test_simple_shear_at_constant_volume_reaches_the_pure_shear_critical_state(both):
    """Without rotation terms, simple shear (v_12 only) is pure shear in other axes: at constant
    volume it ends at u_c, Delta_c of law.critical_state for v_s = gamma_dot/sqrt(2) [3b-3a];
    at constant normal stress the loose layer contracts."""
    from gsh_fem.homogeneous.soil_tests import simple_shear

    MAT = both
    rate = 1e-2
    crit = law.critical_state(RHO, rate / math.sqrt(2), MAT)
    strain = max(0.5, 12 / crit["Lambda1"])  # the slower Delta relaxation has run its course
    c = simple_shear(MAT, RHO, 1e5, rate, strain, constant_volume=True)
    D, us = invariants(c["u"][-1])
    assert us == pytest.approx(crit["u_c"], rel=1e-3) and D == pytest.approx(crit["Delta_c"], rel=1e-3)
    np.testing.assert_allclose(c["rho"], RHO, rtol=1e-12)
    rho_c = tg_critical_density(MAT)
    loose = simple_shear(MAT, rho_c - 40.0, 1e5, rate, 0.5)
    np.testing.assert_allclose(loose["sigma"][:, 1, 1], 1e5, rtol=1e-6)
    assert loose["rho"][-1] > rho_c - 30.0
