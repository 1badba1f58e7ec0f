"""The Lagrangian frame of a DynamicProblem: the mesh moves with the grains.

The vertices move by the same BDF formula as the state, (a0 x + a1 x_n + a2 x_nm1)/dt = v, with
v the velocity at the vertices (its P1 interpolant), so d_t is the material derivative and a
sample compressed between platens shortens as a real one does. Needs an affine (degree-1)
mesh geometry, whose nodes are the P1 dofs.

``axes`` restricts the motion to some axes (an arbitrary Lagrangian-Eulerian frame): a layer
flowing along x, periodic in x, follows its dilation along y only; the convective term v_x d_x
that this frame drops vanishes for fields that do not depend on x.
"""

from __future__ import annotations

from collections.abc import Sequence

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem
from dolfinx.mesh import Mesh

from gsh_fem.dynamic.history import StepHistory
from gsh_fem.errors import InputError


class LagrangianFrame:
    """Moves ``mesh``'s geometry with a velocity field (gdim components, any continuous space);
    ``length`` is the mesh's size (m), for the check that geometry nodes are P1 dofs; ``axes``
    the axes along which the vertices follow the grains (None: all)."""

    def __init__(
        self, mesh: Mesh, gdim: int, length: float, axes: Sequence[int] | None = None, vdim: int | None = None
    ):
        if mesh.geometry.cmaps[0].degree != 1:
            raise InputError("the Lagrangian frame needs an affine (degree-1) mesh geometry")
        self.mesh, self.gdim = mesh, gdim
        if axes is not None and not all(0 <= a < gdim for a in axes):
            raise InputError(f"frame axes {tuple(axes)} must lie in [0, {gdim})")
        self.axes = tuple(range(gdim)) if axes is None else tuple(axes)
        self.vdim = vdim or gdim  # velocity components (3 with swirl: the hoop one moves nothing)
        self._vg = fem.Function(fem.functionspace(mesh, ("Lagrange", 1, (self.vdim,))))
        V = self._vg.function_space
        g2v = np.empty(len(mesh.geometry.x), dtype=np.int64)
        g2v[mesh.geometry.dofmaps[0].reshape(-1)] = V.dofmap.list.reshape(-1)
        xv = V.tabulate_dof_coordinates()[g2v]
        if not np.allclose(xv, mesh.geometry.x, atol=1e-12 * length):
            raise RuntimeError("geometry nodes and P1 dofs do not coincide")
        self._g2v = g2v  # geometry node -> P1 vertex dof

    def configuration(self) -> np.ndarray:
        """A copy of the current vertex coordinates."""
        return self.mesh.geometry.x.copy()

    def put(self, x: np.ndarray) -> None:
        """Move the mesh to the configuration x (e.g. an accepted one)."""
        self.mesh.geometry.x[:] = x

    def vertex_velocity(self, velocity: fem.Function) -> np.ndarray:
        """The velocity at the geometry nodes, shaped like geometry.x (3 columns)."""
        self._vg.interpolate(velocity)
        self._vg.x.scatter_forward()
        vv = self._vg.x.array.reshape(-1, self.vdim)[self._g2v]
        out = np.zeros_like(self.mesh.geometry.x)
        out[:, self.axes] = vv[:, self.axes]
        return out

    def move(self, velocity: fem.Function, dt: float, a: Sequence[float], history: StepHistory) -> None:
        """x_{n+1} from the BDF formula (a0 x + a1 x_n + a2 x_nm1)/dt = v (coefficients ``a``,
        the past configurations from ``history``), with v the velocity at the vertices."""
        x_vel = self.vertex_velocity(velocity)
        a0, a1, a2 = a
        x_n, x_m = history[0].x, history[1].x if a2 != 0 else 0.0
        if x_n is None or x_m is None:
            raise RuntimeError("the history holds no mesh configurations (not a Lagrangian problem?)")
        self.mesh.geometry.x[:] = (dt * x_vel - a1 * x_n - a2 * x_m) / a0
