"""Pictures of cell fields: the whole mesh gathered on one rank, drawn with axes in metres.

2D: matplotlib (cells as polygons, equal aspect, x and y axes); 3D: pyvista off screen with
labelled bounds. The colour range is the values' range unless a few cells stretch it
(``colour_limits``): then it is clipped to the 1-99 % quantiles, the colour bar's ends show
arrows, and the title gives the clipped extremes (a stress concentration at one corner no
longer washes out the picture).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem, plot

CLIP_QUANTILE = 0.01  # quantiles of the clipped colour range (cells, not area)
STRETCH = 0.5  # clip when the values beyond the quantiles widen the range by more than this

Line = tuple[np.ndarray, np.ndarray, str]  # x, y and a label, drawn over a 2D picture


def colour_limits(values: np.ndarray) -> tuple[float, float, str]:
    """(low, high, extend): the colour range and which ends are clipped ('neither', 'min',
    'max', 'both'; matplotlib's colour-bar ``extend``)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0.0, 1.0, "neither"
    lo, hi = float(v.min()), float(v.max())
    qlo, qhi = (float(q) for q in np.quantile(v, [CLIP_QUANTILE, 1 - CLIP_QUANTILE]))
    span = max(qhi - qlo, 1e-300)
    low_clip, high_clip = qlo - lo > STRETCH * span, hi - qhi > STRETCH * span
    low, high = (qlo if low_clip else lo), (qhi if high_clip else hi)
    if high <= low:
        high = low + (abs(low) * 1e-6 or 1.0)
    extend = {(False, False): "neither", (True, False): "min", (False, True): "max", (True, True): "both"}
    return low, high, extend[(low_clip, high_clip)]


def gather_cell_grid(
    f: fem.Function, disp: fem.Function | None = None, root: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None] | None:
    """Gather owned cells, their vertex coordinates and the DG0 values of f (scalar) on rank
    ``root``: (topology, cell types, points, cell values, point displacements or None); None
    elsewhere."""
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
    parts = comm.gather((topo, types, x, vals, dvals), root=root)
    if comm.rank != root:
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


def _caption(title: str, vals: np.ndarray, extend: str) -> str:
    if extend == "neither":
        return title
    return f"{title}\n(colours clipped; values {np.nanmin(vals):.3g} to {np.nanmax(vals):.3g})"


def draw_cells(
    path: Path,
    grid: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None],
    label: str,
    heading: str,
    scale: float = 0.0,
    lines: Sequence[Line] = (),
) -> None:
    """Draw the gathered grid's cell values (``gather_cell_grid``) into the PNG ``path``;
    ``scale`` > 0 draws the deformed body (points + scale * displacement); ``lines`` (2D only):
    (x, y, label) drawn over it, e.g. a band's centre line and edges."""
    topo, types, x, vals, disp = grid
    if disp is not None and scale:
        x = x + scale * disp
    low, high, extend = colour_limits(vals)
    warp = f"; displacement x {scale:g}" if disp is not None and scale else ""
    title = _caption(f"{heading}: {label}{warp}", vals, extend)
    if np.ptp(x[:, 2]) == 0:
        _draw_2d(path, topo, types, x, vals, label, title, (low, high), extend, lines)
    else:
        _draw_3d(path, topo, types, x, vals, label, title, (low, high))


def _draw_2d(path, topo, types, x, vals, label, title, clim, extend, lines=()) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    cells = topo.reshape(len(types), -1)[:, 1:]
    polys = x[cells][:, :, :2]
    span = np.ptp(x[:, :2], axis=0)
    aspect = span[1] / max(span[0], 1e-300)  # height / width of the body
    if aspect > 1:  # tall (a silo, a column): the figure's width follows the body
        size = (float(np.clip(8.0 / aspect + 2.8, 4.0, 10.0)), 8.0)
    else:
        size = (9.0, float(np.clip(7.0 * aspect + 1.5, 3.0, 8.0)))
    fig, ax = plt.subplots(figsize=size)
    coll = PolyCollection(polys, array=vals, cmap="viridis", edgecolors="face", linewidths=0.2)
    coll.set_clim(*clim)
    ax.add_collection(coll)
    for k, (lx, ly, name) in enumerate(lines):
        ax.plot(lx, ly, color="white", ls="-" if k == 0 else "--", lw=1.0, label=name)
    if lines:
        ax.legend(fontsize=7, loc="upper right", framealpha=0.6)
    ax.set_xlim(x[:, 0].min(), x[:, 0].max())
    ax.set_ylim(x[:, 1].min(), x[:, 1].max())
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)
    fig.colorbar(coll, ax=ax, label=label, extend=extend, shrink=0.9)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def _draw_3d(path, topo, types, x, vals, label, title, clim) -> None:
    import pyvista as pv
    from vtkmodules.vtkCommonCore import vtkLogger

    pv.OFF_SCREEN = True
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)  # no "bad X server" warning
    grid = pv.UnstructuredGrid(topo, types, x)
    grid.cell_data[label] = vals
    p = pv.Plotter(off_screen=True, window_size=(1000, 900))  # type: ignore[arg-type]
    p.add_mesh(
        grid,
        scalars=label,
        cmap="viridis",
        clim=list(clim),
        above_color="white" if vals.max() > clim[1] else None,
        below_color="black" if vals.min() < clim[0] else None,
        scalar_bar_args={
            "title": label,
            "vertical": True,
            "fmt": "%.3g",
            "position_x": 0.85,
            "position_y": 0.1,
            "height": 0.8,
            "width": 0.06,
            "label_font_size": 14,
        },
    )
    p.show_bounds(xtitle="x (m)", ytitle="y (m)", ztitle="z (m)", fmt="%.3g", font_size=10)  # type: ignore[call-arg]
    p.view_isometric()  # type: ignore[call-arg]
    p.add_text(title, font_size=9)
    p.screenshot(str(path))
    p.close()
