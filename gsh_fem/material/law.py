"""The GSH constitutive law, written once.

Every function takes a math namespace ``m`` (``numpy``, ``ufl`` or ``sympy``: anything with
``sqrt``) so that the same expression builds a UFL form, evaluates on NumPy arrays at points,
and is differentiated symbolically (``pointwise``). Nothing here knows about meshes.

Names follow the paper (docs/theory.md):
``Delta = -tr(u)`` compression of the elastic strain u, ``us2 = u*:u*`` (u_s^2), ``ut3 =
tr(u*.u*.u*)`` (u_t^3), ``B(rho)`` the bulk stiffness coefficient, ``T_g`` the granular
temperature (in 1/s), ``P_T`` the seismic pressure.
"""

from __future__ import annotations

import math
from typing import Any

from gsh_fem.material.parameters import Material

Expr = Any  # a float, NumPy array, UFL or SymPy expression


# --- Energy [2b-2, 2b-4, 2b-5a, 2b-6] -------------------------------------------------


def B_of_rho(rho: Expr, mat: Material) -> Expr:
    """B(rho) = B0 ((rho - rho_bar)/(rho_cp - rho))^0.15 [2b-4]."""
    return mat.B0 * ((rho - mat.rho_bar) / (mat.rho_cp - rho)) ** 0.15


def elastic_energy(Delta: Expr, us2: Expr, ut3: Expr, B: Expr, mat: Any, m: Any) -> Expr:
    """w_Delta = B sqrt(Delta)(2/5 Delta^2 + u_s^2/xi - (C/B) u_t^3/Delta)
    - B0 (D1 Delta^3 + D2 Delta u_s^2 + D3 u_s^4)   [2b-2, 2b-6, 2b-5a].

    Valid for Delta > 0 (grains in contact); callers set w = 0 in tension. ``mat`` needs the
    attributes xi, C_over_B, D1, D2, D3, B0 (a Material, or symbols for sympy).
    """
    sD = m.sqrt(Delta)
    w = B * sD * (2 * Delta**2 / 5 + us2 / mat.xi - mat.C_over_B * ut3 / Delta)
    return w - mat.B0 * (mat.D1 * Delta**3 + mat.D2 * Delta * us2 + mat.D3 * us2**2)


def plastic_coefficients(xi: Expr, m: Any = math) -> tuple[Expr, Expr]:
    """(a, b) of the perfectly plastic continuation B (a Delta + b u_s)^2.5 of the Drucker-Prager
    energy beyond its static yield ray u_s/Delta = sqrt(2 xi) [2b-3]: the C^1 match there of the
    degree-2.5 homogeneous function whose Hessian is degenerate (rank one in (Delta, u_s)), so
    that the continued energy stays convex and the stress ratio stays at pi_s/P = b/a =
    sqrt(2/xi), the static yield value: Hencky (deformation-theory) perfect plasticity at the
    GSH yield surface. ``m``: the module of sqrt (math, or ufl for a Constant xi)."""
    t = m.sqrt(2.0 * xi)
    g, dg = 2.0 / 5.0 + t * t / xi, 2.0 * t / xi
    b = dg / (2.5 * g**0.6)
    return g**0.4 - b * t, b


def plastic_energy(Delta: Expr, us: Expr, B: Expr, mat: Any, m: Any = math) -> Expr:
    """B (a Delta + b u_s)^2.5: the energy beyond the static yield surface under the plastic
    treatment (see plastic_coefficients); equals w_Delta on the yield ray with its gradient."""
    if mat.C_over_B != 0 or mat.D1 != 0 or mat.D2 != 0 or mat.D3 != 0:
        from gsh_fem.errors import InputError

        raise InputError(
            "the plastic yield treatment needs the Drucker-Prager energy (C_over_B = D1 = D2 = D3 = 0)"
        )
    a, b = plastic_coefficients(mat.xi, m)
    return B * (a * Delta + b * us) ** 2.5


# --- Strain-gradient energy [GSE3] ----------------------------------------------------


def gradient_stiffness(Delta: Expr, B: Expr, mat: Material, m: Any) -> Expr:
    """K_g = l_g^2 2 B sqrt(Delta)/xi (Pa m^2), l_g = ``mat.gradient_length_m``: the modulus of
    the gradient energy w_g = K_g/2 grad_k u_ij grad_k u_ij that the seed adds to w [GSE3].

    2 B sqrt(Delta)/xi is the shear stiffness d^2 w/du_s^2 of [2b-2] at u_s = 0, so w_g is the
    energy of a strain that changes over l_g, it scales with B(rho) as the rest of w does, and it
    vanishes with the contacts (Delta -> 0): no gradient stress between grains apart. Its
    conjugate phi_ijk = K_g grad_k u_ij adds grad_k phi_ijk ~ K_g lap u_ij to the elastic
    stress, and d K_g/d Delta adds the pressure (K_g'/2)|grad u|^2 ~ 1/l^2 of a band of width l
    (the seed's P_l). ``Delta`` must be >= 0 (callers pass its smooth positive part)."""
    return mat.gradient_length_m**2 * 2 * B * m.sqrt(Delta) / mat.xi


def density_gradient_stiffness(Delta: Expr, B: Expr, rho: Expr, mat: Material) -> Expr:
    """K_rho = c_rho l_g^2 B Delta^1.5/rho^2 (Pa m^8/kg^2), c_rho = ``mat.density_gradient``: the
    modulus of a density-gradient energy w_rho = K_rho/2 |grad rho|^2 (not the seed's; see
    docs/theory.md, "Gradient energies"), whose (Korteweg) pressure -rho K_rho lap rho resists
    short density waves. B Delta^1.5 is the elastic pressure: no contacts, no such energy."""
    return mat.density_gradient * mat.gradient_length_m**2 * B * Delta**1.5 / rho**2


# --- Granular heat [2b-1, 2b-5] -------------------------------------------------------


def b_of_rho(rho: Expr, mat: Material) -> Expr:
    """b = b0 (1 - rho/rho_cp)^a [2b-5]."""
    mat.require("b0", "a")
    return mat.b0 * (1 - rho / mat.rho_cp) ** mat.a


def granular_heat_energy(rho: Expr, T_g: Expr, mat: Material) -> Expr:
    """w_T = s_g^2/(2 rho b) = rho b T_g^2 / 2, with s_g = rho b T_g [2b-1]."""
    return rho * b_of_rho(rho, mat) * T_g**2 / 2


def seismic_pressure(rho: Expr, T_g: Expr, mat: Material) -> Expr:
    """P_T = a b rho^2 T_g^2 / (2 (rho_cp - rho)) [2b-5]."""
    return mat.a * b_of_rho(rho, mat) * rho**2 * T_g**2 / (2 * (mat.rho_cp - rho))


# --- Transport coefficients [2c-3, 2c-5, density-dependence, 3b-4] --------------------


def _scaled(value: float, n: float, rho: Expr, mat: Material) -> Expr:
    t = mat.require_transport()
    return value * ((mat.rho_cp - rho) / (mat.rho_cp - t.rho_ref)) ** n


def loose_factor(rho: Expr, mat: Material) -> Expr:
    """F_l = 1 + c x^q/(c + x^q), x = (rho_cp - rho)/(rho_cp - rho_l), q = (rho_cp - rho_l)/w:
    the common factor of lambda, lambda1 and alpha1_bar that lowers the critical line towards a
    loose bound rho_l = ``rho_loose`` (not the seed's; docs/theory.md, "The loose bound").

    F_l - 1 ~ exp(-(rho - rho_l)/w) near rho_l (x^q with x = 1 - (rho - rho_l)/(rho_cp - rho_l)),
    so above rho_l + 3 w it is within 5% of 1, and below rho_l it grows e-fold every w until it
    saturates at 1 + c (c = ``loose_cap``). The critical pressure P_c ~ (alpha1_bar/(lambda
    lambda1))^1.5 [3b-4] then falls by e^1.5 every w below rho_l (by at most c^-1.5), while the
    ratios lambda1/alpha1_bar and alpha1_bar/lambda that set the critical friction stay as they
    are. ``rho_loose = 0``: F_l = 1 (the default)."""
    t = mat.require_transport()
    if isinstance(t.rho_loose, (int, float)) and t.rho_loose == 0:
        return 1.0
    xq = ((mat.rho_cp - rho) / (mat.rho_cp - t.rho_loose)) ** ((mat.rho_cp - t.rho_loose) / t.loose_width)
    return 1 + t.loose_cap * xq / (t.loose_cap + xq)


def relaxation_rates(rho: Expr, mat: Material) -> tuple[Expr, Expr]:
    """(lambda, lambda1): relaxation of u* and Delta is lambda T_g, lambda1 T_g [2c-7xx, 2c-8];
    both carry the loose bound ``loose_factor`` (1 unless ``rho_loose`` is set)."""
    t = mat.require_transport()
    f = loose_factor(rho, mat)
    return (_scaled(t.lambda_, t.n_lambda, rho, mat) * f, _scaled(t.lambda1, t.n_lambda1, rho, mat) * f)


def softening(rho: Expr, T_g: Expr, mat: Material) -> tuple[Expr, Expr]:
    """(alpha, alpha1) = (alpha_bar, alpha1_bar) T_g/(T_alpha + T_g) [2c-3]; alpha1_bar carries
    the loose bound ``loose_factor`` (1 unless ``rho_loose`` is set)."""
    t = mat.require_transport()
    s = T_g / (t.T_alpha + T_g)
    return (
        _scaled(t.alpha_bar, t.n_alpha_bar, rho, mat) * s,
        _scaled(t.alpha1_bar, t.n_alpha1_bar, rho, mat) * loose_factor(rho, mat) * s,
    )


def viscosities(rho: Expr, T_g: Expr, mat: Material) -> tuple[Expr, Expr]:
    """(eta_g, zeta_g) = (eta1, zeta1) T_g [2c-3]."""
    t = mat.require_transport()
    return (_scaled(t.eta1, t.n_eta1, rho, mat) * T_g, _scaled(t.zeta1, t.n_zeta1, rho, mat) * T_g)


def conductivity(rho: Expr, T_g: Expr, mat: Material) -> Expr:
    """kappa = kappa1 T_g [2c-3]."""
    t = mat.require_transport()
    return _scaled(t.kappa1, t.n_kappa1, rho, mat) * T_g


def temperature_relaxation(rho: Expr, T_g: Expr, mat: Material) -> Expr:
    """gamma = gamma0 + gamma1 T_g [2c-5]."""
    t = mat.require_transport()
    return t.gamma0 + _scaled(t.gamma1, t.n_gamma1, rho, mat) * T_g


def eta1_gamma1(rho: Expr, mat: Material) -> tuple[Expr, Expr]:
    """(eta1(rho), gamma1(rho)) [density-dependence]."""
    t = mat.require_transport()
    return _scaled(t.eta1, t.n_eta1, rho, mat), _scaled(t.gamma1, t.n_gamma1, rho, mat)


def h_factor(rho: Expr, T_g: Expr, mat: Material, m: Any = math) -> Expr:
    """h = sqrt(1 + gamma0/(gamma1 T_g)) [2c-5a]: 1 hypoplastic, -> infinity quasi-elastic."""
    t = mat.require_transport()
    return m.sqrt(1 + t.gamma0 / (_scaled(t.gamma1, t.n_gamma1, rho, mat) * T_g))


def hypoplastic_Lambdas(rho: Expr, T_g: Expr, mat: Material, m: Any = math) -> tuple[Expr, Expr]:
    """(Lambda, Lambda1) = (lambda, lambda1)/h sqrt(eta1/gamma1) [3b-4]."""
    lam, lam1 = relaxation_rates(rho, mat)
    eta1, gamma1 = eta1_gamma1(rho, mat)
    f = m.sqrt(eta1 / gamma1) / h_factor(rho, T_g, mat, m)
    return lam * f, lam1 * f


def stationary_T_g(rho: Expr, v_s: Expr, v_ll: Expr, mat: Material, m: Any = math) -> Expr:
    """Uniform stationary T_g: gamma1 T^2 + gamma0 T = eta1 v_s^2 + zeta1 v_ll^2 [2c-6].

    Written as 2 S/(gamma0 + sqrt(gamma0^2 + 4 gamma1 S)) so that it stays accurate in the
    quasi-elastic limit (T -> v_s^2 eta1/gamma0 [TgVs2]) as well as the hypoplastic one
    (T -> |v_s| sqrt(eta1/gamma1) [TgVs]).
    """
    t = mat.require_transport()
    eta1, gamma1 = eta1_gamma1(rho, mat)
    S = eta1 * v_s**2 + _scaled(t.zeta1, t.n_zeta1, rho, mat) * v_ll**2
    return 2 * S / (t.gamma0 + m.sqrt(t.gamma0**2 + 4 * gamma1 * S))


def isotropic_compression(rho: float, p: float, T_g: float, mat: Material) -> float:
    """Delta of the isotropic elastic strain whose total stress at rest is p:
    (1 - alpha) B Delta^1.5 + P_T = p [2c-2]."""
    a = softening(rho, T_g, mat)[0] if T_g > 0 else 0.0
    return float(((p - seismic_pressure(rho, T_g, mat)) / ((1 - a) * B_of_rho(rho, mat))) ** (2.0 / 3.0))


def critical_state(rho: float, v_s: float, mat: Material) -> dict[str, float]:
    """Critical state at constant density and shear rate v_s, T_g stationary [3b-3a, 3b-4]:
    T_g, Lambda = lambda T_g/v_s, Lambda1, u_c = (1 - alpha)/Lambda, Delta_c = u_c alpha1/Lambda1."""
    T = float(stationary_T_g(rho, v_s, 0.0, mat))
    a, a1 = softening(rho, T, mat)
    lam, lam1 = relaxation_rates(rho, mat)
    Lam, Lam1 = lam * T / v_s, lam1 * T / v_s
    u_c = (1 - a) / Lam
    return {"T_g": T, "alpha": a, "Lambda": Lam, "Lambda1": Lam1, "u_c": u_c, "Delta_c": u_c * a1 / Lam1}
