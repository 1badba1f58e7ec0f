"""A granular column: rectangle (2D, plane strain) or square box (3D) on a base.

Physical groups: ``base`` (bottom), ``walls_x`` (sides normal to x), ``walls_y`` (3D: sides
normal to y), ``top`` (free surface), cells ``grains``. The vertical axis is y in 2D, z in 3D.
The mesh is refined toward the base corners by ``corner_refinement`` (ratio of the local to
the global size; 1 = uniform).
"""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

from gsh_fem.fem.domain import Domain
from gsh_fem.meshes.common import box_of, build, check_h, physical_groups, positive, refine_near

BOUNDARIES = ("base", "walls_x", "walls_y", "top")


def column(
    comm: MPI.Comm,
    width: float,
    height: float,
    h: float,
    dim: int = 2,
    corner_refinement: float = 1.0,
    msh_file: str | Path | None = None,
) -> Domain:
    """Column of the given width (and depth, in 3D) and height; characteristic mesh size h."""
    positive(width=width, height=height, corner_refinement=corner_refinement)
    check_h(h, width, height)
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim}")

    def make(model) -> None:
        occ = model.occ
        if dim == 2:
            occ.addRectangle(0, 0, 0, width, height)
        else:
            occ.addBox(0, 0, 0, width, width, height)
        occ.synchronize()
        up = dim - 1  # the vertical axis
        tol = 1e-5 * height

        def classify(c, ext):
            if abs(c[up]) < tol:
                return "base"
            if abs(c[up] - height) < tol:
                return "top"
            return "walls_x" if ext[0] < tol else "walls_y"

        physical_groups(model, dim, classify)
        corners = [(0, t) for _, t in model.getEntities(0) if abs(box_of(occ, 0, t)[0][up]) < 1e-5 * height]
        refine_near(model, corners, h, corner_refinement, 0.5 * width)
        model.mesh.generate(dim)

    dom = build(comm, "column", dim, make, msh_file)
    dom.info.update({"width": width, "height": height, "h": h, "dim": dim})
    return dom
