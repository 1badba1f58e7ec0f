"""Biaxial (plane-strain) specimen: the whole W x H rectangle, unstructured triangles (a
structured mesh's diagonals would steer a shear band).

Physical groups: ``bottom`` (y = 0, both halves of the base platen), ``pin`` (the middle
``pin_width`` of the base: held sideways too, so that smooth platens leave no rigid sliding),
``top`` (y = H), ``left`` (x = 0, with the dent if any) and ``right`` (x = W), the membrane
sides; cells ``grains``.

A ``BandStrip`` meshes a straight strip along the expected band finer than the rest: a band
about 11 grain diameters wide needs cells a quarter of the gradient length across it, not in
the elastic rest of the sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mpi4py import MPI

from gsh_fem.errors import InputError
from gsh_fem.fem.domain import Domain
from gsh_fem.meshes.common import build, check_h, physical_groups, positive, sizes_from_fields_only

BOUNDARIES = ("bottom", "pin", "top", "left", "right")
GROWTH = 0.4  # outside a strip the cell size grows by this much per unit distance


@dataclass(frozen=True)
class BandStrip:
    """Cells of size ``h`` within ``half_width`` of the line through the middle of the left
    side (x = 0, y = H/2, the dent) at ``angle_deg`` from the vertical, signed as the band
    reader's (gsh_fem.io.bands: dx/dy = tan(angle), so negative runs down to the right); the
    size then grows back at GROWTH per unit distance. The mesh moves with the grains, so the
    strip lies in the sample as built: the default, -39 deg, is the band that the h = 2 mm run
    ends with at -45.5 deg, taken back by its 15% shortening and 10% widening (-38.5, rounded); a strip at
    -45 deg leaves the band's lower end in the graded cells, and the band then runs into the
    base's corner (docs/dynamics.md)."""

    h: float
    angle_deg: float = -39.0
    half_width: float = 0.007

    def check(self, width: float, h: float) -> None:
        positive(band_h=self.h, band_half_width=self.half_width)
        if not self.h < h:
            raise InputError(f"band strip's cell size {self.h!r} must be below the mesh size h = {h!r} m")
        if not self.half_width <= width:
            raise InputError(f"band strip's half width {self.half_width!r} must be at most W = {width!r} m")
        if not abs(self.angle_deg) < 80:
            raise InputError(f"band strip's angle {self.angle_deg!r} must lie in (-80, 80) deg")

    def size_field(self, model, height: float, h: float) -> None:
        """The strip as gmsh's background size field (the distance to the line in closed form)."""
        a = math.radians(self.angle_deg)
        distance = model.mesh.field.add("MathEval")
        model.mesh.field.setString(
            distance, "F", f"Fabs(x*({math.cos(a)!r}) - (y - ({height / 2!r}))*({math.sin(a)!r}))"
        )
        size = model.mesh.field.add("Threshold")
        model.mesh.field.setNumber(size, "InField", distance)
        model.mesh.field.setNumber(size, "SizeMin", self.h)
        model.mesh.field.setNumber(size, "SizeMax", h)
        model.mesh.field.setNumber(size, "DistMin", self.half_width)
        model.mesh.field.setNumber(size, "DistMax", self.half_width + (h - self.h) / GROWTH)
        model.mesh.field.setAsBackgroundMesh(size)
        sizes_from_fields_only()


def biaxial_sample(
    comm: MPI.Comm,
    width: float,
    height: float,
    h: float,
    pin_width: float | None = None,
    dent: float = 0.0,
    dent_width: float | None = None,
    msh_file: str | Path | None = None,
    strip: BandStrip | None = None,
) -> Domain:
    """The specimen with mesh size h (the pin: one cell wide unless ``pin_width`` is given) and,
    for ``dent`` > 0, its left side pushed in by x = dent exp(-((y - H/2)/R)^2), R =
    ``dent_width`` (default W/8): a smooth weak spot (no corner, no stress singularity) that
    leaves the isotropic start in equilibrium; ``strip``: finer cells along the expected band."""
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
    if strip is not None:
        strip.check(width, h)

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
        gmsh.option.setNumber("Mesh.MeshSizeMin", min(h, pin, strip.h if strip else h))
        if strip is not None:
            strip.size_field(model, height, h)
        gmsh.option.setNumber("Mesh.Algorithm", 6)  # frontal-Delaunay: near-equilateral triangles
        model.mesh.generate(2)

    dom = build(comm, "biaxial", 2, make, msh_file, shared_facets=True)  # for the gradient energies
    dom.info.update(
        {"width": width, "height": height, "h": h, "pin_width": pin, "dent": dent, "dent_width": R}
    )
    if strip is not None:
        dom.info["band_strip"] = {"h": strip.h, "angle_deg": strip.angle_deg, "half_width": strip.half_width}
    return dom
