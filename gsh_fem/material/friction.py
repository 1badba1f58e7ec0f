"""Friction-angle helpers for the yield laws quoted after [2b-6].

Stresses are compression-positive. ``phi`` is in radians. The paper defines the friction angle
through ``pi_s/P = sqrt(6) sin(phi)/sqrt(3 + sin(phi)^2)`` (Drucker-Prager form, pi_s = |dev pi|,
P = tr(pi)/3); Coulomb and Lade-Duncan use the principal stresses pi_1 <= pi_2 <= pi_3.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def shear_ratio_drucker_prager(phi: ArrayLike) -> np.ndarray:
    """pi_s/P on the Drucker-Prager cone of friction angle phi."""
    s = np.sin(np.asarray(phi, dtype=float))
    return np.sqrt(6.0) * s / np.sqrt(3.0 + s**2)


def friction_angle_drucker_prager(shear_ratio: ArrayLike) -> np.ndarray:
    """phi = arcsin sqrt(3/(6 P^2/pi_s^2 - 1)), the inverse of shear_ratio_drucker_prager."""
    r = np.asarray(shear_ratio, dtype=float)
    if np.any((r < 0) | (r >= np.sqrt(2.0))):
        raise ValueError("pi_s/P must be in [0, sqrt(2)) for a Drucker-Prager friction angle")
    with np.errstate(divide="ignore"):
        return np.arcsin(np.sqrt(3.0 / (6.0 / r**2 - 1.0)))


def principal(pi: ArrayLike) -> np.ndarray:
    """Principal stresses, ascending, of symmetric tensors (..., 3, 3)."""
    return np.linalg.eigvalsh(np.asarray(pi, dtype=float))


def friction_angle_coulomb(pi: ArrayLike) -> np.ndarray:
    """Mobilised Coulomb angle: sin(phi) = (pi_3 - pi_1)/(pi_3 + pi_1)."""
    p = principal(pi)
    return np.arcsin((p[..., 2] - p[..., 0]) / (p[..., 2] + p[..., 0]))


def lade_duncan_ratio(phi: ArrayLike) -> np.ndarray:
    """pi_1 pi_2 pi_3 / P^3 on the Lade-Duncan surface of friction angle phi."""
    s = np.sin(np.asarray(phi, dtype=float))
    return 27.0 * (1.0 - s) * (1.0 - s**2) / (3.0 - s) ** 3


def friction_angle_lade_duncan(pi: ArrayLike) -> np.ndarray:
    """Mobilised Lade-Duncan angle of stress tensors: solves lade_duncan_ratio(phi) = I3/P^3."""
    p = principal(pi)
    target = np.prod(p, axis=-1) / (np.sum(p, axis=-1) / 3.0) ** 3
    lo = np.zeros_like(target)
    hi = np.full_like(target, np.pi / 2)
    for _ in range(60):  # the ratio falls monotonically from 1 (phi = 0) to 0 (phi = 90 deg)
        mid = 0.5 * (lo + hi)
        above = lade_duncan_ratio(mid) > target
        lo = np.where(above, mid, lo)
        hi = np.where(above, hi, mid)
    return 0.5 * (lo + hi)


def grain_limited_mu(
    sigma: np.ndarray, normal: np.ndarray, tangent: np.ndarray, xi: float, Y: float = 1.0
) -> np.ndarray:
    """Largest wall friction tau/sigma_n the grains next to a wall carry [2b-3]: with the
    shear traction tau = t.sigma.n (t the unit vector of axis ``tangent``, n the wall normal)
    replaced by tau*, the stress sigma (compression positive, (m, 3, 3)) reaches the cone of
    yield ratio Y of the Drucker-Prager energy, |dev sigma| = c P with c = sqrt(2/xi) 2Y/(1 + Y^2)
    (the stress ratio along the strain ray u_s/Delta = Y sqrt(2 xi); Y = 1: the static yield
    cone). tau* only changes the deviator's (t, n) pair, so tau*^2 = (c^2 P^2 - |dev sigma|^2 +
    2 tau^2)/2; 0 where the normal stresses alone are beyond the cone or carry no pressure."""
    m = len(sigma)
    n = np.zeros((m, 3))
    n[:, : normal.shape[1]] = normal
    P = np.trace(sigma, axis1=1, axis2=2) / 3
    dev = sigma - P[:, None, None] * np.eye(3)
    tau = np.einsum("ij,ij->i", sigma[np.arange(m), tangent], n)
    sn = np.einsum("ij,ijk,ik->i", n, sigma, n)
    c2 = (2.0 / xi) * (2.0 * Y / (1.0 + Y**2)) ** 2
    t2 = (c2 * P**2 - np.einsum("ijk,ijk->i", dev, dev) + 2 * tau**2) / 2
    ok = (P > 0) & (sn > 0) & (t2 > 0)
    return np.where(ok, np.sqrt(np.where(ok, t2, 0.0)) / np.where(ok, sn, 1.0), 0.0)
