"""Granular bodies built under gravity by the GSH dynamics (silo filling, pile pouring).

The static solver loads the finished body in one elastic step; where that breaches the static
yield surface (rough walls, steep slopes) GSH prescribes relaxation: while the grains move they
are agitated (T_g > 0) and the elastic strain relaxes [2c-7xx, 2c-8]. Here gravity is ramped up
over ``fill_time`` (hypoplastic, so the ramp time does not matter), the grains start
isotropically at the surface pressure with the T_g of pouring ``T0``, and the run holds gravity
until T_g has decayed everywhere below ``T_end`` (default 0.1 T_alpha, where the softening
alpha(T_g) has switched off: the stress is the static pi(u) then, and the state left is the
static one) or ``hold_time`` is reached (a state still creeping). T_g falls about as 1/t, so
this takes ~100 s of model time and ~200 steps. The free surface needs a small pressure (its
grains must stay in contact, Delta > 0): ``p_surface``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import ufl
from dolfinx import fem

from gsh_fem.conditions.boundary import Support, Traction
from gsh_fem.constants import G
from gsh_fem.dynamic.fields import DynamicFields, yield_ratio
from gsh_fem.dynamic.problem import DynamicOptions, DynamicProblem, isotropic_state
from gsh_fem.dynamic.stepping import RunResult, run
from gsh_fem.errors import InputError
from gsh_fem.fem.domain import Domain
from gsh_fem.material.parameters import Material


@dataclass
class Filling:
    """How the body is built: gravity ramp, hold, T_g of pouring, pressure on the free surface."""

    fill_time: float = 1.0  # s
    hold_time: float = 1e4  # s: at the latest
    T_end: float | None = None  # 1/s: T_g below which the body counts as static (0.1 T_alpha)
    T0: float = 1e-3  # 1/s; near T_alpha the first step fails (see README)
    p_surface: float = 3000.0  # Pa
    rtol: float = 1e-4
    void_viscosity: float = 1e-6  # staged: DynamicOptions.void_viscosity (cells not yet poured)
    void_capacity: float = 1e-6  # staged: DynamicOptions.void_capacity
    linear_solver: str = "direct"
    jacobian_reuse: float = 0.0  # DynamicOptions.jacobian_reuse
    degree: int = 1  # velocity degree (1: constant-strain cells; 2: DG1 strain, ~25x the cost)
    petsc_options: dict = field(default_factory=dict)
    verbose: bool = True

    def validate(self) -> None:
        for name in ("fill_time", "hold_time", "T0", "p_surface"):
            if not getattr(self, name) > 0:
                raise InputError(f"filling: {name} = {getattr(self, name)} must be > 0")
        if self.degree not in (1, 2):
            raise InputError(f"filling: degree = {self.degree}: the velocity's degree must be 1 or 2")
        if self.hold_time <= self.fill_time:
            raise InputError(
                f"filling: hold_time ({self.hold_time} s) must exceed fill_time ({self.fill_time} s)"
            )
        self.dynamic_options().validate()

    def dynamic_options(self) -> DynamicOptions:
        """P1 velocity / DG0 strain by default (exact for uniform states; their stress alternates
        between the cells on a boundary and those above them, docs/static_scenes.md, "The
        read-off"), P2 / DG1 with ``degree`` 2; the mesh moves with the grains."""
        return DynamicOptions(
            degree=self.degree,
            rtol=self.rtol,
            linear_solver=self.linear_solver,
            jacobian_reuse=self.jacobian_reuse,
            petsc_options=self.petsc_options,
            verbose=self.verbose,
            void_viscosity=self.void_viscosity,
            void_capacity=self.void_capacity,
        )


@dataclass
class Filled:
    """The built body: the problem, its run, output fields, the total stress (DG(k - 1), 3x3,
    compression positive), the largest yield ratio over the run, and the end state's numbers."""

    problem: DynamicProblem
    result: RunResult
    fields: dict
    stress: fem.Function
    max_Y: float
    max_Y_end: float
    yielded_fraction_end: float
    T_g_max_end: float
    static: bool  # T_g fell below T_end everywhere

    def report(self, mat: Material, domain: Domain) -> tuple[str, dict, dict]:
        """(status "ok"/"diverged", the yield and run block, the summary's common part); a
        failure names the usual cause and the remedy."""
        res, pb = self.result, self.problem
        block = {
            "max_Y": self.max_Y,
            "max_Y_end": self.max_Y_end,
            "yielded_volume_fraction_end": self.yielded_fraction_end,
            "T_g_max_end": self.T_g_max_end,
            "static": self.static,
            "t_end": pb.t,
            "steps": res.steps,
            "rejected_steps": res.rejected,
            "newton_iterations": res.newton,
            "seconds": res.seconds,
        }
        message = res.message
        if res.status != "ok":
            message += (
                f" - max Y {self.max_Y_end:.3g}; grains at the free surface pass the yield surface "
                "when the surface pressure is too small (next to a rough wall or base): raise it"
            )
            if pb.opts.degree == 1:  # constant-strain cells: the calibrated 3D cone needs P2
                message += "; on coarse or 3D meshes a P2 filling (--filling-degree 2) may hold"
        common = {
            "message": message,
            "parameters": mat.as_dict(),
            "mesh": {**domain.describe(), "dofs": pb.num_dofs()},
        }
        return ("ok" if res.status == "ok" else "diverged"), block, common


def fill(
    domain: Domain,
    mat: Material,
    rho: float,
    supports: Sequence[Support],
    surface: str,
    up: int,
    how: Filling,
    stages: Sequence[np.ndarray] | None = None,
) -> Filled:
    """Build the body on ``domain`` under gravity along -x_up (see the module docstring).

    ``stages`` (local cell indices, owned and ghost, of each stage; first built first): the
    body is poured stage after stage instead, each over ``fill_time`` (continuous feeding):
    a stage's grains join the body unloaded (isotropic at p_surface) with the T_g of pouring
    T0, their weight ramped up (DynamicProblem.activate); after the last stage the body is held
    until static. The pressure p_surface acts on the free surface of the cells built so far
    (DynamicProblem's ``confinement``), not on the tag ``surface``. Waiting for rest between
    stages fails: pouring hot grains onto a body cooled below T_alpha softens its surface
    faster than the quasi-static equations can follow."""
    how.validate()
    opts = how.dynamic_options()
    gravity: list = [0.0] * domain.gdim
    state = isotropic_state(mat, rho, how.p_surface, how.T0)
    if stages is None:
        gravity[up] = lambda t: -G * min(t / how.fill_time, 1.0)
        pb = DynamicProblem(
            domain,
            mat,
            state,
            supports,
            [Traction(surface, pressure=how.p_surface)],
            gravity=gravity,
            options=opts,
        )
    else:
        gravity[up] = -G  # each stage's weight is ramped by its cells' own clock
        pb = DynamicProblem(
            domain,
            mat,
            state,
            supports,
            gravity=gravity,
            options=opts,
            staged=True,
            confinement=how.p_surface,
        )
        pb.deactivate_all_but(stages[0], ramp=how.fill_time)
    T_end = how.T_end if how.T_end is not None else 0.1 * mat.require_transport().T_alpha
    Ys: list[float] = []
    poured = how.fill_time * (1 if stages is None else len(stages))  # the end of the pouring

    def record(p: DynamicProblem) -> bool:
        Ys.append(yield_ratio(p))
        return False

    def step(p: DynamicProblem) -> bool:
        record(p)
        return p.t > poured and p.field_range(3)[1] < T_end  # static: stop

    if stages is None:
        res = run(pb, how.hold_time, 1e-4 * how.fill_time, on_step=step)
    else:  # poured stage after stage, each over fill_time; then held until static
        res = None
        for k, cells in enumerate(stages):
            if k:
                if how.verbose and pb.comm.rank == 0:
                    print(f"  stage {k + 1}/{len(stages)} poured from t = {pb.t:.4g} s", flush=True)
                pb.activate(cells, ramp=how.fill_time)
            final = k == len(stages) - 1
            now = run(
                pb,
                poured + how.hold_time if final else (k + 1) * how.fill_time,
                1e-4 * how.fill_time,
                on_step=step if final else record,
            )
            res = now if res is None else _chain(res, now)
            if now.status not in ("ok", "stopped"):
                break
    if res is None:
        raise InputError("fill: stages must hold at least one stage")
    fields = DynamicFields(pb).update()
    stress_space = fem.functionspace(domain.mesh, ("DG", opts.degree - 1, (3, 3)))
    stress = fem.Function(stress_space, name="stress")
    stress.interpolate(fem.Expression(pb.sigma, stress.function_space.element.interpolation_points))
    yielded = pb.integral(ufl.conditional(ufl.gt(fields["Y"], 1.0), 1.0, 0.0)) / pb.volume()
    T_max = pb.field_range(3)[1]
    if res.status == "stopped":  # T_g has decayed: that is the end of the filling, not a failure
        res.status, res.message = "ok", f"static at t = {pb.t:.4g} s: T_g < {T_end:.3g} /s everywhere"
    return Filled(
        pb,
        res,
        fields,
        stress,
        float(max(Ys)) if Ys else float("nan"),
        yield_ratio(pb),
        yielded,
        T_max,
        T_max < T_end,
    )


def _chain(first: RunResult, then: RunResult) -> RunResult:
    """One RunResult for two consecutive runs (counts and times summed)."""
    return RunResult(
        then.status,
        then.t,
        then.steps,
        first.rejected + then.rejected,
        first.newton + then.newton,
        first.linear + then.linear,
        then.message,
        first.seconds + then.seconds,
        then.dt_last,
        first.history + then.history,
    )
