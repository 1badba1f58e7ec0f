"""Uniform element tests: the GSH balance equations for a homogeneous state, no mesh.

State: the elastic strain tensor u (six components), the density rho and the granular
temperature T_g. Each of the six strain-rate components v_ij (tension positive) is either
given (rate control) or free, fixed by a condition on the same component of the total stress
(stress control) or of the elastic strain (strain control). Equations (docs/theory.md,
"Balance equations", uniform fields):

    d_t Delta = -(1 - alpha) v_ll + alpha1 u*:v* - lambda1 T_g Delta          [2c-7xx]
    d_t u*    =  (1 - alpha) v*   - lambda T_g u*                             [2c-8]
    d_t rho   = -rho v_ll                                                      [2c-1]
    d_t(b rho T_g) + b rho T_g v_ll = eta1 v_s^2 + zeta1 v_ll^2 - gamma0 T_g - gamma1 T_g^2 + eta1 v_T^2
    sigma = (1 - alpha) pi + P_T I - zeta_g v_ll I - alpha1 P_Delta u* - eta_g v*     [2c-2]

Time stepping: variable-step BDF2 (started by backward Euler; both stable for relaxation rates
lambda T_g dt >> 1) solved by Newton on the state and the free rates together; the local error
is estimated from the predictor-corrector difference as in the FEM stepper (stepping.py).
The law is evaluated by the compiled kernel (``material/uniform_kernel.py``: values and exact
Jacobian in one C call, a fresh Jacobian at every iteration) where a C compiler is found, else
(or with ``kernel="python"``) by NumPy with finite-difference Jacobians reused while Newton
converges fast; both give the same curves to the integration tolerance.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gsh_fem import bdf
from gsh_fem.errors import InputError
from gsh_fem.material import law, pointwise, uniform_kernel
from gsh_fem.material.parameters import Material

VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
_I = np.eye(3)
Control = tuple[str, float | Callable[[float], float]]  # ("rate" | "stress" | "strain", value)


_TO_TENSOR = np.array([0, 5, 4, 5, 1, 3, 4, 3, 2])  # Voigt index of each tensor entry
_ROWS, _COLS = (np.array(ix) for ix in zip(*VOIGT, strict=True))


def tensor(c: np.ndarray) -> np.ndarray:
    """Symmetric tensors (..., 3, 3) from their Voigt components (..., 6)."""
    a = np.asarray(c, dtype=float)
    return a[..., _TO_TENSOR].reshape(a.shape[:-1] + (3, 3))


def voigt(t: np.ndarray) -> np.ndarray:
    return t[_ROWS, _COLS]


RUN_C = Path(__file__).with_name("element_run.c")
_CONTROLS = ctypes.CFUNCTYPE(None, ctypes.c_double, ctypes.POINTER(ctypes.c_double))


def _c_runner(law_: uniform_kernel.UniformLaw) -> Any:
    fn = law_.library.gsh_element_run
    fn.argtypes = (
        *(ctypes.c_void_p,) * 3,
        _CONTROLS,
        ctypes.c_void_p,
        ctypes.c_void_p,
        ctypes.POINTER(ctypes.c_int),
    )
    fn.restype = ctypes.c_int
    return fn


class ControlLostError(RuntimeError):
    """No strain rate satisfies the stress/strain controls: the homogeneous test cannot go on."""

    def __init__(self, message: str, t: float) -> None:
        super().__init__(message)
        self.t = t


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
    controls: Sequence[Control]
    v_T: float = 0.0
    rtol: float = 1e-5
    dt_min: float = 1e-9  # relative to t_end: below it a failing step ends the run
    kernel: str = "auto"  # "compiled" (C, exact Jacobian), "python" (NumPy), "auto": compiled if possible
    rows_per_call: int = 4096  # accepted steps the compiled run returns per call (then resumes)
    _J: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.mat.require("b0", "a", "transport")
        if len(self.controls) != 6:
            raise InputError("an element test needs six controls (Voigt order 11, 22, 33, 23, 13, 12)")
        for kind, _ in self.controls:
            if kind not in ("rate", "stress", "strain"):
                raise InputError(f"control kind '{kind}' must be 'rate', 'stress' or 'strain'")
        if self.kernel not in ("auto", "compiled", "python"):
            raise InputError(f"kernel '{self.kernel}' must be 'auto', 'compiled' or 'python'")
        self.free = [k for k, (kind, _) in enumerate(self.controls) if kind != "rate"]
        self._law = None if self.kernel == "python" else uniform_kernel.load(self.mat, self.v_T, (RUN_C,))
        if self._law is None and self.kernel == "compiled":
            raise InputError("kernel 'compiled' needs a C compiler ($CC or cc) and GSH_UNIFORM_KERNEL unset")
        nz = 8 + len(self.free)
        # z = (u6, rho, T_g, free rates): its columns in the kernel's x = (u6, rho, T_g, v6)
        self._cols = np.r_[np.arange(8), 8 + np.array(self.free, dtype=int)]
        # control conditions read sigma_k (stress) or u_k (strain) from (sigma6, u6)
        self._src = np.array([k if self.controls[k][0] == "stress" else 6 + k for k in self.free], dtype=int)
        self._Eu = np.eye(6, nz)
        self._dy0 = np.eye(8, nz)
        self._at_t: tuple[float, np.ndarray, np.ndarray] | None = None

    # --- constitutive evaluation ---------------------------------------------------------------
    def _value(self, k: int, t: float) -> float:
        v = self.controls[k][1]
        return float(v(t)) if callable(v) else float(v)

    def rates(self, w: np.ndarray, t: float) -> np.ndarray:
        """Strain-rate tensor from the given components and the free ones w."""
        c = np.array([self._value(k, t) if self.controls[k][0] == "rate" else 0.0 for k in range(6)])
        c[self.free] = w
        return tensor(c)

    def _kernel(self, s: ElementState, v: np.ndarray, part: slice) -> np.ndarray:
        """The compiled law's outputs at (s, v); ValueError where ``part`` of them is not finite
        (outside the energy's domain, as ``pointwise.stress_one``)."""
        assert self._law is not None
        out = self._law.evaluate(np.concatenate((voigt(s.u), (s.rho, max(s.T_g, 0.0)), voigt(v))))
        if not np.all(np.isfinite(out[part])):
            raise ValueError(f"state outside the law's domain (rho = {s.rho}, T_g = {s.T_g})")
        return out

    def stress(self, s: ElementState, v: np.ndarray) -> np.ndarray:
        """Total stress [2c-2] (compression positive)."""
        if self._law is not None:
            return tensor(self._kernel(s, v, slice(8, 14))[8:14])
        return pointwise.total_stress(s.u, s.rho, s.T_g, v, self.mat)

    def derivatives(self, s: ElementState, v: np.ndarray) -> tuple[np.ndarray, float, float]:
        """(d_t u, d_t rho, d_t s_g) at a state and rate, s_g = b rho T_g."""
        if self._law is not None:
            out = self._kernel(s, v, slice(0, 8))
            return tensor(out[:6]), float(out[6]), float(out[7])
        return self._numpy_derivatives(s, v)

    def controlled(self, s: ElementState, v: np.ndarray) -> np.ndarray:
        """The controlled quantities of the free components: stress or elastic strain."""
        sig = self.stress(s, v)
        return np.array(
            [sig[VOIGT[k]] if self.controls[k][0] == "stress" else s.u[VOIGT[k]] for k in self.free]
        )

    def rate_of_controlled(self, s: ElementState, v: np.ndarray) -> np.ndarray:
        """Time derivative of ``controlled`` as the state evolves at the rate v with T_g held:
        exact (the kernel's Jacobian) when compiled, else a central difference in time over a
        strain change of 1e-6 of the strain (to about 1e-10 of the compiled one)."""
        if self._law is not None:
            out = self._kernel(s, v, slice(0, 14))
            f = out[:7].copy()
            dsig = self._law.jacobian[8:14, :7] @ f
            return np.concatenate((dsig, f[:6]))[self._src]
        du, drho, _ = self.derivatives(s, v)
        h = 1e-6 * max(float(np.abs(s.u).max()), 1e-12) / max(float(np.abs(du).max()), 1e-300)
        ahead = ElementState(s.u + h * du, s.rho + h * drho, s.T_g)
        behind = ElementState(s.u - h * du, s.rho - h * drho, s.T_g)
        return (self.controlled(ahead, v) - self.controlled(behind, v)) / (2 * h)

    def _numpy_derivatives(self, s: ElementState, v: np.ndarray) -> tuple[np.ndarray, float, float]:
        m, rho, T = self.mat, s.rho, max(s.T_g, 0.0)
        a, a1 = law.softening(rho, T, m)
        lam, lam1 = law.relaxation_rates(rho, m)
        Delta = -(s.u[0, 0] + s.u[1, 1] + s.u[2, 2])
        ustar = s.u + Delta / 3 * _I
        vll = v[0, 0] + v[1, 1] + v[2, 2]
        vstar = v - vll / 3 * _I
        dDelta = -(1 - a) * vll + a1 * float(np.vdot(ustar, vstar)) - lam1 * T * Delta
        dustar = (1 - a) * vstar - lam * T * ustar
        du = dustar - dDelta / 3 * _I
        drho = -rho * vll
        eta1, _ = law.eta1_gamma1(rho, m)
        t = m.require_transport()
        zeta1 = t.zeta1 * ((m.rho_cp - rho) / (m.rho_cp - t.rho_ref)) ** t.n_zeta1
        vs2 = float(np.vdot(vstar, vstar))
        b = law.b_of_rho(rho, m)
        ds = (
            eta1 * (vs2 + self.v_T**2)
            + zeta1 * vll**2
            - law.temperature_relaxation(rho, T, m) * T
            - b * rho * T * vll
        )
        return du, drho, ds

    # --- one implicit step ---------------------------------------------------------------------
    def _pack(self, s: ElementState, w: np.ndarray) -> np.ndarray:
        return np.concatenate((voigt(s.u), (s.rho, s.T_g), w))

    def _unpack(self, z: np.ndarray) -> tuple[ElementState, np.ndarray]:
        return ElementState(tensor(z[:6]), float(z[6]), float(z[7])), z[8:]

    def _balanced(self, z: np.ndarray) -> np.ndarray:
        """The balanced quantities y = (u in Voigt order, rho, s_g = b rho T_g) of a packed z."""
        s_g = law.b_of_rho(z[6], self.mat) * z[6] * z[7]
        return np.concatenate((z[:7], (s_g,)))

    def _controls_at(self, t1: float) -> tuple[np.ndarray, np.ndarray]:
        """(the given rates in Voigt order with zeros where free, the free controls' targets)."""
        if self._at_t is None or self._at_t[0] != t1:
            given = np.array([self._value(k, t1) if self.controls[k][0] == "rate" else 0.0 for k in range(6)])
            self._at_t = (t1, given, np.array([self._value(k, t1) for k in self.free]))
        return self._at_t[1], self._at_t[2]

    def _compiled_parts(self, z: np.ndarray, t1: float) -> tuple[np.ndarray, ...]:
        """(y, f, c) as ``_parts`` and their exact derivatives (dy, df, dc) in z, from one call
        of the compiled law."""
        assert self._law is not None
        given, targets = self._controls_at(t1)
        x = np.concatenate((z[:8], given))
        x[self._cols[8:]] = z[8:]
        out = self._law.evaluate(x)
        Jz = self._law.jacobian[:, self._cols]
        y = np.concatenate((z[:7], out[14:15]))
        scale = self._control_scale
        c = (np.concatenate((out[8:14], z[:6]))[self._src] - targets) * scale
        dy = self._dy0.copy()
        dy[7] = Jz[14]
        dc = np.vstack((Jz[8:14], self._Eu))[self._src] * scale[:, None]
        return y, out[:8].copy(), c, dy, Jz[:8], dc

    def _parts(self, z: np.ndarray, t1: float) -> tuple[np.ndarray, ...]:
        """(y, f, c) at z: the balanced quantities, their time derivatives f(y) and the
        control conditions on the free rates (scaled); compiled, also their derivatives."""
        if self._law is not None:
            return self._compiled_parts(z, t1)
        s, w = self._unpack(z)
        v = self.rates(w, t1)
        du, drho, dsg = self.derivatives(s, v)
        sig = None
        c = np.empty(len(self.free))
        for n, k in enumerate(self.free):
            i, j = VOIGT[k]
            if self.controls[k][0] == "stress":
                sig = self.stress(s, v) if sig is None else sig
                c[n] = (sig[i, j] - self._value(k, t1)) / self._stress_scale
            else:
                c[n] = (s.u[i, j] - self._value(k, t1)) / self._strain_scale
        return self._balanced(z), np.concatenate((voigt(du), (drho, dsg))), c

    def _residual(self, parts: tuple, old: np.ndarray, a0: float, dt: float) -> np.ndarray:
        """BDF residual a0 y + old - dt f(y) (old = a1 y_n + a2 y_nm1), scaled, and the
        control conditions."""
        y, f, c = parts[:3]
        return np.concatenate(((a0 * y + old - dt * f) * self._residual_scale, c))

    def _jacobian(self, z: np.ndarray, parts: tuple, t1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Finite-difference derivatives of (y, f, c) in z: the Newton matrix for any (a0, dt)
        is assembled from them without new evaluations (see _matrix)."""
        y, f, c = parts
        dy, df, dc = (np.empty((len(x), len(z))) for x in parts)
        for k in range(len(z)):
            h = 1e-7 * max(abs(z[k]), self._z_scale[k])
            zk = z.copy()
            zk[k] += h
            yk, fk, ck = self._parts(zk, t1)
            dy[:, k], df[:, k], dc[:, k] = (yk - y) / h, (fk - f) / h, (ck - c) / h
        return dy, df, dc

    def _matrix(self, a0: float, dt: float) -> np.ndarray:
        assert self._J is not None
        dy, df, dc = self._J
        return np.vstack(((a0 * dy - dt * df) * self._residual_scale[:, None], dc))

    def _solve(
        self, z: np.ndarray, past: list[np.ndarray], a: tuple[float, float, float], t1: float, dt: float
    ) -> np.ndarray:
        """Newton from the predictor z; reuses the last derivatives (refreshed when it stalls)."""
        old = np.asarray(sum(c * self._balanced(p) for c, p in zip(a[1 : 1 + len(past)], past, strict=True)))
        self._residual_scale = np.r_[
            np.full(6, 1 / self._strain_scale), 1 / past[0][6], 1 / self._entropy_scale
        ]

        def evaluate(zt: np.ndarray) -> tuple[tuple, np.ndarray, float] | None:
            """(parts, residual, norm) at zt, None where the state leaves the law's domain."""
            try:
                with np.errstate(all="raise"):
                    parts = self._parts(zt, t1)
                    r = self._residual(parts, old, a[0], dt)
            except (FloatingPointError, OverflowError, ZeroDivisionError, ValueError):
                return None
            norm = float(np.max(np.abs(r)))
            return (parts, r, norm) if np.isfinite(norm) else None

        now = evaluate(z)
        if now is None:
            raise RuntimeError(f"element test: state out of range at t = {t1:.4g}")
        parts, r, norm = now
        K = None if self._J is None else self._matrix(a[0], dt)
        fresh, prev = False, np.inf
        for it in range(40):
            if norm < 1e-10:  # scaled residual: 1e-6 of the rtol-level step errors
                return z
            if len(parts) == 6:  # compiled: the exact Jacobian at z
                self._J = parts[3:]
                K = self._matrix(a[0], dt)
            elif K is None or (not fresh and (norm > 0.2 * prev or it >= 6)):
                self._J, fresh = self._jacobian(z, parts, t1), True
                K = self._matrix(a[0], dt)
            try:
                dz = np.linalg.solve(K, -r)
            except np.linalg.LinAlgError:  # singular: no rate satisfies the controls here
                break
            step, trial = 1.0, None
            for _ in range(30):  # the full Newton step, shortened only where it leaves the domain
                zt = self._clip(z + step * dz)
                trial = evaluate(zt)
                if trial is not None:
                    break
                step /= 2
            if trial is None:
                break
            prev = norm
            z, (parts, r, norm) = zt, trial
            if np.max(np.abs(step * dz) / self._z_scale) < 1e-12:
                return z
        raise RuntimeError(f"element test: Newton did not converge at t = {t1:.4g} (dt = {dt:.3g})")

    def _clip(self, z: np.ndarray) -> np.ndarray:
        """T_g >= 0 and rho below random close packing."""
        z[7] = max(z[7], 0.0)
        z[6] = min(max(z[6], self.mat.rho_lp * 0.5), self.mat.rho_cp * (1 - 1e-12))
        return z

    def step(self, s0: ElementState, w0: np.ndarray, t0: float, dt: float) -> tuple[ElementState, np.ndarray]:
        """One backward-Euler step from (s0, free rates w0) at t0 (step-by-step comparisons
        with the FEM); scales from s0 unless a run has set them."""
        if not hasattr(self, "_z_scale"):
            self._set_scales(s0)
        z0 = self._pack(s0, w0)
        return self._unpack(self._solve(z0.copy(), [z0], (1.0, -1.0, 0.0), t0 + dt, dt))

    def probe(self, s0: ElementState, w: np.ndarray, t0: float, dt: float) -> np.ndarray:
        """Total stress after one backward-Euler step of size dt from s0 with the free rates set
        to w: where no w brings the controlled stresses back to their targets as dt -> 0, the
        mixed control has no solution (a diagnostic of ControlLostError)."""
        controls = list(self.controls)
        for k, wk in zip(self.free, w, strict=True):
            controls[k] = ("rate", float(wk))
        fixed = ElementTest(self.mat, controls, v_T=self.v_T, kernel=self.kernel)
        s1, _ = fixed.step(s0, np.zeros(0), t0, dt)
        return fixed.stress(s1, fixed.rates(np.zeros(0), t0 + dt))

    def _scaled(self, d: np.ndarray, z: np.ndarray) -> float:
        scale = np.maximum(np.abs(z[:8]), self._z_scale[:8])  # relative, floored by the scales
        scale[:6] = max(float(np.max(np.abs(z[:6]))), self._z_scale[0])  # strain: one scale
        return float(np.max(np.abs(d[:8]) / scale))

    def _set_scales(self, s: ElementState) -> None:
        """Residual and state scales from the initial state (strain Delta0, its stress, ...)."""
        D0 = max(abs(np.trace(s.u)), 1e-6)
        self._strain_scale = D0
        self._stress_scale = float(law.B_of_rho(s.rho, self.mat)) * D0**1.5
        self._entropy_scale = max(law.b_of_rho(s.rho, self.mat) * s.rho * max(s.T_g, 1e-3), 1e-300)
        rate_scale = max(
            [abs(self._value(k, 0.0)) for k in range(6) if self.controls[k][0] == "rate"] + [1e-6]
        )
        self._z_scale = np.r_[np.full(6, D0), s.rho, max(s.T_g, 1e-3), np.full(len(self.free), rate_scale)]
        self._control_scale = np.array(
            [
                1 / (self._stress_scale if self.controls[k][0] == "stress" else self._strain_scale)
                for k in self.free
            ]
        )
        self._J = None

    # --- integration ---------------------------------------------------------------------------
    def run(
        self,
        s: ElementState,
        t_end: float,
        dt0: float,
        record: Callable | None = None,
        max_steps: int = 200000,
    ) -> ElementState:
        """Integrate to t_end by variable-step BDF2 (L-stable start by backward Euler, the
        first step checked by halving) with the predictor-corrector error estimate of the FEM
        stepper (stepping.py): local error <= rtol of the state scale. The accepted steps are
        kept in ``trajectory`` (arrays ``t``, ``z`` = (u6, rho, T_g, free rates) and ``sigma``
        in Voigt order), also when the run fails; ``record(t, state, rates, stress)`` is
        called for each of them."""
        self._set_scales(s)
        self.steps = 0
        rows: list[np.ndarray] = []
        try:
            z = (self._run_compiled if self._law is not None else self._run_numpy)(
                s, t_end, dt0, max_steps, rows
            )
        finally:
            nz = 8 + len(self.free)
            a = np.concatenate(rows) if rows else np.zeros((0, 7 + nz))
            self.trajectory = {"t": a[:, 0], "z": a[:, 1 : 1 + nz], "sigma": a[:, 1 + nz :]}
            if record is not None:
                for t, zk, sig in zip(
                    self.trajectory["t"], self.trajectory["z"], self.trajectory["sigma"], strict=True
                ):
                    st, w = self._unpack(zk)
                    record(float(t), st, self.rates(w, float(t)), tensor(sig))
        return self._unpack(z)[0]

    def rates_along(self, t: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Strain-rate tensors (n, 3, 3) at the times t (n,) with the free rates w (n, nfree)."""
        c = np.empty((len(t), 6))
        for k, (kind, value) in enumerate(self.controls):
            if kind == "rate":
                c[:, k] = [float(value(ti)) for ti in t] if callable(value) else float(value)
        c[:, self.free] = w
        return tensor(c)

    def _run_numpy(self, s: ElementState, t_end: float, dt0: float, max_steps: int, rows: list) -> np.ndarray:
        past = [(0.0, self._pack(s, np.zeros(len(self.free))))]  # accepted (t, z), newest first
        t, dt = 0.0, dt0
        for _ in range(max_steps):
            if t >= t_end * (1 - 1e-12):
                return past[0][1]
            dt = min(dt, t_end - t)
            try:
                z, err, order = self._attempt(past, t, dt)
            except RuntimeError as failure:
                self._J = None
                dt /= 4  # a failed step is retried smaller
                if dt < self.dt_min * t_end:
                    raise (self._lost(t, past[0][1]) if self.free else failure) from failure
                continue
            if err <= self.rtol:
                if len(past) == 1:  # the first step was taken as two halves
                    past.insert(0, (t + dt / 2, self._half))
                t += dt
                past.insert(0, (t, z))
                del past[3:]
                self.steps += 1
                st, w = self._unpack(z)
                rows.append(np.r_[t, z, voigt(self.stress(st, self.rates(w, t)))][None, :])
            dt *= min(2.0, max(0.2, 0.9 * (self.rtol / max(err, 1e-300)) ** (1.0 / (order + 1))))
        raise RuntimeError(f"element test: {max_steps} steps did not reach t = {t_end}")

    def _run_compiled(
        self, s: ElementState, t_end: float, dt0: float, max_steps: int, rows: list
    ) -> np.ndarray:
        """``_run_numpy`` in C (element_run.c): the same algorithm, step for step."""
        assert self._law is not None
        run = _c_runner(self._law)
        nf, nz = len(self.free), 8 + len(self.free)
        kinds = [("rate", "stress", "strain").index(kind) for kind, _ in self.controls]
        chunk = self.rows_per_call
        info = np.array([nf, *self.free, *[0] * (6 - nf), *kinds, chunk, max_steps], dtype=np.intc)
        timed = any(callable(v) for _, v in self.controls)
        constant = [0.0 if callable(v) else float(v) for _, v in self.controls]
        cfg = np.r_[t_end, self.rtol, self.dt_min, self.mat.rho_lp, self._strain_scale, self._entropy_scale]
        cfg = np.r_[cfg, self._z_scale, self._control_scale, constant]

        def fill(t: float, out: Any) -> None:
            for k in range(6):
                out[k] = self._value(k, t)

        callback = _CONTROLS(fill) if timed else _CONTROLS()  # a null pointer: constant controls
        work = np.zeros(11 + 3 * nz)
        work[1], work[2] = dt0, 1
        work[8 : 8 + nz] = self._pack(s, np.zeros(nf))
        buf = np.empty((chunk, 7 + nz))
        n = ctypes.c_int()
        args = (info.ctypes.data, self._law.parameters.ctypes.data, cfg.ctypes.data, callback)
        while True:
            code = run(*args, work.ctypes.data, buf.ctypes.data, ctypes.byref(n))
            rows.append(buf[: n.value].copy())
            self.steps = int(work[4])
            if code != 1:
                break
        t, z = float(work[0]), work[8 : 8 + nz].copy()
        if code == 2:
            kind, t1, dt = work[8 + 3 * nz : 11 + 3 * nz]
            failure = RuntimeError(
                f"element test: state out of range at t = {t1:.4g}"
                if kind == 1
                else f"element test: Newton did not converge at t = {t1:.4g} (dt = {dt:.3g})"
            )
            raise (self._lost(t, z) if self.free else failure) from failure
        if code == 3:
            raise RuntimeError(f"element test: {max_steps} steps did not reach t = {t_end}")
        return z

    def _lost(self, t: float, z: np.ndarray) -> ControlLostError:
        st, w = self._unpack(z)
        held = ", ".join(f"{self.controls[k][0]} {VOIGT[k][0] + 1}{VOIGT[k][1] + 1}" for k in self.free)
        sig = self.stress(st, self.rates(w, t))
        return ControlLostError(
            f"element test: no strain rate keeps the controlled {held} beyond t = {t:.4g} s (steps down to "
            f"{self.dt_min:g} t_end fail): the mixed control is lost (Nova's loss of controllability; "
            f"a real sample would localise or collapse here). Last state: rho = {st.rho:.2f}, "
            f"p = {np.trace(sig) / 3:.4g} Pa, T_g = {st.T_g:.3g} /s, free rates {np.round(w, 8)}",
            t,
        )

    def _attempt(
        self, past: list[tuple[float, np.ndarray]], t: float, dt: float
    ) -> tuple[np.ndarray, float, int]:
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
