"""A block preconditioner for the mixed system of a dynamic step (``linear_solver = "schur"``).

The unknowns of a step are the velocity v (continuous) and the state z = (u_ij, rho, T_g): the
elastic strain and the density live in cellwise (DG) spaces, T_g is continuous or cellwise.
Ordered as [z, v], the Jacobian is

    J = [[A_zz, A_zv],
         [A_vz, A_vv]],

where A_zz couples z within a cell (and T_g between neighbours by its diffusion): it is close to
block diagonal, so an ILU without fill is nearly its exact inverse. Eliminating z leaves the
velocity's Schur complement S = A_vv - A_vz A_zz^-1 A_zv, an elasticity-like operator (dt times
the contact stiffness, plus inertia and viscosity). PETSc's PCFIELDSPLIT applies the full
factorisation

    J^-1 = [[I, -A_zz^-1 A_zv], [0, I]] [[A_zz^-1, 0], [0, S^-1]] [[I, 0], [-A_vz A_zz^-1, I]]

with A_zz^-1 by ILU (block Jacobi + ILU on several ranks) and S^-1 by algebraic multigrid on
S_p = A_vv - A_vz diag(A_zz)^-1 A_zv (``selfp``), with the velocity's rigid-body modes as its
near-nullspace and its components as blocks; FGMRES outside. The sub-solvers can be changed by
PETSc options (``-fieldsplit_1_pc_type lu``: MUMPS on S_p). Measured against MUMPS on the
whole system in docs/performance.md ("A block preconditioner").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem.fem import solvers

VELOCITY = 0  # the sub-field of the mixed space that is kept; the others are eliminated


def _owned_global_indices(W: fem.FunctionSpace, fields: Sequence[int]) -> np.ndarray:
    """Sorted global indices (in W's PETSc numbering) of the owned dofs of sub-fields ``fields``."""
    imap = W.dofmap.index_map
    n_owned = imap.size_local * W.dofmap.index_map_bs
    parts = []
    for i in fields:
        dofs = np.asarray(W.sub(i).collapse()[1]).ravel()
        parts.append(dofs[dofs < n_owned])
    local = np.sort(np.concatenate(parts)).astype(np.int32)
    return imap.local_to_global(local).astype(PETSc.IntType)


class VelocitySchur:
    """The two splits of the mixed space W (state z first, velocity second) and their PETSc
    options; ``attach(ksp)`` hands them to a KSP (again after every ``KSP.reset``)."""

    def __init__(self, W: fem.FunctionSpace, n_fields: int):
        comm = W.mesh.comm
        self.comm = comm
        state = [i for i in range(n_fields) if i != VELOCITY]
        self.is_state = PETSc.IS().createGeneral(_owned_global_indices(W, state), comm=comm)  # type: ignore[arg-type]
        self.is_velocity = PETSc.IS().createGeneral(_owned_global_indices(W, [VELOCITY]), comm=comm)  # type: ignore[arg-type]
        V, dofs = W.sub(VELOCITY).collapse()
        bs = V.dofmap.index_map_bs
        owned = np.asarray(dofs).ravel()[: V.dofmap.index_map.size_local * bs]
        order = np.argsort(owned)  # V's owned dofs in the order of the velocity split
        self._near_nullspace = None
        if bs == W.mesh.geometry.dim:  # (not with swirl: a hoop component on a plane mesh)
            self._near_nullspace = self._modes_in_split_order(V, order)
            self.is_velocity.compose("nearnullspace", self._near_nullspace)
        # the components of a node follow each other in W: then the split has blocks of bs
        w_sorted = owned[order].reshape(-1, bs)
        v_sorted = order.reshape(-1, bs)
        blocked = bool(
            np.all(np.diff(w_sorted, axis=1) == 1)
            and np.all(v_sorted % bs == np.arange(bs))
            and np.all(v_sorted // bs == v_sorted[:, :1] // bs)
        )
        if comm.allreduce(blocked, op=MPI.LAND):
            self.is_velocity.setBlockSize(bs)

    def _modes_in_split_order(self, V: fem.FunctionSpace, order: np.ndarray) -> PETSc.NullSpace:
        modes = solvers.rigid_body_modes(V)
        vecs = []
        for m in modes.getVecs():
            a = m.getArray(readonly=True)[: len(order)][order]
            w = PETSc.Vec().createMPI((len(a), PETSc.DECIDE), comm=self.comm)
            w.setArray(a.copy())
            vecs.append(w)
        self._mode_vecs = vecs  # the null space refers to them: keep them alive
        return PETSc.NullSpace().create(vectors=vecs, comm=self.comm)

    def options(self) -> dict[str, object]:
        """KSP/PC options of the block preconditioner (the module docstring)."""
        serial = self.comm.size == 1
        return {
            "ksp_type": "fgmres",
            "ksp_rtol": 1e-8,
            "ksp_max_it": 500,
            "ksp_gmres_restart": 100,
            "pc_type": "fieldsplit",
            "pc_fieldsplit_type": "schur",
            "pc_fieldsplit_schur_fact_type": "full",
            "pc_fieldsplit_schur_precondition": "selfp",
            "fieldsplit_0_ksp_type": "preonly",
            "fieldsplit_0_pc_type": "ilu" if serial else "bjacobi",
            **({} if serial else {"fieldsplit_0_sub_pc_type": "ilu"}),
            "fieldsplit_1_ksp_type": "preonly",
            "fieldsplit_1_pc_type": "gamg",
            "fieldsplit_1_pc_gamg_threshold": 0.01,
        }

    def attach(self, ksp: PETSc.KSP) -> None:
        """Give the splits to ``ksp``'s fieldsplit preconditioner (before its set-up)."""
        pc = ksp.getPC()
        pc.setType("fieldsplit")
        pc.setFieldSplitIS(("0", self.is_state), ("1", self.is_velocity))
