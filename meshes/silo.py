"""Silo: a granular column of width (2D slab) or diameter (3D cylinder) D and height H.

Physical groups: ``base`` (z = 0), ``wall`` (the sides; in 2D both vertical lines), ``top``
(free surface), cells ``grains``; ``axisymmetric``: the cylinder's (r, z) section, r = x in (0,
D/2), with ``axis`` (x = 0) and the ``wall`` at x = D/2. The vertical axis is y in 2D, z in 3D;
the axis of the silo is x = D/2 (2D) or x = y = 0 (3D). The mesh is refined by
``corner_refinement`` (ratio of local to global size) toward the bottom corners, where the wall
friction meets the rigid base."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mpi4py import MPI

from gsh_fem.fem.domain import Domain
from gsh_fem.fem.domain import axisymmetric as domain_axisymmetric
from gsh_fem.meshes.common import box_of, build, check_h, physical_groups, positive, refine_near

BOUNDARIES = ("base", "wall", "top")


def silo(
    comm: MPI.Comm,
    diameter: float,
    height: float,
    h: float,
    dim: int = 2,
    corner_refinement: float = 0.4,
    msh_file: str | Path | None = None,
    axisymmetric: bool = False,
) -> Domain:
    positive(diameter=diameter, height=height, corner_refinement=corner_refinement)
    check_h(h, diameter / 2 if axisymmetric else diameter, height)
    if dim not in (2, 3) or (axisymmetric and dim != 2):
        raise ValueError(f"dim must be 2 or 3 (2 when axisymmetric), got {dim}")

    def make(model) -> None:
        occ = model.occ
        if axisymmetric:  # the section r in (0, D/2): the axis at x = 0, the wall at x = D/2
            occ.addRectangle(0, 0, 0, diameter / 2, height)
        elif dim == 2:
            occ.addRectangle(0, 0, 0, diameter, height)
        else:
            occ.addCylinder(0, 0, 0, 0, 0, height, diameter / 2)
        occ.synchronize()
        up = dim - 1
        tol = 1e-5 * height

        def classify(c, ext):
            if ext[up] < tol:
                return "base" if abs(c[up]) < tol else "top"
            return "axis" if axisymmetric and abs(c[0]) < tol else "wall"

        physical_groups(model, dim, classify)
        # the bottom rim: the two corner points (2D; the wall's, axisymmetric) or the base circle (3D)
        rim = [
            (d, t)
            for d, t in model.getEntities(dim - 2)
            if abs(box_of(occ, d, t)[0][up]) < tol
            and box_of(occ, d, t)[1][up] < tol
            and not (axisymmetric and box_of(occ, d, t)[0][0] < tol)
        ]
        refine_near(model, rim, h, corner_refinement, 0.5 * diameter)
        model.mesh.generate(dim)

    dom = build(comm, "silo", dim, make, msh_file)
    dom.info.update(
        {"diameter": diameter, "height": height, "h": h, "dim": dim, "corner_refinement": corner_refinement}
    )
    return domain_axisymmetric(dom) if axisymmetric else dom


def wall_normal(dim: int, diameter: float, axisymmetric: bool = False):
    """Outward unit normal of the wall at points x (columns)."""
    if axisymmetric:  # the wall r = D/2 of the section
        return lambda x: np.vstack([np.ones(x.shape[1]), np.zeros(x.shape[1])])
    if dim == 2:
        return lambda x: np.vstack([np.sign(x[0] - diameter / 2), np.zeros(x.shape[1])])

    def normal(x):
        r = np.sqrt(x[0] ** 2 + x[1] ** 2)
        r = np.where(r > 0, r, 1.0)
        return np.vstack([x[0] / r, x[1] / r, np.zeros(x.shape[1])])

    return normal
