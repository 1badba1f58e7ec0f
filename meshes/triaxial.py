"""Triaxial sample: a cylinder of diameter D and height H (3D, one quarter by symmetry) or a
plane-strain specimen of width D (2D, one half).

Physical groups: ``bottom`` (z = 0 platen), ``top`` (z = H platen), ``side`` (the membrane:
mantle in 3D, x = D/2 in 2D), symmetry planes ``sym_x`` (x = 0) and, in 3D, ``sym_y`` (y = 0);
cells ``grains``. The axis of the sample is x = 0 (2D) or x = y = 0 (3D); the vertical is y
in 2D, z in 3D. In 3D the mesh is a layered extrusion of a quarter-disc mesh (vertical membrane
facets); ``edge_refinement`` (local / global size) refines toward the platen edges in 2D and
sets the layer height h * edge_refinement in 3D.
"""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

from gsh_fem.fem.domain import Domain
from gsh_fem.meshes.common import box_of, build, check_h, physical_groups, positive, refine_near

BOUNDARIES = ("bottom", "top", "side", "sym_x")


def triaxial_sample(
    comm: MPI.Comm,
    diameter: float,
    height: float,
    h: float,
    dim: int = 3,
    edge_refinement: float = 1.0,
    msh_file: str | Path | None = None,
    layered: bool = True,
) -> Domain:
    positive(diameter=diameter, height=height, edge_refinement=edge_refinement)
    check_h(h, diameter, height)
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim}")
    R = diameter / 2

    def make(model) -> None:
        occ = model.occ
        if dim == 2:
            occ.addRectangle(0, 0, 0, R, height)
        else:  # a quarter disc extruded in layers: the membrane facets are then vertical, so a
            # uniform state is exact on the faceted mantle (a free mesh tilts them: spurious shear)
            o, a, b = occ.addPoint(0, 0, 0), occ.addPoint(R, 0, 0), occ.addPoint(0, R, 0)
            loop = occ.addCurveLoop([occ.addLine(o, a), occ.addCircleArc(a, o, b), occ.addLine(b, o)])
            disc = occ.addPlaneSurface([loop])
            layers = max(1, round(height / (h * edge_refinement)))
            occ.extrude([(2, disc)], 0, 0, height, numElements=[layers] if layered else [])
        occ.synchronize()
        up = dim - 1
        tol = 1e-5 * max(R, height)  # gmsh pads bounding boxes by ~1e-7

        def classify(lo, ext):
            if ext[up] < tol:
                return "bottom" if abs(lo[up]) < tol else "top"
            if ext[0] < tol and abs(lo[0]) < tol:
                return "sym_x"
            if dim == 3 and ext[1] < tol and abs(lo[1]) < tol:
                return "sym_y"
            return "side"

        physical_groups(model, dim, classify)

        def platen_edge(d, t):
            centre, ext = box_of(occ, d, t)
            if ext[up] > tol:
                return False
            return abs(centre[0] - R) < tol if dim == 2 else ext[0] > tol and ext[1] > tol

        edges = [(d, t) for d, t in model.getEntities(dim - 2) if platen_edge(d, t)]
        refine_near(model, edges, h, edge_refinement, 0.3 * R)
        model.mesh.generate(dim)

    dom = build(comm, "triaxial", dim, make, msh_file)
    dom.info.update(
        {
            "diameter": diameter,
            "height": height,
            "h": h,
            "dim": dim,
            "edge_refinement": edge_refinement,
            "layered": layered,
        }
    )
    return dom
