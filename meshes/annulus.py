"""Annular gap: the (r, z) section of the grains between two coaxial cylinders, for the
axisymmetric scenes with swirl (annular_shear.py, intruder.py).

A structured rectangle r in (R_i, R_i + gap), z in (0, H), ``nr`` cells across the gap and as
many along z as keep them square; boundaries ``inner``, ``outer``, ``bottom``, ``top``.
"""

from __future__ import annotations

import numpy as np
from dolfinx import mesh as dmesh
from mpi4py import MPI

from gsh_fem.errors import InputError
from gsh_fem.fem.domain import Domain, axisymmetric, tag_boundaries


def annulus(comm: MPI.Comm, inner_radius: float, gap: float, height: float, nr: int) -> Domain:
    """The gap's section as an axisymmetric Domain (refused: a radius, gap or height <= 0, or
    fewer than 4 cells across)."""
    if not (inner_radius > 0 and gap > 0 and height > 0):
        raise InputError(
            f"annulus: inner radius, gap and height must be > 0, got {inner_radius}, {gap}, {height}"
        )
    if nr < 4:
        raise InputError(f"annulus: nr must be >= 4 (cells across the gap), got {nr}")
    Ri, Ro = inner_radius, inner_radius + gap
    nz = max(1, round(nr * height / gap))
    msh = dmesh.create_rectangle(comm, [[Ri, 0.0], [Ro, height]], [nr, nz])
    tol = 1e-9 * Ro
    where = {
        "inner": lambda x: np.abs(x[0] - Ri) < tol,
        "outer": lambda x: np.abs(x[0] - Ro) < tol,
        "bottom": lambda x: np.abs(x[1]) < tol,
        "top": lambda x: np.abs(x[1] - height) < tol,
    }
    dom = axisymmetric(tag_boundaries(msh, where, name="annulus"))
    dom.info.update({"inner_radius": Ri, "gap": gap, "height": height, "nr": nr, "nz": nz})
    return dom
