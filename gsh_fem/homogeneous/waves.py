"""Plane-wave analysis of a uniform GSH state (no mesh): elastic waves and stability.

``acoustic_speeds``: the quasi-static elastic wave speeds c_qs, square roots of the
eigenvalues of the acoustic tensor Q_ik = K_ijkl q_j q_l / rho, K = d^2 w/du du [ew4]
(stress-induced anisotropy: they depend on the elastic strain, not only on Delta).

``modes``: growth rates s of perturbations exp(i q.x + s t) of the full balance equations
linearised about a uniform state (u, rho, T_g) that may itself be shearing at a uniform rate
(frozen coefficients): the strain equations [2c-7xx, 2c-8], mass, the T_g balance [2c-4] with
diffusion kappa q^2, and momentum with inertia (rho s v = -i q.sigma) or without it (q.sigma = 0,
quasi-static: v eliminated, the viscous stress dropped). The derivatives are those of the
element test (element.py), taken by finite differences, so the analysis uses exactly the
equations the FEM solves. Without
T_g, alpha and the lambda-terms vanish and s = +-i c_qs |q|; with T_g and alpha1 = 0 it is the
telegraph equation s^2 + lambda T_g s + (1 - alpha)^2 c_qs^2 q^2 = 0 [ew1..ew3]. Re(s) > 0
for some direction q means the uniform state is unstable (ill-posed when the rate does not
depend on |q|).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from gsh_fem.errors import InputError
from gsh_fem.homogeneous.element_test import VOIGT, ElementState, ElementTest, tensor, voigt
from gsh_fem.material import law, pointwise
from gsh_fem.material.parameters import Material

_C = np.array([1.0, 1.0, 1.0, math.sqrt(2), math.sqrt(2), math.sqrt(2)])  # Mandel factors


def stiffness(u: np.ndarray, rho: float, mat: Material) -> np.ndarray:
    """K_ijkl = d^2 w / du_ij du_kl (3, 3, 3, 3), from the Mandel tangent."""
    H = pointwise.tangent(u, rho, mat) / np.outer(_C, _C)
    K = np.empty((3, 3, 3, 3))
    for a, (i, j) in enumerate(VOIGT):
        for b, (k, l) in enumerate(VOIGT):
            for ii, jj in {(i, j), (j, i)}:
                for kk, ll in {(k, l), (l, k)}:
                    K[ii, jj, kk, ll] = H[a, b]
    return K


def acoustic_speeds(u: np.ndarray, rho: float, mat: Material, direction: ArrayLike) -> np.ndarray:
    """Quasi-static elastic wave speeds c_qs (m/s, ascending) along ``direction`` [ew4]."""
    q = np.asarray(direction, dtype=float)
    q = q / np.linalg.norm(q)
    Q = np.einsum("ijkl,j,l->ik", stiffness(u, rho, mat), q, q) / rho
    return np.sqrt(np.linalg.eigvalsh(Q))


@dataclass(frozen=True)
class Linearised:
    """The balance equations linearised about one uniform state (``linearise``): the
    Jacobians of the strain, mass and T_g equations (rhs) and of the stress (sigma) with
    respect to the state y = (u, rho, s_g) and to the rate V, and the coefficients of the
    q^2 terms (T_g diffusion, gradient energies). Everything of ``modes`` that does not depend
    on the wave vector, so that many q cost one linearisation."""

    rho: float
    evolving: bool
    Fy: np.ndarray  # d rhs / d y (n, n)
    Sy: np.ndarray  # d sigma / d y (3, 3, n)
    FV: np.ndarray  # d rhs / d V (n, 3, 3)
    SV: np.ndarray  # d sigma / d V (3, 3, 3, 3)
    diffusion: tuple[float, float]  # q^2 coefficients of d_t s_g in delta s_g and delta rho
    strain_gradient: float  # (1 - alpha) K_g: delta sigma gains -K q^2 delta u [GSE3]
    density_gradient: float  # rho K_rho: delta sigma gains +K q^2 delta rho (Korteweg)

    def growth_rates(self, q: ArrayLike, inertia: bool = True) -> np.ndarray:
        """Growth rates s (1/s, complex, by descending real part) at wave vector q (1/m)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (3,) or not np.all(np.isfinite(q)):
            raise InputError(f"modes: q must be a finite 3-vector (1/m), got {q!r}")
        qq = float(q @ q)
        Fy, Sy = self.Fy.copy(), self.Sy.copy()
        if self.strain_gradient or self.density_gradient:
            for k in range(6):
                Sy[:, :, k] -= self.strain_gradient * qq * tensor(np.eye(6)[k])
            Sy[:, :, 6] += self.density_gradient * qq * np.eye(3)
        if self.evolving:  # diffusion of T_g: d_t s_g gains -kappa q^2 delta T_g
            Fy[7, 7] -= self.diffusion[0] * qq
            Fy[7, 6] += self.diffusion[1] * qq
        # delta V = sym(i q (x) v): rate maps for a velocity amplitude v (3 complex components)
        Rv = np.zeros((3, 3, 3), dtype=complex)  # delta V_ij = Rv[i, j, k] v_k
        for k in range(3):
            Rv[:, k, k] += 0.5j * q
            Rv[k, :, k] += 0.5j * q
        A_yv = np.einsum("nij,ijk->nk", self.FV, Rv)  # d_t delta y from v
        S_v = np.einsum("abij,ijk->abk", self.SV, Rv)  # delta sigma from v
        M_y = -1j * np.einsum("b,abn->an", q, Sy)  # -i q.delta sigma from delta y
        M_v = -1j * np.einsum("b,abk->ak", q, S_v)  # -i q.delta sigma from v
        if inertia:
            A = np.block([[Fy.astype(complex), A_yv], [M_y / self.rho, M_v / self.rho]])
        else:  # q.sigma = 0 with the viscous part dropped (eta s / stiffness ~ 1e-8): the state
            # stays on ker(M_y) and v follows from d_t (M_y y) = 0 (an index-2 reduction). In rapid
            # flows the viscous stress carries a fair share of sigma_xy and this limit misjudges
            # their stability: use inertia there (benchmarks/shear_stability.py compares both)
            v_of_y = -np.linalg.solve(M_y @ A_yv, M_y @ Fy)
            _, sv, Vh = np.linalg.svd(M_y)
            N = Vh[int(np.sum(sv > 1e-12 * sv[0])) :].conj().T  # orthonormal basis of ker(M_y)
            A = N.conj().T @ (Fy + A_yv @ v_of_y) @ N
        s = np.linalg.eigvals(A)
        return s[np.argsort(-s.real)]


def linearise(
    mat: Material,
    u: np.ndarray,
    rho: float,
    T_g: float,
    rate: np.ndarray | None = None,
    temperature: str = "evolving",
    v_T: float = 0.0,
    gradient: bool = False,
) -> Linearised:
    """The balance equations linearised about the uniform state (u, rho, T_g) shearing at
    ``rate`` (strain rate tensor, default 0), by finite differences of the element test's
    derivatives. Arguments as for ``modes``."""
    if temperature not in ("evolving", "prescribed"):
        raise InputError(f"modes: temperature '{temperature}' must be 'evolving' or 'prescribed'")
    if not mat.rho_bar < rho < mat.rho_cp or T_g < 0:
        raise InputError(f"modes: need rho_bar < rho = {rho} < rho_cp and T_g = {T_g} >= 0")
    if gradient and mat.gradient_length_m <= 0:
        raise InputError(f"modes: gradient = True needs a material gradient_length > 0 ({mat.name})")
    V0 = np.zeros((3, 3)) if rate is None else np.asarray(rate, dtype=float)
    et = ElementTest(mat, [("rate", 0.0)] * 6, v_T=v_T)
    b = lambda r: float(law.b_of_rho(r, mat))  # noqa: E731
    evolving = temperature == "evolving"
    y0 = np.r_[voigt(u), rho, b(rho) * rho * T_g] if evolving else np.r_[voigt(u), rho]

    def state(y):
        T = y[7] / (b(y[6]) * y[6]) if evolving else T_g
        return ElementState(tensor(y[:6]), y[6], T)

    def rhs(y, V):
        du, drho, ds = et.derivatives(state(y), V)
        return np.r_[voigt(du), drho, ds][: len(y)]

    def sig(y, V):
        return et.stress(state(y), V)

    n = len(y0)
    scale_y = np.r_[np.full(6, max(abs(np.trace(u)), 1e-6)), rho, max(abs(y0[-1]), 1e-12)][:n]
    f0, s0 = rhs(y0, V0), sig(y0, V0)
    Fy, Sy = np.empty((n, n)), np.empty((3, 3, n))
    for k in range(n):
        h = 1e-7 * scale_y[k]
        yk = y0.copy()
        yk[k] += h
        Fy[:, k], Sy[:, :, k] = (rhs(yk, V0) - f0) / h, (sig(yk, V0) - s0) / h
    strain_gradient = density_gradient = 0.0
    if gradient:
        Delta = max(-float(np.trace(u)), 0.0)
        K_g = float(law.gradient_stiffness(Delta, law.B_of_rho(rho, mat), mat, math))
        strain_gradient = (1 - float(law.softening(rho, T_g, mat)[0])) * K_g
        density_gradient = rho * float(
            law.density_gradient_stiffness(Delta, law.B_of_rho(rho, mat), rho, mat)
        )
    hv = 1e-6 * max(float(np.abs(V0).max()), 1e-6)  # rhs: quadratic in V (shear heating)
    eta, zeta = law.viscosities(rho, T_g, mat)
    hs = 1e-3 * float(np.abs(s0).max()) / max(float(eta + zeta), 1e-300)  # stress: linear in V
    FV, SV = np.empty((n, 3, 3)), np.empty((3, 3, 3, 3))
    for i in range(3):
        for j in range(3):
            E = np.zeros((3, 3))
            E[i, j] = E[j, i] = 1.0 if i == j else 0.5  # symmetric perturbations
            FV[:, i, j] = (rhs(y0, V0 + hv * E) - rhs(y0, V0 - hv * E)) / (2 * hv)
            SV[:, :, i, j] = (sig(y0, V0 + hs * E) - s0) / hs
    diffusion = (0.0, 0.0)
    if evolving:  # delta T_g = (delta s_g - T_g d(b rho)/d rho delta rho)/(b rho)
        kappa = float(law.conductivity(rho, T_g, mat))
        h = 1e-7 * rho
        dbrho = (b(rho + h) * (rho + h) - b(rho - h) * (rho - h)) / (2 * h)
        diffusion = (kappa / (b(rho) * rho), kappa * T_g * dbrho / (b(rho) * rho))
    return Linearised(rho, evolving, Fy, Sy, FV, SV, diffusion, strain_gradient, density_gradient)


def modes(
    mat: Material,
    u: np.ndarray,
    rho: float,
    T_g: float,
    q: ArrayLike,
    rate: np.ndarray | None = None,
    inertia: bool = True,
    temperature: str = "evolving",
    v_T: float = 0.0,
    gradient: bool = False,
) -> np.ndarray:
    """Growth rates s (1/s, complex, sorted by descending real part) of plane-wave perturbations
    with wave vector q (1/m) about the uniform state (u, rho, T_g) shearing at ``rate`` (strain
    rate tensor, default 0). ``temperature``: "evolving" (T_g balance with diffusion) or
    "prescribed" (T_g fixed, as DynamicOptions(temperature="prescribed")); ``v_T`` the ambient
    agitation; ``gradient``: with the strain-gradient energy [GSE3] of the material, whose
    stress (1 - alpha) K_g lap u adds -(1 - alpha) K_g q^2 delta u (law.gradient_stiffness; its
    pressure term is quadratic in the perturbation)."""
    q = np.asarray(q, dtype=float)
    if q.shape != (3,) or not np.all(np.isfinite(q)):
        raise InputError(f"modes: q must be a finite 3-vector (1/m), got {q!r}")
    lin = linearise(mat, u, rho, T_g, rate, temperature, v_T, gradient)
    return lin.growth_rates(q, inertia)


def max_growth(
    mat: Material,
    u: np.ndarray,
    rho: float,
    T_g: float,
    rate: np.ndarray,
    q_norm: float,
    inertia: bool = False,
    angles: int = 19,
    gradient: bool = False,
) -> tuple[float, float]:
    """(largest Re s, its angle in degrees from the x3 axis) over wave vectors of length
    q_norm in the x1-x3 plane (0 to 90 degrees: the base states here are symmetric)."""
    return largest_growth(linearise(mat, u, rho, T_g, rate, gradient=gradient), q_norm, inertia, angles)


def largest_growth(
    lin: Linearised, q_norm: float, inertia: bool = False, angles: int = 19
) -> tuple[float, float]:
    """``max_growth`` of a state already linearised."""
    best = (-math.inf, 0.0)
    for th in np.linspace(0.0, 90.0, angles):
        t = math.radians(th)
        s = lin.growth_rates(q_norm * np.array([math.sin(t), 0.0, math.cos(t)]), inertia)
        best = max(best, (float(s[0].real), float(th)))
    return best


def path_stability(mat: Material, path: Mapping[str, np.ndarray], q_norm: float, rate: float) -> dict:
    """Plane-wave stability (``max_growth``, quasi-static, 10 angles) of the uniform states of an
    element-test path (``path``: axial_strain, u, rho, T_g, rate, e.g. ``soil_tests``' curves; 12
    states sampled evenly along it) at |q| = q_norm: where Re s > 100 ``rate`` (an e-fold per 1%
    of strain), the equations do not keep a sample uniform and a FEM curve holds only while
    nothing seeds the growing mode. Largest growth rate, where, and the last strain unstable."""
    idx = np.unique(np.linspace(0, len(path["axial_strain"]) - 1, 12).astype(int))
    g = [
        (
            max_growth(mat, path["u"][i], path["rho"][i], path["T_g"][i], path["rate"][i], q_norm, angles=10)[
                0
            ],
            float(path["axial_strain"][i]),
        )
        for i in idx
    ]
    unstable = [e for gi, e in g if gi > 100 * rate]  # an e-fold per 1% of strain or faster
    gmax, at = max(g)
    return {
        "q_per_m": q_norm,
        "max_growth_rate_per_s": gmax,
        "at_axial_strain": at,
        "unstable_until_axial_strain": max(unstable) if unstable else None,
    }


def path_amplification(
    mat: Material,
    path: Mapping[str, np.ndarray],
    wavelength: float,
    inertia: bool = True,
    gradient: bool = True,
    angles: int = 37,
) -> np.ndarray:
    """How much a small perturbation of one ``wavelength`` (m) has grown along an element-test
    path (``path``: t, u, rho, T_g, rate, e.g. ``soil_tests``' curves), frozen coefficients:
    ln A(t) = int_0^t max(s, 0) dt' with s the largest growth rate over the directions
    (``max_growth``), trapezoidal between the path's states. Where a non-uniform mode must grow
    by a factor A0 from its seed to show, ln A = ln A0 says when (the biaxial band's onset:
    docs/dynamics.md); a larger seed shows earlier by ln(seed ratio)."""
    if not wavelength > 0:
        raise InputError(f"path_amplification: wavelength {wavelength!r} must be > 0 m")
    q = 2 * math.pi / wavelength
    s = np.array(
        [
            max_growth(mat, u, rho, T, v, q, inertia=inertia, angles=angles, gradient=gradient)[0]
            for u, rho, T, v in zip(path["u"], path["rho"], path["T_g"], path["rate"], strict=True)
        ]
    )
    grow = np.maximum(s, 0.0)
    return np.concatenate([[0.0], np.cumsum(0.5 * (grow[1:] + grow[:-1]) * np.diff(path["t"]))])


def instability_note(stability: Mapping[str, float | None]) -> str:
    """The sentence a failed run's message gets when ``path_stability`` found the uniform states
    unstable ("" when they are stable): a non-uniform mode took over (localisation)."""
    if stability["unstable_until_axial_strain"] is None:
        return ""
    return (
        f" - the uniform state is unstable here (growth {stability['max_growth_rate_per_s']:.3g} /s, "
        f"waves.modes): a non-uniform mode took over (localisation, which needs a length scale "
        f"this model does not have)"
    )


def shear_layer_growth(
    mat: Material, u: np.ndarray, rho: float, T_g: float, shear_rate: float, wavelength: float
) -> float:
    """Largest growth rate (1/s, with inertia) of perturbations normal to a layer in steady
    simple shear (x along the flow, y across; rate gamma_dot = ``shear_rate``) at the
    ``wavelength`` (m). Positive: the uniform flow of the layer cannot persist. (The
    quasi-static variant of ``modes`` drops the viscous stress, which carries a fair share of
    sigma_xy in rapid flows: benchmarks/shear_stability.py keeps it.)"""
    v = np.zeros((3, 3))
    v[0, 1] = v[1, 0] = shear_rate / 2
    q = np.array([0.0, 2 * math.pi / wavelength, 0.0])
    return float(modes(mat, u, rho, T_g, q, rate=v)[0].real)


def gradient_cutoff(
    mat: Material,
    u: np.ndarray,
    rho: float,
    T_g: float,
    rate: np.ndarray,
    inertia: bool = True,
    q_range: tuple[float, float] | None = None,
    points: int = 25,
    angles: int = 10,
) -> dict[str, float]:
    """How the strain-gradient energy [GSE3] regularises a uniform state (``max_growth`` with
    ``gradient=True``): the largest growth rate over |q| in ``q_range`` (default 1 /m to
    100/l_g, where round-off of the gradient stiffness sets in) and where, and the cut-off q_c
    beyond which every plane wave decays (bisected in log q to 1e-3), with the cut-off
    wavelength 2 pi/q_c and q_c l_g. q_c = 0 when the state is stable at all q; q_c = inf when
    it is still unstable at the top of the range. Inertial by default: the quasi-static limit
    has a pole (s -> infinity) where the gradient stiffness balances the softening."""
    l_g = mat.gradient_length_m
    if l_g <= 0:
        raise InputError(f"gradient_cutoff needs a material gradient_length > 0 ({mat.name})")
    lo_q, hi_q = q_range or (1.0, 100.0 / l_g)

    lin = linearise(mat, u, rho, T_g, rate, gradient=True)

    def growth(q: float) -> float:
        return largest_growth(lin, q, inertia, angles)[0]

    qs = np.logspace(math.log10(lo_q), math.log10(hi_q), points)
    g = np.array([growth(q) for q in qs])
    out = {"max_growth_per_s": float(g.max()), "q_at_max_per_m": float(qs[g.argmax()])}
    unstable = np.nonzero(g > 0)[0]
    if not len(unstable):
        q_c = 0.0
    elif unstable[-1] == points - 1:
        q_c = math.inf
    else:
        lo, hi = math.log(qs[unstable[-1]]), math.log(qs[unstable[-1] + 1])
        while hi - lo > 1e-3:
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if growth(math.exp(mid)) > 0 else (lo, mid)
        q_c = math.exp((lo + hi) / 2)
    out |= {
        "q_cutoff_per_m": q_c,
        "cutoff_wavelength_m": 2 * math.pi / q_c if q_c > 0 else math.inf,
        "q_cutoff_times_l_g": q_c * l_g,
    }
    return out
