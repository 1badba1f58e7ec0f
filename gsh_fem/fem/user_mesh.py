"""Meshes from other pre-processors (Abaqus .inp, MED, VTK .vtu/.vtk), read with meshio and
converted to the gmsh file the scenes read (``--msh``; ``gsh-fem convert``).

Named sets become gmsh physical groups, so the scenes find their boundaries by name:
- Abaqus: element sets of facet elements (lines in 2D, triangles/quads in 3D) are boundaries,
  element sets of body elements are regions; a node set with no element set of its name is
  the boundary made of every facet whose vertices all lie in it (the way Abaqus users tag
  boundaries for conditions).
- MED (Salome): the groups of the families (cell and node groups, as for Abaqus).
- VTK: an integer cell array (``tags``; found by name among ``TAG_ARRAYS`` when not given)
  with the names given as ``{name: tag}`` (VTK files carry no names).
Body cells in no region form one region ``body``. Linear cells only (triangles, quadrilaterals,
tetrahedra, hexahedra): the scenes' higher degrees come from their elements, not the geometry.
Every named facet must be a face of a body cell, and a facet lies in at most one set.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gsh_fem.errors import InputError

FORMATS = {".inp": "Abaqus", ".med": "MED", ".vtu": "VTK XML", ".vtk": "VTK legacy"}
BODY = {2: ("triangle", "quad"), 3: ("tetra", "hexahedron")}
FACET_OF = {"triangle": "line", "quad": "line", "tetra": "triangle", "hexahedron": "quad"}
FACES = {  # local vertex numbers of each facet (meshio's = VTK's ordering)
    "triangle": ((0, 1), (1, 2), (2, 0)),
    "quad": ((0, 1), (1, 2), (2, 3), (3, 0)),
    "tetra": ((1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1)),
    "hexahedron": ((0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)),
}
TAG_ARRAYS = ("gmsh:physical", "CellEntityIds", "cell_tags", "tags", "MaterialIds")


@dataclass
class NamedMesh:
    """Points, body cells of one type, and named facets (boundaries) and cell sets (regions)."""

    points: np.ndarray
    cell_type: str
    cells: np.ndarray
    boundaries: dict[str, np.ndarray] = field(default_factory=dict)  # name -> facets (vertices)
    regions: dict[str, np.ndarray] = field(default_factory=dict)  # name -> body cell indices


def read_user_mesh(
    path: str | Path, gdim: int, names: dict[str, int] | None = None, tags: str | None = None
) -> NamedMesh:
    """Read ``path`` (a format of FORMATS) into a NamedMesh of dimension gdim."""
    import meshio

    p = Path(path)
    if p.suffix.lower() not in FORMATS:
        raise InputError(f"mesh file '{p}': format '{p.suffix}' not read (read: {', '.join(FORMATS)}, .msh)")
    if not p.is_file():
        raise InputError(f"mesh file '{p}' does not exist")
    try:
        m = meshio.read(p)
    except Exception as exc:
        raise InputError(f"mesh file '{p}' cannot be read as {FORMATS[p.suffix.lower()]}: {exc}") from None
    body = [k for k, b in enumerate(m.cells) if b.type in BODY[gdim]]
    types = {m.cells[k].type for k in body}
    if len(types) != 1:
        found = sorted({b.type for b in m.cells})
        raise InputError(
            f"mesh file '{p}': needs body cells of one linear type of {BODY[gdim]} for dimension "
            f"{gdim}, found {found}"
        )
    cell_type = types.pop()
    facet_type = FACET_OF[cell_type]
    offsets = np.cumsum([0] + [len(m.cells[k].data) for k in body])
    cells = np.concatenate([m.cells[k].data for k in body])
    sets: dict[str, list[tuple[int, np.ndarray]]] = {}  # name -> (block, indices in block)
    points_sets: dict[str, np.ndarray] = {}
    suffix = p.suffix.lower()
    if suffix == ".inp":
        for name, per_block in m.cell_sets.items():
            sets[name] = [(k, np.asarray(ix)) for k, ix in enumerate(per_block) if len(ix)]
        points_sets = {k: np.asarray(v) for k, v in m.point_sets.items()}
    elif suffix == ".med":
        cell_names = getattr(m, "cell_tags", {}) or {}
        for k, values in enumerate(m.cell_data.get("cell_tags", [])):
            for tag, groups in cell_names.items():
                ix = np.flatnonzero(np.asarray(values) == tag)
                for g in groups if len(ix) else ():
                    sets.setdefault(g, []).append((k, ix))
        node_names = getattr(m, "point_tags", {}) or {}
        values = m.point_data.get("point_tags")
        for tag, groups in node_names.items() if values is not None else ():
            for g in groups:
                points_sets[g] = np.union1d(points_sets.get(g, []), np.flatnonzero(values == tag)).astype(int)
    else:
        key = tags or next((a for a in TAG_ARRAYS if a in m.cell_data), None)
        if key is None or key not in m.cell_data:
            raise InputError(
                f"mesh file '{p}': no integer cell array of tags (looked for {tags or TAG_ARRAYS}; "
                f"it has {sorted(m.cell_data)})"
            )
        given = names or {k: int(v[0]) for k, v in m.field_data.items()}
        if not given:
            raise InputError(f"mesh file '{p}': VTK files carry no names: give them as name=tag pairs")
        for k, values in enumerate(m.cell_data[key]):
            for name, tag in given.items():
                ix = np.flatnonzero(np.asarray(values).ravel() == tag)
                if len(ix):
                    sets.setdefault(name, []).append((k, ix))
    out = NamedMesh(np.asarray(m.points, dtype=float), cell_type, cells)
    faces = _faces(cells, cell_type)
    for name, parts in sets.items():
        facets = [m.cells[k].data[ix] for k, ix in parts if m.cells[k].type == facet_type]
        region = [offsets[body.index(k)] + ix for k, ix in parts if k in body]
        if facets:
            out.boundaries[name] = np.concatenate(facets)
        if region:
            out.regions[name] = np.concatenate(region)
    for name, nodes in points_sets.items():
        if name not in sets:
            on = np.isin(faces["vertices"], nodes).all(axis=1) & (faces["count"] == 1)
            out.boundaries[name] = faces["vertices"][on]
    _check(p, out, faces)
    return out


def _faces(cells: np.ndarray, cell_type: str) -> dict[str, np.ndarray]:
    """Every facet of the body cells once: its vertices (as in the first cell that has it) and
    the number of cells sharing it (1 on the boundary)."""
    local = FACES[cell_type]
    verts = np.concatenate([cells[:, list(f)] for f in local])
    key = np.sort(verts, axis=1)
    _, first, count = np.unique(key, axis=0, return_index=True, return_counts=True)
    return {"vertices": verts[first], "count": count}


def _check(path: Path, mesh: NamedMesh, faces: dict[str, np.ndarray]) -> None:
    known = {tuple(r) for r in np.sort(faces["vertices"], axis=1)}
    owner: dict[tuple, str] = {}
    for name, facets in mesh.boundaries.items():
        if not len(facets):
            raise InputError(f"mesh file '{path}': the set '{name}' holds no facet of the mesh")
        for f in np.sort(facets, axis=1):
            t = tuple(f)
            if t not in known:
                what = f"the set '{name}' has a facet {t} that is no face of a cell"
                raise InputError(f"mesh file '{path}': {what}")
            if owner.setdefault(t, name) != name:
                raise InputError(f"mesh file '{path}': facet {t} lies in both '{owner[t]}' and '{name}'")
    taken = np.zeros(len(mesh.cells), dtype=int)
    for name, ix in mesh.regions.items():
        taken[ix] += 1
        if taken.max() > 1:
            raise InputError(f"mesh file '{path}': the region '{name}' overlaps another")


def write_msh(mesh: NamedMesh, path: str | Path) -> Path:
    """The mesh as a gmsh 2.2 file with a physical group per set (regions first, then
    boundaries; body cells in no region: ``body``)."""
    import meshio

    tdim = 2 if mesh.cell_type in BODY[2] else 3
    regions = dict(mesh.regions)
    named = np.concatenate(list(regions.values())) if regions else np.zeros(0, dtype=int)
    rest = np.setdiff1d(np.arange(len(mesh.cells)), named)
    if len(rest):
        regions["body" if "body" not in regions else "body_rest"] = rest
    blocks, physical, field_data, tag = [], [], {}, 1
    region_tag = np.zeros(len(mesh.cells), dtype=int)
    for name, ix in regions.items():
        region_tag[ix] = tag
        field_data[name] = np.array([tag, tdim])
        tag += 1
    blocks.append((mesh.cell_type, mesh.cells))
    physical.append(region_tag)
    for name, facets in mesh.boundaries.items():
        blocks.append((FACET_OF[mesh.cell_type], facets))
        physical.append(np.full(len(facets), tag))
        field_data[name] = np.array([tag, tdim - 1])
        tag += 1
    out = meshio.Mesh(
        mesh.points,
        blocks,
        cell_data={"gmsh:physical": physical, "gmsh:geometrical": physical},
        field_data=field_data,
    )
    meshio.write(path, out, file_format="gmsh22", binary=False)
    return Path(path)


def convert(
    src: str | Path, dst: str | Path, gdim: int, names: dict[str, int] | None = None, tags: str | None = None
) -> NamedMesh:
    """Read a user's mesh (``read_user_mesh``) and write it as the gmsh file ``dst``."""
    mesh = read_user_mesh(src, gdim, names, tags)
    write_msh(mesh, dst)
    return mesh
