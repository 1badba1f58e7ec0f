"""Uniform dense flow, mesh-free (benchmarks.dense_flow): the Bagnold coefficients of [3b-17a]
are the high-rate limit of the code's full stress, sigma_s/P runs from sigma_c/P_c to e2/e1
[3b-18], the friction at fixed normal stress has a maximum that moves with the pressure, and the
seed's prescription P_c = sigma_c = 0 below rho_lp leaves a window of Bagnold-only states."""

import math

import numpy as np
import pytest

from benchmarks import dense_flow as df
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import law
from gsh_fem.material.parameters import load_material

SQRT2 = math.sqrt(2.0)


@pytest.fixture(scope="module")
def default():
    return load_material("glass_beads")


def rho_c(mat, p):
    return cf.critical_density(mat, p, cf.rate_tensor("simple_shear", df.LOW_RATE))


@pytest.mark.parametrize(
    ("name", "tol"), [("glass_beads", 3e-7), ("glass_beads_seed", 1e-5)], ids=["default", "seed"]
)
def test_high_rate_fit_is_bagnold_with_the_closed_form_coefficients(name, tol):
    """P = P_c + e1 v_s^n, sigma_s = sigma_c + e2 v_s^n over v_s = 1e2..1e3 at the critical
    density of 10 kPa: n = 2 and (e1, e2) = bagnold_coefficients to 5e-8 (default) and 3e-6
    (seed): the residue is the exact T_g against its hypoplastic limit and the P_c drift
    ~ T_alpha/T_g, gamma0/(gamma1 T_g)."""
    mat = load_material(name)
    f = df.fixed_density_fit(mat, rho_c(mat, 1e4))
    assert f["n_P"] == pytest.approx(2.0, abs=3e-5)
    assert f["n_sigma_s"] == pytest.approx(2.0, abs=3e-5)
    assert abs(f["e1_relerr"]) < tol and abs(f["e2_relerr"]) < tol


def test_full_stress_is_the_reduced_one_plus_pt_viscous_and_the_alpha1_term(default):
    """The seed's [3b-17] builds on the reduced stress (1 - alpha) pi: the full stress adds P_T
    to P (nothing else: u* is traceless) and eta_g v_s plus alpha1 P_Delta u_s to sigma_s,
    which makes sigma_c/P_c 0.5920 instead of 0.4695 (26% more)."""
    rho = rho_c(default, 1e4)
    s = df.split(default, rho, SQRT2 * 100.0)
    red = cf.critical_state(default, rho, cf.rate_tensor("simple_shear", SQRT2 * 100.0), stress="reduced")
    assert s.P - s.P_T == pytest.approx(red.P, rel=1e-12)
    a1 = law.softening(rho, s.T_g, default)[1]
    P_D = red.P / (1 - law.softening(rho, s.T_g, default)[0])
    u = cf.critical_state(default, rho, cf.rate_tensor("simple_shear", SQRT2 * 100.0)).u
    u_s = float(np.linalg.norm(u - np.trace(u) / 3 * np.eye(3)))
    assert s.sigma_s_el - s.sigma_s_red == pytest.approx(a1 * P_D * u_s, rel=1e-9)
    low = df.split(default, rho, df.LOW_RATE)
    assert low.sigma_s / low.P == pytest.approx(0.591963, abs=2e-6)
    assert low.sigma_s_red / low.P == pytest.approx(0.469491, abs=2e-6)


def test_stress_ratio_runs_from_critical_to_e2_over_e1(default):
    """[3b-18] at fixed density (critical density of 1 kPa): sigma_s/P = 0.5919 up to a few
    /s, 1.1608 at v_s = 1e3, and e2/e1 = 1.19162 to 3e-6 at v_s = 1e5."""
    rho = rho_c(default, 1e3)
    e1, e2 = cf.bagnold_coefficients(default, rho)
    ratio = {v: df.split(default, rho, SQRT2 * v) for v in (1e-2, 1.0, 1e3, 1e5)}
    ratio = {v: s.sigma_s / s.P for v, s in ratio.items()}
    assert ratio[1e-2] == pytest.approx(0.591939, abs=2e-6)
    assert ratio[1.0] == pytest.approx(ratio[1e-2], abs=1e-4)
    assert ratio[1e3] == pytest.approx(1.16083, abs=1e-5)
    assert e2 / e1 == pytest.approx(1.19162, abs=1e-5)
    assert abs(ratio[1e5] / (e2 / e1) - 1) < 5e-6


def test_normal_stress_is_the_pressure_in_simple_shear(default):
    """No normal-stress difference (Drucker-Prager energy, C = D = 0): sigma_yy = P, so the
    seed's P_0 control and the N = sigma_yy control are the same states."""
    for g in (1e-2, 10.0, 300.0):
        s = df.state_at(default, "N", 1e3, g)
        assert s.N == pytest.approx(s.P, rel=1e-12)
        assert df.state_at(default, "P", 1e3, g).rho == pytest.approx(s.rho, rel=1e-10)


@pytest.mark.parametrize(
    ("N", "mu_deg", "rate", "rho", "x"),
    [
        (1e2, 25.2397, 90.92, 1286.39, 0.5984),
        (1e3, 31.0096, 283.8, 1404.17, 0.6948),
        (1e4, 40.6885, 881.6, 1481.31, 0.7460),
        (1e5, 53.0264, 2748.0, 1529.52, 0.7731),
    ],
)
def test_friction_at_fixed_normal_stress_has_a_maximum(default, N, mu_deg, rate, rho, x):
    """The friction is the mean mu_el (1 - x) + mu_B x of the critical friction (tan 22.71) and
    the Bagnold one mu_B(rho) = e2/(sqrt 2 e1), weighted by the seismic share x = P_T/N: x grows
    with the rate, but at fixed N the flow dilates and mu_B falls with the density (eta1 ~
    1/(rho_cp - rho)), so the friction peaks; the peak moves up in rate ~ sqrt(N/e1)."""
    grid = np.log(rate * np.array([0.7, 0.9, 1.1, 1.3]))
    mu = [df.friction(df.state_at(default, "N", N, math.exp(t)), "N") for t in grid]
    ext = df.extrema(
        lambda t: df.friction(df.state_at(default, "N", N, math.exp(t)), "N"), grid, np.array(mu)
    )
    assert [e[0] for e in ext] == ["max"]
    _, r, m = ext[0]
    assert df.deg(m) == pytest.approx(mu_deg, abs=2e-4)
    assert r == pytest.approx(rate, rel=2e-3)
    s = df.state_at(default, "N", N, r)
    assert s.rho == pytest.approx(rho, abs=0.02)
    mix = df.mixture(s)
    assert mix["x"] == pytest.approx(x, abs=2e-4)
    assert mix["mu_el"] == pytest.approx(0.4186, abs=1e-4)
    assert s.mu == pytest.approx(mix["mu_el"] * (1 - mix["x"]) + mix["mu_B"] * mix["x"], rel=1e-12)
    assert sum(df.attribution(default, s).values()) == pytest.approx(0.0, abs=1e-4)


def test_friction_falls_to_the_bagnold_friction_of_rho_bar(default):
    """Past the maximum the density reaches rho_bar at the largest rate with a steady state,
    where mu -> mu_B(rho_bar) = tan 23.436 deg at every N: above the critical tan 22.71, so no
    minimum follows the maximum. mu_B = e2/(sqrt 2 e1) ~ 1/(rho^2 (rho_cp - rho)) is
    stationary at 2/3 rho_cp = rho_bar and grows with the density above it."""
    for N, rate_max in ((1e2, 141.55), (1e4, 1417.3)):
        r = df.largest_rate(default, "N", N)
        assert r == pytest.approx(rate_max, rel=1e-4)
        s = df.state_at(default, "N", N, r * (1 - 1e-7))
        assert s.rho == pytest.approx(default.rho_bar, abs=0.01)
        assert df.deg(s.mu) == pytest.approx(23.436, abs=2e-3)
    mu_B = [cf.bagnold_coefficients(default, r) for r in (default.rho_bar * (1 + 1e-6), 1300.0, 1500.0)]
    mu_B = [df.deg(e2 / e1 / SQRT2) for e1, e2 in mu_B]
    assert mu_B == pytest.approx([23.4359, 27.4214, 49.4573], abs=1e-3)


def test_density_at_fixed_normal_stress(default):
    """At 100 Pa the critical density 1345.69 already lies below rho_lp = 1360; a slight
    compaction to 1345.83 at 1 /s (alpha(T_g) still growing), then dilation: 1264.9 at 100 /s.
    At 1 kPa the flow crosses rho_lp at 328.3 /s."""
    rho = [df.state_at(default, "N", 1e2, g).rho for g in (1e-2, 1.0, 100.0)]
    assert rho == pytest.approx([1345.688, 1345.826, 1264.909], abs=2e-3)
    hi = df.largest_rate(default, "N", 1e3)
    assert df.rate_of_density(default, "N", 1e3, default.rho_lp, hi) == pytest.approx(328.28, rel=1e-4)


def test_seed_prescription_leaves_a_window_of_bagnold_states(default):
    """P_c = sigma_c = 0 below rho_lp: at N = 100 Pa (critical density below rho_lp) there is no
    steady shear below 111.2 /s, Bagnold-only states between 111.2 and 141.7 /s whose friction
    falls from tan 30.65 (rho_lp) to tan 23.44 (rho_bar); the code has 24.12 deg at 120 /s
    against the prescription's 25.98. At 1 kPa the elastic branch ends at 328.3 /s and the
    Bagnold one starts at 351.5 /s: no steady state at 340 /s."""
    lo, hi = df.seed_window(default, 1e2)
    assert (lo, hi) == pytest.approx((111.17, 141.74), rel=1e-4)
    assert df.seed_prescription(default, 1e2, 50.0) == []
    (s,) = df.seed_prescription(default, 1e2, 120.0)
    assert s.rho < default.rho_lp and abs(s.S_el) < 1e-12 * s.S
    assert (s.rho, df.deg(s.mu)) == pytest.approx((1259.88, 25.977), abs=2e-3)
    assert df.deg(df.state_at(default, "N", 1e2, 120.0).mu) == pytest.approx(24.122, abs=2e-3)
    assert df.deg(df.bagnold_friction(default, default.rho_lp, lo)) == pytest.approx(30.650, abs=2e-3)
    assert df.seed_window(default, 1e3)[0] == pytest.approx(351.54, rel=1e-4)
    assert df.seed_prescription(default, 1e3, 340.0) == []
    assert df.state_at(default, "N", 1e3, 340.0).rho < default.rho_lp


def test_seed_set_critical_friction_lies_outside_its_static_cone():
    """The seed's parameters: sigma_s/P of the critical state (full stress) 1.1544 exceeds the
    static sqrt(2/xi) = 1.0954 (the reduced stress's 0.638 lies inside), and e2/e1 = 52.8 at
    the critical density of 10 kPa (1216 < rho_lp): Bagnold friction angles near 88 deg."""
    mat = load_material("glass_beads_seed")
    rho = rho_c(mat, 1e4)
    assert rho == pytest.approx(1216.15, abs=0.01) and rho < mat.rho_lp
    s = df.split(mat, rho, df.LOW_RATE)
    assert s.sigma_s / s.P == pytest.approx(1.15435, abs=2e-5)
    assert s.sigma_s / s.P > math.sqrt(2 / mat.xi) > 0.7 > s.sigma_s_red / s.P
    assert s.sigma_s_red / s.P == pytest.approx(0.63788, abs=2e-5)
    e1, e2 = cf.bagnold_coefficients(mat, rho)
    assert e2 / e1 == pytest.approx(52.8461, abs=1e-3)


def test_with_the_loose_bound_steady_shear_at_given_pressure_is_stable_from_I_0_117():
    """Plane waves normal to a layer in steady simple shear at 100 Pa (waves.shear_layer_growth,
    with inertia): with the loose bound the uniform flow is unstable at small I (the dilatancy
    instability, stronger than the default's) and stable from I = 0.117 (25.88 deg) to the
    steepest steady shear, 34.32 deg: a window of 8.4 deg, against 0.5 deg for the default
    (24.72-25.24 deg, from I = 0.169). Measured flows are steady from 20.9 to 32.8 deg."""
    from benchmarks.incline_loose_bound import stability_window

    theta, I, theta_max = stability_window(100.0)
    assert theta == pytest.approx(25.877, abs=0.01) and I == pytest.approx(0.1172, abs=5e-4)
    assert theta_max == pytest.approx(34.316, abs=0.01)
    theta, I, theta_max = stability_window(100.0, material="glass_beads")
    assert theta == pytest.approx(24.724, abs=0.01) and I == pytest.approx(0.1695, abs=5e-4)
    assert theta_max == pytest.approx(25.240, abs=0.01)
