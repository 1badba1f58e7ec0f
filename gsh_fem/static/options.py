"""What the static solver is asked and what it answers: its numerical options (each one's effect
measured in tests/ or benchmarks/) and the result of a solve (status, message, steps, timings)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from gsh_fem.errors import InputError
from gsh_fem.fem import solvers

STATUSES = ("ok", "yield", "tension", "diverged", "error")
METHODS = ("auto", "newton", "lbfgs")


@dataclass
class StaticOptions:
    """Numerical parameters of the static solver (each one's effect is measured in tests or
    benchmarks/)."""

    degree: int = 2
    quadrature_degree: int | None = None
    linear_solver: str = "auto"  # "direct" (MUMPS), "iterative" (CG+GAMG), "auto": by size (solvers.py)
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
    # Newton tolerance of the P1 start (None: rtol): it only makes the first P2 iterate; 1e-3
    # saves 3 of its 5 Newton steps at 116k dofs with the same P2 iterations and L2 error
    p1_start_rtol: float | None = 1e-3
    # Newton rebuilds (and refactorises) the Jacobian every jacobian_lag iterations (1: every one;
    # the P1 start always 1): fewer factorisations for a few more, cheaper iterations
    jacobian_lag: int = 1
    # or, with jacobian_reuse = r > 0, only where the last iteration shrank the residual by less
    # than r (|F_k| > r |F_k-1|), as the dynamics' option; 0: off
    jacobian_reuse: float = 0.0
    linesearch: str = "cp"
    # "newton": Newton's method (line search ``linesearch``); "lbfgs": limited-memory BFGS whose
    # first inverse Hessian is the factorised Jacobian of the starting iterate, so one
    # factorisation per solve (falls back to Newton from the same start if it fails); "auto":
    # lbfgs with a direct linear solver where the Jacobian is symmetric (no Coulomb walls) and
    # there is no plastic continuation, Newton elsewhere. Gravity column at 1e5 dofs: 1.5x faster
    # in 2D, 3.3x in 3D (docs/performance.md)
    method: str = "auto"
    strain_gradient: bool = False  # the material's gradient energy [GSE3] (fem/strain_gradient.py)
    gradient_penalty: float = 10.0  # its interior-penalty beta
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
            self.linear_solver in solvers.STATIC_LINEAR_SOLVERS,
            "linear_solver",
            f"one of {solvers.STATIC_LINEAR_SOLVERS}",
        )
        need(0 <= self.stiffness_floor < 1, "stiffness_floor", "in [0, 1)")
        need(0 <= self.tension_tolerance < 1, "tension_tolerance", "in [0, 1)")
        need(0 <= self.contact_strain < 1, "contact_strain", "in [0, 1)")
        need(0 < self.rtol < 1e-2, "rtol", "in (0, 1e-2)")
        need(
            self.p1_start_rtol is None or 0 < self.p1_start_rtol < 1e-1,
            "p1_start_rtol",
            "None or in (0, 0.1)",
        )
        need(self.max_newton >= 1, "max_newton", ">= 1")
        need(
            not self.strain_gradient or self.degree >= 2, "degree", ">= 2 with strain_gradient (a DG1 strain)"
        )
        need(1 <= self.gradient_penalty <= 1e4, "gradient_penalty", "in [1, 1e4]")
        need(1 <= self.jacobian_lag <= 10, "jacobian_lag", "an integer in [1, 10]")
        need(0 <= self.jacobian_reuse <= 0.9, "jacobian_reuse", "in [0, 0.9]")
        need(self.jacobian_reuse == 0 or self.jacobian_lag == 1, "jacobian_reuse", "0 when jacobian_lag > 1")
        need(0 < self.min_step <= self.first_step <= 1, "first_step", "in [min_step, 1]")
        need(self.growth >= 1, "growth", ">= 1")
        need(self.predictor in ("homogeneous", "previous"), "predictor", "'homogeneous' or 'previous'")
        need(self.method in METHODS, "method", f"one of {METHODS}")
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
    and where; ``load`` is the load factor of the returned state; ``jacobians`` counts the
    Jacobian assemblies (with the direct solver: factorisations)."""

    status: str
    message: str
    load: float
    steps: list[dict[str, Any]]
    newton_iterations: int
    linear_iterations: int
    diagnostics: dict[str, Any]
    timings: dict[str, float]
    method: str = "newton"  # of the SNES (StaticOptions.method resolved)
    jacobians: int = 0  # Jacobian assemblies of the solve (P1 start not counted)
    lbfgs_fallbacks: int = 0  # L-BFGS solves that failed and were redone by Newton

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
            "method": self.method,
            "jacobians": self.jacobians,
            "lbfgs_fallbacks": self.lbfgs_fallbacks,
            "steps": self.steps,
        }

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
