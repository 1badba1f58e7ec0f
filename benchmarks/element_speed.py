"""Error against run time of the uniform element test: one drained triaxial curve (p0 = 100 kPa,
1e-3 /s, to 30% axial strain), loose (1440) and dense (1560), the scene's two samples.

For each tolerance rtol of the integrator the curve's error is the largest |q/p - q/p_ref| over
its own steps, the reference (rtol 1e-8, ~1000 steps) interpolated there; the time is the best
of five runs after a warm-up, start state (the consistent T_g) included. Three integrators:
- ``compiled``: the default, the C integrator on the compiled law with its exact Jacobian
  (``homogeneous/element_run.c``, ``material/uniform_kernel.py``);
- ``python``: the same algorithm in Python on the NumPy law, finite-difference Jacobians
  (``ElementTest(kernel="python")``, what every curve cost before);
- ``reference``: an independent naive implementation written here from the balance equations
  (fixed-step backward Euler, each step solved by ``scipy.optimize.root``): the cost of the
  obvious code, at the same error.

    python -m benchmarks.element_speed      -> results/benchmarks/element_speed.csv
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable

import numpy as np
from scipy.optimize import root

from benchmarks.common import RESULTS
from gsh_fem.homogeneous import soil_tests
from gsh_fem.homogeneous.element_test import ElementState, ElementTest
from gsh_fem.material import law, load_material, pointwise
from gsh_fem.material.parameters import Material

P0, RATE, EPS = 1e5, 1e-3, 0.3
T_END = EPS / RATE


def best_of(f: Callable[[], object], n: int = 5) -> float:
    best = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def curve(mat: Material, rho0: float, rtol: float, kernel: str) -> tuple[np.ndarray, np.ndarray, int]:
    """(axial strain, q/p, steps) of the package's element test."""
    controls = soil_tests.triaxial_controls(P0, RATE, False, False)
    start = soil_tests.shearing_start(mat, rho0, P0, controls)
    test = ElementTest(mat, controls, rtol=rtol, kernel=kernel)
    test.run(start, T_END, 1e-3 * T_END)
    s = test.trajectory["sigma"]
    p = s[:, :3].sum(axis=1) / 3
    return RATE * test.trajectory["t"], (s[:, 2] - s[:, 0]) / p, test.steps


def naive_curve(mat: Material, start: ElementState, steps: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Backward Euler with constant steps; unknowns (u 6, rho, T_g, lateral rate w); the
    lateral stresses held at P0, the axial rate given [2c-1, 2c-2, 2c-6, 2c-7xx, 2c-8]."""
    dt = T_END / steps
    I3 = np.eye(3)
    voigt = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))

    def unpack(y: np.ndarray) -> tuple[np.ndarray, float, float, np.ndarray]:
        u = np.zeros((3, 3))
        for k, (i, j) in enumerate(voigt):
            u[i, j] = u[j, i] = y[k]
        return u, y[6], max(y[7], 0.0), np.diag([y[8], y[8], -RATE])

    def balance(u: np.ndarray, rho: float, T: float, v: np.ndarray) -> tuple[np.ndarray, float, float]:
        a, a1 = law.softening(rho, T, mat)
        lam, lam1 = law.relaxation_rates(rho, mat)
        Delta = -np.trace(u)
        us, vll = u + Delta / 3 * I3, np.trace(v)
        vs = v - vll / 3 * I3
        dDelta = -(1 - a) * vll + a1 * np.sum(us * vs) - lam1 * T * Delta
        du = (1 - a) * vs - lam * T * us - dDelta / 3 * I3
        eta1, _ = law.eta1_gamma1(rho, mat)
        zeta1 = law.viscosities(rho, 1.0, mat)[1]
        b = law.b_of_rho(rho, mat)
        heat = eta1 * np.sum(vs * vs) + zeta1 * vll**2 - law.temperature_relaxation(rho, T, mat) * T
        return du, -rho * vll, heat - b * rho * T * vll

    def entropy(rho: float, T: float) -> float:
        return law.b_of_rho(rho, mat) * rho * T

    y = np.r_[[start.u[i, j] for i, j in voigt], start.rho, start.T_g, 0.0]
    D0 = -np.trace(start.u)
    s_scale = entropy(start.rho, max(start.T_g, 1e-3))
    eps, qp = [0.0], [0.0]
    for n in range(steps):
        u0, rho0, T0, _ = unpack(y)
        s0 = entropy(rho0, T0)

        def residual(x: np.ndarray, u0=u0, rho0=rho0, s0=s0) -> np.ndarray:
            u, rho, T, v = unpack(x)
            du, drho, ds = balance(u, rho, T, v)
            sig = pointwise.total_stress(u, rho, T, v, mat)
            r_u = [(u[i, j] - u0[i, j] - dt * du[i, j]) / D0 for i, j in voigt]
            r_rho = (rho - rho0 - dt * drho) / rho0
            r_s = (entropy(rho, T) - s0 - dt * ds) / s_scale
            return np.r_[r_u, r_rho, r_s, (sig[0, 0] - P0) / P0]

        y = root(residual, y, method="hybr", options={"xtol": 1e-12}).x
        u, rho, T, v = unpack(y)
        sig = pointwise.total_stress(u, rho, T, v, mat)
        eps.append(RATE * dt * (n + 1))
        qp.append((sig[2, 2] - sig[0, 0]) / (np.trace(sig) / 3))
    return np.array(eps), np.array(qp), steps


def main() -> None:
    mat = load_material()
    t0 = time.perf_counter()
    curve(mat, 1500.0, 1e-3, "compiled")
    print(f"warm-up (loading or compiling the law): {time.perf_counter() - t0:.2f} s")
    rows = []
    for rho in (1440.0, 1560.0):
        ref_eps, ref_qp, ref_steps = curve(mat, rho, 1e-8, "compiled")
        controls = soil_tests.triaxial_controls(P0, RATE, False, False)
        start = soil_tests.shearing_start(mat, rho, P0, controls)
        runs: list[tuple[str, float, Callable]] = []
        for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
            for kernel in ("compiled", "python"):
                runs.append((kernel, rtol, lambda r=rtol, k=kernel: curve(mat, rho, r, k)))
        for steps in (100, 300, 1000, 3000):
            runs.append(("reference", float(steps), lambda n=steps: naive_curve(mat, start, n)))
        for name, knob, f in runs:
            eps, qp, steps = f()
            err = float(np.max(np.abs(qp - np.interp(eps, ref_eps, ref_qp))))
            ms = 1e3 * best_of(f, 5 if name != "reference" else 1)
            rows.append(
                {
                    "rho0": rho,
                    "integrator": name,
                    "rtol_or_steps": knob,
                    "steps": steps,
                    "qp_error": err,
                    "ms": ms,
                }
            )
            print(f"rho0 {rho:.0f} {name:9s} {knob:8g}: {steps:5d} steps, q/p error {err:.2e}, {ms:8.1f} ms")
        print(f"  (reference curve: {ref_steps} steps at rtol 1e-8, q/p end {ref_qp[-1]:.5f})")
    RESULTS.mkdir(parents=True, exist_ok=True)
    with open(RESULTS / "element_speed.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
