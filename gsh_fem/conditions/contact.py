"""Coulomb friction on rigid walls, node by node, with an active set (no penalty).

At each wall node the normal displacement is held (a roller support, or a ``Slip`` constraint on
a curved wall) and its reaction N (>= 0, compressive) is read off the residual. The node either
slips, the wall then pushing along the tangent t with force s mu N opposite to the slip
(s = +-1), or sticks (u.t = 0, the needed tangential force W_t must satisfy |W_t| <= mu N).
For fixed states the problem is smooth and Newton solves it (non-symmetric Jacobian: rows of
slipping nodes get + s mu n.J_normal); between solves the states are updated from the
complementarity conditions until none changes. This is the discrete Coulomb law exactly,
for a monotonic load path (no history is stored).

A wall ``limited_by_grains`` (the rough wall of a static scene) caps each node's coefficient by
what the grains next to it can carry: ``grain_limited_mu``, the ratio tau/sigma_n at which their
stress, with its wall shear traction raised, reaches the yield ratio ``grain_yield``. Such a wall
holds the grains until they (nearly) yield next to it; then they slip along it, the thin shear
band of real rough walls taken as slip at the wall. The caps are updated from the stress between
solves, with the slip states, until neither changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem.errors import InputError
from gsh_fem.material.friction import grain_limited_mu

if TYPE_CHECKING:
    from gsh_fem.fem.domain import Domain


@dataclass(frozen=True)
class CoulombWall:
    """Rigid wall on ``boundary`` with friction coefficient ``mu`` acting along the axis
    ``tangent`` (e.g. the vertical); ``normal(x)`` is the outward unit normal (columns per
    point, shape (gdim, n)). The normal displacement must be held by a roller or Slip."""

    boundary: str | int
    mu: float
    tangent: int
    normal: Callable[[np.ndarray], np.ndarray]
    limited_by_grains: bool = False
    # start from the no-slip state (all nodes stuck; the linear predictor holds them too), for a
    # base under a body that would spread on a frictionless start (a pile); else from the slip
    # directions of the frictionless predictor (walls along which the body settles: a silo)
    start_stuck: bool = False
    # the yield ratio Y of the grains next to the wall when it lets go. At Y = 1 (and 0.9) the
    # wall layer sits on the loss of convexity and the silo's lambda changes with the mesh
    # without converging; 0.8 converges (README, silo)
    grain_yield: float = 0.8

    def __post_init__(self) -> None:
        if not 0.0 < self.grain_yield <= 1.0:
            raise InputError(f"wall '{self.boundary}': grain_yield = {self.grain_yield!r} must be in (0, 1]")
        if self.limited_by_grains and self.mu == math.inf:
            return  # a rough wall: only the grains next to it limit the friction
        if not (0 <= self.mu < 10) or self.mu != self.mu:
            raise InputError(f"wall friction mu = {self.mu!r} must be in [0, 10)")


# damping of the grain-limited caps between solves, node by node: a node's step is halved each
# time it reverses, for good. Nodes next to the free surface, in the yielded corner, have caps
# that wander between 0 and 0.7 from round to round (the stress there sits on the yield cone,
# where every ratio is self-consistent); the damping lets them settle, the others keep full steps
SHRINK = 0.5


class FrictionNodes:
    """Owned wall nodes of all Coulomb walls: their dofs, normals and current states."""

    def __init__(
        self, V: fem.FunctionSpace, domain: Domain, walls: Sequence[CoulombWall], fixed_local: np.ndarray
    ) -> None:
        bs = V.dofmap.index_map_bs
        n_owned = V.dofmap.index_map.size_local
        fdim = domain.mesh.topology.dim - 1
        x = V.tabulate_dof_coordinates()
        fixed = set(fixed_local.tolist())
        nodes, normals, mus, tang, limited, grain_yield, stuck = [], [], [], [], [], [], []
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
            limited.append(np.full(len(nd), w.limited_by_grains))
            grain_yield.append(np.full(len(nd), w.grain_yield))
            stuck.append(np.full(len(nd), w.start_stuck))
        cat = lambda a, shape: np.concatenate(a) if a else np.zeros(shape)  # noqa: E731
        self.nodes = cat(nodes, (0,)).astype(np.int32)
        self.normal = cat(normals, (0, bs))
        self.mu_wall = cat(mus, (0,))  # the walls' own coefficients
        self.mu = self.mu_wall.copy()  # in force: capped by the grains where a wall is limited by them
        self.tangent = cat(tang, (0,)).astype(np.int32)
        self.limited = cat(limited, (0,)).astype(bool)
        self.grain_yield = cat(grain_yield, (0,))
        self.start_stuck = cat(stuck, (0,)).astype(bool)
        self.x = x[self.nodes] if len(self.nodes) else np.zeros((0, 3))
        self.bs = bs
        self.t_dof = self.nodes * bs + self.tangent  # local unrolled indices
        self.state = np.ones(len(self.nodes), dtype=np.int8)  # +1/-1 slipping, 0 stuck
        self.comm = V.mesh.comm
        self.any_limited = bool(self.comm.allreduce(int(self.limited.any()), op=MPI.MAX))  # on any rank

    def __len__(self) -> int:
        return self.comm.allreduce(len(self.nodes))

    def start(self, u: np.ndarray) -> None:
        """Initial states from a trial displacement: slip, the wall opposing the motion
        (stuck at the nodes of walls that start stuck)."""
        ut = u[self.t_dof]
        self.state = np.where(ut > 0, -1, 1).astype(np.int8)
        self.state[self.start_stuck] = 0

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
            assert cols_acc is not None and vals_acc is not None  # a unit normal has a nonzero entry
            updates.append((row_start + self.t_dof[i], cols_acc, vals_acc))
        for row, cols, vals in updates:
            A.setValues([row], cols, vals, addv=PETSc.InsertMode.ADD_VALUES)  # type: ignore[arg-type]
        A.assemble()

    def limit_by_grains(
        self, sigma: np.ndarray, xi: float, tol: float = 1e-3, F: np.ndarray | None = None
    ) -> int:
        """Cap mu at the limited nodes by ``grain_limited_mu`` of the stress ``sigma`` there
        ((m, 3, 3), one per owned wall node). At a start (F None) the caps are set outright;
        between solves they move by a damped step (SHRINK), and the result is 1 (not settled)
        while the wall friction force moves by more than ``tol`` of its total,
        sum |d mu| N > tol sum mu N, N from the residual F without friction (a per-node test
        never settles: next to the free surface, inside the yielded corner, a few caps keep
        jumping by ~0.2 while carrying ~5% of the largest nodal force), else 0."""
        new = self.mu_wall.copy()
        lim = self.limited
        cap = grain_limited_mu(sigma[lim], self.normal[lim], self.tangent[lim], xi, self.grain_yield[lim])
        new[lim] = np.minimum(self.mu_wall[lim], cap)
        if F is None:
            self.mu = new
            self._omega, self._step = np.ones(len(new)), np.zeros(len(new))
            return 0
        step = new - self.mu
        self._omega = np.where(step * self._step < 0, SHRINK * self._omega, self._omega)
        self._step = self._omega * step
        new = self.mu + self._step
        N = np.maximum(self.normal_force(F), 0.0)
        moved = self.comm.allreduce(float(np.sum(np.abs(new - self.mu) * N)), op=MPI.SUM)
        total = self.comm.allreduce(float(np.sum(new * N)), op=MPI.SUM)
        self.mu = new
        return int(moved > tol * total)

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
        out = {
            "wall_nodes": n,
            "slipping": slipping,
            "stuck": n - slipping,
            "nodes_with_wall_tension": pulling,
        }
        if self.any_limited:
            mu = self.mu[self.limited]
            x = np.concatenate(self.comm.allgather(self.x[self.limited]))
            every = np.concatenate(self.comm.allgather(mu))
            order = np.lexsort(x.T[::-1])
            out["grain_limited_mu_at_nodes"] = {"x": x[order].tolist(), "mu": every[order].tolist()}
            out["grain_limited_mu"] = {
                "min": self.comm.allreduce(float(mu.min(initial=np.inf)), op=MPI.MIN),
                "max": self.comm.allreduce(float(mu.max(initial=-np.inf)), op=MPI.MAX),
                "mean": self.comm.allreduce(float(mu.sum()), op=MPI.SUM)
                / max(self.comm.allreduce(len(mu), op=MPI.SUM), 1),
            }
        return out
