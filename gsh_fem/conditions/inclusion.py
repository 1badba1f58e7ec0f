"""A rigid inclusion in the grains: a region whose strain rate is penalised.

A rigid body moves by translation and rotation only, D(v) = 0 in it. Inside the region the
total stress gets a viscous part, sigma_r = -2 eta D(v) (compression positive, as GSH's
stress), so that for eta far above the grains' effective viscosity around it (their stress
over their strain rate) the region moves rigidly and carries its load as a body would. eta is
a penalty, a named number: its effect on what is read is measured where it is used
(docs/dynamics.md, "Nonlocal fluidization"). In an axisymmetric domain with swirl the rigid
motions that keep the symmetry are a translation along the axis and a rotation about it; the
penalty leaves both free.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gsh_fem.errors import InputError


@dataclass(frozen=True)
class RigidInclusion:
    """The cells whose midpoints satisfy ``inside(x)`` move rigidly, up to the penalty
    ``viscosity`` (Pa s)."""

    inside: Callable[[np.ndarray], np.ndarray]
    viscosity: float = 1e10

    def __post_init__(self) -> None:
        if not (math.isfinite(self.viscosity) and self.viscosity > 0):
            raise InputError(f"rigid inclusion: viscosity must be > 0 Pa s and finite, got {self.viscosity}")
