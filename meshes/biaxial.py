"""Biaxial (plane-strain) specimen: the whole W x H rectangle, unstructured triangles (a
structured mesh's diagonals would steer a shear band).

Physical groups: ``bottom`` (y = 0, both halves of the base platen), ``pin`` (the middle
``pin_width`` of the base: held sideways too, so that smooth platens leave no rigid sliding),
``top`` (y = H), ``left`` (x = 0, with the dent if any) and ``right`` (x = W), the membrane
sides; cells ``grains``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from mpi4py import MPI

from gsh_fem.errors import InputError
from gsh_fem.fem.domain import Domain
from gsh_fem.meshes.common import build, check_h, physical_groups, positive

BOUNDARIES = ("bottom", "pin", "top", "left", "right")


def biaxial_sample(
    comm: MPI.Comm,
    width: float,
    height: float,
    h: float,
    pin_width: float | None = None,
    dent: float = 0.0,
    dent_width: float | None = None,
    msh_file: str | Path | None = None,
) -> Domain:
    """The specimen with mesh size h (the pin: one cell wide unless ``pin_width`` is given) and,
    for ``dent`` > 0, its left side pushed in by x = dent exp(-((y - H/2)/R)^2), R =
    ``dent_width`` (default W/8): a smooth weak spot (no corner, no stress singularity) that
    leaves the isotropic start in equilibrium."""
    positive(width=width, height=height)
    R = width / 8 if dent_width is None else dent_width
    if not 0 <= dent < width / 10:
        raise InputError(f"dent depth {dent!r} must lie in [0, W/10) m")
    if dent > 0 and not 0 < R < height / 4:
        raise InputError(f"dent width {R!r} must lie in (0, H/4) m")
    check_h(h, width, height)
    pin = h if pin_width is None else pin_width
    if not 0 < pin < width / 2:
        raise InputError(f"pin width {pin!r} must lie in (0, W/2 = {width / 2!r}) m")

    def make(model) -> None:
        import gmsh

        occ = model.occ
        xs = (0.0, (width - pin) / 2, (width + pin) / 2, width)
        base = [occ.addPoint(x, 0, 0) for x in xs]
        tr, tl = occ.addPoint(width, height, 0), occ.addPoint(0, height, 0)
        pts = [*base, tr, tl]
        lines = [occ.addLine(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts) - 1)]
        if dent > 0:  # the left side as a smooth spline through x = dent exp(-((y - H/2)/R)^2)
            ys = np.linspace(height, 0.0, 81)[1:-1]
            inner = [occ.addPoint(dent * math.exp(-(((y - height / 2) / R) ** 2)), y, 0) for y in ys]
            lines.append(occ.addSpline([tl, *inner, base[0]]))
        else:
            lines.append(occ.addLine(tl, base[0]))
        occ.addPlaneSurface([occ.addCurveLoop(lines)])
        occ.synchronize()
        tol = 1e-5 * max(width, height)  # gmsh pads bounding boxes by ~1e-7

        def classify(centre, ext):
            if ext[1] < tol:
                if centre[1] > height / 2:
                    return "top"
                return "pin" if abs(centre[0] - width / 2) < pin / 2 else "bottom"
            return "left" if centre[0] < width / 2 else "right"

        physical_groups(model, 2, classify)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.option.setNumber("Mesh.MeshSizeMin", min(h, pin))
        gmsh.option.setNumber("Mesh.Algorithm", 6)  # frontal-Delaunay: near-equilateral triangles
        model.mesh.generate(2)

    dom = build(comm, "biaxial", 2, make, msh_file, shared_facets=True)  # for the gradient energies
    dom.info.update(
        {"width": width, "height": height, "h": h, "pin_width": pin, "dent": dent, "dent_width": R}
    )
    return dom
