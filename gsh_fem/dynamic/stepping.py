"""Adaptive time stepping of a DynamicProblem: error control, retries, progress, checkpoints.

Step-size rule: a step is kept when Newton converged and the local error estimate is at most
``rtol``; the next step is dt * clip(0.9 (rtol/err)^(1/(p+1)), 0.2, growth) for a scheme of
order p, and no larger than 1.5 dt when Newton needed more than 6 iterations on a fresh
Jacobian (see ``DynamicOptions.jacobian_reuse``). A failed step (Newton diverged, density out
of range, error too large) is retried smaller, down to dt_min; below it the run stops with
status ``diverged`` and says why, when and where it stood. Where Newton failed, the next
CEILING_STEPS accepted steps stay below CEILING_FRACTION of that size (the ceiling is part of
the history, and of a checkpoint).

Checkpoints (every ``checkpoint_every`` accepted steps, and at a SIGINT/SIGTERM: the step in
progress is finished, then every rank stops at the same step, see ``gsh_fem.interrupt``) hold
the state and the run's counts (``RunCounts``), so a restarted run reports the same totals as
the uninterrupted one; ``on_checkpoint`` lets the scene save what it records alongside.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gsh_fem import interrupt
from gsh_fem.dynamic.fields import state_report
from gsh_fem.dynamic.problem import DynamicProblem, StepReport
from gsh_fem.errors import InputError


@dataclass
class RunCounts:
    """What a run has done so far: rejected steps, Newton and linear iterations, wall seconds
    (a checkpoint carries them over to the restarted run)."""

    rejected: int = 0
    newton: int = 0
    linear: int = 0
    seconds: float = 0.0


@dataclass
class RunResult:
    status: str  # "ok" | "diverged" | "stopped" (by the callback)
    t: float
    steps: int
    rejected: int
    newton: int
    linear: int
    message: str
    seconds: float
    dt_last: float
    history: list[dict] = field(default_factory=list)


# After a failed solve the steps stay below CEILING_FRACTION of the step size that failed for
# CEILING_STEPS accepted steps, then may try it again: without it a step cut by 4 grows back to
# the failing size and fails again (the dense biaxial sample on 1.33 mm: one failure per two
# accepted steps).
CEILING_FRACTION = 0.7
CEILING_STEPS = 25
STALL_STEPS = 200  # accepted steps after which t must have moved by
STALL_FRACTION = 1e-3  # this fraction of max(t, dt0), or the run is reported as stalled


def run(
    problem: DynamicProblem,
    t_end: float,
    dt0: float,
    on_step: Callable[[DynamicProblem], bool | None] | None = None,
    checkpoint: str | Path | None = None,
    checkpoint_every: int = 0,
    checkpoint_context: Mapping[str, Any] | None = None,
    on_checkpoint: Callable[[DynamicProblem], Mapping[str, Any]] | None = None,
    counts: RunCounts | None = None,
    progress_every: int = 10,
    max_steps: int = 1_000_000,
    fixed: bool = False,
) -> RunResult:
    """Advance to t_end from problem.t with adaptive steps starting at dt0 (``fixed``: constant
    steps dt0, no error control, for convergence studies). ``on_step(problem)`` runs after
    every accepted step (record curves there); returning True stops the run. A checkpoint is
    written after ``on_step``, with what ``on_checkpoint(problem)`` returns (the scene's
    records, JSON) inside; ``counts``: those of the run before a restart (``checkpoint.load``
    returns them with the records)."""
    from gsh_fem.dynamic import checkpoint as ckpt

    o = problem.opts
    if not (t_end > problem.t and math.isfinite(t_end)):
        raise InputError(f"t_end = {t_end} must be finite and after the current time {problem.t}")
    if not (o.dt_min <= dt0 <= o.dt_max):
        raise InputError(f"dt0 = {dt0} must lie in [dt_min, dt_max] = [{o.dt_min}, {o.dt_max}]")
    rank0 = problem.comm.rank == 0
    bad = problem.non_finite_fields()
    if bad:  # no step can mend that: stop before the first (the retries would only shrink dt)
        why = (
            f"the state at t = {problem.t:.6g} s is not finite in {', '.join(bad)} (a NaN or inf in the start"
        )
        return RunResult("diverged", problem.t, problem.steps, 0, 0, 0, why + " or a loaded field)", 0.0, dt0)
    dt = dt0 if problem.history.dt_next is None else problem.history.dt_next
    before = counts or RunCounts()
    t_start = time.perf_counter() - before.seconds
    rejected, newton, linear = before.rejected, before.newton, before.linear
    status, message = "ok", "reached t_end"
    hist: list[dict] = []
    last_failure = ""
    mark = (problem.steps, problem.t)  # stall check: STALL_STEPS accepted steps must move t
    with interrupt.deferred():
        for _ in range(max_steps):
            if interrupt.requested(problem.comm):  # a signal: stop at the last accepted step
                if checkpoint is not None:
                    counted = RunCounts(rejected, newton, linear, time.perf_counter() - t_start)
                    extras = on_checkpoint(problem) if on_checkpoint is not None else None
                    ckpt.save(problem, checkpoint, checkpoint_context, counted, extras)
                if rank0:
                    kept = f"; checkpoint {checkpoint} written" if checkpoint is not None else ""
                    print(
                        f"  interrupted after step {problem.steps} at t = {problem.t:.6g} s{kept}", flush=True
                    )
                interrupt.raise_now()
            if problem.t >= t_end * (1 - 1e-12):
                break
            dt = min(dt, o.dt_max, t_end - problem.t)
            if fixed:
                rep = problem.advance(dt)
                if not rep.converged:
                    status = "diverged"
                    message = f"fixed step {dt:g} s failed at t = {problem.t:.6g} s: {rep.reason}"
                    break
                rep.error = None
            elif len(problem.history) == 1:  # no history: check the first step by step halving
                rep = _first_step(problem, dt)
            else:
                rep = problem.advance(dt)
            newton += rep.newton
            linear += rep.linear
            order = problem.order  # of the step just taken (not accepted yet)
            if not rep.converged or (rep.error is not None and rep.error > o.rtol):
                rejected += 1
                last_failure = rep.reason if not rep.converged else f"local error {rep.error:.3g}"
                if rep.converged and rep.error is not None:
                    dt *= max(0.2, 0.9 * (o.rtol / rep.error) ** (1.0 / (order + 1)))
                else:
                    _lower_ceiling(problem, dt)
                    dt /= 4
                if dt < o.dt_min:
                    status = "diverged"
                    why = (
                        rep.reason
                        if not rep.converged
                        else (
                            f"local error {rep.error:.3g} > rtol = {o.rtol:g} at every step size (a jump in "
                            "the state: is a load applied suddenly? ramp it)"
                        )
                    )
                    message = f"step size fell below dt_min = {o.dt_min:g} s at t = {problem.t:.6g} s: {why}"
                    break
                continue
            problem.accept()
            hist.append(
                {"t": problem.t, "dt": dt, "newton": rep.newton, "reused": rep.reused, "error": rep.error}
            )
            if problem.steps - mark[0] >= STALL_STEPS:
                if problem.t - mark[1] < STALL_FRACTION * max(abs(problem.t), dt0):
                    status = "diverged"
                    message = (
                        f"stalled at t = {problem.t:.6g} s: {STALL_STEPS} steps moved t by only "
                        f"{problem.t - mark[1]:.3g} s (steps of {dt:.3g} s succeed, longer ones fail: "
                        f"{last_failure})"
                    )
                    break
                mark = (problem.steps, problem.t)
            if rank0 and o.verbose and progress_every and problem.steps % progress_every == 0:
                err = f"{rep.error:.2e}" if rep.error is not None else "-"
                print(
                    f"  step {problem.steps:5d}  t = {problem.t:.5g} / {t_end:.5g} s  dt = {dt:.3g} s  "
                    f"Newton {rep.newton}  error {err}",
                    flush=True,
                )
            fac = (
                o.growth
                if rep.error is None
                else min(o.growth, max(0.2, 0.9 * (o.rtol / max(rep.error, 1e-300)) ** (1.0 / (order + 1))))
            )
            if rep.newton - rep.reused > 6:  # iterations on a fresh Jacobian: Newton struggles
                fac = min(fac, 1.5)
            dt = dt0 if fixed else _below_ceiling(problem, dt * fac)
            problem.history.dt_next = dt
            stop = on_step is not None and on_step(problem)
            if checkpoint is not None and checkpoint_every and problem.steps % checkpoint_every == 0:
                counted = RunCounts(rejected, newton, linear, time.perf_counter() - t_start)
                extras = on_checkpoint(problem) if on_checkpoint is not None else None
                ckpt.save(problem, checkpoint, checkpoint_context, counted, extras)
            if stop:
                status, message = "stopped", f"stopped by the scene at t = {problem.t:.6g} s"
                break
        else:
            status, message = "diverged", f"{max_steps} steps did not reach t = {t_end} s"
    if interrupt.requested(problem.comm):  # a signal during the last step: stop the scene
        interrupt.raise_now()
    if status == "diverged":  # where: the extremes of the last accepted state
        problem.restore()
        message += f"; {state_report(problem)}"
    problem.history.dt_next = dt
    return RunResult(
        status,
        problem.t,
        problem.steps,
        rejected,
        newton,
        linear,
        message,
        time.perf_counter() - t_start,
        dt,
        hist,
    )


def _lower_ceiling(problem: DynamicProblem, dt: float) -> None:
    """Newton failed at step size dt: keep the next CEILING_STEPS accepted steps below it."""
    old = problem.history.ceiling
    size = dt if old is None or problem.steps >= old[1] else min(dt, old[0])
    problem.history.ceiling = (size, problem.steps + CEILING_STEPS)


def _below_ceiling(problem: DynamicProblem, dt: float) -> float:
    """dt, or CEILING_FRACTION of the size that failed while the ceiling holds."""
    ceiling = problem.history.ceiling
    if ceiling is None:
        return dt
    if problem.steps >= ceiling[1]:
        problem.history.ceiling = None
        return dt
    return min(dt, CEILING_FRACTION * ceiling[0])


def _first_step(problem: DynamicProblem, dt: float) -> StepReport:
    """The first step has no history for an error estimate: take it whole and as two halves;
    their difference estimates the error (backward Euler: about that of the halved result).
    On success the first half is already accepted and the second is pending, like advance()."""
    full = problem.advance(dt)
    if not full.converged:
        return full
    z_full = problem.z.x.array.copy()
    problem.restore()
    half = problem.advance(dt / 2)
    if not half.converged:
        return half
    problem.accept()
    second = problem.advance(dt / 2)
    its = full.newton + half.newton + second.newton
    lits = full.linear + half.linear + second.linear
    reused = full.reused + half.reused + second.reused
    if not second.converged:
        problem.undo_last()
        return StepReport(False, its, lits, None, second.reason, reused)
    err = problem.scaled_difference(z_full)
    if err > problem.opts.rtol:
        problem.undo_last()
    return StepReport(True, its, lits, err, "converged", reused)
