"""SNES callbacks for problems with multi-point constraints or Coulomb walls.

The residual is assembled on the full space at u = P x, friction forces are added at slipping
wall nodes, the result is reduced with P^T, and Dirichlet rows (supports and stuck wall nodes)
are set last. The Jacobian follows the same path (P^T A P, then rows and columns of Dirichlet
dofs zeroed with a unit diagonal).
"""

from __future__ import annotations

from collections.abc import Sequence

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem
from dolfinx.fem.petsc import assemble_matrix, assemble_vector, assign, set_bc
from petsc4py import PETSc

from gsh_fem.conditions.constraints import MPC
from gsh_fem.conditions.contact import FrictionNodes


def dirichlet_dofs(bcs: Sequence[fem.DirichletBC]) -> np.ndarray:
    """Owned local (unrolled) dof indices of all Dirichlet conditions."""
    parts: list[np.ndarray] = []
    for bc in bcs:
        dofs, first_ghost = bc.dof_indices()
        parts.append(dofs[:first_ghost])
    return np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int32)


class TransformedSystem:
    """Residual/Jacobian with constraints P and friction; holds the reduced Jacobian."""

    def __init__(
        self,
        F_form: fem.Form | Sequence[fem.Form],
        J_form: fem.Form | Sequence[Sequence[fem.Form]],
        u: fem.Function,
        bcs: Sequence[fem.DirichletBC],
        A: PETSc.Mat,
        b: PETSc.Vec,
        mpc: MPC | None,
        friction: FrictionNodes | None,
    ) -> None:
        self.F_form, self.J_form, self.u, self.bcs = F_form, J_form, u, bcs
        self.A, self.mpc, self.friction = A, mpc, friction
        self.b_full = b.duplicate()
        self.y = b.duplicate()
        self.row_start = A.getOwnershipRange()[0]
        self.bc_local = dirichlet_dofs(bcs)
        self.timer = 0.0

    # the state u = P x ------------------------------------------------------------------
    def set_state(self, x: PETSc.Vec) -> None:
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)  # type: ignore[arg-type]
        if self.mpc is None:
            assign(x, self.u)  # type: ignore[arg-type]
        else:
            self.mpc.expand(x, self.y)
            assign(self.y, self.u)  # type: ignore[arg-type]
        self.u.x.scatter_forward()

    def full_residual(self, with_friction: bool = True) -> np.ndarray:
        """Residual on the full space at the current u, no Dirichlet rows (owned part)."""
        with self.b_full.localForm() as bl:
            bl.set(0.0)
        assemble_vector(self.b_full, self.F_form)  # type: ignore[arg-type]
        self.b_full.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type]
        arr = self.b_full.getArray()
        if with_friction and self.friction is not None:
            self.friction.apply_to_residual(arr)
        return arr

    def _dirichlet_rows(self) -> np.ndarray:
        if self.friction is None:
            return self.bc_local
        return np.union1d(self.bc_local, self.friction.stuck_dofs())

    # SNES callbacks ---------------------------------------------------------------------
    def residual(self, snes: PETSc.SNES, x: PETSc.Vec, b: PETSc.Vec) -> None:
        self.set_state(x)
        self.full_residual()
        if self.mpc is None:
            self.b_full.copy(b)
        else:
            self.mpc.reduce_vector(self.b_full, b)
        set_bc(b, self.bcs, x0=x, alpha=-1.0)
        if self.friction is not None:
            stuck = self.friction.stuck_dofs()
            arr, xa = b.getArray(), x.getArray(readonly=True)
            arr[stuck] = xa[stuck]  # stuck: u_t = 0
        b.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)  # type: ignore[arg-type]

    def jacobian(self, snes: PETSc.SNES, x: PETSc.Vec, J: PETSc.Mat, P: PETSc.Mat) -> None:
        self.set_state(x)
        self.A.zeroEntries()
        assemble_matrix(self.A, self.J_form, bcs=[])  # type: ignore[arg-type, misc]
        self.A.assemble()
        if self.friction is not None:
            self.friction.apply_to_jacobian(self.A, self.row_start)
        Jr = self.A if self.mpc is None else self.mpc.reduce_matrix(self.A)
        rows = (self.row_start + self._dirichlet_rows()).astype(PETSc.IntType)
        Jr.zeroRowsColumns(rows, diag=1.0)  # type: ignore[arg-type]

    def matrix(self) -> PETSc.Mat:
        """The Jacobian matrix SNES must be given (reduced when there are constraints)."""
        if self.mpc is None:
            return self.A
        self.A.zeroEntries()
        assemble_matrix(self.A, self.J_form, bcs=[])  # type: ignore[arg-type, misc]
        self.A.assemble()
        return self.mpc.reduce_matrix(self.A)


def constrained_linear_solve(a: fem.Form, L: fem.Form, bcs: list, mpc: MPC, out: fem.Function) -> None:
    """A linear solve with multi-point constraints u = x0 + P z: P^T K P z = P^T (f - K x0)
    (x0 carries the Dirichlet values; their rows are held at zero correction), by MUMPS LU;
    the solution is written to ``out``."""
    A = assemble_matrix(a, bcs=[])
    A.assemble()
    b = assemble_vector(L)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type]
    x0 = b.duplicate()
    x0.zeroEntries()
    arr = x0.getArray()
    for bc in bcs:
        bc.set(arr)
    r = b.duplicate()
    A.mult(x0, r)
    b.axpy(-1.0, r)  # f - K x0
    Ar = A.PtAP(mpc.P)
    for s_ in mpc.slaves:
        Ar.setValue(int(s_), int(s_), 1.0, addv=PETSc.InsertMode.ADD_VALUES)
    Ar.assemble()
    rows = (A.getOwnershipRange()[0] + dirichlet_dofs(bcs)).astype(PETSc.IntType)
    Ar.zeroRowsColumns(rows, diag=1.0)
    br = b.duplicate()
    mpc.reduce_vector(b, br)
    br.getArray()[dirichlet_dofs(bcs)] = 0.0
    ksp = PETSc.KSP().create(A.getComm())
    ksp.setOperators(Ar)
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps")
    z = br.duplicate()
    ksp.solve(br, z)
    y = b.duplicate()
    mpc.expand(z, y)
    y.axpy(1.0, x0)
    assign(y, out)  # type: ignore[arg-type]
    for o in (A, b, x0, r, Ar, br, z, y, ksp):
        o.destroy()
