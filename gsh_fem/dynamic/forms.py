"""UFL layer of the GSH balance equations (docs/theory.md, "Balance equations").

Unknowns of one time step: the velocity v, the elastic strain u (its independent components in
a DG vector), the density rho and, unless prescribed, the granular temperature T_g. Time
derivatives are backward-difference formulas ``Dt(y) = (a0 y + a1 y_n + a2 y_nm1)/dt`` with
coefficients held in Constants (backward Euler: 1, -1, 0; variable-step BDF2 otherwise).
The local right-hand sides are the same expressions as the element tests' (``element.py``),
written with the same ``law`` functions, so a uniform FEM state follows the element ODE exactly.

Each residual is scaled to be dimensionless per unit volume (stress by p_scale, strain by
Delta_scale, density by rho_scale, entropy by s_scale) so that one Newton tolerance fits all.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import ufl

from gsh_fem.material import law
from gsh_fem.material import ufl_law as forms
from gsh_fem.material.parameters import Material

# independent components of the 3x3 elastic strain: plane strain keeps u_33 (it relaxes even
# where v_33 = 0) but has u_13 = u_23 = 0
COMPONENTS = {2: ((0, 0), (1, 1), (2, 2), (0, 1)), 3: ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))}


def strain_from_components(c: Any, gdim: int) -> Any:
    """3x3 symmetric UFL tensor from the component vector (order of COMPONENTS[gdim])."""
    t = [[0, 0, 0], [0, 0, 0], [0, 0, 0]]
    for k, (i, j) in enumerate(COMPONENTS[gdim]):
        t[i][j] = t[j][i] = c[k]
    return ufl.as_tensor(t)


@dataclass
class Scales:
    """Equation scales: stress (Pa), elastic strain, density (kg/m^3), entropy b rho T (Pa s),
    length (m)."""

    p: float
    Delta: float
    rho: float
    s: float
    length: float

    @classmethod
    def of(cls, u: Any, rho: float, T_g: float, mat: Material, length: float) -> Scales:
        """The scales of a uniform state (elastic strain u, 3x3) on a body of size ``length``:
        p = B Delta^1.5, s = b rho max(T_g, 1e-3 /s)."""
        Delta = max(-float(np.trace(u)), 1e-8)
        T_s = max(T_g, 1e-3)
        return cls(
            p=float(law.B_of_rho(rho, mat)) * Delta**1.5,
            Delta=Delta,
            rho=rho,
            s=float(law.b_of_rho(rho, mat)) * rho * T_s,
            length=length,
        )


@dataclass
class BDF:
    """Backward-difference coefficients as UFL-visible Constants (set before each step)."""

    a0: Any
    a1: Any
    a2: Any
    dt: Any

    def Dt(self, y: Any, y_n: Any, y_nm1: Any) -> Any:
        return (self.a0 * y + self.a1 * y_n + self.a2 * y_nm1) / self.dt


def positive(T: Any) -> Any:
    """T_g in the coefficients: negative Newton iterates act as T_g = 0."""
    return ufl.max_value(T, 0)


def total_stress(
    u: Any, rho: Any, T: Any, vrate: Any, mat: Material, delta: Any = 0.0, plastic: bool = False
) -> Any:
    """sigma = (1 - alpha) pi + P_T I - zeta_g v_ll I - alpha1 P_Delta u* - eta_g v*  [2c-2]
    (compression positive, 3x3); ``plastic``: pi beyond the static yield ray from the static
    solver's convex continuation (``law.plastic_energy``)."""
    Tp = positive(T)
    pi = forms.elastic_stress(u, law.B_of_rho(rho, mat), mat, delta, plastic)
    P_D = ufl.tr(pi) / 3
    a, a1 = law.softening(rho, Tp, mat)
    eta, zeta = law.viscosities(rho, Tp, mat)
    PT = law.seismic_pressure(rho, Tp, mat)
    I3 = ufl.Identity(3)
    return (1 - a) * pi + (PT - zeta * ufl.tr(vrate)) * I3 - a1 * P_D * ufl.dev(u) - eta * ufl.dev(vrate)


def strain_rate_rhs(u: Any, rho: Any, T: Any, vrate: Any, mat: Material) -> Any:
    """d_t u from [2c-7xx, 2c-8]: d_t Delta = -(1 - alpha) v_ll + alpha1 u*:v* - lambda1 T Delta,
    d_t u* = (1 - alpha) v* - lambda T u*; returned as the 3x3 tensor d_t u* - d_t Delta I/3."""
    Tp = positive(T)
    a, a1 = law.softening(rho, Tp, mat)
    lam, lam1 = law.relaxation_rates(rho, mat)
    Delta = -ufl.tr(u)
    ustar, vstar = ufl.dev(u), ufl.dev(vrate)
    dDelta = -(1 - a) * ufl.tr(vrate) + a1 * ufl.inner(ustar, vstar) - lam1 * Tp * Delta
    return (1 - a) * vstar - lam * Tp * ustar - dDelta / 3 * ufl.Identity(3)


def entropy(rho: Any, T: Any, mat: Material) -> Any:
    """s_g = b rho T_g [2b-1]."""
    return law.b_of_rho(rho, mat) * rho * T


def entropy_rhs(rho: Any, T: Any, vrate: Any, v_T: Any, mat: Material) -> Any:
    """Local part of [2c-4] in the material frame: D_t s_g = eta1 (v_s^2 + v_T^2) + zeta1 v_ll^2
    - gamma T_g - s_g v_ll (the divergence of the convective flux moved to the left)."""
    Tp = positive(T)
    t = mat.require_transport()
    eta1, _ = law.eta1_gamma1(rho, mat)
    zeta1 = t.zeta1 * ((mat.rho_cp - rho) / (mat.rho_cp - t.rho_ref)) ** t.n_zeta1
    vs2 = ufl.inner(ufl.dev(vrate), ufl.dev(vrate))
    vll = ufl.tr(vrate)
    return (
        eta1 * (vs2 + v_T**2)
        + zeta1 * vll**2
        - law.temperature_relaxation(rho, Tp, mat) * Tp
        - entropy(rho, T, mat) * vll
    )
