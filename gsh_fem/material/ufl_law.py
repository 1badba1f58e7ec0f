"""UFL layer of the GSH law: strain tensors and the energy of ``material.law`` as UFL.

Plane strain embeds the 2D strain in a 3x3 tensor (u_33 = 0): the deviator, u_s and u_t
must be those of the 3D tensor, not of its 2x2 block.
"""

from __future__ import annotations

from typing import Any

import ufl

from gsh_fem.material import law
from gsh_fem.material.parameters import Material


def strain_tensor(disp: Any) -> ufl.core.expr.Expr:
    """3x3 small strain sym(grad disp) (tension positive); 2D means plane strain."""
    e = ufl.sym(ufl.grad(disp))
    if e.ufl_shape == (3, 3):
        return e
    return ufl.as_tensor([[e[0, 0], e[0, 1], 0], [e[1, 0], e[1, 1], 0], [0, 0, 0]])


def invariants(u: Any) -> tuple[Any, Any, Any, Any]:
    """(Delta = -tr u, u_s^2 = u*:u*, u_t^3 = tr(u*.u*.u*), u*) of a 3x3 UFL tensor."""
    Delta = -ufl.tr(u)
    ustar = ufl.dev(u)
    us2 = ufl.inner(ustar, ustar)
    ut3 = ufl.tr(ustar * ustar * ustar)
    return Delta, us2, ut3, ustar


def B_field(rho: Any, mat: Material) -> Any:
    """B(rho) [2b-4] for a float, Constant or Function density."""
    return law.B_of_rho(rho, mat)


def contact_compression(Delta: Any, delta: Any) -> Any:
    """Smooth positive part (Delta + sqrt(Delta^2 + delta^2))/2 of the compression.

    Equals Delta up to delta^2/(4 Delta) in compression and decays like delta^2/(4|Delta|) in
    tension, so grains apart keep a vanishing stiffness instead of none and the 1/sqrt(Delta)
    terms of the shear stiffness stay bounded at free surfaces (the ``contact_strain``
    regularisation of the static solver; delta = 0 gives the exact law)."""
    return (Delta + ufl.sqrt(Delta**2 + delta**2)) / 2


def elastic_energy(u: Any, B: Any, mat: Material, delta: Any = 0.0, plastic: bool = False) -> Any:
    """w_Delta(u) of ``law.elastic_energy``: exactly zero in tension (Delta <= 0) for delta = 0,
    else evaluated at the smooth positive part of Delta (see contact_compression). With
    ``plastic``, beyond the static yield ray the energy is ``law.plastic_energy``."""
    Delta, us2, ut3, _ = invariants(u)
    exact = isinstance(delta, (int, float)) and delta == 0
    D = ufl.max_value(Delta, 1e-300) if exact else contact_compression(Delta, delta)
    w = law.elastic_energy(D, us2, ut3, B, mat, ufl)
    if plastic:
        us = ufl.sqrt(us2 + 1e-300)
        beyond = ufl.gt(us, mat.yield_strain_ratio * D)
        w = ufl.conditional(beyond, law.plastic_energy(D, us, B, mat, ufl), w)
    if exact:  # grains apart: no energy (max_value above keeps the unused branch finite)
        return ufl.conditional(ufl.gt(Delta, 0), w, 0)
    return w


def elastic_stress(u: Any, B: Any, mat: Material, delta: Any = 0.0, plastic: bool = False) -> Any:
    """pi = -dw/du (compression positive) [2b-2a], by differentiating the energy."""
    uv = ufl.variable(u)
    return -ufl.diff(elastic_energy(uv, B, mat, delta, plastic), uv)


def linear_energy(u: Any, K: Any, G: Any) -> Any:
    """Isotropic linear elastic energy K/2 tr(u)^2 + G u*:u* (predictor, regularisation)."""
    return 0.5 * K * ufl.tr(u) ** 2 + G * ufl.inner(ufl.dev(u), ufl.dev(u))
