"""Boundary conditions of static problems: supports (Dirichlet) and tractions (Neumann)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Support:
    """Prescribed displacement on a boundary: all components (rough/clamped) or some
    (frictionless wall: the normal one). ``value`` is the displacement at full load: one
    number per component, or (all components only) a function x -> (gdim, n) array."""

    boundary: str | int
    components: tuple[int, ...] | None = None
    value: tuple[float, ...] | Callable[[np.ndarray], np.ndarray] | None = None


def fixed(boundary: str | int) -> Support:
    """No-slip (rough) rigid boundary."""
    return Support(boundary)


def roller(boundary: str | int, component: int) -> Support:
    """Frictionless rigid wall normal to axis ``component``: that displacement is zero."""
    return Support(boundary, (component,))


@dataclass(frozen=True)
class Spring:
    """Elastic (Winkler) support: on ``boundary`` the body feels the traction -k u_c along axis
    ``component`` (k = ``stiffness``, Pa/m): a compliant base or wall. Not scaled by the load."""

    boundary: str | int
    component: int
    stiffness: float


@dataclass(frozen=True)
class Traction:
    """Cauchy traction (tension positive, Pa) on a boundary at full load; ``pressure`` adds a
    compressive normal pressure p (traction -p n)."""

    boundary: str | int
    vector: tuple[float, ...] | None = None
    pressure: float = 0.0


def pressure(boundary: str | int, p: float) -> Traction:
    """Uniform compressive pressure p (Pa) on a boundary."""
    return Traction(boundary, None, p)
