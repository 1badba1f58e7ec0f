"""Field files and pictures as ParaView users get them: one grid per time step, VTX at the
fields' own degree, colour ranges not set by one cell."""

import gsh_fem.dolfinx_env  # noqa: F401  (the MPI library before dolfinx)

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from gsh_fem.io.field_files import FieldSeries, vtx_ready, xdmf_times
from gsh_fem.io.output import SceneOutput
from gsh_fem.io.pictures import colour_limits


@pytest.mark.fast
def test_colour_limits_clip_a_few_outlying_cells_only():
    """One cell at 11 among values 0.2-0.4 (the silo's corner) no longer sets the range; a
    smooth field keeps its whole range; clipping at both ends is reported."""
    rng = np.random.default_rng(1)
    v = rng.uniform(0.2, 0.4, 2000)
    lo, hi, extend = colour_limits(v)
    assert (lo, hi, extend) == (v.min(), v.max(), "neither")
    w = np.r_[v, 11.0]
    lo, hi, extend = colour_limits(w)
    assert extend == "max" and hi == pytest.approx(np.quantile(w, 0.99)) and hi < 0.41 and lo == v.min()
    lo, hi, extend = colour_limits(np.r_[w, -9.0])
    assert extend == "both" and lo > 0.19
    x = np.linspace(0.0, 1.0, 500) ** 3  # a steep but smooth field: not clipped
    assert colour_limits(x)[2] == "neither"


def _fields(n=4):
    msh = mesh.create_unit_square(MPI.COMM_WORLD, n, n)
    u = fem.Function(fem.functionspace(msh, ("Lagrange", 2, (2,))), name="displacement")
    u.interpolate(lambda x: np.vstack([x[0] ** 2, x[0] * x[1]]))
    s = fem.Function(fem.functionspace(msh, ("DG", 1, (2, 2))), name="stress")
    s.interpolate(fem.Expression(ufl.grad(u), s.function_space.element.interpolation_points))
    P = fem.Function(fem.functionspace(msh, ("DG", 0)), name="P")
    P.interpolate(lambda x: 1 + x[0])
    return msh, u, s, P


@pytest.mark.fast
def test_vtx_keeps_every_field_exactly():
    """A P2 displacement next to a DG1 stress: both go to DG2, which holds them exactly; the
    DG0 field stays as it is; fields that share an element are left alone."""
    msh, u, s, P = _fields()
    out = vtx_ready([u, s, P])
    assert out[2] is P
    for f, g in zip((u, s), out[:2], strict=True):
        el = g.function_space.ufl_element()
        assert el.embedded_superdegree == 2 and el.discontinuous and g.name == f.name
        err = fem.assemble_scalar(fem.form(ufl.inner(f - g, f - g) * ufl.dx))
        assert abs(err) < 1e-26
    same = vtx_ready([u, P])
    assert same[0] is u and same[1] is P


@pytest.mark.fast
def test_field_files_open_as_one_grid_per_step(tmp_path):
    """The XDMF a scene writes opens in VTK's XDMF reader (ParaView's) as one grid holding every
    field, at each of the series' times; the nodal values are the displacement's vertex values;
    a series resumed from its copy (a restart) holds the steps of both parts."""
    import pyvista as pv

    msh, u, s, P = _fields()
    out = SceneOutput("fields", MPI.COMM_WORLD, tmp_path)
    out.write_fields("state", [u, s, P])
    grid = pv.read(out.dir / "state.xdmf")
    assert isinstance(grid, pv.UnstructuredGrid)
    assert {"displacement", "stress", "P"} <= set(grid.array_names)
    x = grid.points
    np.testing.assert_allclose(grid.point_data["displacement"][:, 0], x[:, 0] ** 2, atol=1e-12)
    np.testing.assert_allclose(grid.point_data["displacement"][:, 1], x[:, 0] * x[:, 1], atol=1e-12)
    assert (out.dir / "state.bp" / "md.idx").stat().st_size > 0

    series = FieldSeries(out, "series", [u, P])
    for t in (0.0, 0.5, 1.0):
        P.x.array[:] = t
        series.write(t)
    copy = series.save(out.dir / "copy")
    series.write(1.5)  # written after the copy, then lost with the stop
    series.close()
    resumed = FieldSeries(out, "series", [u, P], resume=copy)
    for t in (1.5, 2.0):
        P.x.array[:] = t
        resumed.write(t)
    resumed.close()
    assert xdmf_times(out.dir / "series.xdmf") == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert (out.dir / "series_end.bp" / "md.idx").is_file() and (out.dir / "series_paraview.py").is_file()
    reader = pv.get_reader(out.dir / "series.xdmf")
    assert reader.time_values == [0.0, 0.5, 1.0, 1.5, 2.0]
    reader.set_active_time_value(0.5)
    g = reader.read()
    assert isinstance(g, pv.UnstructuredGrid) and np.allclose(g.cell_data["P"], 0.5)
    out.close()


@pytest.mark.fast
def test_a_restarted_series_holds_the_uninterrupted_runs_steps_only(tmp_path):
    """Fields every 5 steps: a run stopped at step 22 (off the schedule) and restarted from its
    checkpoint writes the same times as the run that was never stopped (no frame at the stop)."""
    from types import SimpleNamespace

    from gsh_fem.io.exports import FieldsOverTime

    msh, u, s, P = _fields(2)

    def steps(fields, first, last):
        for k in range(first, last + 1):
            fields(SimpleNamespace(steps=k, t=0.1 * k))

    whole = SceneOutput("whole", MPI.COMM_WORLD, tmp_path)
    f = FieldsOverTime(whole, "series", lambda: {"P": P}, 5, 0.0)
    steps(f, 1, 30)
    f.close(3.0)
    parted = SceneOutput("parted", MPI.COMM_WORLD, tmp_path)
    f = FieldsOverTime(parted, "series", lambda: {"P": P}, 5, 0.0)
    steps(f, 1, 22)
    copy = f.save(parted.dir / "checkpoint_fields")  # the stop at step 22
    f = FieldsOverTime(parted, "series", lambda: {"P": P}, 5, 2.2, resume=copy)
    steps(f, 23, 30)
    f.close(3.0)
    expected = xdmf_times(whole.dir / "series.xdmf")
    assert len(expected) == 7 and xdmf_times(parted.dir / "series.xdmf") == expected
    whole.close()
    parted.close()


def _pvpython() -> list[str] | None:
    import shutil

    pv = shutil.which("pvpython") or shutil.which("pvbatch")
    if pv is None:
        return None
    return ["xvfb-run", "-a", pv] if shutil.which("xvfb-run") else [pv, "--force-offscreen-rendering"]


@pytest.mark.slow
@pytest.mark.skipif(_pvpython() is None, reason="ParaView's pvpython is not installed")
@pytest.mark.parametrize("dim", [2, 3])
def test_the_paraview_script_draws_the_picture(tmp_path, dim):
    """The script written next to a field file runs in ParaView's own Python: it opens the
    XDMF as one grid, colours by P with the PNGs' clipped range (one outlying cell) and writes
    the picture."""
    import re
    import subprocess

    if dim == 2:
        msh = mesh.create_unit_square(MPI.COMM_WORLD, 8, 8)
    else:
        msh = mesh.create_unit_cube(MPI.COMM_WORLD, 4, 4, 4)
    u = fem.Function(fem.functionspace(msh, ("Lagrange", 1, (dim,))), name="displacement")
    u.interpolate(lambda x: np.vstack([0.01 * x[0]] + [0 * x[0]] * (dim - 1)))
    P = fem.Function(fem.functionspace(msh, ("DG", 0)), name="P")
    P.interpolate(lambda x: 1 + x[0])
    P.x.array[0] = 40.0  # one cell far out
    out = SceneOutput("pv", MPI.COMM_WORLD, tmp_path)
    out.write_fields("state", [u, P])
    out.close()
    script = out.dir / "state_paraview.py"
    r = subprocess.run([*_pvpython(), str(script)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    low, high = (float(v) for v in re.search(r"colours (\S+) to (\S+)", r.stdout).groups())
    want = colour_limits(P.x.array)
    assert (low, high) == pytest.approx(want[:2], rel=1e-3) and want[2] == "max"
    assert (out.dir / "state_paraview.png").stat().st_size > 10_000
