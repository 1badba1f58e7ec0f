"""The compiled law of a uniform state (material/uniform_kernel.py) and the element test's C
integrator (homogeneous/element_run.c) against the NumPy law and the Python integrator."""

import math

import numpy as np
import pytest

from gsh_fem.homogeneous import soil_tests
from gsh_fem.homogeneous.element_test import RUN_C, ControlLostError, ElementState, ElementTest, voigt
from gsh_fem.material import load_material, uniform_kernel

MAT = load_material()
SEED = load_material("glass_beads_seed")
LOOSE = load_material("glass_beads_loose_bound")
LAW = uniform_kernel.load(MAT, 0.3, (RUN_C,))
pytestmark = pytest.mark.skipif(LAW is None, reason="no C compiler: the element test runs on NumPy")


def random_state(rng, Delta=2e-4, T=0.3):
    u = -Delta / 3 * np.eye(3) + 0.3 * Delta * rng.standard_normal((3, 3))
    v = 1e-2 * rng.standard_normal((3, 3))
    return ElementState((u + u.T) / 2, 1400.0 + 150.0 * rng.random(), T * rng.random()), (v + v.T) / 2


@pytest.mark.parametrize(
    "mat",
    [MAT, SEED.with_(C_over_B=0.3, D1=0.02, D2=0.01, D3=0.01), LOOSE],
    ids=["default", "full", "loose_bound"],
)
def test_kernel_equals_the_numpy_law(mat):
    """Balance equations and total stress of the kernel = the NumPy expressions (the same
    functions of law.py, once through sympy and C) to round-off, with shear, rates and T_g,
    also for the full energy (third invariant and caps) and the loose bound of the critical line
    (densities 1400-1550 straddle its rho_l = 1440)."""
    rng = np.random.default_rng(1)
    compiled = ElementTest(mat, [("rate", 0.0)] * 6, v_T=0.05, kernel="compiled")
    numpy = ElementTest(mat, [("rate", 0.0)] * 6, v_T=0.05, kernel="python")
    for _ in range(20):
        s, v = random_state(rng)
        for a, b in zip(compiled.derivatives(s, v), numpy.derivatives(s, v), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-13 * np.max(np.abs(b)))
        sig = numpy.stress(s, v)
        np.testing.assert_allclose(compiled.stress(s, v), sig, rtol=1e-11, atol=1e-12 * np.abs(sig).max())


def test_kernel_jacobian_is_the_derivative_of_its_values():
    """The exact Jacobian (sympy) against central differences of the kernel's own values, in
    every column, at a sheared state; tension gives zero elastic stress; a density outside
    (rho_bar, rho_cp) is refused."""
    rng = np.random.default_rng(2)
    s, v = random_state(rng)
    x = np.r_[voigt(s.u), s.rho, 0.2, voigt(v)]
    J = LAW.evaluate(x).copy()[15:].reshape(15, 14)
    scale = np.r_[np.full(6, 2e-4), s.rho, 0.2, np.full(6, 1e-2)]
    for j in range(14):
        h = 1e-5 * scale[j]
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        fd = (LAW.evaluate(up)[:15].copy() - LAW.evaluate(down)[:15]) / (2 * h)
        np.testing.assert_allclose(
            J[:, j] * scale[j], fd * scale[j], rtol=0, atol=2e-7 * np.abs(J * scale).max(axis=1).max()
        )
    test = ElementTest(MAT, [("rate", 0.0)] * 6, kernel="compiled")
    stretched = ElementState(1e-4 * np.eye(3), 1500.0, 0.0)
    np.testing.assert_array_equal(test.stress(stretched, np.zeros((3, 3))), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="outside the law's domain"):
        test.stress(ElementState(-1e-4 * np.eye(3), MAT.rho_cp + 1.0, 0.0), np.zeros((3, 3)))


@pytest.mark.parametrize("rho0", [1440.0, 1560.0])
def test_compiled_run_is_the_python_run(rho0):
    """The C integrator takes the Python integrator's steps: the same number of steps and the
    same curve to the Newton tolerance (both are Newton-converged BDF2 on the same equations;
    the Jacobians differ: exact against finite differences)."""
    runs = {}
    for kernel in ("compiled", "python"):
        controls = soil_tests.triaxial_controls(1e5, 1e-3, False, False)
        start = soil_tests.shearing_start(MAT, rho0, 1e5, controls)
        test = ElementTest(MAT, controls, rtol=1e-4, kernel=kernel)
        test.run(start, 100.0, 0.1)
        runs[kernel] = test
    c, p = runs["compiled"], runs["python"]
    assert c.steps == p.steps > 20
    np.testing.assert_allclose(c.trajectory["t"], p.trajectory["t"], rtol=1e-7)
    np.testing.assert_allclose(c.trajectory["sigma"], p.trajectory["sigma"], rtol=0, atol=1e-6 * 1e5)
    np.testing.assert_allclose(c.trajectory["z"][:, 6], p.trajectory["z"][:, 6], rtol=1e-8)


def test_compiled_run_with_timed_controls_resumes_and_reports_loss():
    """Controls given as functions of time (a pressure ramp and back) reach the C integrator
    through the callback; a run returned in chunks of 7 steps is the run in one piece; a dense
    extension loses control at the same time in C and in Python."""
    curves = {}
    for kernel, rows in (("compiled", 4096), ("compiled", 7), ("python", 4096)):
        target = lambda t: 1e5 * 2.0 ** (t if t <= 1.0 else 2.0 - t)  # noqa: E731
        controls = [("stress", target)] * 3 + [("rate", 0.0)] * 3
        start = ElementState(
            -soil_tests.law.isotropic_compression(1500.0, 1e5, 0.0, MAT) / 3 * np.eye(3), 1500.0, 0.0
        )
        test = ElementTest(MAT, controls, rtol=1e-5, kernel=kernel, rows_per_call=rows)
        test.run(start, 2.0, 1e-4)
        curves[kernel, rows] = test.trajectory
    one, chunked, py = curves["compiled", 4096], curves["compiled", 7], curves["python", 4096]
    assert len(one["t"]) > 30
    for key in ("t", "z", "sigma"):
        np.testing.assert_array_equal(one[key], chunked[key])
    np.testing.assert_allclose(one["sigma"][:, 0], [target(t) for t in one["t"]], rtol=1e-8)
    np.testing.assert_allclose(one["z"][:, 6], py["z"][:, 6], rtol=1e-7)
    lost = {}
    for kernel in ("compiled", "python"):
        controls = soil_tests.triaxial_controls(1e5, 1e-3, True, False)
        start = soil_tests.shearing_start(SEED, 1570.0, 1e5, controls)
        with pytest.raises(ControlLostError, match="no strain rate keeps the controlled stress 11") as err:
            ElementTest(SEED, controls, rtol=1e-4, kernel=kernel).run(start, 50.0, 0.05)
        lost[kernel] = err.value.t
    assert math.isclose(lost["compiled"], lost["python"], rel_tol=1e-6)


def test_the_rate_of_the_controlled_stresses_agrees_on_both_paths():
    """The start state's ingredient (consistent_T_g): d/dt of the controlled lateral stresses,
    exact from the kernel's Jacobian, a central difference on NumPy; they agree to 1e-8 for
    zero, unit and small free rates, loose and dense."""
    controls = soil_tests.triaxial_controls(1e5, 1e-3, False, False)
    for rho in (1440.0, 1560.0):
        s = soil_tests.shearing_start(MAT, rho, 1e5, controls)
        c = ElementTest(MAT, controls, kernel="compiled")
        p = ElementTest(MAT, controls, kernel="python")
        for w in (np.zeros(2), np.array([1.0, 0.0]), np.array([3e-4, 3e-4])):
            a, b = c.rate_of_controlled(s, c.rates(w, 0.0)), p.rate_of_controlled(s, p.rates(w, 0.0))
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-8 * np.abs(a).max())
