"""The GSH law at points (no mesh): closed forms, derivatives, yield, granular heat, transport."""

import math

import numpy as np
import pytest

from gsh_fem.errors import InputError
from gsh_fem.material import Material, Transport, friction, law, pointwise


def iso(D):
    return -D / 3 * np.eye(3)


def B_at(mat, rho):
    return float(law.B_of_rho(rho, mat))


def test_default_set_is_consistent(mat):
    assert mat.rho_lp < mat.rho_cp < mat.rho_g
    assert mat.rho_bar == pytest.approx((20 * mat.rho_lp - 11 * mat.rho_cp) / 9)
    assert mat.rho_bar / mat.rho_cp == pytest.approx(0.6667, abs=1e-3)


def test_default_material_meets_what_docs_validation_claims(mat):
    """Every fitted calibration target of the default material lies within its tolerance except
    the ones docs/validation.md names as its price, which miss by the stated amount: a change of
    the default or of a target shows here."""
    from gsh_fem.calibration import GLASS_BEADS
    from gsh_fem.calibration.fit import evaluate

    price = {
        "mu_critical": 1.29,
        "static_gap_one_go": -1.26,
        "static_gap_left": 4.25,
        "phi_c_100kPa": 1.01,
        "vp_over_vs": 5.69,
        "quasi_elastic_rate": -1.19,
    }
    fitted = [t for t in GLASS_BEADS if t.fit]
    for t, x in zip(fitted, evaluate(mat, fitted), strict=True):
        r = t.residual(x)
        if t.name in price:
            assert r == pytest.approx(price[t.name], abs=0.02), t.name
        else:
            assert abs(r) <= 1.0, (t.name, x, r)


@pytest.mark.parametrize("rho", [1370.0, 1500.0, 1598.0])
@pytest.mark.parametrize("D", [1e-8, 1e-4, 3e-3])
def test_isotropic_compression_closed_form(mat, rho, D):
    """P = B Delta^1.5, bulk modulus 1.5 B sqrt(Delta), shear modulus A sqrt(Delta)."""
    B = B_at(mat, rho)
    pi = pointwise.stress(iso(D), rho, mat)
    np.testing.assert_allclose(pi, B * D**1.5 * np.eye(3), rtol=1e-12)
    eig = np.linalg.eigvalsh(pointwise.tangent(iso(D), rho, mat))
    K, G = 1.5 * B * math.sqrt(D), B / mat.xi * math.sqrt(D)
    np.testing.assert_allclose(eig[:5], 2 * G, rtol=1e-10)  # Mandel: deviatoric eigenvalue 2G
    assert eig[5] == pytest.approx(3 * K, rel=1e-10)  # and the volumetric one 3K


@pytest.mark.parametrize("xi", [5 / 3, 1.2, 3.0])
@pytest.mark.parametrize("B0,D", [(2.5e9, 1e-3), (1e12, 1e-7), (1e6, 2e-2)])
def test_uniaxial_strain_K0(mat, xi, B0, D):
    """Rigid frictionless walls: K0 = (1 - 1/(3 xi))/(1 + 5/(3 xi)), independent of B and Delta."""
    m = mat.with_(xi=xi, B0=B0)
    u = np.diag([0.0, 0.0, -D])
    pi = pointwise.stress(u, 1500.0, m)
    K0 = (1 - 1 / (3 * xi)) / (1 + 5 / (3 * xi))
    assert pi[0, 0] / pi[2, 2] == pytest.approx(K0, rel=1e-12)
    assert pi[1, 1] / pi[2, 2] == pytest.approx(K0, rel=1e-12)
    if xi == 5 / 3:
        assert K0 == pytest.approx(0.4)


def random_compressive_strains(n, seed=1, D=1e-3, shear=0.8):
    rng = np.random.default_rng(seed)
    u = np.empty((n, 3, 3))
    for i in range(n):
        a = rng.normal(size=(3, 3))
        dev = 0.5 * (a + a.T)
        dev -= np.trace(dev) / 3 * np.eye(3)
        dev *= shear * D * rng.uniform(0.1, 1.0) / np.linalg.norm(dev)
        u[i] = dev - D * rng.uniform(0.5, 2) / 3 * np.eye(3)
    return u


def test_stress_closed_form_2b2a(mat):
    """pi = sqrt(Delta)(B Delta + A u_s^2/(2 Delta)) I - 2 A sqrt(Delta) u* [2b-2a]."""
    u = random_compressive_strains(20)
    rho = 1450.0
    B, A = B_at(mat, rho), B_at(mat, rho) / mat.xi
    Delta, us2, _, ustar = pointwise.invariants(u)
    sD = np.sqrt(Delta)[:, None, None]
    expected = sD * (B * Delta + A * us2 / (2 * Delta))[:, None, None] * np.eye(3) - 2 * A * sD * ustar
    np.testing.assert_allclose(pointwise.stress(u, rho, mat), expected, rtol=1e-11, atol=0)
    P, pi_s = pointwise.pressure_and_shear(expected)
    np.testing.assert_allclose(pi_s, 2 * A * np.sqrt(Delta) * np.sqrt(us2), rtol=1e-11)  # [2b-2b]


@pytest.mark.parametrize("extra", [{}, {"C_over_B": 0.3}, {"D1": 5.0, "D2": 3.0, "D3": 40.0}])
def test_stress_and_tangent_are_energy_derivatives(mat, extra):
    """Finite differences of w and pi against the compiled stress and tangent (sympy path)."""
    m = mat.with_(**extra)
    rho, h = 1500.0, 1e-9
    for u in random_compressive_strains(5, seed=3):
        pi = pointwise.stress(u, rho, m)
        H = pointwise.tangent(u, rho, m)
        rng = np.random.default_rng(7)
        a = rng.normal(size=(3, 3))
        du = h * 1e-3 * 0.5 * (a + a.T)
        dw = (pointwise.energy(u + du, rho, m) - pointwise.energy(u - du, rho, m)) / 2
        assert dw == pytest.approx(-np.sum(pi * du), rel=1e-6)
        dpi = (pointwise.stress(u + du, rho, m) - pointwise.stress(u - du, rho, m)) / 2
        mandel = np.array(
            [du[0, 0], du[1, 1], du[2, 2], *(math.sqrt(2) * du[i, j] for i, j in ((1, 2), (0, 2), (0, 1)))]
        )
        dpi_m = np.array(
            [
                dpi[0, 0],
                dpi[1, 1],
                dpi[2, 2],
                *(math.sqrt(2) * dpi[i, j] for i, j in ((1, 2), (0, 2), (0, 1))),
            ]
        )
        np.testing.assert_allclose(-dpi_m, H @ mandel, rtol=1e-5, atol=1e-9 * np.abs(H @ mandel).max())


def deviator_direction(lode):
    """Unit deviator with Lode angle parameter: 0 = triaxial compression-type, pi/3 = extension."""
    e = np.array([math.cos(lode), math.cos(lode - 2 * math.pi / 3), math.cos(lode + 2 * math.pi / 3)])
    e -= e.mean()
    return np.diag(e / np.linalg.norm(e))


@pytest.mark.parametrize("lode", [0.0, 0.4, math.pi / 3, math.pi / 6])
def test_yield_hessian_matches_closed_form(mat, lode):
    """The general convexity test reproduces u_s/Delta = sqrt(2 xi) [2b-3] for C = 0."""
    D = 1e-3
    s = np.array([0.3, 1.0, 1.7, 1.82, 1.83, 2.5])
    u = np.array([si * D * deviator_direction(lode) - D / 3 * np.eye(3) for si in s])
    Y_closed = pointwise.yield_ratio(u, 1500.0, mat)
    Y_hess = pointwise.yield_ratio(u, 1500.0, mat, method="hessian")
    np.testing.assert_allclose(Y_closed, s / math.sqrt(2 * mat.xi), rtol=1e-12)
    np.testing.assert_allclose(Y_hess, Y_closed, rtol=1e-8)
    assert np.all((Y_hess > 1) == (s > math.sqrt(2 * mat.xi)))
    # and it is a loss of convexity: the smallest Hessian eigenvalue changes sign there
    lam = pointwise.min_curvature(u, 1500.0, mat)
    assert np.all((lam < 0) == (s > math.sqrt(2 * mat.xi)))


def test_third_invariant_makes_yield_lode_dependent():
    """C > 0 [2b-6] makes the convex region depend on the Lode angle, larger in triaxial
    compression (pi_1 largest: u* along -(1, -1/2, -1/2)) than in extension, as for the Coulomb
    and Lade-Duncan surfaces; with C = 0 it is the round Drucker-Prager cone (on the seed's set,
    xi = 5/3, for which the C values below are moderate)."""
    from gsh_fem.material import load_material

    mat = load_material("glass_beads_seed")
    D = 1e-3

    def s_crit(m, lode):
        u = 1.0 * D * deviator_direction(lode) - D / 3 * np.eye(3)
        return 1.0 / pointwise.yield_ratio(u[None], 1500.0, m, method="hessian")[0]

    assert s_crit(mat, 0.0) == pytest.approx(s_crit(mat, math.pi), rel=1e-8)
    prev = math.inf
    for C in (0.1, 0.4):
        m = mat.with_(C_over_B=C)
        compression, extension = s_crit(m, math.pi), s_crit(m, 0.0)
        assert compression > 1.2 * extension
        assert extension < math.sqrt(2 * mat.xi)
        assert extension < prev
        prev = extension


def test_tension_has_no_energy(mat):
    u = np.array([np.diag([1e-3, 0, 0]), 1e-4 * np.eye(3), np.zeros((3, 3))])
    assert np.all(pointwise.energy(u, 1500.0, mat) == 0)
    assert np.all(pointwise.stress(u, 1500.0, mat) == 0)
    assert np.all(np.isinf(pointwise.yield_ratio(u[:2], 1500.0, mat)))


def test_B_of_rho(mat):
    """B(rho_lp) = B0 (11/9)^0.15; B grows with rho and diverges (slowly) at rho_cp [2b-4]."""
    assert B_at(mat, mat.rho_lp) == pytest.approx(mat.B0 * (11 / 9) ** 0.15, rel=1e-12)
    rho = np.linspace(mat.rho_lp, mat.rho_cp * (1 - 1e-9), 50)
    B = law.B_of_rho(rho, mat)
    assert np.all(np.diff(B) > 0)
    assert B[-1] > 10 * mat.B0
    assert law.B_of_rho(mat.rho_bar * 1.000001, mat) < 0.2 * mat.B0


def heat_material(mat):
    return mat.with_(b0=1e-2, a=0.8)


def test_seismic_pressure_is_thermodynamic(mat):
    """P_T = rho^2 d(w_T/rho)/d rho at fixed s_g/rho [2a-1, 2b-5]."""
    m = heat_material(mat)
    for rho, T in [(1400.0, 0.5), (1590.0, 3.0)]:
        s_per_mass = law.b_of_rho(rho, m) * T  # s_g/rho = b T_g [2b-1]

        def w_over_rho(r):
            b = law.b_of_rho(r, m)
            s_g = s_per_mass * r
            return s_g**2 / (2 * r * b) / r

        h = 1e-4
        P = rho**2 * (w_over_rho(rho + h) - w_over_rho(rho - h)) / (2 * h)
        assert law.seismic_pressure(rho, T, m) == pytest.approx(P, rel=1e-6)
        assert law.granular_heat_energy(rho, T, m) == pytest.approx(rho * law.b_of_rho(rho, m) * T**2 / 2)


def test_heat_parameters_required(mat):
    with pytest.raises(InputError, match="b0"):
        law.seismic_pressure(1500.0, 1.0, mat.with_(b0=None, a=None))


TRANSPORT = Transport(
    rho_ref=1500.0,
    lambda_=500.0,
    lambda1=150.0,
    alpha_bar=0.75,
    alpha1_bar=240.0,
    T_alpha=1e-6,
    eta1=1.0,
    zeta1=0.1,
    kappa1=1e-4,
    gamma0=1e-3,
    gamma1=1.0,
    n_alpha_bar=0.0,
)


def test_softening_must_stay_below_one(mat):
    """alpha_bar ~ (rho_cp - rho) [density-dependence] must not reach 1 at rho_lp."""
    with pytest.raises(InputError, match="alpha_bar.*rho_lp"):
        mat.with_(transport=Transport(**{**TRANSPORT.__dict__, "n_alpha_bar": 1.0}))
    mat.with_(transport=Transport(**{**TRANSPORT.__dict__, "alpha_bar": 0.3, "n_alpha_bar": 1.0}))


def test_transport_density_dependence(mat):
    m = mat.with_(transport=TRANSPORT)
    r1, r2 = 1500.0, 1550.0  # rho_cp - rho halves
    lam1, lam11 = law.relaxation_rates(r1, m)
    lam2, lam12 = law.relaxation_rates(r2, m)
    assert (lam1, lam11) == pytest.approx((500.0, 150.0))
    assert lam2 / lam1 == pytest.approx(0.5) and lam12 / lam11 == pytest.approx(0.5)
    e1, g1 = law.eta1_gamma1(r1, m)
    e2, g2 = law.eta1_gamma1(r2, m)
    assert e2 / e1 == pytest.approx(2.0) and g2 / g1 == pytest.approx(2.0)  # 1/eta1, 1/gamma1 ~ rho_cp - rho
    polystyrene = m.with_(transport=Transport(**{**TRANSPORT.__dict__, "n_gamma1": 0.5, "n_eta1": 1.5}))
    e3, g3 = law.eta1_gamma1(r2, polystyrene)
    assert g3 == pytest.approx(0.5**0.5) and e3 == pytest.approx(0.5**1.5)


def test_transport_temperature_dependence(mat):
    m = mat.with_(transport=TRANSPORT)
    rho = 1500.0
    a, a1 = law.softening(rho, np.array([0.0, 1e-6, 1.0]), m)
    np.testing.assert_allclose(a, [0.0, 0.375, 0.75 / (1 + 1e-6)])
    np.testing.assert_allclose(a1[1:] / a[1:], 240.0 / 0.75)
    eta, zeta = law.viscosities(rho, 2.0, m)
    assert (eta, zeta) == pytest.approx((2.0, 0.2))
    assert law.conductivity(rho, 2.0, m) == pytest.approx(2e-4)
    assert law.temperature_relaxation(rho, 2.0, m) == pytest.approx(1e-3 + 2.0)
    assert law.h_factor(rho, 1e3, m) == pytest.approx(1.0, abs=1e-6)
    assert law.h_factor(rho, 1e-9, m) > 100
    Lam, Lam1 = law.hypoplastic_Lambdas(rho, 1e6, m)
    assert Lam / Lam1 == pytest.approx(500 / 150)
    assert Lam == pytest.approx(500.0, rel=1e-6)


@pytest.mark.parametrize("v_s", [1e-7, 1e-4, 1.0, 1e3])
def test_stationary_T_g(mat, v_s):
    """gamma1 T^2 + gamma0 T = eta1 v_s^2 + zeta1 v_ll^2 and its two limits [TgVs, TgVs2]."""
    m = mat.with_(transport=TRANSPORT)
    T = law.stationary_T_g(1500.0, v_s, 0.0, m)
    assert 1.0 * T**2 + 1e-3 * T == pytest.approx(1.0 * v_s**2, rel=1e-10)
    if v_s >= 1.0:
        assert T == pytest.approx(v_s * math.sqrt(1.0 / 1.0), rel=2e-3)
    if v_s <= 1e-7:
        assert T == pytest.approx(v_s**2 * 1.0 / 1e-3, rel=1e-6)


def test_transport_required(mat):
    with pytest.raises(InputError, match="transport"):
        law.relaxation_rates(1500.0, mat.with_(transport=None))


def test_friction_helpers():
    phi = np.radians([5.0, 20.0, 30.0, 45.0])
    np.testing.assert_allclose(
        friction.friction_angle_drucker_prager(friction.shear_ratio_drucker_prager(phi)), phi, rtol=1e-12
    )
    # Coulomb: pi_3/pi_1 = (1 + sin)/(1 - sin)
    for p in phi:
        s = math.sin(p)
        r = (1 + s) / (1 - s)
        pi = np.diag([1.0, 0.5 * (1 + r), r])
        assert friction.friction_angle_coulomb(pi) == pytest.approx(p, rel=1e-12)
    assert friction.lade_duncan_ratio(0.0) == pytest.approx(1.0)
    tensors = np.array([np.diag([1.0, 2.0, 3.0]), np.diag([1.0, 1.0, 4.0]), np.diag([2.0, 2.0, 2.1])])
    ld = friction.friction_angle_lade_duncan(tensors)
    p = np.linalg.eigvalsh(tensors)
    np.testing.assert_allclose(friction.lade_duncan_ratio(ld), p.prod(-1) / (p.mean(-1) ** 3), rtol=1e-10)
    assert np.all(np.diff(friction.lade_duncan_ratio(np.radians(np.arange(0, 89, 5)))) < 0)


def test_gsh_yield_friction_angles(both):
    """The DP cone u_s/Delta = sqrt(2 xi) in Coulomb terms: sin(phi) = 3 M/(6 + M) in triaxial
    compression and 3 M/(6 - M) in extension, M = sqrt(3/xi) (33.2 and 59.7 deg for xi = 5/3,
    20.2 and 26.7 deg for the default xi = 4.92)."""
    mat = both
    D = 1e-3
    s = math.sqrt(2 * mat.xi)
    comp = pointwise.stress(s * D * -deviator_direction(0.0) - D / 3 * np.eye(3), 1500.0, mat)
    ext = pointwise.stress(s * D * deviator_direction(0.0) - D / 3 * np.eye(3), 1500.0, mat)
    M = math.sqrt(3 / mat.xi)
    assert math.degrees(friction.friction_angle_coulomb(comp)) == pytest.approx(
        math.degrees(math.asin(3 * M / (6 + M))), abs=1e-8
    )
    assert math.degrees(friction.friction_angle_coulomb(ext)) == pytest.approx(
        math.degrees(math.asin(3 * M / (6 - M))), abs=1e-8
    )
    if mat.xi == pytest.approx(5 / 3):
        assert math.degrees(friction.friction_angle_coulomb(comp)) == pytest.approx(33.2, abs=0.05)
    P, pi_s = pointwise.pressure_and_shear(comp)
    assert pi_s / P == pytest.approx(math.sqrt(2 / mat.xi), rel=1e-10)  # [2b-3], stress form


def test_material_is_validated():
    good = dict(name="x", rho_g=2500.0, rho_cp=1600.0, rho_lp=1360.0, B0=1e9)
    Material(**good)
    for bad, word in [
        ({"rho_lp": 1700.0}, "rho_lp"),
        ({"B0": -1.0}, "B0"),
        ({"xi": 0.0}, "xi"),
        ({"rho_cp": 2600.0}, "rho_cp"),
        ({"C_over_B": -0.1}, "C_over_B"),
        ({"B0": float("nan")}, "B0"),
        ({"D2": "big"}, "D2"),
    ]:
        with pytest.raises(InputError, match=word):
            Material(**{**good, **bad})


def test_grain_limited_wall_friction_is_the_yield_surface(mat):
    """friction.grain_limited_mu: for a state with yield ratio Y (from the strain, the law's own
    ray) the cap at that Y equals the shear traction ratio already there, for a vertical wall
    (normal x, friction along z) and a rotated one; the cap at Y = 1 lies above it for Y < 1;
    normal stresses beyond the cone alone leave no friction."""
    D = 1e-3
    rng = np.random.default_rng(3)
    for normal in (np.array([1.0, 0.0, 0.0]), np.array([math.cos(0.7), math.sin(0.7), 0.0])):
        t = np.array([0.0, 0.0, 1.0])
        for _ in range(5):
            d = deviator_direction(rng.uniform(0, math.pi / 3)) * rng.uniform(0.2, 1.0)
            shear = np.outer(t, normal) + np.outer(normal, t)
            ustar = d + rng.uniform(0.3, 1.0) * shear
            ustar /= np.linalg.norm(ustar)
            for Y in (1.0, 0.6):
                u = Y * math.sqrt(2 * mat.xi) * D * ustar - D / 3 * np.eye(3)
                assert pointwise.yield_ratio(u, 1500.0, mat) == pytest.approx(Y, rel=1e-10)
                s = pointwise.stress(u, 1500.0, mat)
                ratio = abs(t @ s @ normal) / (normal @ s @ normal)
                n = normal[None, :2] if normal[2] == 0 else normal[None]
                at_Y = friction.grain_limited_mu(s[None], n, np.array([2]), mat.xi, Y)[0]
                assert at_Y == pytest.approx(ratio, rel=1e-8)
                if Y < 1.0:
                    assert friction.grain_limited_mu(s[None], n, np.array([2]), mat.xi)[0] > ratio * 1.05
    beyond = np.diag([1.0, 1.0, 4.0])  # |dev| = sqrt(6) > sqrt(2/xi) P = 2.19: no law stress gets here
    assert friction.grain_limited_mu(beyond[None], np.array([[1.0, 0.0]]), np.array([2]), mat.xi)[0] == 0.0


_CACHE_PROBE = """
import json, sys
import numpy as np
from gsh_fem.material import load_material, pointwise
mat = load_material()
rng = np.random.default_rng(7)
u = -0.2e-3 * np.eye(3) + 0.3e-4 * rng.standard_normal((5, 3, 3))
u = 0.5 * (u + np.swapaxes(u, -1, -2))
out = {
    "sympy_imported_before": "sympy" in sys.modules,
    "energy": pointwise.energy(u, 1550.0, mat).tolist(),
    "stress": pointwise.stress(u, 1550.0, mat).tolist(),
    "tangent": pointwise.tangent(u, 1550.0, mat).tolist(),
    "one": pointwise.stress_one(u[0], 1550.0, mat).tolist(),
    "sympy_imported": "sympy" in sys.modules,
}
print(json.dumps(out))
"""


@pytest.mark.slow  # three interpreters, two of them building the law with sympy
def test_the_compiled_law_is_cached_on_disk_and_identical(tmp_path):
    """The first run builds the law with sympy and stores it; the next one loads it without
    importing sympy and gives bit-identical energy, stress, tangent and single-point stress;
    GSH_CACHE=off builds in memory and agrees too."""
    import json
    import os
    import subprocess
    import sys

    def run(cache):
        env = {**os.environ, "GSH_CACHE": str(cache)}
        r = subprocess.run([sys.executable, "-c", _CACHE_PROBE], capture_output=True, text=True, env=env)
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout.strip().splitlines()[-1])

    first, second, off = run(tmp_path), run(tmp_path), run("off")
    assert sorted(p.name.split("-")[0] for p in tmp_path.glob("*.py")) == ["law", "stress"]
    assert first["sympy_imported"] and not second["sympy_imported"] and off["sympy_imported"]
    for key in ("energy", "stress", "tangent", "one"):
        assert first[key] == second[key] == off[key], key


@pytest.mark.slow  # two interpreters, one of them building the law with sympy
def test_two_processes_starting_together_build_the_law_once(tmp_path):
    """Two runs started at once on an empty cache (two ranks, two test workers): one builds the
    law while the other waits on the lock and then loads it without sympy; both get the same
    numbers and one file is left, no temporary one."""
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, "GSH_CACHE": str(tmp_path)}
    runs = [
        subprocess.Popen([sys.executable, "-c", _CACHE_PROBE], stdout=subprocess.PIPE, text=True, env=env)
        for _ in range(2)
    ]
    outs = [json.loads(r.communicate()[0].strip().splitlines()[-1]) for r in runs]
    assert all(r.returncode == 0 for r in runs)
    assert sorted(o["sympy_imported"] for o in outs) == [False, True]
    assert outs[0]["stress"] == outs[1]["stress"]
    assert sorted(p.name.split("-")[0] for p in tmp_path.glob("*.py")) == ["law", "stress"]
    assert not list(tmp_path.glob("*.tmp"))


# --- The loose bound of the critical line (law.loose_factor) ---------------------------------


def _loose(mat, rho_l=1440.0, w=10.0, cap=1e4):
    return mat.with_(rho_loose=rho_l, loose_width=w, loose_cap=cap)


def test_the_loose_bound_lowers_the_critical_pressure_by_its_factor_and_keeps_the_friction(mat):
    """With the common factor F_l of lambda, lambda1, alpha1_bar the reduced-stress critical
    pressure is the default's times F_l^-1.5 [3b-4] at every density, exactly, and the critical
    friction of the full stress is unchanged (F_l leaves the ratios lambda1/alpha1_bar and
    alpha1_bar/lambda alone) wherever the elastic stress carries it (at 1250, P_c = 3e-5 Pa and
    the unscaled rate terms shift it by 0.4%); F_l is 1.036 three widths above rho_l and
    saturates at 1 + cap."""
    from gsh_fem.material import closed_forms as cf

    loose = _loose(mat)
    v = cf.rate_tensor("simple_shear", 1e-2)
    for rho in (1250.0, 1350.0, 1400.0, 1440.0, 1480.0, 1550.0):
        F = float(law.loose_factor(rho, loose))
        ref = cf.critical_state(mat, rho, v, "reduced")
        new = cf.critical_state(loose, rho, v, "reduced")
        assert new.P / ref.P == pytest.approx(F**-1.5, rel=1e-10)
        if rho < 1300:
            continue
        full_ref, full_new = cf.critical_state(mat, rho, v), cf.critical_state(loose, rho, v)
        mu_ref = full_ref.sigma[0, 1] / full_ref.sigma[1, 1]
        assert full_new.sigma[0, 1] / full_new.sigma[1, 1] == pytest.approx(mu_ref, rel=2e-4)
    x = (mat.rho_cp - 1470.0) / (mat.rho_cp - 1440.0)
    assert float(law.loose_factor(1470.0, loose)) - 1 == pytest.approx(1e4 * x**16 / (1e4 + x**16), rel=1e-12)
    assert 0.03 < float(law.loose_factor(1470.0, loose)) - 1 < 0.05
    assert float(law.loose_factor(mat.rho_bar + 1.0, loose)) == pytest.approx(1 + 1e4, rel=1e-4)
    assert law.loose_factor(1300.0, mat) == 1.0


def test_the_loose_bound_puts_the_critical_packing_of_slow_flows_in_the_measured_range(mat):
    """Validation (GDR MiDi 2004; Forterre & Pouliquen 2008: slow glass-bead flows at 0.57-0.60):
    the bundled glass_beads_loose_bound keeps the critical packing of the default at 10 and 100
    kPa (0.606, 0.620) and lifts it at 10 / 100 Pa from 0.469 / 0.538 to 0.566 / 0.573; its
    steepest steady shear at 10 Pa is Pouliquen's theta2 = 32.8 deg (the value loose_width was
    chosen for), against 23.4 deg for the default."""
    from gsh_fem.material import closed_forms as cf
    from gsh_fem.material import load_material

    loose = load_material("glass_beads_loose_bound")
    v = cf.rate_tensor("simple_shear", 1e-2)

    def phi(m, p):
        return cf.critical_density(m, p, v) / m.rho_g

    for p in (1e4, 1e5):
        assert phi(loose, p) == pytest.approx(phi(mat, p), abs=2e-5)
    assert phi(mat, 10.0) == pytest.approx(0.4693, abs=2e-4)
    assert phi(loose, 10.0) == pytest.approx(0.5659, abs=2e-4)
    assert phi(loose, 100.0) == pytest.approx(0.5727, abs=2e-4)
    assert 0.565 < phi(loose, 10.0) < phi(loose, 100.0) < phi(loose, 1e3) < 0.60
    theta = math.degrees(math.atan(cf.largest_steady_friction(loose, 10.0)[0]))
    assert theta == pytest.approx(32.78, abs=0.05)
    assert math.degrees(math.atan(cf.largest_steady_friction(mat, 10.0)[0])) == pytest.approx(23.42, abs=0.05)


def test_a_loose_bound_outside_the_packings_is_refused(mat):
    for kw, culprit in (
        ({"rho_loose": mat.rho_cp}, "rho_loose"),
        ({"rho_loose": 1000.0}, "rho_loose"),
        ({"rho_loose": 1440.0, "loose_width": 0.0}, "loose_width"),
        ({"rho_loose": 1440.0, "loose_cap": 0.5}, "loose_cap"),
    ):
        with pytest.raises(InputError, match=culprit):
            mat.with_(**kw)


def test_set_reaches_the_transport_table():
    """``--set`` (load_material's overrides) takes [transport] keys too: the loose bound can be
    tried on any material file without editing it."""
    from gsh_fem.material import load_material

    m = load_material(None, rho_loose=1430.0, loose_width=8.0, B0=9e9)
    assert (m.transport.rho_loose, m.transport.loose_width, m.B0) == (1430.0, 8.0, 9e9)
    assert m == load_material().with_(rho_loose=1430.0, loose_width=8.0, B0=9e9)
    with pytest.raises(InputError, match="lacks transport"):
        load_material().with_(transport=None).with_(rho_loose=1430.0)
    assert m.transport.lambda_ == load_material().transport.lambda_


def test_the_flow_material_scales_the_granular_temperature_s_stresses_and_nothing_else():
    """glass_beads_flow is the loose bound with b0, eta1, gamma1, gamma0, zeta1, kappa1 over
    F = 4: the T_g balance [2c-4] scales as a whole, so its relaxation time (at a given
    density), the creep length and the slow critical states stay; P_T and the viscous stresses
    fall by F, so steady shear of a given friction runs at sqrt(F) = 2 times the inertial
    number (27 deg: 0.275, Jop et al. 2006: 0.266), and mu at I = 0.1, 1 kPa falls from 0.484
    to 0.435 (Jop: 0.451)."""
    from gsh_fem.calibration import targets as tg
    from gsh_fem.material import closed_forms as cf
    from gsh_fem.material import load_material

    loose, flow = load_material("glass_beads_loose_bound"), load_material("glass_beads_flow")
    scaled = ("b0", "eta1", "gamma1", "gamma0", "zeta1", "kappa1")
    for name in scaled:
        a, b = (getattr(m, name, None) or getattr(m.transport, name) for m in (loose, flow))
        assert b == pytest.approx(a / 4, rel=1e-12), name
    rest = [
        {k: v for k, v in _flat(m.as_dict()).items() if k not in (*scaled, "name", "source")}
        for m in (loose, flow)
    ]
    assert rest[0] == rest[1]
    for f in (tg.creep_length, lambda m: tg.critical_packing(m, 1e3)):
        assert f(flow) == pytest.approx(f(loose), rel=1e-9)
    # at 1 kPa and 100 /s: the density there moves with P_T, and b with it
    assert tg.relaxation_time_dense_flow(flow) == pytest.approx(
        tg.relaxation_time_dense_flow(loose), rel=0.03
    )
    e1, e2 = cf.bagnold_coefficients(loose, 1420.0)
    assert cf.bagnold_coefficients(flow, 1420.0) == pytest.approx((e1 / 4, e2 / 4), rel=1e-12)

    def I_at(m, theta):
        s = cf.local_rate_of_friction(m, 100.0, math.tan(math.radians(theta)))
        return cf.inertial_number(m, 2 * s.v[0, 1], 100.0)

    for theta in (27.0, 28.0):
        assert I_at(flow, theta) == pytest.approx(2 * I_at(loose, theta), rel=5e-3)
    assert I_at(flow, 27.0) == pytest.approx(0.275, abs=0.002)
    assert tg.mu_of_I(flow, 0.1) == pytest.approx(0.4354, abs=5e-4)
    assert tg.mu_of_I(loose, 0.1) == pytest.approx(0.4840, abs=5e-4)


def _flat(d: dict, out: dict | None = None) -> dict:
    """A nested parameter dict flattened to its leaf keys."""
    out = {} if out is None else out
    for k, v in d.items():
        if isinstance(v, dict):
            _flat(v, out)
        else:
            out[k] = v
    return out
