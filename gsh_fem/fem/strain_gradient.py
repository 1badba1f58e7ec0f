"""The strain-gradient energy [GSE3] on a discontinuous elastic strain: symmetric interior penalty.

The seed adds w_g = K_g/2 grad_k u_ij grad_k u_ij to the elastic energy (K_g =
``law.gradient_stiffness``: l_g^2 times the shear stiffness, vanishing with the contacts). Its
variation in a direction q is

    dW_g[q] = int K_g grad u : grad q - 1/2 K_g' |grad u|^2 tr q dx      (K_g' = dK_g/dDelta)

(boundary term: phi_ijk n_k = K_g d_n u_ij = 0, no double traction on any boundary), and the
elastic stress gains pi_g = -dW_g/du = div(K_g grad u) + K_g'/2 |grad u|^2 I: the seed's
grad_k phi_ijk ~ lap u_ij and, from the contacts' stiffening, the pressure ~ 1/l^2 of a band.

Why interior penalty: the time stepper keeps u in DG_{k-1}, the space of grad v, so that a
uniform state follows the element test exactly; a continuous u would need a projection of grad v
and a mixed field for pi_g. On broken fields the gradient energy is the symmetric interior
penalty (SIPG) energy

    E_h(u) = sum_K int_K K_g/2 |grad u|^2 - sum_F int_F ({K_g grad u}.n : [u] - beta {K_g}/(2h) |[u]|^2)

with [.] the jump across an interior facet, {.} the average, h the mean cell diameter, beta the
``penalty`` (coercive for beta above a few units for u in DG1; measured in
benchmarks/gradient_mms.py). ``gradient_work`` is its exact variation dE_h[q], the K_g' terms
on the facets included: they vanish with the jumps (the form is consistent), and without them
the linearised form is not adjoint consistent (DG2: L2 error h^2 instead of h^3, measured).
u needs degree >= 1: on DG0, grad u = 0 in the cells and only the penalty remains, which is no
discretisation of the Laplacian on a general mesh. Periodic boundaries carry no facet terms:
fields that vary across them are not coupled there.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import ufl

from gsh_fem.material import law
from gsh_fem.material import ufl_law as forms
from gsh_fem.material.parameters import Material

Gradient = Callable[[Any], Any]  # a field's gradient, the derivative direction last


def strain_direction(dK: Any, q: Any) -> Any:
    """dK_g[q] = -dK_g/dDelta tr q, the variation of K_g in the strain direction q."""
    return -dK * ufl.tr(q)


def _in_contact(Delta: Any, delta: Any) -> Any:
    """The compression the gradient moduli see: ``ufl_law.contact_compression`` (its smooth
    positive part), or max(Delta, 0) for delta = 0 (no stiffness, no gradient stress in tension)."""
    exact = isinstance(delta, (int, float)) and delta == 0
    return ufl.max_value(Delta, 1e-30) if exact else forms.contact_compression(Delta, delta)


def density_stiffness_and_slope(u: Any, rho: Any, mat: Material, delta: Any = 0.0) -> tuple[Any, Any]:
    """(K_rho, dK_rho/drho) of ``law.density_gradient_stiffness`` (its dependence on the strain
    is not varied: the density energy does no work on u)."""
    pos = _in_contact(-ufl.tr(u), delta)
    r = ufl.variable(rho)
    K = law.density_gradient_stiffness(pos, law.B_of_rho(r, mat), r, mat)
    return K, ufl.diff(K, r)


def stiffness_and_slope(u: Any, rho: Any, mat: Material, delta: Any = 0.0) -> tuple[Any, Any]:
    """(K_g, dK_g/dDelta) at the elastic strain u (3x3) and density rho, Delta in contact
    (``_in_contact``)."""
    D = ufl.variable(-ufl.tr(u))
    K = law.gradient_stiffness(_in_contact(D, delta), law.B_of_rho(rho, mat), mat, ufl)
    return K, ufl.diff(K, D)


def _normal(msh: Any, G: Any) -> Any:
    """The '+' facet normal, padded with a zero hoop component where the gradient G has one."""
    n = ufl.FacetNormal(msh)("+")
    if G.ufl_shape[-1] == n.ufl_shape[0]:
        return n
    return ufl.as_vector([n[0], n[1], 0])


def gradient_energy(u: Any, K: Any, dx: Any, dS: Any, penalty: float, grad: Gradient = ufl.grad) -> Any:
    """E_h(u) of the module docstring (J, or J/m in plane strain); ``grad``: the domain's
    gradient (``Domain.gradient``: with its hoop part when axisymmetric; dx, dS weighted)."""
    msh = dx.ufl_domain()
    h = ufl.avg(ufl.CellDiameter(msh))
    Gu, ju = grad(u), ufl.jump(u)
    n = _normal(msh, Gu)
    cells = 0.5 * K * ufl.inner(Gu, Gu) * dx
    return (
        cells
        + (-ufl.inner(ufl.dot(ufl.avg(K * Gu), n), ju) + 0.5 * penalty * ufl.avg(K) / h * ufl.inner(ju, ju))
        * dS
    )


def gradient_work(
    u: Any, q: Any, K: Any, dKq: Any, dx: Any, dS: Any, penalty: float, grad: Gradient = ufl.grad
) -> Any:
    """dE_h(u)[q], the variation of ``gradient_energy`` in the direction q (UFL fields on broken
    spaces, 3x3 tensors or scalars; q may be any expression, e.g. (1 - alpha) eps(w)): the work
    of the gradient stress. ``K`` the modulus, ``dKq`` its variation in the direction q (for the
    strain: -dK/dDelta tr q, ``stiffness_and_slope``), ``dS`` the interior facets, ``grad`` the
    domain's gradient (as in ``gradient_energy``)."""
    msh = dx.ufl_domain()
    h = ufl.avg(ufl.CellDiameter(msh))
    Gu, Gq = grad(u), grad(q)
    n = _normal(msh, Gu)
    cells = (K * ufl.inner(Gu, Gq) + 0.5 * dKq * ufl.inner(Gu, Gu)) * dx
    ju, jq = ufl.jump(u), ufl.jump(q)
    facets = (
        -ufl.inner(ufl.dot(ufl.avg(K * Gu), n), jq)
        - ufl.inner(ufl.dot(ufl.avg(K * Gq + dKq * Gu), n), ju)
        + penalty / h * (ufl.avg(K) * ufl.inner(ju, jq) + 0.5 * ufl.avg(dKq) * ufl.inner(ju, ju))
    ) * dS
    return cells + facets
