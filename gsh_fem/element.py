"""Uniform element tests: the GSH balance equations for a homogeneous state, no mesh.

State: the elastic strain tensor u (six components), the density rho and the granular
temperature T_g. Each of the six strain-rate components v_ij (tension positive) is either
given (rate control) or free, fixed by a condition on the same component of the total stress
(stress control) or of the elastic strain (strain control). Equations (GSH_REFERENCE.md,
"Balance equations", uniform fields):

    d_t Delta = -(1 - alpha) v_ll + alpha1 u*:v* - lambda1 T_g Delta          [2c-7xx]
    d_t u*    =  (1 - alpha) v*   - lambda T_g u*                             [2c-8]
    d_t rho   = -rho v_ll                                                      [2c-1]
    d_t(b rho T_g) + b rho T_g v_ll = eta1 v_s^2 + zeta1 v_ll^2 - gamma0 T_g - gamma1 T_g^2 + eta1 v_T^2
    sigma = (1 - alpha) pi + P_T I - zeta_g v_ll I - alpha1 P_Delta u* - eta_g v*     [2c-2]

Time stepping: variable-step BDF2 (started by backward Euler; both stable for relaxation rates
lambda T_g dt >> 1) solved by Newton with a finite-difference Jacobian on the state and the
free rates together; the local error is estimated from the predictor-corrector difference as
in the FEM stepper (stepping.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from gsh_fem import bdf
from gsh_fem.errors import InputError
from gsh_fem.material import law, pointwise
from gsh_fem.material.parameters import Material

VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
Control = tuple[str, float | Callable[[float], float]]  # ("rate" | "stress" | "strain", value)


def tensor(c: np.ndarray) -> np.ndarray:
    t = np.zeros((3, 3))
    for k, (i, j) in enumerate(VOIGT):
        t[i, j] = t[j, i] = c[k]
    return t


def voigt(t: np.ndarray) -> np.ndarray:
    return np.array([t[i, j] for i, j in VOIGT])


@dataclass
class ElementState:
    u: np.ndarray  # elastic strain (3, 3), tension positive
    rho: float
    T_g: float

    def copy(self) -> ElementState:
        return ElementState(self.u.copy(), self.rho, self.T_g)


@dataclass
class ElementTest:
    """A homogeneous sample under mixed control. ``controls``: six entries in Voigt order
    (11, 22, 33, 23, 13, 12), each ("rate", v) or ("stress", sigma) or ("strain", u), values
    constant or functions of time. ``v_T`` is the ambient agitation as an equivalent shear rate."""

    mat: Material
    controls: list[Control]
    v_T: float = 0.0
    rtol: float = 1e-5
    history: list[dict] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.mat.require("b0", "a", "transport")
        if len(self.controls) != 6:
            raise InputError("an element test needs six controls (Voigt order 11, 22, 33, 23, 13, 12)")
        for kind, _ in self.controls:
            if kind not in ("rate", "stress", "strain"):
                raise InputError(f"control kind '{kind}' must be 'rate', 'stress' or 'strain'")
        self.free = [k for k, (kind, _) in enumerate(self.controls) if kind != "rate"]

    # --- constitutive evaluation ---------------------------------------------------------------
    def _value(self, k: int, t: float) -> float:
        v = self.controls[k][1]
        return float(v(t)) if callable(v) else float(v)

    def rates(self, w: np.ndarray, t: float) -> np.ndarray:
        """Strain-rate tensor from the given components and the free ones w."""
        c = np.array([self._value(k, t) if self.controls[k][0] == "rate" else 0.0 for k in range(6)])
        c[self.free] = w
        return tensor(c)

    def stress(self, s: ElementState, v: np.ndarray) -> np.ndarray:
        """Total stress [2c-2] (compression positive)."""
        m, rho, T = self.mat, s.rho, max(s.T_g, 0.0)
        pi = pointwise.stress(s.u, rho, m)
        P_D = np.trace(pi) / 3
        a, a1 = law.softening(rho, T, m)
        eta, zeta = law.viscosities(rho, T, m)
        ustar = s.u - np.trace(s.u) / 3 * np.eye(3)
        vstar = v - np.trace(v) / 3 * np.eye(3)
        PT = law.seismic_pressure(rho, T, m)
        return ((1 - a) * pi + (PT - zeta * np.trace(v)) * np.eye(3)
                - a1 * P_D * ustar - eta * vstar)

    def derivatives(self, s: ElementState, v: np.ndarray) -> tuple[np.ndarray, float, float]:
        """(d_t u, d_t rho, d_t s_g) at a state and rate, s_g = b rho T_g."""
        m, rho, T = self.mat, s.rho, max(s.T_g, 0.0)
        a, a1 = law.softening(rho, T, m)
        lam, lam1 = law.relaxation_rates(rho, m)
        Delta = -np.trace(s.u)
        ustar = s.u + Delta / 3 * np.eye(3)
        vll = np.trace(v)
        vstar = v - vll / 3 * np.eye(3)
        dDelta = -(1 - a) * vll + a1 * np.sum(ustar * vstar) - lam1 * T * Delta
        dustar = (1 - a) * vstar - lam * T * ustar
        du = dustar - dDelta / 3 * np.eye(3)
        drho = -rho * vll
        eta1, _ = law.eta1_gamma1(rho, m)
        t = m.transport
        zeta1 = t.zeta1 * ((m.rho_cp - rho) / (m.rho_cp - t.rho_ref)) ** t.n_zeta1
        vs2 = np.sum(vstar * vstar)
        b = law.b_of_rho(rho, m)
        ds = (eta1 * (vs2 + self.v_T**2) + zeta1 * vll**2 - law.temperature_relaxation(rho, T, m) * T
              - b * rho * T * vll)
        return du, drho, ds

    # --- one implicit step ---------------------------------------------------------------------
    def _pack(self, s: ElementState, w: np.ndarray) -> np.ndarray:
        return np.r_[voigt(s.u), s.rho, s.T_g, w]

    def _unpack(self, z: np.ndarray) -> tuple[ElementState, np.ndarray]:
        return ElementState(tensor(z[:6]), float(z[6]), float(z[7])), z[8:]

    def _residual(self, z: np.ndarray, past: list[np.ndarray], a: tuple[float, float, float],
                  t1: float, dt: float) -> np.ndarray:
        """BDF residual a0 y + a1 y_n + a2 y_nm1 - dt f(y) for y = (u, rho, s_g = b rho T_g),
        and the control conditions on the free rates."""
        s, w = self._unpack(z)
        v = self.rates(w, t1)
        du, drho, dsg = self.derivatives(s, v)
        hist = [self._unpack(p)[0] for p in past]
        coef = (a[1], a[2])[: len(hist)]

        def bdf(value, olds):
            return a[0] * value + sum(c * o for c, o in zip(coef, olds, strict=True))

        sg = lambda st: law.b_of_rho(st.rho, self.mat) * st.rho * st.T_g  # noqa: E731
        r_u = voigt(bdf(s.u, [h.u for h in hist]) - dt * du)
        r_rho = (bdf(s.rho, [h.rho for h in hist]) - dt * drho) / hist[0].rho
        r_s = bdf(sg(s), [sg(h) for h in hist]) - dt * dsg
        sig = None
        r_c = []
        for k in self.free:
            kind = self.controls[k][0]
            i, j = VOIGT[k]
            if kind == "stress":
                sig = self.stress(s, v) if sig is None else sig
                r_c.append((sig[i, j] - self._value(k, t1)) / self._stress_scale)
            else:
                r_c.append((s.u[i, j] - self._value(k, t1)) / self._strain_scale)
        return np.r_[r_u / self._strain_scale, r_rho, r_s / self._entropy_scale, r_c]

    def _jacobian(self, z: np.ndarray, r: np.ndarray, *args) -> np.ndarray:
        J = np.empty((len(r), len(z)))
        for c in range(len(z)):
            h = 1e-7 * max(abs(z[c]), self._z_scale[c])
            zc = z.copy()
            zc[c] += h
            J[:, c] = (self._residual(zc, *args) - r) / h
        return J

    def _solve(self, z: np.ndarray, past: list[np.ndarray], a: tuple[float, float, float],
               t1: float, dt: float) -> np.ndarray:
        """Newton from the predictor z; reuses the last Jacobian (refreshed when it stalls)."""
        args = (past, a, t1, dt)
        fresh = False
        prev = np.inf
        for it in range(40):
            try:
                with np.errstate(all="raise"):
                    r = self._residual(z, *args)
            except (FloatingPointError, OverflowError, ZeroDivisionError):
                raise RuntimeError(f"element test: state out of range at t = {t1:.4g}") from None
            norm = float(np.max(np.abs(r)))
            if not np.isfinite(norm):
                raise RuntimeError(f"element test: non-finite residual at t = {t1:.4g}")
            if norm < 1e-11:
                return z
            if self._J is None or (not fresh and (norm > 0.2 * prev or it >= 6)):
                self._J, fresh = self._jacobian(z, r, *args), True
            prev = norm
            dz = np.linalg.solve(self._J, -r)
            z = z + dz
            z[7] = max(z[7], 0.0)  # T_g >= 0
            z[6] = min(max(z[6], self.mat.rho_lp * 0.5), self.mat.rho_cp * (1 - 1e-12))  # rho < rho_cp
            if np.max(np.abs(dz) / self._z_scale) < 1e-12:
                return z
        raise RuntimeError(f"element test: Newton did not converge at t = {t1:.4g} (dt = {dt:.3g})")

    def _step(self, s0: ElementState, w0: np.ndarray, t0: float,
              dt: float) -> tuple[ElementState, np.ndarray]:
        """One backward-Euler step (kept for step-by-step comparisons with the FEM)."""
        z0 = self._pack(s0, w0)
        return self._unpack(self._solve(z0.copy(), [z0], (1.0, -1.0, 0.0), t0 + dt, dt))

    def _scaled(self, d: np.ndarray, z: np.ndarray) -> float:
        scale = np.maximum(np.abs(z[:8]), self._z_scale[:8])  # relative, floored by the scales
        scale[:6] = max(float(np.max(np.abs(z[:6]))), self._z_scale[0])  # strain: one scale
        return float(np.max(np.abs(d[:8]) / scale))

    # --- integration ---------------------------------------------------------------------------
    def run(self, s: ElementState, t_end: float, dt0: float, record: Callable | None = None,
            max_steps: int = 200000) -> ElementState:
        """Integrate to t_end by variable-step BDF2 (L-stable start by backward Euler, the
        first step checked by halving) with the predictor-corrector error estimate of the FEM
        stepper (stepping.py): local error <= rtol of the state scale. ``record(t, state,
        rates, stress)`` is called after every accepted step."""
        D0 = max(abs(np.trace(s.u)), 1e-6)
        self._strain_scale = D0
        self._stress_scale = float(law.B_of_rho(s.rho, self.mat)) * D0**1.5
        self._entropy_scale = max(law.b_of_rho(s.rho, self.mat) * s.rho * max(s.T_g, 1e-3), 1e-300)
        rate_scale = max([abs(self._value(k, 0.0)) for k in range(6) if self.controls[k][0] == "rate"]
                         + [1e-6])
        self._z_scale = np.r_[np.full(6, D0), s.rho, max(s.T_g, 1e-3), np.full(len(self.free), rate_scale)]
        self._J = None
        self.steps = 0
        past = [(0.0, self._pack(s, np.zeros(len(self.free))))]  # accepted (t, z), newest first
        t, dt = 0.0, dt0
        for _ in range(max_steps):
            if t >= t_end * (1 - 1e-12):
                break
            dt = min(dt, t_end - t)
            try:
                z, err, order = self._attempt(past, t, dt)
            except RuntimeError:
                self._J = None
                dt /= 4  # a failed step is retried smaller
                if dt < 1e-14 * max(t_end, 1.0):
                    raise
                continue
            if err <= self.rtol:
                if len(past) == 1:  # the first step was taken as two halves
                    past.insert(0, (t + dt / 2, self._half))
                t += dt
                past.insert(0, (t, z))
                del past[3:]
                self.steps += 1
                if record is not None:
                    st, w = self._unpack(z)
                    v = self.rates(w, t)
                    record(t, st, v, self.stress(st, v))
            dt *= min(2.0, max(0.2, 0.9 * (self.rtol / max(err, 1e-300)) ** (1.0 / (order + 1))))
        else:
            raise RuntimeError(f"element test: {max_steps} steps did not reach t = {t_end}")
        return self._unpack(past[0][1])[0]

    def _attempt(self, past: list[tuple[float, np.ndarray]], t: float,
                 dt: float) -> tuple[np.ndarray, float, int]:
        """(new z, error estimate, order) of one step of size dt from the accepted history."""
        t1 = t + dt
        if len(past) == 1:  # no history: whole step against two halves (backward Euler)
            z0 = past[0][1]
            be = (1.0, -1.0, 0.0)
            full = self._solve(z0.copy(), [z0], be, t1, dt)
            half = self._solve(z0.copy(), [z0], be, t + dt / 2, dt / 2)
            two = self._solve(half.copy(), [half], be, t1, dt / 2)
            self._half = half
            return two, self._scaled(two - full, two), 1
        pts = past[:3]
        pred = bdf.extrapolate(pts, t1)
        a = bdf.coefficients(dt, past[0][0] - past[1][0])
        z = self._solve(pred.copy(), [past[0][1], past[1][1]], a, t1, dt)
        C = bdf.error_constant(2, len(pts), dt, past[0][0] - past[1][0])
        return z, C * self._scaled(z - pred, z), 2


def drained_triaxial(mat: Material, rho0: float, p0: float, rate: float, eps_end: float,
                     extension: bool = False, rtol: float = 1e-4,
                     plane_strain: bool = False) -> dict[str, np.ndarray]:
    """Drained triaxial compression (or extension) at lateral stress p0 and axial strain rate
    ``rate`` (> 0), from a sample already shearing at that rate (T_g = law.triaxial_T_g,
    elastic strain isotropic with total stress p0). ``plane_strain``: no strain rate along x2
    and no stress control there (the plane-strain test of problems/triaxial.py --dim 2, whose
    axial direction is x1 here). Returns curves against the axial strain (compression > 0)."""
    T0 = law.triaxial_T_g(rho0, rate, mat)
    D0 = law.isotropic_compression(rho0, p0, T0, mat)
    axial = rate if extension else -rate
    second = ("rate", 0.0) if plane_strain else ("stress", p0)
    test = ElementTest(mat, [("stress", p0), second, ("rate", axial),
                             ("rate", 0.0), ("rate", 0.0), ("rate", 0.0)], rtol=rtol)
    rec: list[tuple] = []
    test.run(ElementState(-D0 / 3 * np.eye(3), rho0, T0), eps_end / rate, 1e-3 * eps_end / rate,
             record=lambda t, s, v, sig: rec.append((t, s.rho, sig[2, 2], sig[0, 0], sig[1, 1], s.T_g)))
    t, rho, s_ax, s_lat, s_2, T = (np.array(c) for c in zip(*rec, strict=True))
    p = (s_ax + s_lat + s_2) / 3
    return {"axial_strain": rate * t, "rho": rho, "q": s_ax - s_lat, "p": p, "T_g": T,
            "volumetric_strain": np.log(rho / rho0), "void_ratio": mat.rho_g / rho - 1,
            "steps": np.array(test.steps)}
