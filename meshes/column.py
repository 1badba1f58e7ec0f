"""A granular column: rectangle (2D, plane strain) or square box (3D) on a base.

Physical groups: ``base`` (bottom), ``walls_x`` (sides normal to x), ``walls_y`` (3D: sides
normal to y), ``top`` (free surface), cells ``grains``. The vertical axis is y in 2D, z in 3D.
The mesh is refined toward the base corners by ``corner_refinement`` (ratio of the local to
the global size; 1 = uniform).
"""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

from gsh_fem.domain import Domain
from meshes.common import build, check_h, positive

BOUNDARIES = ("base", "walls_x", "walls_y", "top")


def column(comm: MPI.Comm, width: float, height: float, h: float, dim: int = 2,
           corner_refinement: float = 1.0, msh_file: str | Path | None = None) -> Domain:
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
        tdim = dim
        up = dim - 1  # the vertical axis
        groups: dict[str, list[int]] = {"base": [], "walls_x": [], "walls_y": [], "top": []}
        for d, tag in model.getEntities(tdim - 1):
            c = occ.getCenterOfMass(d, tag)
            if abs(c[up]) < 1e-9 * height:
                groups["base"].append(tag)
            elif abs(c[up] - height) < 1e-9 * height:
                groups["top"].append(tag)
            elif abs(c[0]) < 1e-9 * width or abs(c[0] - width) < 1e-9 * width:
                groups["walls_x"].append(tag)
            else:
                groups["walls_y"].append(tag)
        for name, tags in groups.items():
            if tags:
                model.addPhysicalGroup(tdim - 1, tags, name=name)
        model.addPhysicalGroup(tdim, [t for _, t in model.getEntities(tdim)], name="grains")
        _size_field(model, dim, width, height, h, corner_refinement)
        model.mesh.generate(dim)

    dom = build(comm, "column", dim, make, msh_file)
    dom.info.update({"width": width, "height": height, "h": h, "dim": dim})
    return dom


def _size_field(model, dim: int, width: float, height: float, h: float, ratio: float) -> None:
    """Uniform size h, or h*ratio near the base corners, growing back to h over ~width/2."""
    import gmsh

    gmsh.option.setNumber("Mesh.MeshSizeMax", h)
    gmsh.option.setNumber("Mesh.MeshSizeMin", min(h, h * ratio))
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    if ratio >= 1.0:
        return
    corners = [t for d, t in model.getEntities(0)
               if abs(model.occ.getBoundingBox(0, t)[dim - 1]) < 1e-9 * height]
    dist = model.mesh.field.add("Distance")
    model.mesh.field.setNumbers(dist, "PointsList", corners)
    thr = model.mesh.field.add("Threshold")
    model.mesh.field.setNumber(thr, "InField", dist)
    model.mesh.field.setNumber(thr, "SizeMin", h * ratio)
    model.mesh.field.setNumber(thr, "SizeMax", h)
    model.mesh.field.setNumber(thr, "DistMin", 0.0)
    model.mesh.field.setNumber(thr, "DistMax", 0.5 * width)
    model.mesh.field.setAsBackgroundMesh(thr)
