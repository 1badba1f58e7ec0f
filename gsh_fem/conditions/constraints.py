"""Linear multi-point constraints (periodicity, slip on curved walls) by elimination.

A constraint makes a slave dof a combination of master dofs, x_s = sum_m c_sm x_m. With the
matrix P (full -> full: identity on free dofs, the combination on slave rows), the constrained
problem is  P^T F(P x) = 0  with Jacobian  P^T J P  (+1 on the slave diagonal, whose entries are
dummies): symmetric when J is, exact, no penalty. Dofs under Dirichlet conditions are never slaves.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem.errors import InputError

if TYPE_CHECKING:
    from gsh_fem.fem.domain import Domain


@dataclass(frozen=True)
class Periodic:
    """Nodes with ``is_slave(x)`` are tied to the node at ``to_master(x)`` (all components)."""

    is_slave: Callable[[np.ndarray], np.ndarray]
    to_master: Callable[[np.ndarray], np.ndarray]
    name: str = "periodic"

    @classmethod
    def along(cls, axis: int, length: float) -> Periodic:
        """Periodicity of period ``length`` along ``axis`` of a box starting at 0: the nodes at
        x_axis = length are tied to those at x_axis = 0."""
        return cls(
            lambda x: np.abs(x[axis] - length) < 1e-9 * length,
            lambda x: x - length * np.eye(3)[axis][:, None],
            name=f"periodic {'xyz'[axis]}",
        )


@dataclass(frozen=True)
class Slip:
    """No normal displacement on a curved wall: u.n = 0 with n = normal(x) (unit, per node)."""

    boundary: str | int
    normal: Callable[[np.ndarray], np.ndarray]


class MPC:
    """Assembled constraint matrix P and the bookkeeping around it."""

    def __init__(self, V: fem.FunctionSpace, rows: dict[int, list[tuple[int, float]]]) -> None:
        """``rows``: owned slave global dof -> [(master global dof, coefficient)]."""
        self.V = V
        imap, bs = V.dofmap.index_map, V.dofmap.index_map_bs
        n_local = imap.size_local * bs
        comm = V.mesh.comm
        start = comm.exscan(n_local) or 0
        n_global = comm.allreduce(n_local)
        indptr: list[int] = [0]
        cols: list[int] = []
        vals: list[float] = []
        for i in range(start, start + n_local):
            if i in rows:  # structural zero on the diagonal keeps it in P^T J P
                entries = sorted([(i, 0.0), *rows[i]])
            else:
                entries = [(i, 1.0)]
            cols.extend(c for c, _ in entries)
            vals.extend(v for _, v in entries)
            indptr.append(len(cols))
        P = PETSc.Mat().createAIJ(
            ((n_local, n_global), (n_local, n_global)),
            comm=comm,
            csr=(  # type: ignore[arg-type]
                np.array(indptr, dtype=PETSc.IntType),
                np.array(cols, dtype=PETSc.IntType),
                np.array(vals, dtype=PETSc.ScalarType),
            ),
        )
        P.assemble()
        self.P = P
        self.slaves = np.array(sorted(rows), dtype=np.int32)
        self.n_slaves = comm.allreduce(len(rows))
        self._J: PETSc.Mat | None = None

    def expand(self, x: PETSc.Vec, y: PETSc.Vec) -> None:
        """y = P x (slave entries of x are dummies), ghosts updated."""
        self.P.mult(x, y)
        y.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)  # type: ignore[arg-type]

    def reduce_vector(self, b_full: PETSc.Vec, b: PETSc.Vec) -> None:
        self.P.multTranspose(b_full, b)

    def reduce_matrix(self, A: PETSc.Mat) -> PETSc.Mat:
        """P^T A P with 1 on the slave diagonal (the matrix is reused between calls)."""
        if self._J is None:
            self._J = A.PtAP(self.P)
            self._J.setOption(PETSc.Mat.Option.KEEP_NONZERO_PATTERN, True)  # type: ignore[arg-type]
        else:
            A.PtAP(self.P, result=self._J)
        for s in self.slaves:
            self._J.setValue(int(s), int(s), 1.0, addv=PETSc.InsertMode.ADD_VALUES)  # type: ignore[arg-type]
        self._J.assemble()
        return self._J


def _global_dofs(V: fem.FunctionSpace) -> np.ndarray:
    """Global (unrolled) dof index of every local node, shape (n_nodes, bs)."""
    imap, bs = V.dofmap.index_map, V.dofmap.index_map_bs
    blocks = imap.local_to_global(np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32))
    return blocks[:, None] * bs + np.arange(bs)[None, :]


def build_mpc(
    V: fem.FunctionSpace,
    domain: Domain,
    constraints: Sequence[Periodic | Slip],
    dirichlet_local: np.ndarray,
) -> MPC | None:
    """Collect every constraint's slave rows (owned), resolve chains, drop Dirichlet slaves."""
    if not constraints:
        return None
    comm = V.mesh.comm
    bs = V.dofmap.index_map_bs
    n_owned_nodes = V.dofmap.index_map.size_local
    x = V.tabulate_dof_coordinates()
    gdofs = _global_dofs(V)
    fixed = set(int(g) for g in gdofs.reshape(-1)[dirichlet_local[dirichlet_local < n_owned_nodes * bs]])
    fixed_all = set().union(*comm.allgather(fixed))
    rows: dict[int, list[tuple[int, float]]] = {}
    for c in constraints:
        if isinstance(c, Periodic):
            _periodic_rows(c, x, gdofs, n_owned_nodes, comm, rows)
        else:
            _slip_rows(c, V, domain, x, gdofs, n_owned_nodes, rows, fixed_all)
    resolve_chains(rows, comm)
    rows = {s: ms for s, ms in rows.items() if s not in fixed_all}
    return MPC(V, rows)


def resolve_chains(rows: dict[int, list[tuple[int, float]]], comm: MPI.Comm) -> None:
    """Rewrite, in place, every slave's masters that are themselves slaves (on any rank) in
    terms of final masters: a corner periodic in two directions is tied to the one node that
    is no slave."""
    all_rows: dict[int, list[tuple[int, float]]] = {}
    for part in comm.allgather(rows):
        all_rows.update(part)
    for s in list(rows):
        for _ in range(8):
            new: list[tuple[int, float]] = []
            changed = False
            for m, cm in rows[s]:
                if m in all_rows and m != s:
                    new.extend((mm, cm * cc) for mm, cc in all_rows[m])
                    changed = True
                else:
                    new.append((m, cm))
            rows[s] = new
            if not changed:
                break
        merged: dict[int, float] = {}
        for m, cm in rows[s]:
            merged[m] = merged.get(m, 0.0) + cm
        rows[s] = [(m, cm) for m, cm in merged.items() if m != s]


def _periodic_rows(c: Periodic, x, gdofs, n_owned, comm, rows) -> None:
    xo = x[:n_owned]
    slave = np.nonzero(c.is_slave(xo.T))[0]
    target = np.atleast_2d(c.to_master(xo[slave].T)).T if len(slave) else np.zeros((0, 3))
    # every rank offers its owned nodes as possible masters (only boundary nodes matter, but the
    # map is cheap: round coordinates to find them)
    scale = max(float(np.abs(x).max()) if len(x) else 1.0, 1e-300)
    scale = comm.allreduce(scale, op=MPI.MAX)
    key = lambda p: tuple(np.round(p / scale, 9))  # noqa: E731
    want = {key(t) for t in target}
    want_all = set().union(*comm.allgather(want))
    offer = {key(p): gdofs[i].tolist() for i, p in enumerate(xo) if key(p) in want_all}
    table: dict = {}
    for part in comm.allgather(offer):
        table.update(part)
    for i, t in zip(slave, target, strict=True):
        k = key(t)
        if k not in table:
            raise InputError(f"periodic constraint '{c.name}': no node at {t} matches the one at {xo[i]}")
        for gs, gm in zip(gdofs[i], table[k], strict=True):
            if gs != gm:
                rows[int(gs)] = [(int(gm), 1.0)]


def _slip_rows(c: Slip, V, domain, x, gdofs, n_owned, rows, fixed_all) -> None:
    fdim = domain.mesh.topology.dim - 1
    nodes = fem.locate_dofs_topological(V, fdim, domain.facets(c.boundary))
    nodes = nodes[nodes < n_owned]
    if len(nodes) == 0:
        return
    n = np.atleast_2d(c.normal(x[nodes].T)).T[:, : V.dofmap.index_map_bs]
    n = n / np.linalg.norm(n, axis=1)[:, None]
    for node, ni in zip(nodes, n, strict=True):
        g = gdofs[node]
        s = int(np.argmax(np.abs(ni)))
        if int(g[s]) in fixed_all:
            continue
        rows[int(g[s])] = [
            (int(g[k]), -ni[k] / ni[s]) for k in range(len(g)) if k != s and abs(ni[k]) > 1e-14
        ]


def periodic_rows_for(
    W: fem.FunctionSpace,
    sub: int,
    constraints: Sequence[Periodic],
    dirichlet_local: np.ndarray,
    rows: dict[int, list[tuple[int, float]]],
) -> None:
    """Periodic slave rows for the continuous sub-field ``sub`` of a mixed space W (bs = 1),
    added to ``rows``; slaves under Dirichlet conditions are dropped."""
    comm = W.mesh.comm
    Vs, sub_dofs = W.sub(sub).collapse()
    bs = Vs.dofmap.index_map_bs
    n_owned_W = W.dofmap.index_map.size_local
    x = Vs.tabulate_dof_coordinates()
    dofs = np.asarray(sub_dofs).reshape(-1, bs)
    gdofs = W.dofmap.index_map.local_to_global(dofs.reshape(-1).astype(np.int32)).reshape(-1, bs)
    owned = dofs[:, 0] < n_owned_W
    order = np.argsort(~owned, kind="stable")
    fixed = set(
        W.dofmap.index_map.local_to_global(
            dirichlet_local[dirichlet_local < n_owned_W].astype(np.int32)
        ).tolist()
    )
    fixed_all = set().union(*comm.allgather(fixed))
    new: dict[int, list[tuple[int, float]]] = {}
    for c in constraints:
        _periodic_rows(c, x[order], gdofs[order], int(owned.sum()), comm, new)
    resolve_chains(new, comm)  # corners periodic in two directions
    rows.update({s: m for s, m in new.items() if s not in fixed_all})
