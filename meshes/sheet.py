"""Granular sheet: a layer of thickness h and width 2 L (2D) or 2 L x 2 L (3D) on a rigid base,
with a loading patch of width a centred on the top.

Physical groups: ``base``, ``walls_x`` (sides normal to x), ``walls_y`` (3D: sides normal to
y), ``top`` (free surface), ``patch`` (the loaded part of the top), cells ``grains``. The
vertical axis is the last one; the patch is centred on x = 0 (and y = 0). The mesh is refined
toward the patch by ``refinement``.
"""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

from gsh_fem.errors import InputError
from gsh_fem.fem.domain import Domain
from gsh_fem.meshes.common import build, check_h, physical_groups, positive, refine_near

BOUNDARIES = ("base", "walls_x", "walls_y", "top", "patch")


def sheet(
    comm: MPI.Comm,
    thickness: float,
    half_width: float,
    patch: float,
    h: float,
    dim: int = 2,
    refinement: float = 0.2,
    msh_file: str | Path | None = None,
) -> Domain:
    positive(thickness=thickness, half_width=half_width, patch=patch, refinement=refinement)
    check_h(h, thickness, half_width)
    if patch >= half_width:
        raise InputError(f"patch width {patch!r} must be smaller than the half width {half_width!r}")

    def make(model) -> None:
        occ = model.occ
        L, a = half_width, patch / 2
        if dim == 2:  # the patch is imprinted on the top face (no sliver volume)
            body = occ.addRectangle(-L, 0, 0, 2 * L, thickness)
            cut = occ.addLine(occ.addPoint(-a, thickness, 0), occ.addPoint(a, thickness, 0))
        else:
            body = occ.addBox(-L, -L, 0, 2 * L, 2 * L, thickness)
            cut = occ.addRectangle(-a, -a, thickness, 2 * a, 2 * a)
        occ.fragment([(dim, body)], [(dim - 1, cut)])
        occ.synchronize()
        up, tol = dim - 1, 1e-5 * thickness + 1e-6

        def classify(c, ext):
            if ext[up] < tol and abs(c[up]) < tol:
                return "base"
            if ext[up] < tol and abs(c[up] - thickness) < tol:
                return "patch" if max(ext[:up]) < 2 * a + tol else "top"
            if ext[up] > 0.5 * thickness:
                return "walls_x" if ext[0] < tol else "walls_y"
            return None

        groups = physical_groups(model, dim, classify)
        near = [(dim - 1, t) for t in groups["patch"]]
        refine_near(model, near, h, refinement, 2 * thickness)
        model.mesh.generate(dim)

    dom = build(comm, "sheet", dim, make, msh_file)
    dom.info.update({"thickness": thickness, "half_width": half_width, "patch": patch, "h": h, "dim": dim})
    return dom
