"""NumPy evaluation of the GSH law at points (no mesh).

The energy of ``law.elastic_energy`` is differentiated once symbolically (sympy) with respect to
the six independent strain components; gradient (stress) and Hessian (tangent) are compiled to
vectorised NumPy functions. Arrays of strain tensors have shape ``(..., 3, 3)``; the tangent
is returned in Mandel notation (``(..., 6, 6)``, order 11, 22, 33, 23, 13, 12, shear
components scaled by sqrt(2)) so its eigenvalues are those of the fourth-order tensor.
"""

from __future__ import annotations

import functools
import math
from types import SimpleNamespace
from typing import Any

import numpy as np

from gsh_fem.material import law
from gsh_fem.material.compiled import load_or_build
from gsh_fem.material.parameters import Material

_VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
_MANDEL_SCALE = np.array([1.0, 1.0, 1.0, 1 / math.sqrt(2), 1 / math.sqrt(2), 1 / math.sqrt(2)])
_PARAMS = ("xi", "C_over_B", "D1", "D2", "D3", "B0")


@functools.lru_cache(maxsize=1)
def _symbolic() -> tuple[Any, Any, list]:
    """(arguments, energy, gradient) of the law in the six Voigt components, in sympy."""
    import sympy as sp

    comps = sp.symbols("u11 u22 u33 u23 u13 u12", real=True)
    B = sp.Symbol("B", positive=True)
    par = SimpleNamespace(**{k: sp.Symbol(k, real=True) for k in _PARAMS})
    u = sp.zeros(3, 3)
    for c, (i, j) in zip(comps, _VOIGT, strict=True):
        u[i, j] = u[j, i] = c
    Delta = -u.trace()
    ustar = u + Delta / 3 * sp.eye(3)
    us2 = sum(ustar[i, j] ** 2 for i in range(3) for j in range(3))
    ut3 = (ustar * ustar * ustar).trace()
    w = law.elastic_energy(Delta, us2, ut3, B, par, sp)
    args = (*comps, B, *(getattr(par, k) for k in _PARAMS))
    return args, w, [sp.diff(w, c) for c in comps]


def _build_vectorised() -> tuple[Any, Any, Any]:
    import sympy as sp

    args, w, grad = _symbolic()
    hess = [[sp.diff(g, c) for c in args[:6]] for g in grad]
    f_w = sp.lambdify(args, w, "numpy", cse=True)
    f_g = sp.lambdify(args, grad, "numpy", cse=True)
    f_h = sp.lambdify(args, hess, "numpy", cse=True)
    return f_w, f_g, f_h


@functools.lru_cache(maxsize=1)
def _compiled() -> tuple[Any, ...]:
    """Lambdified (energy, gradient, Hessian), vectorised over NumPy arrays (cached on disk:
    ``compiled.py``)."""
    return load_or_build("law", "numpy", _build_vectorised)


def _build_scalar() -> tuple[Any]:
    import sympy as sp

    args, _, grad = _symbolic()
    return (sp.lambdify(args, grad, "math", cse=True),)


@functools.lru_cache(maxsize=1)
def _compiled_scalar() -> Any:
    """The gradient compiled for one tensor of Python floats (``math``): ten times cheaper
    than the vectorised function on a single point (element tests; cached on disk)."""
    return load_or_build("stress", "math", _build_scalar)[0]


def stress_one(u: np.ndarray, rho: float, mat: Material) -> np.ndarray:
    """``stress`` of a single strain tensor (3, 3), for the element tests' inner loops.
    Raises ValueError outside the energy's domain (Delta <= 0 is zero stress)."""
    if not mat.rho_bar < rho < mat.rho_cp:
        raise ValueError(f"density {rho} outside the energy's domain (rho_bar, rho_cp)")
    if -(u[0, 0] + u[1, 1] + u[2, 2]) <= 0:
        return np.zeros((3, 3))
    g = _compiled_scalar()(
        *(float(u[i, j]) for i, j in _VOIGT),
        float(law.B_of_rho(rho, mat)),
        *(getattr(mat, k) for k in _PARAMS),
    )
    return -np.array(
        [[g[0], 0.5 * g[5], 0.5 * g[4]], [0.5 * g[5], g[1], 0.5 * g[3]], [0.5 * g[4], 0.5 * g[3], g[2]]]
    )


def total_stress(u: np.ndarray, rho: float, T_g: float, v: np.ndarray, mat: Material) -> np.ndarray:
    """Total stress of one uniform state, compression positive [2c-2, 2c-2a]:
    sigma = (1 - alpha) pi + (P_T - zeta_g v_ll) I - alpha1 P_Delta u* - eta_g v*, with the
    elastic stress pi of the strain u (3, 3), the strain rate v (3, 3, tension positive) and
    the coefficients at (rho, T_g)."""
    T = max(T_g, 0.0)
    pi = stress_one(u, rho, mat)
    P_D = (pi[0, 0] + pi[1, 1] + pi[2, 2]) / 3
    a, a1 = law.softening(rho, T, mat)
    eta, zeta = law.viscosities(rho, T, mat)
    vll = v[0, 0] + v[1, 1] + v[2, 2]
    ustar = u - (u[0, 0] + u[1, 1] + u[2, 2]) / 3 * np.eye(3)
    vstar = v - vll / 3 * np.eye(3)
    return (
        (1 - a) * pi
        + (law.seismic_pressure(rho, T, mat) - zeta * vll) * np.eye(3)
        - a1 * P_D * ustar
        - eta * vstar
    )


def _args(u: np.ndarray, B: Any, mat: Material) -> tuple:
    u = np.asarray(u, dtype=float)
    return (*(u[..., i, j] for i, j in _VOIGT), B, *(getattr(mat, k) for k in _PARAMS))


def invariants(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Delta, u_s^2, u_t^3, u*) of strain tensors u (..., 3, 3)."""
    u = np.asarray(u, dtype=float)
    Delta = -np.trace(u, axis1=-2, axis2=-1)
    ustar = u + (Delta / 3)[..., None, None] * np.eye(3)
    us2 = np.einsum("...ij,...ij->...", ustar, ustar)
    ut3 = np.einsum("...ij,...jk,...ki->...", ustar, ustar, ustar)
    return Delta, us2, ut3, ustar


def _B(rho: Any, mat: Material) -> np.ndarray:
    return np.asarray(law.B_of_rho(np.asarray(rho, dtype=float), mat))


def energy(u: np.ndarray, rho: Any, mat: Material) -> np.ndarray:
    """Elastic energy density w_Delta (J/m^3); zero in tension (Delta <= 0)."""
    Delta = invariants(u)[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.broadcast_to(_compiled()[0](*_args(u, _B(rho, mat), mat)), Delta.shape)
    return np.where(Delta > 0, w, 0.0)


def stress(u: np.ndarray, rho: Any, mat: Material) -> np.ndarray:
    """Elastic stress pi = -dw/du (compression positive) [2b-2a], shape (..., 3, 3)."""
    Delta = invariants(u)[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        g = _compiled()[1](*_args(u, _B(rho, mat), mat))
    pi = np.zeros(Delta.shape + (3, 3))
    for k, (i, j) in enumerate(_VOIGT):
        val = -np.broadcast_to(g[k], Delta.shape) * (1.0 if i == j else 0.5)
        pi[..., i, j] = pi[..., j, i] = val
    return np.where((Delta > 0)[..., None, None], pi, 0.0)


def tangent(u: np.ndarray, rho: Any, mat: Material) -> np.ndarray:
    """Hessian d^2 w/du du in Mandel form (..., 6, 6); zero in tension."""
    Delta = invariants(u)[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        h = _compiled()[2](*_args(u, _B(rho, mat), mat))
    H = np.empty(Delta.shape + (6, 6))
    for a in range(6):
        for b in range(6):
            H[..., a, b] = np.broadcast_to(h[a][b], Delta.shape) * _MANDEL_SCALE[a] * _MANDEL_SCALE[b]
    return np.where((Delta > 0)[..., None, None], H, 0.0)


def pressure_and_shear(pi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(P = tr(pi)/3, pi_s = |dev(pi)|) of stress tensors [2b-2b]."""
    P = np.trace(pi, axis1=-2, axis2=-1) / 3
    dev = pi - P[..., None, None] * np.eye(3)
    return P, np.sqrt(np.einsum("...ij,...ij->...", dev, dev))


def min_curvature(u: np.ndarray, rho: Any, mat: Material) -> np.ndarray:
    """Smallest eigenvalue of the tangent, divided by B sqrt(Delta): < 0 means not convex."""
    Delta = invariants(u)[0]
    lam = np.linalg.eigvalsh(tangent(u, rho, mat))[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(Delta > 0, lam / (_B(rho, mat) * np.sqrt(np.abs(Delta))), -np.inf)


def is_drucker_prager(mat: Material) -> bool:
    return mat.C_over_B == 0 and mat.D1 == 0 and mat.D2 == 0 and mat.D3 == 0


def yield_ratio(
    u: np.ndarray, rho: Any, mat: Material, *, method: str = "auto", samples: int = 48, bisections: int = 40
) -> np.ndarray:
    """Convexity ratio Y: 1 on the static yield surface, > 1 beyond it [2b-3].

    Y = (u_s/Delta)/s_c where s_c is the smallest u_s/Delta, along the ray of fixed Delta and
    fixed direction of u*, at which the energy stops being convex. For the pure Drucker-Prager
    energy (C = D = 0) s_c = sqrt(2 xi) in closed form; otherwise s_c is found from the
    Hessian's smallest eigenvalue (scan, then bisection; ``method='hessian'`` forces this path,
    which tests compare with the closed form). Tension (Delta <= 0) gives +inf.
    """
    Delta, us2, _, ustar = invariants(u)
    us = np.sqrt(us2)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(Delta > 0, us / Delta, np.inf)
    if method == "auto" and is_drucker_prager(mat):
        return ratio / mat.yield_strain_ratio
    flat_D, flat_us = Delta.reshape(-1), us.reshape(-1)
    n = ustar.reshape(-1, 3, 3) / np.where(flat_us > 0, flat_us, 1.0)[:, None, None]
    n[flat_us == 0] = np.diag([1.0, -0.5, -0.5]) / math.sqrt(1.5)  # any direction will do
    rho_f = np.broadcast_to(np.asarray(rho, dtype=float), Delta.shape).reshape(-1)
    ok = flat_D > 0
    s_c = np.full(flat_D.shape, np.inf)
    D, nn, rr = flat_D[ok], n[ok], rho_f[ok]

    def convex(s: np.ndarray) -> np.ndarray:
        uu = nn * (s * D)[:, None, None] - (D / 3)[:, None, None] * np.eye(3)
        return min_curvature(uu, rr, mat) > 0

    grid = np.linspace(0.0, 4.0 * mat.yield_strain_ratio, samples + 1)
    lo = np.zeros(D.shape)
    hi = np.full(D.shape, np.inf)
    found = np.zeros(D.shape, bool)
    if D.size:
        at0 = convex(np.zeros(D.shape))
        hi[~at0], lo[~at0], found[~at0] = 0.0, 0.0, True
        for s0, s1 in zip(grid[:-1], grid[1:], strict=True):
            todo = ~found
            if not todo.any():
                break
            c = convex(np.full(D.shape, s1))
            newly = todo & ~c
            lo[newly], hi[newly], found[newly] = s0, s1, True
        for _ in range(bisections):
            mid = np.where(found, 0.5 * (lo + hi), 0.0)
            c = convex(mid)
            lo = np.where(found & c, mid, lo)
            hi = np.where(found & ~c, mid, hi)
        s_c[ok] = np.where(found, 0.5 * (lo + hi), np.inf)
    s_yield = s_c.reshape(Delta.shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(Delta > 0, np.where(s_yield > 0, ratio / s_yield, np.inf), np.inf)
