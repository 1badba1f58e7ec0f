"""Closed forms of uniform states and the calibration tool (mesh-free, fast)."""

import math

import numpy as np
import pytest

from gsh_fem.calibration import Free, Target, conflicts, fit, with_parameters
from gsh_fem.calibration import targets as tg
from gsh_fem.calibration.fit import critical_design, get_parameter
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import load_material, pointwise

MATERIALS = ("glass_beads", "glass_beads_seed")


@pytest.fixture(scope="module", params=MATERIALS)
def any_mat(request):
    return load_material(request.param).with_(d=5e-4)


def test_critical_state_is_stationary_for_the_element_test(any_mat):
    """The tensorial critical state [3b-3a] makes every time derivative of the element test
    vanish (strain, density, T_g) at its rate: it is the steady state, not an approximation."""
    from gsh_fem.homogeneous.element_test import ElementState, ElementTest

    for path in cf.PATHS:
        v = cf.rate_tensor(path, 1e-2)
        s = cf.critical_state(any_mat, 1520.0, v)
        du, drho, ds = ElementTest(any_mat, [("rate", 0.0)] * 6).derivatives(
            ElementState(s.u, s.rho, s.T_g), v
        )
        Delta = -np.trace(s.u)
        assert np.max(np.abs(du)) < 1e-12 * Delta * 1e-2  # relative to Delta times the rate
        assert drho == 0.0
        b_rho = float(tg.law.b_of_rho(s.rho, any_mat)) * s.rho
        assert abs(ds) < 1e-10 * b_rho * s.T_g * 1e-2


def test_simple_shear_element_test_ends_on_the_closed_form(any_mat):
    """Simple shear at 100 kPa, 1 /s, to a shear strain of 3: the element test's stress ratio and
    density end on steady_state_at_pressure (full stress [2c-2])."""
    from gsh_fem.homogeneous.soil_tests import simple_shear

    s = cf.steady_state_at_pressure(any_mat, 1e5, cf.rate_tensor("simple_shear", 1.0))
    rho0 = s.rho + 15.0  # start off the critical line: the test must get there
    c = simple_shear(any_mat, rho0, 1e5, 1.0, 3.0)
    assert c["tau"][-1] / c["sigma"][-1][1, 1] == pytest.approx(-s.mu, rel=2e-4)
    assert c["rho"][-1] == pytest.approx(s.rho, abs=0.05)


def test_full_and_reduced_critical_stress_differ_by_the_alpha1_term(any_mat):
    """sigma_s(full) - sigma_s(reduced) = alpha1 P_Delta u_c + eta_g v_s [2c-2a] at the same state,
    and the pressures differ by P_T only: which of the seed's two forms a number uses matters."""
    v = cf.rate_tensor("simple_shear", 1e-2)
    full, red = cf.critical_state(any_mat, 1520.0, v), cf.critical_state(any_mat, 1520.0, v, "reduced")
    a, a1 = tg.law.softening(1520.0, full.T_g, any_mat)
    P_D = float(np.trace(pointwise.stress_one(full.u, 1520.0, any_mat))) / 3
    u_s = math.sqrt(float(np.sum((full.u + (-np.trace(full.u)) / 3 * np.eye(3)) ** 2)))
    eta = tg.law.viscosities(1520.0, full.T_g, any_mat)[0]
    v_s = 1e-2 / math.sqrt(2)
    assert full.sigma_s - red.sigma_s == pytest.approx(a1 * P_D * u_s + eta * v_s, rel=1e-9)
    assert full.P - red.P == pytest.approx(
        float(tg.law.seismic_pressure(1520.0, full.T_g, any_mat)), abs=1e-12 * full.P
    )


def test_critical_density_inverts_the_pressure(any_mat):
    v = cf.rate_tensor("triaxial_compression", 1e-3)
    for p in (1e4, 1e5, 1e6):
        rho = cf.critical_density(any_mat, p, v)
        assert cf.critical_state(any_mat, rho, v).P == pytest.approx(p, rel=1e-9)
    with pytest.raises(ValueError, match="no steady state"):  # the seismic pressure alone exceeds 1 Pa
        cf.critical_density(any_mat, 1.0, cf.rate_tensor("simple_shear", 1e4))


@pytest.mark.parametrize("rho0", [tg.LOOSE, tg.DENSE])
def test_drained_triaxial_ends_on_the_critical_line(rho0):
    """Loose and dense samples of the default material at 100% axial strain: q/p and density on
    the closed-form critical state of the final pressure (triaxial compression, full stress)."""
    from gsh_fem.homogeneous.soil_tests import drained_triaxial

    m = load_material()
    c = drained_triaxial(m, rho0, 1e5, 1e-3, 1.0)
    s = cf.steady_state_at_pressure(m, c["p"][-1], cf.rate_tensor("triaxial_compression", 1e-3))
    q = s.sigma[2, 2] - s.sigma[0, 0]
    assert c["q"][-1] / c["p"][-1] == pytest.approx(q / s.P, rel=1e-4)
    assert c["rho"][-1] == pytest.approx(s.rho, abs=0.01)


def test_incline_closed_form_matches_the_yield_of_its_strain_ray(any_mat):
    """One-go layer: uniaxial strain eps plus shear gamma yields where Y = 1; the stress there has
    sigma_12/sigma_22 = tan(incline_stability_deg)."""
    g = math.sqrt(4 * any_mat.xi - 4 / 3)  # gamma/eps where (u_s/Delta)^2 = 2/3 + g^2/2 = 2 xi
    u = np.array([[0.0, g / 2, 0.0], [g / 2, -1.0, 0.0], [0.0, 0.0, 0.0]]) * 1e-3
    assert float(pointwise.yield_ratio(u, 1520.0, any_mat)) == pytest.approx(1.0, rel=1e-12)
    s = pointwise.stress_one(u, 1520.0, any_mat)
    assert math.degrees(math.atan(abs(s[0, 1]) / s[1, 1])) == pytest.approx(
        cf.incline_stability_deg(any_mat), rel=1e-12
    )


def test_isotropic_wave_speeds_closed_form(any_mat):
    """c_s^2 = A sqrt(Delta)/rho, c_p^2 = (1.5 B + 4 A/3) sqrt(Delta)/rho at P = B Delta^1.5."""
    rho, p = 1520.0, 1e5
    B = float(tg.law.B_of_rho(rho, any_mat))
    D = (p / B) ** (2 / 3)
    c_p, c_s = cf.isotropic_wave_speeds(any_mat, rho, p)
    assert c_s == pytest.approx(math.sqrt(B / any_mat.xi * math.sqrt(D) / rho), rel=1e-10)
    M = (1.5 * B + 4 * B / (3 * any_mat.xi)) * math.sqrt(D)  # P-wave modulus K + 4 G/3
    assert c_p == pytest.approx(math.sqrt(M / rho), rel=1e-10)
    assert tg.wave_exponent(any_mat) == pytest.approx(1 / 6, rel=1e-9)


def test_design_variables_round_trip(any_mat):
    """(P_c_ref, r_c, k_relax) -> lambda, lambda1, alpha1_bar -> the same design, and the design
    critical pressure is the closed-form one in the hypoplastic limit."""
    d = critical_design(any_mat)
    new = {"P_c_ref": 0.5 * d["P_c_ref"], "r_c": 0.8 * d["r_c"], "k_relax": 2.0 * d["k_relax"]}
    m = with_parameters(any_mat, new)
    for k, v in critical_design(m).items():
        assert v == pytest.approx(new[k], rel=1e-12)
    # the critical state at a hypoplastic rate, with T_alpha and gamma0 switched off
    tr = m.transport
    ideal = m.with_(transport=type(tr)(**{**tr.__dict__, "T_alpha": 1e-30, "gamma0": 0.0}))
    s = cf.critical_state(ideal, tr.rho_ref, cf.rate_tensor("simple_shear", 1e-2), "reduced")
    assert s.P == pytest.approx(new["P_c_ref"], rel=1e-9)
    assert s.strain_ratio == pytest.approx(new["r_c"], rel=1e-9)


def test_fit_recovers_a_known_material():
    """Targets computed from a known material, fitted from a perturbed start: the known values
    come back (identifiable closed-form targets)."""
    truth = load_material().with_(d=5e-4)
    names = ("mu_critical", "static_gap_one_go", "phi_c_100kPa", "c_s_100kPa")
    chosen = [t for t in tg.GLASS_BEADS if t.name in names]
    synthetic = [
        Target(
            t.name,
            t.quantity,
            t.evaluate(truth),
            1e-3 if t.scale == "linear" else 1.001,
            t.unit,
            "synthetic",
            t.evaluate,
            scale=t.scale,
        )
        for t in chosen
    ]
    free = [
        Free("xi", 0.5, 6, log=False),
        Free("k_relax", 1, 1e3),
        Free("P_c_ref", 1e2, 1e8),
        Free("B0", 1e8, 1e11),
    ]
    start = with_parameters(
        truth,
        {
            "xi": 1.3 * truth.xi,
            "k_relax": 0.7 * critical_design(truth)["k_relax"],
            "P_c_ref": 2 * critical_design(truth)["P_c_ref"],
            "B0": 0.5 * truth.B0,
        },
    )
    c = fit(start, synthetic, free)
    assert max(abs(r) for r in c.residuals) < 1e-3
    for f in free:
        assert get_parameter(c.material, f.name) == pytest.approx(get_parameter(truth, f.name), rel=1e-4)
    # each target's sensitivity names the parameters that set it: mu_critical depends on xi and
    # k_relax, not on B0; c_s on B0 and xi
    fixes = {t.name: [n for n, _ in c.fixes(i, share=0.1)] for i, t in enumerate(c.targets)}
    assert "B0" not in fixes["mu_critical"] and "k_relax" in fixes["mu_critical"]
    assert "B0" in fixes["c_s_100kPa"]


def test_conflicts_names_incompatible_pairs_and_impossible_targets():
    """Two targets asking different values of one quantity conflict as a pair; the wave-speed
    pressure exponent (1/6 for the degree-2.5 energy) cannot be met at all."""
    m = load_material().with_(d=5e-4)
    mu = next(t for t in tg.GLASS_BEADS if t.name == "mu_critical")
    other = Target("mu_high", mu.quantity, 0.5, 0.01, "", "synthetic", mu.evaluate)
    expo = next(t for t in tg.GLASS_BEADS if t.name == "wave_exponent")
    expo = Target(expo.name, expo.quantity, expo.value, expo.tol, "", expo.source, expo.evaluate)  # fitted
    free = [Free("xi", 0.5, 6, log=False), Free("k_relax", 1, 1e3)]
    out = conflicts(m, [Target(mu.name, mu.quantity, 0.38, 0.01, "", "", mu.evaluate), other, expo], free)
    assert out["alone"] == ["wave_exponent"]
    assert [p[:2] for p in out["pairs"]] == [("mu_critical", "mu_high")]


def test_confined_column_at_rest_isotropises_unless_lambda1_relaxes_fast():
    """One depth of a silo filled by the dynamics and left at rest (targets.rest_K): the
    lateral stress ratio K rises towards 1 with Lambda/Lambda1 (relaxation of u* against that
    of Delta); the default's 8.98, which puts the critical state inside the static cone, leaves
    K above the measured 0.4-0.8 (docs/validation.md, the Janssen row)."""
    mat = load_material()
    K = [tg.rest_K(with_parameters(mat, {"k_relax": k})) for k in (2.0, 3.3, 8.98)]
    assert K[0] < K[1] < K[2] < 1.0
    assert K[0] < 0.8 < K[2]
