"""Elastic waves [ew1..ew4]: the plane-wave analysis (waves.py) against closed forms, and the
inertial FEM against it (standing waves in a strip, periodic across)."""

import math

import numpy as np
import pytest
import ufl
from mpi4py import MPI

from gsh_fem.conditions.boundary import Support
from gsh_fem.conditions.constraints import Periodic
from gsh_fem.dynamic.problem import DynamicOptions, DynamicProblem, UniformState
from gsh_fem.dynamic.stepping import run
from gsh_fem.fem.domain import box
from gsh_fem.homogeneous import waves
from gsh_fem.material import law, load_material
from gsh_fem.material.parameters import Transport

MAT = load_material("glass_beads_seed")  # the FEM verification set (tests of the default: below)
RHO, D = 1500.0, 1e-3
ISO = -D / 3 * np.eye(3)
Q = np.array([math.pi, 0.0, 0.0])  # half a wavelength over the 1 m strip


def with_transport(**changes):
    return MAT.with_(transport=Transport(**{**MAT.transport.__dict__, **changes}))


def test_acoustic_speeds_isotropic_closed_form():
    """Isotropic Delta: c_s^2 = A sqrt(Delta)/rho, c_p^2 = (3/2 B + 4/3 A) sqrt(Delta)/rho
    (bulk modulus d^2 w/d Delta^2 = 3/2 B sqrt(Delta), shear modulus A sqrt(Delta))."""
    B = float(law.B_of_rho(RHO, MAT))
    A = B / MAT.xi
    c = waves.acoustic_speeds(ISO, RHO, MAT, [1.0, 2.0, -0.5])
    s = math.sqrt(A * math.sqrt(D) / RHO)
    np.testing.assert_allclose(c, [s, s, math.sqrt((1.5 * B + 4 / 3 * A) * math.sqrt(D) / RHO)], rtol=1e-10)
    aniso = np.diag([-0.5 * D, -0.25 * D, -0.25 * D])  # stress-induced anisotropy of the P wave
    assert (
        waves.acoustic_speeds(aniso, RHO, MAT, [1, 0, 0])[2]
        > 1.02 * waves.acoustic_speeds(aniso, RHO, MAT, [0, 1, 0])[2]
    )


def test_modes_at_zero_temperature_are_undamped_elastic_waves():
    s = waves.modes(MAT, ISO, RHO, 0.0, Q, temperature="prescribed")
    c_s = waves.acoustic_speeds(ISO, RHO, MAT, Q)[0]
    shear = np.sort(np.abs(s.imag))[[-6, -5, -4, -3]]  # two polarisations, +-i omega each
    np.testing.assert_allclose(shear, c_s * math.pi, rtol=1e-6)
    assert np.abs(s.real).max() < 1e-6 * c_s * math.pi


def test_modes_give_the_telegraph_equation():
    """alpha1 = 0, T_g prescribed: shear waves obey s^2 + lambda T_g s + (1 - alpha)^2 c_qs^2 q^2
    = 0 [ew1..ew3], underdamped at T_g = 1e-2 /s, close to critical damping at 1 /s."""
    mat = with_transport(alpha1_bar=0.0, eta1=1e-9)  # no viscous damping eta q^2/rho either
    for T in (1e-2, 1.0):
        a, _ = law.softening(RHO, T, mat)
        lam, _ = law.relaxation_rates(RHO, mat)
        k = (1 - a) * waves.acoustic_speeds(ISO, RHO, mat, Q)[0] * math.pi
        expected = np.roots([1.0, lam * T, k * k])
        s = waves.modes(mat, ISO, RHO, T, Q, temperature="prescribed")
        for root in expected:
            assert np.min(np.abs(s - root)) < 1e-5 * abs(root)


def standing_wave(mat, u, T, comp=1, per_period=100, periods=1.5, V=1e-4, nx=32):
    """FEM strip [0, 1] x [0, 1/16], walls at x = 0, 1, periodic in y, inertial, T_g prescribed;
    initial velocity V sin(pi x) along ``comp``. Returns (t, modal amplitude) and omega_0."""
    H = 1 / 16
    dom = box(MPI.COMM_WORLD, [1.0, H], [nx, 2])
    per = Periodic(lambda x: np.isclose(x[1], H), lambda x: np.vstack([x[0], x[1] - H, x[2]]))
    opts = DynamicOptions(
        inertia=True, temperature="prescribed", T_prescribed=T, lagrangian=False, verbose=False
    )
    pb = DynamicProblem(
        dom, mat, UniformState(u, RHO, T), [Support("x0"), Support("x1")], constraints=[per], options=opts
    )

    def v0(x):
        out = np.zeros((2, x.shape[1]))
        out[comp] = V * np.sin(math.pi * x[0])
        return out

    pb.set_velocity(v0)
    x = ufl.SpatialCoordinate(dom.mesh)
    amplitude = pb.z.sub(0)[comp] * ufl.sin(math.pi * x[0]) * 2 / H / V
    omega = waves.acoustic_speeds(u, RHO, mat, Q)[2 if comp == 0 else 0] * math.pi
    rec = [(0.0, pb.integral(amplitude))]
    r = run(
        pb,
        periods * 2 * math.pi / omega,
        2 * math.pi / omega / per_period,
        fixed=True,
        on_step=lambda p: rec.append((p.t, p.integral(amplitude))),
    )
    assert r.status == "ok"
    t, a = np.array(rec).T
    return t, a


def zero_crossings(t, a):
    return np.array(
        [
            t[i] - a[i] * (t[i + 1] - t[i]) / (a[i + 1] - a[i])
            for i in range(len(a) - 1)
            if a[i] * a[i + 1] < 0
        ]
    )


def test_fem_standing_shear_wave_at_zero_temperature():
    """T_g = 0 (the h -> infinity limit: pure elasticity) in a uniaxially strained state: the FEM
    shear wave oscillates at c_qs q, undamped."""
    u = np.diag([-0.5 * D, -0.25 * D, -0.25 * D])
    t, a = standing_wave(MAT, u, 0.0, per_period=200)
    zc = zero_crossings(t, a)
    omega = math.pi / np.mean(np.diff(zc))
    assert omega == pytest.approx(waves.acoustic_speeds(u, RHO, MAT, Q)[0] * math.pi, rel=1e-3)
    assert np.abs(a).max() == pytest.approx(1.0, rel=2e-3) and abs(a[-1] + 1) < 3e-3  # not damped


@pytest.mark.parametrize("alpha1_bar", [0.0, 88.0])
def test_fem_damped_shear_wave_follows_the_plane_wave_analysis(alpha1_bar):
    """T_g = 1 /s (lambda T_g = 175 /s, alpha = 0.75): strongly damped shear wave. The base
    state must be stationary, so lambda1 -> 0 here (otherwise Delta relaxes at lambda1 T_g and
    the wave speed drifts). a(t) = e^{-g t}(cos w t + g/w sin w t) with s = -g +- i w from
    waves.modes: the closed-form telegraph for alpha1 = 0, the alpha1 P_Delta u* stiffening else."""
    mat = with_transport(alpha1_bar=alpha1_bar, lambda1=1e-9)
    T = 1.0
    s = waves.modes(mat, ISO, RHO, T, Q, temperature="prescribed")
    osc = s[np.abs(s.imag) > 1]
    sm = osc[np.argmin(np.abs(osc.imag))]
    g, w = -sm.real, abs(sm.imag)
    t, a = standing_wave(mat, ISO, T)
    ref = np.exp(-g * t) * (np.cos(w * t) + g / w * np.sin(w * t))
    assert np.abs(a - ref).max() < 3e-3
    assert g == pytest.approx(0.5 * law.relaxation_rates(RHO, mat)[0] * T, rel=2e-4)  # + eta q^2/2rho


def triaxial_state(mat, rho0, strain=1e-3):
    """(state, strain rate) of drained compression (p0 = 100 kPa, 1e-3 /s) at ``strain``."""
    from gsh_fem.homogeneous.element_test import ElementState
    from gsh_fem.homogeneous.soil_tests import drained_triaxial

    c = drained_triaxial(mat, rho0, 1e5, 1e-3, strain)
    return ElementState(c["u"][-1], c["rho"][-1], c["T_g"][-1]), c["rate"][-1]


def test_quasi_static_uniform_triaxial_states_stable_up_to_1570_ill_posed_beyond():
    """Plane-wave stability of drained triaxial compression (0.1% strain): rho0 = 1570 decays at
    every |q|; rho0 = 1580 grows at ~1e3 /s already at the sample scale and like kappa q^2 at
    short wavelengths (anti-diffusion: no mesh converges). The coupling that drives it is the
    softening alpha(T_g): with T_alpha -> 0 (alpha independent of T_g) 1580 is stable, with the
    earlier T_alpha = 1e-5 /s 1570 was not (the reason for the default 3e-6)."""
    s, v = triaxial_state(MAT, 1570.0)
    for q in (1.0, 1e4):
        assert waves.max_growth(MAT, s.u, s.rho, s.T_g, v, q)[0] < 0
    s, v = triaxial_state(MAT, 1580.0)
    g1, g3, g4 = (waves.max_growth(MAT, s.u, s.rho, s.T_g, v, q)[0] for q in (1.0, 1e3, 1e4))
    assert g1 > 1e4 * 1e-3  # far faster than the deformation (strain rate 1e-3 /s)
    assert g4 - g1 == pytest.approx(100 * (g3 - g1), rel=0.05)  # the excess grows like q^2
    flat = with_transport(T_alpha=1e-9)
    s, v = triaxial_state(flat, 1580.0)
    assert waves.max_growth(flat, s.u, s.rho, s.T_g, v, 1e4)[0] < 0
    earlier = with_transport(T_alpha=1e-5)
    s, v = triaxial_state(earlier, 1570.0)
    assert waves.max_growth(earlier, s.u, s.rho, s.T_g, v, 1.0)[0] > 10.0


def test_inertial_short_waves_are_anti_damped_by_temperature_diffusion():
    """With inertia, a shearing state (rho0 = 1540) has longitudinal waves whose amplitude grows
    like kappa q^2: heating softens (d alpha/d T_g > 0), and T_g diffusion lags the compression.
    No growth without diffusion or without the T_g dependence of alpha."""
    s, v = triaxial_state(MAT, 1540.0)
    g3, g4 = (waves.max_growth(MAT, s.u, s.rho, s.T_g, v, q, inertia=True)[0] for q in (1e3, 1e4))
    assert g3 > 0 and 80 < g4 / g3 < 130  # ~ q^2
    for mat in (with_transport(kappa1=1e-12), with_transport(T_alpha=1e-9)):
        s, v = triaxial_state(mat, 1540.0)
        assert waves.max_growth(mat, s.u, s.rho, s.T_g, v, 1e4, inertia=True)[0] < 0


def test_gradient_energy_makes_elastic_waves_dispersive():
    """T_g = 0 with the gradient energy [GSE3]: w_g = K_g/2 |grad u|^2 with K_g = l_g^2 2 A
    sqrt(Delta) adds K_g q^2/(2 rho) = c_s^2 l_g^2 q^2 to the c^2 of the shear waves (u_xy =
    i q v_y/2s) and twice that to the longitudinal one (u_xx = i q v_x/s): omega^2 = omega_0^2 +
    (1, 1, 2) c_s^2 l_g^2 q^4 about the local law's waves (the longitudinal one with the
    density's d pi/d rho); at q l_g << 1 the waves of the local law."""
    mat = MAT.with_(d=5e-4, gradient_length=4.0)
    c_s = waves.acoustic_speeds(ISO, RHO, mat, [1.0, 0.0, 0.0])[0]
    for qn in (1.0, 500.0, 2000.0):  # q l_g = 0.002, 1, 4
        q = [qn, 0.0, 0.0]
        s0 = waves.modes(mat, ISO, RHO, 0.0, q, temperature="prescribed")
        s = waves.modes(mat, ISO, RHO, 0.0, q, temperature="prescribed", gradient=True)
        omega0, omega = (np.sort(np.abs(x.imag))[-6:][::2] for x in (s0, s))  # one of each +- pair
        expect = np.sqrt(omega0**2 + np.array([1, 1, 2]) * c_s**2 * mat.gradient_length_m**2 * qn**4)
        np.testing.assert_allclose(omega, expect, rtol=1e-6)
        assert np.abs(s.real).max() < 1e-6 * omega.max()


@pytest.mark.parametrize("rho0", [1578.0, 1598.0])
def test_gradient_energy_bounds_the_growth_of_ill_posed_states(rho0):
    """The seed's dense states (drained triaxial at 0.1%, rho0 >= 1578) are ill-posed: with
    inertia the growth rate rises without bound with |q|. The gradient energy cuts it off: every
    wave shorter than 2 pi/q_c decays, q_c l_g is a property of the state (the same for l_g =
    1 and 4 grain diameters, 5.1 at 1578 and 60 at 1598), and the largest growth rate falls
    roughly as 1/l_g. The regularisation leaves long waves alone (|q| l_g << 1)."""
    s, v = triaxial_state(MAT, rho0)
    g5, g6 = (waves.max_growth(MAT, s.u, s.rho, s.T_g, v, q, inertia=True, angles=10)[0] for q in (1e5, 1e6))
    assert g6 > 3 * g5 > 0  # no bound without a length
    cut = {}
    for lg in (1.0, 4.0):
        mat = MAT.with_(d=5e-4, gradient_length=lg)
        cut[lg] = waves.gradient_cutoff(mat, s.u, s.rho, s.T_g, v)
        assert 0 < cut[lg]["q_cutoff_per_m"] < 100 / mat.gradient_length_m
        g_long = [
            waves.max_growth(m, s.u, s.rho, s.T_g, v, 1.0, inertia=True, angles=10, gradient=m is mat)[0]
            for m in (MAT, mat)
        ]
        assert g_long[1] == pytest.approx(g_long[0], rel=1e-4)
    assert cut[4.0]["q_cutoff_times_l_g"] == pytest.approx(cut[1.0]["q_cutoff_times_l_g"], rel=0.02)
    assert 3.0 < cut[1.0]["max_growth_per_s"] / cut[4.0]["max_growth_per_s"] < 5.0


def test_bad_input_is_refused():
    from gsh_fem.errors import InputError

    with pytest.raises(InputError, match="3-vector"):
        waves.modes(MAT, ISO, RHO, 0.0, [1.0, 0.0])
    with pytest.raises(InputError, match="temperature"):
        waves.modes(MAT, ISO, RHO, 0.0, Q, temperature="hot")
    with pytest.raises(InputError, match="rho_cp"):
        waves.modes(MAT, ISO, 1650.0, 0.0, Q)
    with pytest.raises(InputError, match="gradient_length"):
        waves.modes(MAT, ISO, RHO, 0.0, Q, gradient=True)


def test_the_dense_plane_strain_path_amplifies_perturbations_per_strain_not_per_time(mat):
    """``path_amplification`` along the biaxial sample's uniform path (1570, 100 kPa, plane
    strain, gradient energies): nothing grows until the path first turns unstable (between 0.2
    and 0.5%; 0.31% here), and ln A is a function of the strain alone: ten times the rate
    gives the same ln A at 5% to 0.6% (0.44% here; hypoplastic: every growth rate scales with
    the loading rate). So the band's late onset in strain (docs/dynamics.md) holds at any slow
    rate, and a deeper seed can only bring it forward by ln(seed ratio) e-folds."""
    from gsh_fem.errors import InputError
    from gsh_fem.homogeneous import soil_tests

    lam, at = 11.3e-3, 0.05
    ln_a = {}
    for rate in (1e-3, 1e-2):
        path = soil_tests.drained_triaxial(mat, 1570.0, 1e5, rate, 0.08, plane_strain=True)
        a = waves.path_amplification(mat, path, lam, angles=19)
        eps = path["axial_strain"]
        assert a[eps < 0.002].max() == 0.0 and a[eps < 0.005].max() > 0.0
        assert a[-1] > 2.0  # several e-folds by 8%
        ln_a[rate] = float(np.interp(at, eps, a))
    assert ln_a[1e-2] == pytest.approx(ln_a[1e-3], rel=6e-3)
    with pytest.raises(InputError, match="wavelength -1 must be > 0"):
        waves.path_amplification(mat, path, -1)
