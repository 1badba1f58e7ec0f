"""Scene outputs under ``results/<scene>/``: XDMF fields, PNG pictures and profiles, summary.json.

Files are first written into a private temporary folder and moved into place only when
complete, so a crash never leaves a half-written file; a stale summary.json from an earlier
run is removed when a new run starts.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem, io, plot
from mpi4py import MPI

from gsh_fem.errors import InputError


def jsonable(obj: Any) -> Any:
    """Plain JSON types (non-finite numbers become null)."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None  # JSON has no nan/inf: null
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


class SceneOutput:
    """The result folder of one scene run (``results/<scene>`` unless told otherwise)."""

    def __init__(self, scene: str, comm: MPI.Comm, root: str | Path | None = None):
        self.scene, self.comm = scene, comm
        base = Path(root) if root is not None else Path(os.environ.get("GSH_RESULTS", "results"))
        self.dir = base / scene
        tmp, failure = None, None
        if comm.rank == 0:
            try:
                self.dir.mkdir(parents=True, exist_ok=True)
                (self.dir / "summary.json").unlink(missing_ok=True)
                tmp = tempfile.mkdtemp(prefix=".partial-", dir=self.dir)
            except OSError as exc:
                failure = f"cannot write results to '{self.dir}': {exc.strerror or exc}"
        tmp, failure = comm.bcast((tmp, failure), root=0)  # every rank learns of a failure
        if failure is not None:
            raise InputError(failure)
        self.tmp = Path(tmp)
        self.files: list[str] = []

    def publish(self, names: Sequence[str]) -> None:
        """Move files written into ``tmp`` to the result folder (every rank waits; a file is
        either whole there or absent)."""
        self.comm.Barrier()
        if self.comm.rank == 0:
            for n in names:
                os.replace(self.tmp / n, self.dir / n)
        self.comm.Barrier()
        self.files.extend(n for n in names if n not in self.files)

    def write_fields(self, name: str, functions: Sequence[fem.Function]) -> Path:
        """XDMF (+h5) with the mesh, vector fields as P1 and other fields as cell values (DG0)."""
        msh = functions[0].function_space.mesh
        out = []
        for f in functions:
            out.append(_xdmf_compatible(f))
        with io.XDMFFile(self.comm, str(self.tmp / f"{name}.xdmf"), "w") as xdmf:
            xdmf.write_mesh(msh)
            for f in out:
                xdmf.write_function(f)
        self.publish([f"{name}.xdmf", f"{name}.h5"])
        return self.dir / f"{name}.xdmf"

    def png(self, name: str, draw: Callable[[Path], object]) -> Path:
        """Rank 0 calls ``draw(path)`` (matplotlib or pyvista); published when it returns."""
        if self.comm.rank == 0:
            draw(self.tmp / name)
        self.publish([name])
        return self.dir / name

    def field_png(
        self, name: str, f: fem.Function, title: str, warp: fem.Function | None = None, scale: float = 0.0
    ) -> Path:
        """Picture of a cell field (DG0) on the whole (gathered) mesh, optionally deformed."""
        grid_data = gather_cell_grid(f, warp)

        def draw(path: Path) -> None:
            import pyvista as pv
            from vtkmodules.vtkCommonCore import vtkLogger

            pv.OFF_SCREEN = True
            vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)  # no "bad X server" warning
            assert grid_data is not None  # drawn on rank 0, where the grid is gathered
            topo, types, x, vals, disp = grid_data
            grid = pv.UnstructuredGrid(topo, types, x)
            grid.cell_data[title] = vals
            if disp is not None and scale:
                grid.points = x + scale * disp
            p = pv.Plotter(off_screen=True, window_size=(900, 900))  # type: ignore[arg-type]
            p.add_mesh(
                grid,
                scalars=title,
                cmap="viridis",
                show_edges=False,
                scalar_bar_args={
                    "title": title,
                    "vertical": True,
                    "fmt": "%.3g",
                    "position_x": 0.8,
                    "position_y": 0.1,
                    "height": 0.8,
                    "width": 0.08,
                    "label_font_size": 14,
                },
            )
            if np.ptp(x[:, 2]) == 0:
                p.view_xy()  # type: ignore[call-arg]
            else:
                p.view_isometric()  # type: ignore[call-arg]
            p.add_text(self.scene, font_size=10)
            p.screenshot(str(path))
            p.close()

        return self.png(name, draw)

    def write_summary(self, summary: Mapping[str, Any]) -> Path:
        """summary.json, written atomically by rank 0 (all ranks hold the same data)."""
        if self.comm.rank == 0:
            data = jsonable({**summary, "files": sorted(self.files)})
            fd, tmp = tempfile.mkstemp(dir=self.dir, prefix=".summary-", suffix=".json")
            with os.fdopen(fd, "w") as fh:
                json.dump(data, fh, indent=2)
            os.chmod(tmp, 0o644)
            os.replace(tmp, self.dir / "summary.json")
        self.comm.Barrier()
        return self.dir / "summary.json"

    def close(self) -> None:
        self.comm.Barrier()
        if self.comm.rank == 0:
            shutil.rmtree(self.tmp, ignore_errors=True)


def _xdmf_compatible(f: fem.Function) -> fem.Function:
    """XDMF takes P1 (mesh layout) or DG0: interpolate anything else."""
    V = f.function_space
    msh = V.mesh
    el = V.ufl_element()
    deg = el.embedded_superdegree
    shape = f.ufl_shape
    discontinuous = getattr(el, "discontinuous", False)
    if discontinuous:
        if deg == 0:
            return f
        W = fem.functionspace(msh, ("DG", 0, shape) if shape else ("DG", 0))
    else:
        if deg == 1:
            return f
        W = fem.functionspace(msh, ("Lagrange", 1, shape) if shape else ("Lagrange", 1))
    g = fem.Function(W, name=f.name)
    g.interpolate(f)
    return g


def gather_cell_grid(
    f: fem.Function, disp: fem.Function | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None] | None:
    """Gather owned cells, their vertex coordinates and the DG0 values of f (scalar) on rank 0:
    (topology, cell types, points, cell values, point displacements or None)."""
    msh = f.function_space.mesh
    comm = msh.comm
    tdim = msh.topology.dim
    n_owned = msh.topology.index_map(tdim).size_local
    cells = np.arange(n_owned, dtype=np.int32)
    P1 = fem.functionspace(msh, ("Lagrange", 1))
    topo, types, x = plot.vtk_mesh(P1, cells)  # type: ignore[arg-type]  # points = P1 dof coordinates, in dof order
    W = fem.functionspace(msh, ("DG", 0))
    g = fem.Function(W)
    g.interpolate(f)
    vals = g.x.array[:n_owned].copy()
    dvals = None
    if disp is not None:
        Vd = fem.functionspace(msh, ("Lagrange", 1, disp.ufl_shape))
        gd = fem.Function(Vd)
        gd.interpolate(disp)
        dvals = np.zeros((x.shape[0], 3))
        dvals[:, : disp.ufl_shape[0]] = gd.x.array.reshape(-1, disp.ufl_shape[0])[: x.shape[0]]
    parts = comm.gather((topo, types, x, vals, dvals), root=0)
    if comm.rank != 0:
        return None
    topo_all, types_all, x_all, v_all, d_all, offset = [], [], [], [], [], 0
    for tp, ty, xx, vv, dd in parts:
        tp = tp.reshape(len(ty), -1).copy()
        tp[:, 1:] += offset
        topo_all.append(tp.reshape(-1))
        types_all.append(ty)
        x_all.append(xx)
        v_all.append(vv)
        d_all.append(dd if dd is not None else np.zeros_like(xx))
        offset += len(xx)
    return (
        np.concatenate(topo_all),
        np.concatenate(types_all),
        np.concatenate(x_all),
        np.concatenate(v_all),
        np.concatenate(d_all) if disp is not None else None,
    )


class FieldSeries:
    """Fields over time in one XDMF file (mesh written once, in the configuration at creation;
    a ``displacement`` field shows the motion: ParaView's Warp By Vector). Published atomically
    by ``close()``, so a crashed run leaves no half-written series."""

    def __init__(self, out: SceneOutput, name: str, functions: Sequence[fem.Function]):
        self.out, self.name = out, name
        self.functions = list(functions)
        self.xdmf = io.XDMFFile(out.comm, str(out.tmp / f"{name}.xdmf"), "w")
        self.xdmf.write_mesh(self.functions[0].function_space.mesh)
        self.count = 0
        self.last: float | None = None

    def write(self, t: float) -> None:
        """Append the fields at time t (a repeated time is skipped)."""
        if self.last is not None and t <= self.last:
            return
        self.last = t
        for f in self.functions:
            self.xdmf.write_function(_xdmf_compatible(f), t)
        self.count += 1

    def close(self) -> None:
        self.xdmf.close()
        self.out.publish([f"{self.name}.xdmf", f"{self.name}.h5"])


def write_end_state(out: SceneOutput, name: str, fields: dict[str, fem.Function], t: float) -> None:
    """The end state of a time-stepped run (e.g. a body built by ``dynamic.filling``):
    ``name``.xdmf with every field at time t, and the P and Y pictures."""
    series = FieldSeries(out, name, list(fields.values()))
    series.write(t)
    series.close()
    out.field_png("P.png", fields["P"], "P (Pa)")
    out.field_png("Y.png", fields["Y"], "Y (yield ratio)")
