"""Shared gmsh plumbing for the geometry builders: argument checks, one-rank build, distribution."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from pathlib import Path

from mpi4py import MPI

from gsh_fem.errors import InputError
from gsh_fem.fem.domain import Domain, from_gmsh_model, python_signal_handlers


def positive(**values: float) -> None:
    """Refuse non-positive or non-finite sizes, naming the culprit."""
    for name, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0) or v == float("inf"):
            raise InputError(f"mesh parameter '{name}' = {v!r} must be a positive finite number")


MAX_CELLS = 1e8  # a mesh estimated larger than this is refused before gmsh starts


def check_h(h: float, *lengths: float) -> None:
    """The mesh size must be positive, not larger than the geometry, and not so small that the
    mesh (about prod(lengths)/h^n cells for n lengths) could not be built here."""
    positive(h=h)
    if h > max(lengths):
        raise InputError(f"mesh size h = {h!r} is larger than the geometry ({max(lengths)!r})")
    cells = math.prod(L / h for L in lengths)
    if cells > MAX_CELLS:
        raise InputError(
            f"mesh size h = {h!r} would give about {cells:.1e} cells (at most {MAX_CELLS:.0e}): raise h"
        )


@contextlib.contextmanager
def gmsh_session(comm: MPI.Comm, name: str, verbose: bool = False):
    """Initialise gmsh on rank 0 only (other ranks get None) and finalise it afterwards."""
    import gmsh

    model = None
    with python_signal_handlers():
        if comm.rank == 0:
            gmsh.initialize(interruptible=False)
            gmsh.option.setNumber("General.Terminal", 1 if verbose else 0)
            gmsh.model.add(name)
            model = gmsh.model
        try:
            yield model
        finally:
            if comm.rank == 0:
                gmsh.finalize()


def build(
    comm: MPI.Comm,
    name: str,
    gdim: int,
    make: Callable,
    msh_file: str | Path | None = None,
    verbose: bool = False,
    shared_facets: bool = False,
) -> Domain:
    """Run ``make(model)`` on rank 0 (geometry, physical groups, mesh generation), optionally
    save the .msh, and distribute the mesh to all ranks."""
    import gmsh

    with gmsh_session(comm, name, verbose) as model:
        if comm.rank == 0:
            make(model)
            if msh_file is not None:
                Path(msh_file).parent.mkdir(parents=True, exist_ok=True)
                gmsh.write(str(msh_file))
        dom = from_gmsh_model(model, comm, gdim, name, shared_facets=shared_facets)
    return dom


def box_of(occ, dim: int, tag: int) -> tuple[list[float], list[float]]:
    """(centre, extent) of an entity's bounding box (gmsh pads boxes by ~1e-7)."""
    b = occ.getBoundingBox(dim, tag)
    return [(b[i] + b[i + 3]) / 2 for i in range(3)], [b[i + 3] - b[i] for i in range(3)]


def physical_groups(model, dim: int, classify) -> dict[str, list[int]]:
    """Name every boundary entity by ``classify(centre, extent) -> name`` (None: no group), add
    the facet groups and the cell group ``grains``; returns name -> entity tags. Interfaces
    between two cell entities (a fragmented body) are not boundaries and get no group."""
    groups: dict[str, list[int]] = {}
    for d, tag in model.getEntities(dim - 1):
        if len(model.getAdjacencies(d, tag)[0]) > 1:
            continue
        name = classify(*box_of(model.occ, d, tag))
        if name is not None:
            groups.setdefault(name, []).append(tag)
    for name, tags in groups.items():
        model.addPhysicalGroup(dim - 1, tags, name=name)
    model.addPhysicalGroup(dim, [t for _, t in model.getEntities(dim)], name="grains")
    return groups


def sizes_from_fields_only() -> None:
    """gmsh takes the cell sizes from the background field alone (not from the boundary, the
    points or the curvature)."""
    import gmsh

    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)


def refine_near(
    model,
    entities: list[tuple[int, int]],
    h: float,
    ratio: float,
    distance: float,
    extra: list[tuple[list[tuple[int, int]], float, float]] | None = None,
) -> None:
    """Mesh size h, shrinking to h*ratio at the given entities (points, curves or surfaces) and
    growing back to h over ``distance``. ``extra`` adds more (entities, ratio, distance) zones;
    the smallest size wins."""
    import gmsh

    zones = [(entities, ratio, distance)] + list(extra or [])
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)
    gmsh.option.setNumber("Mesh.MeshSizeMin", min([h] + [h * r for _, r, _ in zones]))
    sizes_from_fields_only()
    fields = []
    for ents, r, dist in zones:
        if r >= 1.0 or not ents:
            continue
        f = model.mesh.field.add("Distance")
        for dim, key in ((0, "PointsList"), (1, "CurvesList"), (2, "SurfacesList")):
            tags = [t for d, t in ents if d == dim]
            if tags:
                model.mesh.field.setNumbers(f, key, tags)
        thr = model.mesh.field.add("Threshold")
        model.mesh.field.setNumber(thr, "InField", f)
        model.mesh.field.setNumber(thr, "SizeMin", h * r)
        model.mesh.field.setNumber(thr, "SizeMax", h)
        model.mesh.field.setNumber(thr, "DistMin", 0.0)
        model.mesh.field.setNumber(thr, "DistMax", dist)
        fields.append(thr)
    if fields:
        fmin = model.mesh.field.add("Min")
        model.mesh.field.setNumbers(fmin, "FieldsList", fields)
        model.mesh.field.setAsBackgroundMesh(fmin)
