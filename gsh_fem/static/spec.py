"""What a static problem is, apart from its domain, material and numerical options: the
``StaticSpec`` (density, gravity and the conditions) and its check against the domain and the
material, done before any space or form is built."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem

from gsh_fem.conditions.boundary import Spring, Support, Traction
from gsh_fem.conditions.constraints import Periodic, Slip
from gsh_fem.conditions.contact import CoulombWall
from gsh_fem.constants import G
from gsh_fem.errors import InputError
from gsh_fem.fem import geometry
from gsh_fem.fem.domain import Domain
from gsh_fem.material.parameters import Material

Density = float | Callable[[np.ndarray], np.ndarray] | fem.Function


@dataclass(frozen=True)
class StaticSpec:
    """The density (kg/m^3: a number, a function of x or a Function), gravity (m/s^2, default
    -G along the last axis), supports, tractions, a body force (a UFL expression of x),
    multi-point constraints, Coulomb walls, elastic supports, and whether cells join in
    stages (construction)."""

    density: Density
    gravity: tuple[float, ...] | None = None
    supports: tuple[Support, ...] = ()
    tractions: tuple[Traction, ...] = ()
    body_force: Callable[[Any], Any] | None = None
    constraints: tuple[Periodic | Slip, ...] = ()
    walls: tuple[CoulombWall, ...] = ()
    springs: tuple[Spring, ...] = ()
    staged: bool = False


def check_spec(spec: StaticSpec, domain: Domain, material: Material) -> tuple[float, ...]:
    """One clear InputError for the first inconsistency (naming the boundary); else gravity."""
    gdim = domain.gdim
    gravity = spec.gravity
    g = tuple(gravity) if gravity is not None else tuple([0.0] * (gdim - 1) + [-G])
    if len(g) != gdim or not all(not callable(c) and math.isfinite(c) for c in g):
        raise InputError(f"gravity must be {gdim} finite numbers, got {gravity!r}")
    for s in spec.supports:
        domain.tag(s.boundary)
        if s.components is not None and not all(0 <= c < gdim for c in s.components):
            raise InputError(f"support on '{s.boundary}': components must be in [0, {gdim})")
        if callable(s.value):
            if s.components is not None:
                raise InputError(f"support on '{s.boundary}': a function value needs all components")
            continue
        if s.value is None:
            continue
        if len(s.value) != (len(s.components) if s.components else gdim):
            raise InputError(f"support on '{s.boundary}': value needs one entry per component")
        if any(callable(v) for v in s.value):
            raise InputError(
                f"support on '{s.boundary}': a static support's values are displacements at full "
                "load (numbers, or one function of x for all components), not functions of time"
            )
    for sp in spec.springs:
        domain.tag(sp.boundary)
        if not 0 <= sp.component < gdim:
            raise InputError(
                f"spring on '{sp.boundary}': component must be in [0, {gdim}), got {sp.component}"
            )
        if not (0 < sp.stiffness < math.inf):
            raise InputError(
                f"spring on '{sp.boundary}': stiffness = {sp.stiffness!r} must be a positive "
                "finite number (Pa/m)"
            )
    for t in spec.tractions:
        domain.tag(t.boundary)
        if t.vector is not None and len(t.vector) != gdim:
            raise InputError(f"traction on '{t.boundary}' needs {gdim} components")
        if callable(t.pressure) or (t.vector is not None and any(callable(v) for v in t.vector)):
            raise InputError(
                f"traction on '{t.boundary}': a static traction is its value at full load (numbers), "
                "not a function of time"
            )
    if domain.axisymmetric:
        geometry.check_axisymmetric_loads(g, spec.tractions)
    if not spec.supports:
        raise InputError("a static problem needs at least one support (rigid-body motion)")
    if any(w.limited_by_grains for w in spec.walls) and not (
        material.C_over_B == material.D1 == material.D2 == material.D3 == 0
    ):
        raise InputError(
            "walls limited by the grains need the Drucker-Prager energy (C_over_B = D1 = D2 = D3 = 0): "
            "their friction cap uses its yield cone"
        )
    return g
