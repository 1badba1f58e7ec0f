"""How a static problem is solved: options, result, and the load path (continuation, predictors,
Newton, the floor homotopy on failure, and the diagnosis of what went wrong and where).

``LoadPath`` is mixed into ``StaticProblem``; it uses the problem's SNES, its constants (load,
floor, delta) and its diagnostics, and knows nothing of a particular scene.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem.petsc import LinearProblem
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem.errors import InputError
from gsh_fem.fem import solvers
from gsh_fem.fem.pointfields import yield_and_tension
from gsh_fem.material import ufl_law as forms

STATUSES = ("ok", "yield", "tension", "diverged", "error")


@dataclass
class StaticOptions:
    """Numerical parameters of the static solver (each one's effect is measured in tests or
    benchmarks/)."""

    degree: int = 2
    quadrature_degree: int | None = None
    linear_solver: str = "direct"
    stiffness_floor: float = 1e-8
    contact_strain: float = 1e-4
    tension_tolerance: float = 1e-3
    yield_tolerance: float = 1e-6
    rtol: float = 1e-9
    max_newton: int = 30
    first_step: float = 1.0
    min_step: float = 1.0 / 256
    growth: float = 2.0
    max_steps: int = 64
    predictor: str = "homogeneous"
    predictor_scaling: bool = True
    max_active_set: int = 30
    # walls limited by the grains: their caps count as settled once the wall friction force
    # moves by less than this fraction of its total between solves. Default rough silo: lambda
    # = 0.28446 / 0.28386 m for 1e-3 / 1e-4; 1e-5 does not settle within max_active_set
    wall_mu_rtol: float = 1e-4
    homotopy: bool = True  # on a failed Newton solve, the floor homotopy (diagnosis, robustness)
    yield_treatment: str = "none"  # "plastic": yielded regions perfectly plastic, loose grains accepted
    # the plastic continuation has a cohesion-like energy as Delta -> 0: it is trusted for small
    # regions only (corners, toes); above this yielded volume fraction the status is 'yield'
    plastic_volume_limit: float = 0.02
    degree_sequencing: bool = True
    linesearch: str = "cp"
    petsc_options: dict[str, Any] = field(default_factory=dict)
    verbose: bool = True

    def validate(self) -> None:
        def need(ok: bool, name: str, rng: str) -> None:
            if not ok:
                raise InputError(f"option '{name}' = {getattr(self, name)!r} must be {rng}")

        need(self.degree in (1, 2, 3), "degree", "1, 2 or 3")
        qmin = max(1, 2 * (self.degree - 1))  # below: rank-deficient element stiffness (spurious modes)
        need(
            self.quadrature_degree is None or qmin <= self.quadrature_degree <= 12,
            "quadrature_degree",
            f"None or an integer in [{qmin}, 12] for degree {self.degree}",
        )
        need(
            self.linear_solver in solvers.LINEAR_SOLVERS, "linear_solver", f"one of {solvers.LINEAR_SOLVERS}"
        )
        need(0 <= self.stiffness_floor < 1, "stiffness_floor", "in [0, 1)")
        need(0 <= self.tension_tolerance < 1, "tension_tolerance", "in [0, 1)")
        need(0 <= self.contact_strain < 1, "contact_strain", "in [0, 1)")
        need(0 < self.rtol < 1e-2, "rtol", "in (0, 1e-2)")
        need(self.max_newton >= 1, "max_newton", ">= 1")
        need(0 < self.min_step <= self.first_step <= 1, "first_step", "in [min_step, 1]")
        need(self.growth >= 1, "growth", ">= 1")
        need(self.predictor in ("homogeneous", "previous"), "predictor", "'homogeneous' or 'previous'")
        need(self.linesearch in ("bt", "basic", "cp", "l2"), "linesearch", "one of bt, basic, cp, l2")
        need(self.yield_treatment in ("none", "plastic"), "yield_treatment", "'none' or 'plastic'")
        need(0 <= self.plastic_volume_limit <= 1, "plastic_volume_limit", "in [0, 1]")
        need(1e-6 <= self.wall_mu_rtol <= 0.1, "wall_mu_rtol", "in [1e-6, 0.1]")
        need(self.max_active_set >= 1, "max_active_set", ">= 1")

    @property
    def qdeg(self) -> int:
        return self.quadrature_degree or max(1, 2 * (self.degree - 1))


@dataclass
class StaticResult:
    """Outcome of StaticProblem.solve(): ``status`` is one of STATUSES; ``message`` says why
    and where; ``load`` is the load factor of the returned state."""

    status: str
    message: str
    load: float
    steps: list[dict[str, Any]]
    newton_iterations: int
    linear_iterations: int
    diagnostics: dict[str, Any]
    timings: dict[str, float]

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def snes_summary(self) -> dict[str, Any]:
        fine = [s for s in self.steps if s["kind"] != "p1 start"]
        p1 = [s for s in self.steps if s["kind"] == "p1 start"]
        return {
            "load_steps": len(fine),
            "accepted_steps": sum(s["converged"] for s in fine),
            "newton_iterations": self.newton_iterations,
            "linear_iterations": self.linear_iterations,
            "p1_start_newton_iterations": sum(s["newton"] for s in p1),
            "steps": self.steps,
        }

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class LoadPath:
    """Solve strategy of StaticProblem (see the module docstring)."""

    def set_load(self, lam: float) -> None:
        """Loads x lam, prescribed displacements and the contact strain delta x lam^(2/3) (so
        the regularised problem stays homogeneous: its solution scales as lam^(2/3))."""
        self.load.value = lam
        scale = lam ** (2.0 / 3.0)
        self.delta.value = self.opts.contact_strain * self.Delta_ref * scale
        for obj, val in self._bc_values:
            if isinstance(obj, fem.Function):
                obj.x.array[:] = val * scale
            else:
                obj.value = val * scale

    def _elastic_predictor(self) -> None:
        """Linear-elastic solve at the reference moduli, then the factor c minimising
        Pi(c d) (exact for homogeneous data: c^1.5 = work / (2.5 elastic energy))."""
        t0 = time.perf_counter()
        du, v = ufl.TrialFunction(self.V), ufl.TestFunction(self.V)
        e_du, e_v = forms.strain_tensor(du), forms.strain_tensor(v)
        a = (
            self.K_ref * ufl.tr(e_du) * ufl.tr(e_v) + 2 * self.G_ref * ufl.inner(ufl.dev(e_du), ufl.dev(e_v))
        ) * ufl.dx
        if self.spring_energy_ufl is not None:
            a += ufl.derivative(ufl.derivative(self.spring_energy_ufl, self.disp, v), self.disp, du)
        L = ufl.derivative(self.work_ufl, self.disp, v)
        prefix = solvers.unique_prefix("gsh_predictor")
        lopts = solvers.linear_solver_options(self.opts.linear_solver, self.domain.gdim)
        lp = LinearProblem(
            a,
            L,
            bcs=self.bcs + self._stuck_wall_bcs(),
            u=self.disp,
            petsc_options_prefix=prefix,
            petsc_options=lopts,
        )
        solvers.clear_options(prefix, lopts)
        lp.A.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        if self.opts.linear_solver == "iterative":
            lp.A.setNearNullSpace(solvers.rigid_body_modes(self.V))
        if self.mpc is None:
            lp.solve()
        else:
            self._constrained_linear_solve(lp)
        self.disp.x.scatter_forward()
        self._timers["linear_elastic"] += time.perf_counter() - t0
        if self.opts.predictor_scaling and self._max_prescribed() == 0.0:
            W, L_ = self.elastic_energy(), self.external_work()
            if W > 0 and L_ > 0:
                self.disp.x.array[:] *= (L_ / (2.5 * W)) ** (2.0 / 3.0)

    def _stuck_wall_bcs(self) -> list:
        """The predictor holds the friction axis of walls that start stuck (no-slip)."""
        *_, walls = self._args
        fdim = self.domain.mesh.topology.dim - 1
        out = []
        for w in (w for w in walls if w.start_stuck):
            Vc = self.V.sub(w.tangent)
            dofs = fem.locate_dofs_topological(Vc, fdim, self.domain.facets(w.boundary))
            out.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, Vc))
        return out

    def _constrained_linear_solve(self, lp: LinearProblem) -> None:
        """The predictor with the multi-point constraints: P^T K P z = P^T (f - K x0), x = x0 + P z
        (x0 carries the Dirichlet values; their rows are held at zero correction)."""
        from dolfinx.fem.petsc import assemble_matrix, assemble_vector, assign

        from gsh_fem.fem.assembly import dirichlet_dofs

        A = assemble_matrix(lp.a, bcs=[])
        A.assemble()
        b = assemble_vector(lp.L)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        x0 = b.duplicate()
        x0.zeroEntries()
        arr = x0.getArray()
        for bc in lp.bcs:
            bc.set(arr)
        r = b.duplicate()
        A.mult(x0, r)
        b.axpy(-1.0, r)  # f - K x0
        Ar = A.PtAP(self.mpc.P)
        for s_ in self.mpc.slaves:
            Ar.setValue(int(s_), int(s_), 1.0, addv=PETSc.InsertMode.ADD_VALUES)
        Ar.assemble()
        rows = (A.getOwnershipRange()[0] + dirichlet_dofs(lp.bcs)).astype(PETSc.IntType)
        Ar.zeroRowsColumns(rows, diag=1.0)
        br = b.duplicate()
        self.mpc.reduce_vector(b, br)
        br.getArray()[dirichlet_dofs(lp.bcs)] = 0.0
        ksp = PETSc.KSP().create(self.comm)
        ksp.setOperators(Ar)
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        ksp.getPC().setFactorSolverType("mumps")
        z = br.duplicate()
        ksp.solve(br, z)
        y = b.duplicate()
        self.mpc.expand(z, y)
        y.axpy(1.0, x0)
        assign(y, self.disp)
        for o in (A, b, x0, r, Ar, br, z, y, ksp):
            o.destroy()

    def _p1_predictor(self, lam: float) -> bool:
        """Degree sequencing: solve the same problem with P1 on the same mesh (about a quarter
        of the unknowns in 2D, fewer in 3D) and interpolate it as the first iterate."""
        if self._coarse is None:
            density, gravity, supports, tractions, body_force, constraints, walls = self._args
            o = replace(
                self.opts,
                degree=1,
                quadrature_degree=None,
                verbose=False,
                degree_sequencing=False,
                max_steps=8,
            )
            self._coarse = type(self)(
                self.domain,
                self.mat,
                density,
                gravity,
                supports,
                tractions,
                o,
                body_force,
                constraints,
                walls,
                springs=self.springs,
            )
        t0 = time.perf_counter()
        res = self._coarse.solve(lam)
        self._timers["p1_start"] += time.perf_counter() - t0
        self._steps.append(
            {
                "kind": "p1 start",
                "load": lam,
                "stiffness_floor": float(self.floor.value),
                "newton": res.newton_iterations,
                "linear": res.linear_iterations,
                "converged": res.status == "ok",
                "residual": float("nan"),
                "reason": 0,
                "seconds": time.perf_counter() - t0,
            }
        )
        self._say(f"  p1 start: {res.status}, Newton its {res.newton_iterations}")
        if res.status != "ok":
            return False
        self.disp.interpolate(self._coarse.disp)
        self.disp.x.scatter_forward()
        return True

    def _predict(self, lam_old: float, lam_new: float, d_old: np.ndarray) -> None:
        if lam_old == 0.0:
            self.set_load(lam_new)
            if not (self.opts.degree_sequencing and self.opts.degree > 1 and self._p1_predictor(lam_new)):
                self._elastic_predictor()
            if self.friction is not None:
                self.friction.start(self.disp.x.array)
                self._limit_walls()
            return
        scale = (lam_new / lam_old) ** (2.0 / 3.0) if self.opts.predictor == "homogeneous" else 1.0
        self.disp.x.array[:] = scale * d_old
        self.set_load(lam_new)

    def _newton(self, max_it: int | None = None) -> tuple[bool, int, int, float, int]:
        """Newton; with Coulomb walls inside an active-set loop (states updated between solves)."""
        if self.friction is None:
            return self._newton_once(max_it)
        its = lin = 0
        for _ in range(self.opts.max_active_set):
            conv, i, li, rel, reason = self._newton_once(max_it)
            its, lin = its + i, lin + li
            if not conv:
                return conv, its, lin, rel, reason
            F = self.system.full_residual(with_friction=False)
            scale = max(self.force_scale(), 1e-300)
            umax = self.comm.allreduce(float(np.max(np.abs(self.disp.x.array), initial=0.0)), op=MPI.MAX)
            changes = self.friction.update(F, self.disp.x.array, self.opts.rtol * scale, 1e-9 * umax)
            changes += self._limit_walls(F)
            if changes == 0:
                return conv, its, lin, rel, reason
        return False, its, lin, rel, -100  # the active set did not settle

    def _limit_walls(self, F: np.ndarray | None = None) -> int:
        """Walls limited by the grains: their friction caps from the current stress; the
        number that moved (F: residual without friction; None at a start: no count)."""
        if not self.friction.any_limited:
            return 0
        return self.friction.limit_by_grains(self.wall_stress(), self.mat.xi, self.opts.wall_mu_rtol, F)

    def _newton_once(self, max_it: int | None = None) -> tuple[bool, int, int, float, int]:
        snes = self.problem.solver
        fnorm_ext = self.force_scale()
        atol = self.opts.rtol * max(fnorm_ext, 1e-300)
        snes.setTolerances(atol=atol, rtol=1e-14, stol=1e-14, max_it=max_it or self.opts.max_newton)
        # the iterate must satisfy the Dirichlet data (the energy line search sees no bc rows)
        for bc in self.bcs:
            bc.set(self.disp.x.array)
        self.disp.x.scatter_forward()
        self.problem.solve()
        if self.system is not None:  # slave dofs of x are dummies: u = P x
            self.system.set_state(self.problem.x)
        reason = snes.getConvergedReason()
        its, lin = snes.getIterationNumber(), snes.getLinearSolveIterations()
        fnorm = snes.getFunctionNorm()
        converged = reason > 0 and math.isfinite(fnorm) and fnorm <= 10 * atol
        if reason <= 0:  # a failed factorisation would fail every later solve: start afresh
            snes.getKSP().reset()
        self.disp.x.scatter_forward()
        return converged, its, lin, fnorm / max(fnorm_ext, 1e-300), reason

    # --- solve -------------------------------------------------------------------------------

    def diagnose(self) -> dict[str, Any]:
        """Yield ratio, tension and their locations at the quadrature points of the energy."""
        report, self._cell_Y, self._cell_Delta = yield_and_tension(
            self.probe.sample(), self.mat, self.comm, self.opts.tension_tolerance * self.Delta_ref
        )
        return report

    def _classify(self, report: dict[str, Any], lam: float, converged: bool, eps: float) -> tuple[str, str]:
        """Status of the state in hand: converged GSH equilibrium, or the last stable state of
        the floor homotopy (``eps`` > target) when the GSH problem itself did not converge."""

        def where(p):
            return "(" + ", ".join(f"{c:.4g}" for c in p[: self.domain.gdim]) + ")"

        if not converged and not math.isfinite(eps):
            return "diverged", (
                f"Newton diverged at load factor {lam:.4g}, even for the problem "
                "stiffened by a linear-elastic floor (eps = 1..100)"
            )
        ctx = (
            ""
            if converged
            else (
                f"; no GSH equilibrium: the homotopy from the stiffened problem stalled at floor "
                f"eps = {eps:.2e} (target {self.opts.stiffness_floor:.1e}), state shown is that one"
            )
        )
        plastic = self.opts.yield_treatment == "plastic"
        if plastic and converged and report["yielded_volume_fraction"] > self.opts.plastic_volume_limit:
            return "yield", (
                f"the plastic treatment holds {report['yielded_volume_fraction']:.3g} of the volume "
                f"beyond the static yield surface (max Y = {report['max_Y']:.4g} at "
                f"{where(report['max_Y_at'])}), more than plastic_volume_limit = "
                f"{self.opts.plastic_volume_limit:g}: no stable elastic state, and too much of the "
                f"body in the continued energy to trust it, at load factor {lam:.4g}"
            )
        if report["max_Y"] > 1 + self.opts.yield_tolerance and not (plastic and converged):
            return "yield", (
                f"static yield surface breached: max Y = {report['max_Y']:.4g} at "
                f"{where(report['max_Y_at'])}, yielded volume fraction "
                f"{report['yielded_volume_fraction']:.3g}, at load factor {lam:.4g}{ctx}"
            )
        if report["tension_volume_fraction"] > 0 and not (plastic and converged):
            return "tension", (
                f"grains in tension (Delta < -{report['tension_strain']:.2g}) over volume fraction "
                f"{report['tension_volume_fraction']:.3g}, min Delta = {report['min_Delta']:.3g} at "
                f"{where(report['min_Delta_at'])}, at load factor {lam:.4g}{ctx}"
            )
        if converged:
            extra = ""
            if plastic and report["yielded_volume_fraction"] > 0:
                extra = (
                    f"; perfectly plastic (at the static yield surface) over volume fraction "
                    f"{report['yielded_volume_fraction']:.3g}, max Y = {report['max_Y']:.3g} at "
                    f"{where(report['max_Y_at'])}"
                )
            if plastic and report["tension_volume_fraction"] > 0:
                extra += (
                    f"; grains out of contact (Delta < 0, no stiffness but the contact-strain "
                    f"remnant) over volume fraction {report['tension_volume_fraction']:.3g} at "
                    f"{where(report['min_Delta_at'])}"
                )
            return "ok", f"converged at load factor {lam:.4g}{extra};"
        return "diverged", f"Newton diverged at load factor {lam:.4g} with no yield or tension found{ctx}"

    def _say(self, msg: str) -> None:
        if self.opts.verbose and self.comm.rank == 0:
            print(msg, flush=True)

    def _homogeneous(self) -> bool:
        """True when w_Delta is homogeneous of degree 2.5 (no cap terms): the problem at load
        lam is the one at load 1 rescaled, so cutting the load step cannot help Newton."""
        m = self.mat
        return m.D1 == 0 and m.D2 == 0 and m.D3 == 0

    def _attempt(self, kind: str, lam: float, max_it: int | None = None) -> bool:
        """One Newton solve from the current iterate; logged as a step."""
        t0 = time.perf_counter()
        conv, its, lin, rel, reason = self._newton(max_it)
        eps = float(self.floor.value)
        self._steps.append(
            {
                "kind": kind,
                "load": lam,
                "stiffness_floor": eps,
                "newton": its,
                "linear": lin,
                "converged": bool(conv),
                "residual": rel,
                "reason": int(reason),
                "seconds": time.perf_counter() - t0,
            }
        )
        label = f"load factor {lam:.4g}" if kind == "load" else f"floor eps {eps:.1e}"
        n = sum(st["kind"] != "p1 start" for st in self._steps)
        self._say(
            f"  {kind} step {n:3d}: {label}  Newton its {its:2d}  "
            f"|F|/|f| = {rel:.2e}  {'ok' if conv else f'FAILED (reason {reason})'}"
        )
        return conv

    def _floor_homotopy(self, lam: float) -> tuple[bool, float]:
        """From a strongly stiffened problem (floor eps = 1, nearly linear elastic) down to the
        target floor, dividing eps by up to 10 per step. Returns (reached the target, last eps
        that converged); the iterate is left at that last converged state, so a stall reports
        a real (regularised) equilibrium: where it breaches the yield surface is where the GSH
        energy has no stable elastic solution."""
        target = self.opts.stiffness_floor
        start = self.disp.x.array.copy()
        eps_ok, factor = None, 10.0
        for eps0 in (1.0, 10.0, 100.0):
            self.disp.x.array[:] = start
            self.floor.value = eps0
            if self._attempt("homotopy", lam, max_it=20):
                eps_ok = eps0
                break
        if eps_ok is None:
            self.floor.value = target
            return False, math.inf
        good = self.disp.x.array.copy()
        while eps_ok > target:
            eps_try = eps_ok / factor
            if eps_try < max(target, 1e-12):
                eps_try = target
            self.floor.value = eps_try
            if self._attempt("homotopy", lam, max_it=15):
                eps_ok, good = eps_try, self.disp.x.array.copy()
                factor = min(10.0, factor * 2)
            else:
                self.disp.x.array[:] = good
                factor = math.sqrt(factor)
                if factor < 1.05:
                    break
        self.disp.x.array[:] = good
        self.disp.x.scatter_forward()
        self.floor.value = eps_ok
        return eps_ok == target, eps_ok

    def solve(self, target: float = 1.0) -> StaticResult:
        """Load continuation from 0 to ``target`` with adaptive steps; returns a StaticResult.

        A failed step is retried with half the load step when that can help (cap terms make
        the energy non-homogeneous), otherwise, or once the step is at ``min_step``, by the
        floor homotopy, which either reaches the GSH solution or stops at the last stable
        regularised state and reports why (yield, tension) and where.
        """
        t_start = time.perf_counter()
        self._timers = {"assembly": 0.0, "linear_elastic": 0.0, "p1_start": 0.0}
        self._steps = []
        self.floor.value = self.opts.stiffness_floor
        lam, step = 0.0, min(self.opts.first_step, 1.0) * target
        d_old = np.zeros_like(self.disp.x.array)
        status, message, report = "ok", "", {}
        if self.p_ref == 0.0:
            self.disp.x.array[:] = 0.0
            return self._result("ok", "no load: zero displacement", 0.0, self.diagnose(), t_start)
        while lam < target * (1 - 1e-12):
            if len(self._steps) >= self.opts.max_steps:
                status, message = (
                    "diverged",
                    (f"load factor {lam:.4g} of {target} reached in {len(self._steps)} steps (max_steps)"),
                )
                break
            lam_new = min(target, lam + step)
            self._predict(lam, lam_new, d_old)
            conv = self._attempt("load", lam_new)
            if not conv and not self._homogeneous() and step / 2 >= self.opts.min_step * target:
                step /= 2
                continue
            eps = self.opts.stiffness_floor
            if not conv and self.opts.homotopy:
                self._predict(lam, lam_new, d_old)
                conv, eps = self._floor_homotopy(lam_new)
            report = self.diagnose()
            status, message = self._classify(report, lam_new, conv, eps)
            if not conv or status != "ok":
                break
            lam, d_old = lam_new, self.disp.x.array.copy()
            if self._steps[-1]["newton"] <= 4:
                step = min(step * self.opts.growth, target)
        if status == "ok":
            n = sum(st["kind"] != "p1 start" for st in self._steps)
            message = message.replace(";", f" in {n} step(s);", 1).rstrip(";")
        return self._result(status, message, lam_new if status != "ok" else lam, report, t_start)

    def resolve(self) -> StaticResult:
        """Solve again at the current load from the current state, after the problem changed
        (a new construction stage, a new angle): Newton, and the floor homotopy if it fails."""
        t_start = time.perf_counter()
        self._timers = {"assembly": 0.0, "linear_elastic": 0.0, "p1_start": 0.0}
        self._steps = []
        lam = float(self.load.value)
        self.floor.value = self.opts.stiffness_floor
        if self.friction is not None:
            self.friction.start(self.disp.x.array)
            self._limit_walls()
        conv, eps = self._attempt("load", lam), self.opts.stiffness_floor
        if not conv and self.opts.homotopy:
            conv, eps = self._floor_homotopy(lam)
        report = self.diagnose()
        status, message = self._classify(report, lam, conv, eps)
        return self._result(status, message.rstrip(";"), lam, report, t_start)

    def _result(self, status, message, lam, report, t_start) -> StaticResult:
        total = time.perf_counter() - t_start
        steps = self._steps
        newton = sum(st["newton"] for st in steps if st["kind"] != "p1 start")
        linear = sum(st["linear"] for st in steps if st["kind"] != "p1 start")
        timings = {
            "assembly": self._timers["assembly"],
            "linear_elastic_predictor": self._timers["linear_elastic"],
            "p1_start": self._timers["p1_start"],
            "solve": total - self._timers["assembly"],
            "total_solve": total,
        }
        self._say(f"  status: {status}: {message}")
        return StaticResult(status, message, lam, steps, newton, linear, report, timings)
