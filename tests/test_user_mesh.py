"""User meshes from Abaqus, MED and VTK files: their named sets become the boundaries the scenes
ask for, and the column scene solved on each gives the closed-form K0."""

import json
import subprocess
import sys

import numpy as np
import pytest

from gsh_fem.errors import InputError
from gsh_fem.fem.user_mesh import read_user_mesh
from tests.conftest import ROOT

W, H = 0.2, 1.0
SIDES = {"base": 1, "walls_x": 2, "top": 3}


@pytest.fixture(scope="module")
def column_mesh(tmp_path_factory):
    """The column's rectangle meshed by gmsh, read by meshio: (points, triangles, lines, line tags)."""
    import gmsh
    import meshio

    folder = tmp_path_factory.mktemp("mesh")
    gmsh.initialize(["-noenv"])
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("column")
    r = gmsh.model.occ.addRectangle(0, 0, 0, W, H)
    gmsh.model.occ.synchronize()
    groups: dict[str, list[int]] = {}
    for _, t in gmsh.model.getBoundary([(2, r)], oriented=False):
        y = gmsh.model.occ.getCenterOfMass(1, t)[1]
        groups.setdefault("base" if y < 1e-9 else "top" if y > H - 1e-9 else "walls_x", []).append(t)
    for name, lines in groups.items():
        gmsh.model.addPhysicalGroup(1, lines, SIDES[name], name)
    gmsh.model.addPhysicalGroup(2, [r], 10, "body")
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.05)
    gmsh.model.mesh.generate(2)
    gmsh.option.setNumber("Mesh.MshFileVersion", 2.2)
    gmsh.write(str(folder / "column.msh"))
    gmsh.finalize()
    m = meshio.read(folder / "column.msh")
    lines = m.cells_dict["line"]
    tags = m.cell_data_dict["gmsh:physical"]["line"]
    return folder, m.points, m.cells_dict["triangle"], lines, tags


def _write(folder, fmt, points, triangles, lines, tags):
    """The mesh as a user's pre-processor would write it: Abaqus with element sets for the walls
    and the top and a node set for the base; MED with groups; VTU with a tag array."""
    import meshio

    path = folder / f"column{fmt}"
    cells = [("line", lines), ("triangle", triangles)]
    if fmt == ".inp":
        sets = {n: [np.flatnonzero(tags == t), np.zeros(0, int)] for n, t in SIDES.items() if n != "base"}
        base_nodes = np.unique(lines[tags == SIDES["base"]])
        mesh = meshio.Mesh(points, cells, cell_sets=sets, point_sets={"base": base_nodes})
    elif fmt == ".med":
        mesh = meshio.Mesh(points, cells, cell_data={"cell_tags": [tags, np.full(len(triangles), -1)]})
        mesh.cell_tags = {**{t: [n] for n, t in SIDES.items()}, -1: ["sand"]}
    else:
        mesh = meshio.Mesh(points, cells, cell_data={"CellEntityIds": [tags, np.full(len(triangles), 7)]})
    meshio.write(path, mesh)
    return path


def _column(msh, out):
    cmd = [sys.executable, str(ROOT / "problems" / "column.py"), "--msh", str(msh), "--results", str(out)]
    r = subprocess.run([*cmd, "--quiet"], capture_output=True, text=True, timeout=600)
    s = json.loads((out / "column" / "summary.json").read_text())
    assert r.returncode == 0 and s["status"] == "ok", s.get("message")
    return s["results"]


@pytest.mark.parametrize("fmt", [".inp", ".med", ".vtu"])
def test_a_user_mesh_becomes_the_scene_boundaries(tmp_path, column_mesh, fmt):
    """Abaqus (element sets + a node set), MED (groups) and VTU (tags + names): the named sets
    are the rectangle's sides, with the right lengths, in the mesh the scenes read (``--msh``:
    Abaqus and MED directly, VTU through ``gsh-fem convert``, as VTK carries no names)."""
    import gsh_fem.dolfinx_env  # noqa: F401

    import ufl
    from dolfinx import fem
    from mpi4py import MPI

    from gsh_fem.fem.domain import read_msh

    folder, points, triangles, lines, tags = column_mesh
    src = _write(tmp_path, fmt, points, triangles, lines, tags)
    mesh = read_user_mesh(src, 2, names=SIDES if fmt == ".vtu" else None)
    if fmt == ".med":
        assert len(mesh.regions["sand"]) == len(triangles)
    if fmt == ".vtu":  # by the command a user would type
        pairs = ",".join(f"{k}={v}" for k, v in SIDES.items())
        cmd = [sys.executable, "-m", "gsh_fem", "convert", str(src), str(tmp_path / "column.msh")]
        r = subprocess.run([*cmd, "--dim", "2", "--names", pairs], capture_output=True, text=True)
        assert r.returncode == 0 and "walls_x (40 facets)" in r.stdout, r.stderr
        src = tmp_path / "column.msh"
    dom = read_msh(src, MPI.COMM_WORLD, 2, required=tuple(SIDES))
    ds = ufl.Measure("ds", domain=dom.mesh, subdomain_data=dom.facet_tags)
    for name, length in (("base", W), ("top", W), ("walls_x", 2 * H)):
        got = fem.assemble_scalar(fem.form(1.0 * ds(dom.tag(name))))
        assert got == pytest.approx(length, rel=1e-12), name
    area = fem.assemble_scalar(fem.form(1.0 * ufl.dx(domain=dom.mesh)))
    assert area == pytest.approx(W * H, rel=1e-12) and dom.num_cells() == len(triangles)


def test_the_column_on_an_abaqus_mesh_is_the_column_on_its_gmsh_file(tmp_path, column_mesh):
    """The column scene on the Abaqus file (boundaries from element and node sets) solves the
    same problem as on the gmsh file it came from: the same numbers to rounding, K0 of the
    closed form on the axis to the mesh's discretisation error."""
    folder, points, triangles, lines, tags = column_mesh
    src = _write(tmp_path, ".inp", points, triangles, lines, tags)
    res, ref = _column(src, tmp_path / "inp"), _column(folder / "column.msh", tmp_path / "msh")
    for key in ("K_axis_mean", "top_settlement", "base_sigma_zz_axis"):
        assert res[key] == pytest.approx(ref[key], rel=1e-9), key
    assert res["K_axis_mean"] == pytest.approx(res["K0_closed_form"], rel=1e-4)


def test_bad_user_meshes_are_named(tmp_path, column_mesh):
    """A VTK file without names, an unknown format, a set that is no face of the mesh: one
    clear error each."""
    import meshio

    folder, points, triangles, lines, tags = column_mesh
    vtu = _write(tmp_path, ".vtu", points, triangles, lines, tags)
    with pytest.raises(InputError, match="no names"):
        read_user_mesh(vtu, 2)
    with pytest.raises(InputError, match="not read"):
        read_user_mesh(tmp_path / "column.stl", 2)
    bad = meshio.Mesh(points, [("line", np.array([[0, len(points) - 1]])), ("triangle", triangles)])
    bad.cell_sets = {"base": [np.array([0]), np.zeros(0, int)]}
    meshio.write(tmp_path / "bad.inp", bad)
    with pytest.raises(InputError, match="no face of a cell"):
        read_user_mesh(tmp_path / "bad.inp", 2)
    with pytest.raises(InputError, match="needs body cells"):
        read_user_mesh(tmp_path / "bad.inp", 3)
