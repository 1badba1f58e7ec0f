"""Evaluate functions at physical points in parallel; every rank gets the full answer."""

from __future__ import annotations

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem, geometry
from mpi4py import MPI


class Probe:
    """Points located once on a mesh; each point is evaluated by the lowest rank owning a cell
    that contains it, and the values are shared with all ranks. Points outside the mesh give NaN."""

    def __init__(self, msh, points: np.ndarray):
        pts = np.zeros((len(points), 3))
        pts[:, : np.asarray(points).shape[1]] = points
        self.msh, self.points = msh, pts
        tdim = msh.topology.dim
        n_owned = msh.topology.index_map(tdim).size_local
        tree = geometry.bb_tree(msh, tdim, padding=1e-12)
        cand = geometry.compute_collisions_points(tree, pts)
        coll = geometry.compute_colliding_cells(msh, cand, pts)
        cells = np.full(len(pts), -1, dtype=np.int32)
        for i in range(len(pts)):
            owned = [c for c in coll.links(i) if c < n_owned]
            if owned:
                cells[i] = owned[0]
        rank = np.where(cells >= 0, msh.comm.rank, msh.comm.size).astype(np.int32)
        first = np.empty_like(rank)
        msh.comm.Allreduce(rank, first, op=MPI.MIN)
        self.mine = (cells >= 0) & (first == msh.comm.rank)
        self.found = first < msh.comm.size
        self.cells = cells

    def __call__(self, f: fem.Function) -> np.ndarray:
        """Values (npoints, value_size) of f; NaN where a point is outside the mesh."""
        size = int(np.prod(f.ufl_shape)) if f.ufl_shape else 1
        out = np.zeros((len(self.points), size))
        if self.mine.any():
            out[self.mine] = f.eval(self.points[self.mine], self.cells[self.mine]).reshape(-1, size)
        self.msh.comm.Allreduce(MPI.IN_PLACE, out, op=MPI.SUM)
        out[~self.found] = np.nan
        return out
