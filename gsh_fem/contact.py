"""Coulomb friction on rigid walls, node by node, with an active set (no penalty).

At each wall node the normal displacement is held (a roller support, or a ``Slip`` constraint on
a curved wall) and its reaction N (>= 0, compressive) is read off the residual. The node either
slips, the wall then pushing along the tangent t with force s mu N opposite to the slip
(s = +-1), or sticks (u.t = 0, the needed tangential force W_t must satisfy |W_t| <= mu N).
For fixed states the problem is smooth and Newton solves it (non-symmetric Jacobian: rows of
slipping nodes get + s mu n.J_normal); between solves the states are updated from the
complementarity conditions until none changes. This is the discrete Coulomb law exactly,
for a monotonic load path (no history is stored).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem.errors import InputError


@dataclass(frozen=True)
class CoulombWall:
    """Rigid wall on ``boundary`` with friction coefficient ``mu`` acting along the axis
    ``tangent`` (e.g. the vertical); ``normal(x)`` is the outward unit normal (columns per
    point, shape (gdim, n)). The normal displacement must be held by a roller or Slip."""

    boundary: str | int
    mu: float
    tangent: int
    normal: Callable[[np.ndarray], np.ndarray]

    def __post_init__(self) -> None:
        if not (0 <= self.mu < 10) or self.mu != self.mu:
            raise InputError(f"wall friction mu = {self.mu!r} must be in [0, 10)")


class FrictionNodes:
    """Owned wall nodes of all Coulomb walls: their dofs, normals and current states."""

    def __init__(self, V: fem.FunctionSpace, domain, walls, fixed_local: np.ndarray):
        bs = V.dofmap.index_map_bs
        n_owned = V.dofmap.index_map.size_local
        fdim = domain.mesh.topology.dim - 1
        x = V.tabulate_dof_coordinates()
        fixed = set(fixed_local.tolist())
        nodes, normals, mus, tang = [], [], [], []
        for w in walls:
            if not 0 <= w.tangent < bs:
                raise InputError(f"wall '{w.boundary}': tangent axis must be in [0, {bs})")
            nd = fem.locate_dofs_topological(V, fdim, domain.facets(w.boundary))
            nd = nd[nd < n_owned]
            nd = np.array([k for k in nd if k * bs + w.tangent not in fixed], dtype=np.int32)
            if len(nd) == 0:
                continue
            n = np.atleast_2d(w.normal(x[nd].T)).T[:, :bs]
            n = n / np.linalg.norm(n, axis=1)[:, None]
            if np.any(np.abs(n[:, w.tangent]) > 1e-8):
                raise InputError(f"wall '{w.boundary}': the friction axis {w.tangent} must be tangent")
            nodes.append(nd)
            normals.append(n)
            mus.append(np.full(len(nd), w.mu))
            tang.append(np.full(len(nd), w.tangent))
        cat = (lambda a, shape: np.concatenate(a) if a else np.zeros(shape))  # noqa: E731
        self.nodes = cat(nodes, (0,)).astype(np.int32)
        self.normal = cat(normals, (0, bs))
        self.mu = cat(mus, (0,))
        self.tangent = cat(tang, (0,)).astype(np.int32)
        self.bs = bs
        self.t_dof = self.nodes * bs + self.tangent  # local unrolled indices
        self.state = np.ones(len(self.nodes), dtype=np.int8)  # +1/-1 slipping, 0 stuck
        self.comm = V.mesh.comm

    def __len__(self) -> int:
        return self.comm.allreduce(len(self.nodes))

    def start(self, u: np.ndarray) -> None:
        """Initial states from a trial displacement: slip, the wall opposing the motion."""
        ut = u[self.t_dof]
        self.state = np.where(ut > 0, -1, 1).astype(np.int8)

    def normal_force(self, F: np.ndarray) -> np.ndarray:
        """N = -n.F at each node (F: full residual = force the wall must supply)."""
        idx = self.nodes[:, None] * self.bs + np.arange(self.bs)[None, :]
        return -np.einsum("ij,ij->i", F[idx], self.normal)

    def _pressed(self, F: np.ndarray) -> np.ndarray:
        """Slipping nodes the wall presses (N > 0); where it would pull, the node stays held
        (bilateral: no separation from the wall is modelled) but feels no friction."""
        return (self.state != 0) & (self.normal_force(F) > 0)

    def apply_to_residual(self, F: np.ndarray) -> None:
        """F_t -= s mu N at slipping nodes (the wall's friction force is an external load)."""
        slip = self._pressed(F)
        N = self.normal_force(F)
        self._active = slip  # the Jacobian uses the same nodes as the last residual
        F[self.t_dof[slip]] -= self.state[slip] * self.mu[slip] * N[slip]

    def apply_to_jacobian(self, A: PETSc.Mat, row_start: int) -> None:
        """Row t += s mu sum_j n_j row j at slipping nodes (d(-s mu N)/du)."""
        slip = np.nonzero(getattr(self, "_active", self.state != 0))[0]
        updates = []
        for i in slip:
            cols_acc, vals_acc = None, None
            for j in range(self.bs):
                if self.normal[i, j] == 0:
                    continue
                cols, vals = A.getRow(row_start + self.nodes[i] * self.bs + j)
                c = self.state[i] * self.mu[i] * self.normal[i, j]
                if cols_acc is None:
                    cols_acc, vals_acc = cols.copy(), c * vals
                else:
                    assert np.array_equal(cols, cols_acc)  # same node: same sparsity
                    vals_acc += c * vals
            updates.append((row_start + self.t_dof[i], cols_acc, vals_acc))
        for row, cols, vals in updates:
            A.setValues([row], cols, vals, addv=PETSc.InsertMode.ADD_VALUES)
        A.assemble()

    def stuck_dofs(self) -> np.ndarray:
        return self.t_dof[self.state == 0]

    def update(self, F: np.ndarray, u: np.ndarray, tol_f: float, tol_u: float) -> int:
        """New states from the converged state; returns the number of changes (all ranks).
        F is the full residual without friction (the force the wall must supply); tol_f and
        tol_u are the force and displacement tolerances of the complementarity tests."""
        N = self.normal_force(F)
        ut = u[self.t_dof]
        Wt = F[self.t_dof]
        new = self.state.copy()
        stuck = self.state == 0
        over = stuck & (np.abs(Wt) > self.mu * np.maximum(N, 0) * (1 + 1e-9) + tol_f)
        new[over] = np.sign(Wt[over]).astype(np.int8)
        wrong = (~stuck) & (ut * self.state > tol_u)
        new[wrong] = 0
        changes = int(np.sum(new != self.state))
        self.state = new
        return self.comm.allreduce(changes, op=MPI.SUM)

    def report(self, F: np.ndarray) -> dict:
        N = self.normal_force(F)
        n = self.comm.allreduce(len(self.nodes))
        slipping = self.comm.allreduce(int(np.sum(self.state != 0)))
        pulling = self.comm.allreduce(int(np.sum(N < 0)))
        return {"wall_nodes": n, "slipping": slipping, "stuck": n - slipping,
                "nodes_with_wall_tension": pulling}
