"""Sand pile: half of a 2D wedge (plane strain) or a quarter of a 3D cone, slope angle theta.

The apex is on the axis x = 0 (2D) or x = y = 0 (3D); symmetry planes carry the groups
``axis`` (x = 0) and, in 3D, ``axis_y`` (y = 0). Other groups: ``base`` (z = 0), ``surface``
(the free slope), cells ``grains``. Refined toward the apex and the toe by the ratio
``refinement``.

With ``layers = (kind, n, core)`` the mesh conforms to the layers of a staged construction
(``problems/pile.py``), so that each stage's free surface is a straight line or a plane instead
of a staircase of cell faces: ``horizontal``, n layers of equal height; ``surface``, a core pile
of base radius ``core`` R and n - 1 shells of equal thickness parallel to the slope.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from mpi4py import MPI

from gsh_fem.errors import InputError
from gsh_fem.fem.domain import Domain
from gsh_fem.meshes.common import box_of, build, check_h, physical_groups, positive, refine_near

BOUNDARIES = ("base", "axis", "axis_y", "surface")


def layer_scales(kind: str, n: int, core: float) -> list[float]:
    """Interfaces of the construction layers: heights z/H (horizontal) or the scale s of the
    similar pile each interface bounds (surface), innermost first."""
    if kind == "horizontal":
        return [k / n for k in range(1, n)]
    return [core + (1.0 - core) * k / (n - 1) for k in range(n - 1)]


def layer_of(x: np.ndarray, dim: int, R: float, theta: float, n: int, kind: str, core: float) -> np.ndarray:
    """Construction layer (0 first) of points x (columns) of a pile of base radius R and slope
    theta (radians), bounded by the interfaces of ``layer_scales``: the height z/H (horizontal)
    or the scale of the similar pile through the point (surface) is counted against them."""
    H = R * math.tan(theta)
    z = x[dim - 1]
    r = x[0] if dim == 2 else np.hypot(x[0], x[1])
    s = z / H if kind == "horizontal" else (z + r * math.tan(theta)) / H
    return np.searchsorted(layer_scales(kind, n, core), s).astype(int)


def layer_cells(
    domain: Domain, R: float, slope_deg: float, kind: str, n: int, core: float
) -> list[np.ndarray] | None:
    """Local cells (owned then ghost) of each of the n construction layers of the pile (base
    radius R, slope in degrees), by their midpoints; None for ``kind`` "one-go"."""
    if kind == "one-go":
        return None
    msh, d = domain.mesh, domain.gdim
    imap = msh.topology.index_map(msh.topology.dim)
    count = imap.size_local + imap.num_ghosts
    mid = msh.geometry.x[:, :d][msh.geometry.dofmaps[0][:count]].mean(axis=1).T
    layer = layer_of(mid, d, R, math.radians(slope_deg), n, kind, core)
    return [np.nonzero(layer == k)[0] for k in range(n)]


def pile(
    comm: MPI.Comm,
    radius: float,
    slope_deg: float,
    h: float,
    dim: int = 2,
    refinement: float = 0.3,
    msh_file: str | Path | None = None,
    layers: tuple[str, int, float] | None = None,
) -> Domain:
    positive(radius=radius, slope_deg=slope_deg, refinement=refinement)
    if not 5.0 <= slope_deg <= 60.0:
        raise InputError(f"pile slope_deg = {slope_deg!r} must be in [5, 60] degrees")
    height = radius * math.tan(math.radians(slope_deg))
    check_h(h, radius, height)

    def make(model) -> None:
        occ = model.occ

        def similar(s):  # the pile scaled by s about the base centre
            if dim == 2:
                p = [occ.addPoint(0, 0, 0), occ.addPoint(s * radius, 0, 0), occ.addPoint(0, s * height, 0)]
                lines = [occ.addLine(p[0], p[1]), occ.addLine(p[1], p[2]), occ.addLine(p[2], p[0])]
                return occ.addPlaneSurface([occ.addCurveLoop(lines)])
            cone = occ.addCone(0, 0, 0, 0, 0, s * height, s * radius, 0)
            quarter = occ.addBox(0, 0, 0, 2 * radius, 2 * radius, 2 * height)
            return occ.intersect([(3, cone)], [(3, quarter)])[0][0][1]

        body = similar(1.0)
        if layers is not None:
            kind, n, core = layers
            tools = []
            for s in layer_scales(kind, n, core):
                if kind == "surface":
                    tools.append((dim, similar(s)))
                else:  # the part of the pile below z = s H
                    box = (
                        occ.addRectangle(0, 0, 0, radius, s * height)
                        if dim == 2
                        else occ.addBox(0, 0, 0, radius, radius, s * height)
                    )
                    tools += occ.intersect([(dim, box)], [(dim, body)], removeTool=False)[0]
            occ.fragment([(dim, body)], tools)
        occ.synchronize()
        up, tol = dim - 1, 1e-5 * radius + 1e-6

        def classify(c, ext):
            if ext[up] < tol and abs(c[up]) < tol:
                return "base"
            if ext[0] < tol and abs(c[0]) < tol:
                return "axis"
            if dim == 3 and ext[1] < tol and abs(c[1]) < tol:
                return "axis_y"
            return "surface"

        physical_groups(model, dim, classify)
        apex = [(0, t) for _, t in model.getEntities(0) if abs(box_of(occ, 0, t)[0][up] - height) < tol]
        toe = [
            (d, t)
            for d, t in model.getEntities(dim - 2)
            if abs(box_of(occ, d, t)[0][up]) < tol
            and box_of(occ, d, t)[1][up] < tol
            and max(box_of(occ, d, t)[0][:up]) > 0.5 * radius
            or (
                d == 0
                and dim == 3
                and abs(box_of(occ, d, t)[0][up]) < tol
                and math.hypot(*box_of(occ, d, t)[0][:2]) > 0.99 * radius
            )
        ]
        refine_near(model, apex, h, refinement, 0.3 * radius, extra=[(toe, refinement, 0.3 * radius)])
        model.mesh.generate(dim)

    dom = build(comm, "pile", dim, make, msh_file)
    dom.info.update({"radius": radius, "slope_deg": slope_deg, "height": height, "h": h, "dim": dim})
    return dom
