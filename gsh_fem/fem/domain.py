"""A mesh with named boundaries: what a scene hands to a problem.

Meshes come from the gmsh builders in ``meshes/`` (built on one rank, distributed), from a
user's ``.msh`` file with the same physical-group names, or from dolfinx's built-in boxes with
boundaries located by coordinates (tests).
"""

from __future__ import annotations

import contextlib
import signal
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import cpp as dcpp
from dolfinx import mesh as dmesh
from dolfinx.io import gmsh as dgmsh
from mpi4py import MPI

from gsh_fem.errors import InputError
from gsh_fem.fem import geometry


@dataclass
class Domain:
    """Mesh, facet tags and the map boundary name -> tag; ``axisymmetric``: the 2D mesh is the
    (r, z) section of a body of revolution (``fem.geometry``; made by ``axisymmetric``)."""

    mesh: dmesh.Mesh
    facet_tags: dmesh.MeshTags | None
    boundaries: dict[str, int]
    name: str = "domain"
    build_seconds: float = 0.0
    info: dict = field(default_factory=dict)
    axisymmetric: bool = False

    def dx(self, quadrature_degree: int | None = None) -> Any:
        """The volume measure (weighted by 2 pi r when axisymmetric)."""
        meta = {"quadrature_degree": quadrature_degree} if quadrature_degree is not None else {}
        return geometry.measure(self.mesh, "dx", self.axisymmetric, metadata=meta)

    def ds(self) -> Any:
        """The boundary measure with the facet tags (weighted by 2 pi r when axisymmetric)."""
        return geometry.measure(self.mesh, "ds", self.axisymmetric, subdomain_data=self.facet_tags)

    def dS(self, quadrature_degree: int | None = None) -> Any:
        """The interior-facet measure (weighted by 2 pi r when axisymmetric)."""
        meta = {"quadrature_degree": quadrature_degree} if quadrature_degree is not None else {}
        return geometry.measure(self.mesh, "dS", self.axisymmetric, metadata=meta)

    def gradient(self, f: Any) -> Any:
        """The gradient of a scalar or 3x3 tensor field on this domain (``geometry.gradient``:
        with its hoop part when axisymmetric)."""
        return geometry.gradient(f, self.axisymmetric, self.mesh)

    def strain(self, vec: Any, nodal: bool = False) -> Any:
        """3x3 small strain of a vector field on this domain (``geometry.strain``; ``nodal``
        for values at points that may lie on the axis)."""
        return geometry.strain(vec, self.axisymmetric, nodal, self.mesh)

    def hoop_acceleration(self, vec: Any) -> Any | None:
        """The turning basis's part of the acceleration of a velocity with swirl
        (``geometry.hoop_acceleration``); None for any other velocity."""
        if not (self.axisymmetric and vec.ufl_shape[0] == 3):
            return None
        return geometry.hoop_acceleration(vec, self.mesh)

    def virtual_work(self, stress: Any, test: Any) -> Any:
        """sigma : grad w per unit volume (``geometry.virtual_work``)."""
        return geometry.virtual_work(stress, test, self.axisymmetric, self.mesh)

    @property
    def kind(self) -> str:
        """'axisymmetric', 'plane strain' (2D) or '3D'."""
        return "axisymmetric" if self.axisymmetric else ("plane strain" if self.gdim == 2 else "3D")

    @property
    def comm(self) -> MPI.Comm:
        return self.mesh.comm

    @property
    def gdim(self) -> int:
        return self.mesh.geometry.dim

    def facets(self, boundary: str | int) -> np.ndarray:
        """Local facet indices of a named (or numbered) boundary."""
        tag = self.tag(boundary)
        assert self.facet_tags is not None
        return self.facet_tags.find(tag)

    def tag(self, boundary: str | int) -> int:
        if isinstance(boundary, (int, np.integer)):
            return int(boundary)
        if boundary not in self.boundaries:
            raise InputError(
                f"boundary '{boundary}' is not in mesh '{self.name}'; it has: "
                f"{', '.join(sorted(self.boundaries)) or 'none'}"
            )
        return self.boundaries[boundary]

    def num_cells(self) -> int:
        return self.mesh.topology.index_map(self.mesh.topology.dim).size_global

    def cell_size(self) -> tuple[float, float]:
        """(min, max) cell diameter over all ranks."""
        tdim = self.mesh.topology.dim
        n = self.mesh.topology.index_map(tdim).size_local
        h = self.mesh.h(tdim, np.arange(n, dtype=np.int32)) if n else np.array([np.inf])
        hmin = self.comm.allreduce(float(h.min()) if n else np.inf, op=MPI.MIN)
        hmax = self.comm.allreduce(float(h.max()) if n else 0.0, op=MPI.MAX)
        return hmin, hmax

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        x = self.mesh.geometry.x[:, : self.gdim]
        lo = x.min(axis=0) if len(x) else np.full(self.gdim, np.inf)
        hi = x.max(axis=0) if len(x) else np.full(self.gdim, -np.inf)
        self.comm.Allreduce(MPI.IN_PLACE, lo, op=MPI.MIN)
        self.comm.Allreduce(MPI.IN_PLACE, hi, op=MPI.MAX)
        return lo, hi

    def volume(self) -> float:
        """Volume of the mesh (area in plane strain; of the body of revolution when
        axisymmetric)."""
        from dolfinx import fem

        return self.comm.allreduce(fem.assemble_scalar(fem.form(1.0 * self.dx())))

    def describe(self) -> dict:
        """Mesh facts for summary.json."""
        hmin, hmax = self.cell_size()
        return {
            "name": self.name,
            "cells": self.num_cells(),
            "gdim": self.gdim,
            "geometry": self.kind,
            "h_min": hmin,
            "h_max": hmax,
            **self.info,
        }


def axisymmetric(domain: Domain) -> Domain:
    """The same mesh as the (r, z) section of a body of revolution about x = 0 (refused unless
    2D and in x >= 0)."""
    geometry.check_half_plane(domain.mesh, domain.name)
    return replace(domain, axisymmetric=True)


def _partitioner(comm: MPI.Comm, shared_facets: bool) -> Any:
    """With ``shared_facets``, the cells across each shared facet are ghosted (as dolfinx's
    built-in meshes are): interior-facet integrals (the gradient energies' jumps) need both
    sides on every rank. Otherwise dolfinx's default for gmsh meshes (no ghosts)."""
    if comm.size == 1 or not shared_facets:
        return None
    return dcpp.mesh.create_cell_partitioner(dmesh.GhostMode.shared_facet, 2)


def from_gmsh_model(
    model: Any, comm: MPI.Comm, gdim: int, name: str, rank: int = 0, shared_facets: bool = False
) -> Domain:
    """Distribute a gmsh model (built on ``rank``) and keep its named physical groups
    (``shared_facets``: see ``_partitioner``)."""
    t0 = time.perf_counter()
    data = dgmsh.model_to_mesh(model, comm, rank, gdim=gdim, partitioner=_partitioner(comm, shared_facets))
    tdim = data.mesh.topology.dim
    names = {k: g.tag for k, g in data.physical_groups.items() if g.dim == tdim - 1}
    data.mesh.topology.create_connectivity(tdim - 1, tdim)
    return Domain(data.mesh, data.facet_tags, names, name=name, build_seconds=time.perf_counter() - t0)


@contextlib.contextmanager
def python_signal_handlers() -> Iterator[None]:
    """gmsh installs C signal handlers of its own (SIGTERM then kills the process outright):
    put back the Python ones (a scene's SIGINT/SIGTERM -> KeyboardInterrupt) afterwards."""
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in saved.items():
            if handler is not None:
                signal.signal(sig, handler)


def read_msh(
    path: str | Path, comm: MPI.Comm, gdim: int, required: Sequence[str] = (), shared_facets: bool = False
) -> Domain:
    """Read a user's gmsh file, or an Abaqus / MED / VTK file with named sets (converted on
    rank 0 by ``fem.user_mesh``); refuse it early if a needed boundary name is missing
    (``shared_facets``: see ``_partitioner``)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"mesh file '{p}' does not exist")
    t0 = time.perf_counter()
    if p.suffix.lower() != ".msh":
        return _read_converted(p, comm, gdim, required, shared_facets)
    with python_signal_handlers():
        data = dgmsh.read_from_msh(str(p), comm, 0, gdim=gdim, partitioner=_partitioner(comm, shared_facets))
    tdim = data.mesh.topology.dim
    names = {k: g.tag for k, g in data.physical_groups.items() if g.dim == tdim - 1}
    missing = [r for r in required if r not in names]
    if missing:
        raise InputError(
            f"mesh file '{p}' lacks the physical group(s) {', '.join(missing)} "
            f"(it has: {', '.join(sorted(names)) or 'none'})"
        )
    data.mesh.topology.create_connectivity(tdim - 1, tdim)
    return Domain(data.mesh, data.facet_tags, names, name=p.stem, build_seconds=time.perf_counter() - t0)


def _read_converted(
    p: Path, comm: MPI.Comm, gdim: int, required: Sequence[str], shared_facets: bool
) -> Domain:
    import shutil
    import tempfile

    from gsh_fem.fem.user_mesh import convert

    where, failure = None, None
    if comm.rank == 0:
        try:
            where = tempfile.mkdtemp(prefix="gsh-mesh-")
            convert(p, Path(where) / f"{p.stem}.msh", gdim)
        except InputError as exc:
            failure = str(exc)
    where, failure = comm.bcast((where, failure), root=0)
    try:
        if failure is not None:
            raise InputError(failure)
        return read_msh(Path(where) / f"{p.stem}.msh", comm, gdim, required, shared_facets)
    finally:
        comm.Barrier()
        if comm.rank == 0 and where is not None:
            shutil.rmtree(where, ignore_errors=True)


def tag_boundaries(
    msh: dmesh.Mesh, locators: Mapping[str, Callable[[np.ndarray], np.ndarray]], name: str = "box"
) -> Domain:
    """Tag boundary facets of a dolfinx mesh with named locator functions x -> bool (in order;
    a facet keeps the first name that claims it)."""
    tdim = msh.topology.dim
    msh.topology.create_connectivity(tdim - 1, tdim)
    indices, values, names = [], [], {}
    claimed = np.zeros(0, dtype=np.int32)
    for tag, (key, where) in enumerate(locators.items(), start=1):
        f = dmesh.locate_entities_boundary(msh, tdim - 1, where)
        f = np.setdiff1d(f, claimed)
        claimed = np.union1d(claimed, f)
        indices.append(f)
        values.append(np.full(len(f), tag, dtype=np.int32))
        names[key] = tag
    idx = np.concatenate(indices) if indices else np.zeros(0, np.int32)
    val = np.concatenate(values) if values else np.zeros(0, np.int32)
    order = np.argsort(idx)
    ft = dmesh.meshtags(msh, tdim - 1, idx[order].astype(np.int32), val[order])
    return Domain(msh, ft, names, name=name)


def box(
    comm: MPI.Comm,
    lengths: Sequence[float],
    cells: Sequence[int],
    cell_type: str | None = None,
    name: str = "box",
) -> Domain:
    """Rectangle/box [0, L]^d with boundaries x0, x1, y0, y1 (, z0, z1): tests and checks."""
    if any(n < 1 for n in cells) or any(L <= 0 for L in lengths):
        raise InputError(f"box needs positive lengths and cell counts, got {lengths}, {cells}")
    d = len(lengths)
    if d == 2:
        ct = dmesh.CellType.triangle if cell_type in (None, "triangle") else dmesh.CellType.quadrilateral
        msh = dmesh.create_rectangle(comm, [[0.0, 0.0], list(lengths)], list(cells), ct)
    else:
        ct = dmesh.CellType.tetrahedron if cell_type in (None, "tetrahedron") else dmesh.CellType.hexahedron
        msh = dmesh.create_box(comm, [[0.0] * 3, list(lengths)], list(cells), ct)
    tol = 1e-10 * max(lengths)
    locs: dict[str, Callable[..., np.ndarray]] = {}
    for i, ax in enumerate("xyz"[:d]):
        locs[f"{ax}0"] = lambda x, i=i: np.abs(x[i]) < tol
        locs[f"{ax}1"] = lambda x, i=i, L=lengths[i]: np.abs(x[i] - L) < tol
    return tag_boundaries(msh, locs, name=name)
