"""The Newton solver of one dynamic step: PETSc SNES on the monolithic residual, its
convergence test, and periodic constraints (a transformed system) when asked.

Newton stops when the scaled residual is below ``newton_tol``, or when the last update of the
state (elastic strain, density, T_g, each relative to its scale) is below 1e-10: at tiny steps
the residual's round-off floor (~eps/dt) can exceed any fixed tolerance while the state has
long converged. A failed solve resets the linear solver (a failed factorisation would fail
every later solve).

Jacobian reuse (``DynamicOptions.jacobian_reuse`` = r > 0): assembling and factorising the
Jacobian is most of an iteration's cost, and between iterations and steps it changes little.
The Jacobian is then rebuilt only when the last iteration contracted the residual by less
than r (|F_k| > r |F_k-1|: the kept Jacobian no longer serves), after a failed solve, and at
the first solve; the first iteration of a step always tries the kept one. A solve that fails
after reusing is repeated with fresh Jacobians, and the state-update stop counts only after
an iteration on a fresh one (a chord step can be short far from the solution). An iteration
on a kept Jacobian costs an assembly of the residual and two triangular solves, against an
assembly and a factorisation. Off by default: a restarted run then equals the uninterrupted
one to the Newton tolerance instead of bit for bit (the kept Jacobian is not in the
checkpoint), and fixed-step studies see iterates that differ at that level.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem
from dolfinx.fem.petsc import NonlinearProblem, assign
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem.conditions.constraints import MPC, Periodic, periodic_rows_for
from gsh_fem.dynamic.options import DynamicOptions
from gsh_fem.errors import InputError
from gsh_fem.fem import solvers
from gsh_fem.fem.assembly import TransformedSystem, dirichlet_dofs
from gsh_fem.fem.block_preconditioner import VelocitySchur
from gsh_fem.fem.domain import Domain


@dataclass
class Outcome:
    """One solve: converged?, Newton and linear iterations, why it failed ("" if it did not)."""

    converged: bool
    newton: int
    linear: int
    reason: str
    reused: int = 0  # iterations on a kept Jacobian


class NewtonSolver:
    """Solves F(z) = 0 for the Function z (Jacobian J, Dirichlet ``bcs``) on the mixed space of
    a DynamicProblem. The residual tolerance is newton_tol x ``volume`` / sqrt(number of dofs);
    ``inverse_scale``: 1/scale of every owned dof of z (0 where the update does not count: the
    velocity), for the state-update stop. Periodic ``constraints`` act on the continuous
    sub-fields (the velocity, and T_g when it is diffusive)."""

    def __init__(
        self,
        F: Any,
        J: Any,
        z: fem.Function,
        bcs: list[fem.DirichletBC],
        opts: DynamicOptions,
        volume: float,
        inverse_scale: np.ndarray,
        domain: Domain,
        constraints: Sequence[Periodic] = (),
    ):
        self.z, self.comm = z, z.function_space.mesh.comm
        W = z.function_space
        atol = opts.newton_tol * volume / math.sqrt(W.dofmap.index_map.size_global)
        petsc = {
            "snes_type": "newtonls",
            "snes_linesearch_type": "basic",
            "snes_max_it": opts.max_newton,
            "snes_rtol": 1e-14,
            "snes_stol": 0.0,
            "snes_atol": atol,
        }
        self.blocks: VelocitySchur | None = None
        if opts.linear_solver == "schur":
            if constraints:
                raise InputError("linear_solver 'schur' does not take periodic constraints: use 'direct'")
            self.blocks = VelocitySchur(W, W.num_sub_spaces)
            petsc.update(self.blocks.options())
        else:
            petsc.update(solvers.linear_solver_options(opts.linear_solver, domain.gdim, symmetric=False))
        if opts.linear_solver == "iterative":
            petsc.update(
                {"ksp_type": "gmres", "pc_type": "ilu"}
                if self.comm.size == 1
                else {"ksp_type": "gmres", "pc_type": "bjacobi", "sub_pc_type": "ilu"}
            )
        prefix = solvers.unique_prefix("gsh_dynamic")
        petsc, extra = solvers.stage_user_options(prefix, petsc, opts.petsc_options)
        self.problem = NonlinearProblem(F, z, bcs=bcs, J=J, petsc_options_prefix=prefix, petsc_options=petsc)
        # options read when the factorisation is first set up (-mat_mumps_*) wait for it
        self.setup_options = solvers.SetupOptions(prefix, petsc, extra)
        self.unused_petsc_options: list[str] = []
        self.snes = self.problem.solver
        if self.blocks is not None:
            self.blocks.attach(self.snes.getKSP())
        self._set_convergence_test(inverse_scale, opts.max_newton)
        solvers.keep_until_exit(self.problem)  # freed collectively at exit, never by the GC
        self.mpc: MPC | None = None
        self.system: TransformedSystem | None = None
        if constraints:
            rows: dict[int, list[tuple[int, float]]] = {}
            held = dirichlet_dofs(bcs)
            for i in (0, 3) if opts.temperature == "diffusive" else (0,):  # DG fields need none
                periodic_rows_for(W, i, constraints, held, rows)
            self.mpc = MPC(W, rows)
            p = self.problem
            self.system = TransformedSystem(p.F, p.J, z, bcs, p.A, p.b, self.mpc, None)
            self.snes.setFunction(self.system.residual, p.b)
            self.snes.setJacobian(self.system.jacobian, self.system.matrix(), None)
        self.reuse = opts.jacobian_reuse
        self._fnorms: list[float] = []
        self._fresh_needed, self._fresh_always, self._reused, self._kept = True, False, 0, False
        if self.reuse > 0:
            J_mat, P_mat, stored = self.snes.getJacobian()
            build, args, kargs = cast(Any, stored)  # petsc4py keeps (function, args, kargs)
            self._build = lambda snes, x, J, P: build(snes, x, J, P, *(args or ()), **(kargs or {}))
            self.snes.setJacobian(solvers.weak_callback(self._jacobian), J_mat, P_mat)

    @property
    def residual_form(self) -> fem.Form:
        """The compiled residual F (reactions are read from it)."""
        F = self.problem.F
        assert isinstance(F, fem.Form)  # one residual, not a block system
        return F

    def _set_convergence_test(self, inv: np.ndarray, max_it: int) -> None:
        self._inv, self._max_it = inv, max_it
        self._atol = self.snes.getTolerances()[1]
        # The SNES holds this method weakly (no cycle through petsc4py, which may hide it from
        # the collector). Freeing the MUMPS factorisation is collective, so on several ranks the
        # solver is kept until exit (solvers.keep_until_exit), never freed by the collector.
        self.snes.setConvergenceTest(solvers.weak_callback(self._converged))

    def renew_jacobian(self) -> None:
        """Rebuild the Jacobian at the next iteration (the state it was built at was rejected)."""
        self._fresh_needed = True

    def _jacobian(self, snes: PETSc.SNES, x: PETSc.Vec, J: PETSc.Mat, P: PETSc.Mat) -> None:
        """Rebuild the Jacobian, or keep the factorised one (see the module docstring): an
        unchanged matrix is not factorised again by the linear solver."""
        k = len(self._fnorms) - 1
        slow = k >= 1 and self._fnorms[k] > self.reuse * self._fnorms[k - 1]
        self._kept = not (self._fresh_needed or slow or self._fresh_always)
        if self._kept:
            self._reused += 1
        else:
            self._build(snes, x, J, P)
            self._fresh_needed = False

    def _converged(self, snes: PETSc.SNES, it: int, norms: tuple[float, float, float]) -> Any:
        """SNES convergence test (see the module docstring); returns a ConvergedReason."""
        R = PETSc.SNES.ConvergedReason
        fnorm = norms[2]
        if it == 0:
            self._fnorms.clear()
        self._fnorms.append(fnorm)
        if not math.isfinite(fnorm):
            return R.DIVERGED_FUNCTION_NANORINF
        if fnorm <= self._atol:
            return R.CONVERGED_FNORM_ABS
        if it > 0 and not self._kept:  # after a kept Jacobian a short update proves nothing
            n_owned = len(self._inv)
            dx = snes.getSolutionUpdate().getArray(readonly=True)
            step = float(np.max(np.abs(dx[:n_owned]) * self._inv)) if n_owned else 0.0
            if self.comm.allreduce(step, op=MPI.MAX) < 1e-10:
                return R.CONVERGED_SNORM_RELATIVE
        if it >= self._max_it:
            return R.DIVERGED_MAX_IT
        return R.ITERATING

    def _snes_solve(self) -> tuple[int, str, int, int]:
        """One SNES solve from the current z: (reason, PETSc message, Newton, linear its)."""
        x = self.problem.x
        assign(self.z, x)
        msg = ""
        try:
            self.snes.solve(None, x)
            reason = cast(int, self.snes.getConvergedReason())
        except RuntimeError as exc:  # NaN/inf in assembly, PETSc error
            reason, msg = -100, str(exc).splitlines()[0]
        if not self.setup_options.settled:
            self.unused_petsc_options = self.setup_options.settle(self.comm)
        if reason <= 0:
            # a failed factorisation (singular or non-finite Jacobian) leaves the direct
            # solver in an error state that fails every later solve: start it afresh
            self.snes.getKSP().reset()
            self._fresh_needed = True
            if self.blocks is not None:  # the reset dropped the splits and their set-up options
                self.setup_options.restore()
                self.blocks.attach(self.snes.getKSP())
        return reason, msg, self.snes.getIterationNumber(), self.snes.getLinearSolveIterations()

    def solve(self) -> Outcome:
        """Newton from the current z; on success z holds the solution (ghosts updated). Where
        a solve that reused a kept Jacobian fails, it is repeated from the same start with a
        fresh Jacobian at every iteration (reuse never costs a step)."""
        self._reused = 0
        start = self.z.x.array.copy() if self.reuse > 0 else None
        reason, msg, its, lits = self._snes_solve()
        if reason <= 0 and self._reused > 0 and start is not None:
            self.z.x.array[:] = start
            self._fresh_always = True
            try:
                reason, msg, its2, lits2 = self._snes_solve()
            finally:
                self._fresh_always = False
            its, lits = its + its2, lits + lits2
        if reason <= 0:
            why = "Newton diverged" if reason != -100 else f"PETSc error in the solve ({msg})"
            if reason == PETSc.SNES.ConvergedReason.DIVERGED_LINEAR_SOLVE:
                why = "the linear solve failed (singular Jacobian: grains apart or a lost state?)"
            return Outcome(False, its, lits, f"{why} (SNES reason {reason})", self._reused)
        x = self.problem.x
        if self.system is not None:
            self.system.set_state(x)
        else:
            x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)  # type: ignore[arg-type]
            assign(x, self.z)  # type: ignore[arg-type]  # the stubs have the Vec -> Function overload backwards
            self.z.x.scatter_forward()
        return Outcome(True, its, lits, "", self._reused)
