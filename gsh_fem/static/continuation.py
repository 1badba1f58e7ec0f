"""How a static problem is solved: load continuation, predictors, the floor homotopy on failure,
and the diagnosis of what went wrong and where.

The energy Pi[d] (``problem.py``) is minimised at load factors 0 < lam_1 < ... < 1 with adaptive
steps. Each step starts from a predictor:

- the first from the P1 solution of the same problem on the same mesh (degree sequencing), or
  from linear elasticity at the reference moduli scaled by c, c^1.5 = work / (2.5 energy), the
  exact factor for the energy homogeneous of degree 2.5 [2a-1];
- the next ones from the last state times (lam_new / lam_old)^(2/3), exact for that energy.

A step whose Newton solve fails is halved where that can help (cap terms make the energy
non-homogeneous) or, at ``min_step``, handed to the floor homotopy: from a problem stiffened by
eps x (linear energy), eps = 1, 10 or 100, down to the target floor. Where the homotopy stalls,
the last converged state is a regularised equilibrium; where it breaches the static yield
surface (Y > 1) or puts grains in tension (Delta < 0) is where GSH has no stable elastic state,
and the result says so with the location.

``Continuation`` drives a ``StaticProblem`` through its public methods only (set_load,
set_floor, state, set_state, elastic_predictor, start_walls, newton, diagnose).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from gsh_fem.static.options import StaticOptions, StaticResult

if TYPE_CHECKING:
    from gsh_fem.static.problem import StaticProblem


def classify(
    report: dict[str, Any], lam: float, converged: bool, eps: float, opts: StaticOptions, gdim: int
) -> tuple[str, str]:
    """Status and message of the state in hand: a converged GSH equilibrium, or the last stable
    state of the floor homotopy (``eps`` above the target) when the GSH problem itself did not
    converge. ``report`` is ``StaticProblem.diagnose()``'s."""

    def where(p: Any) -> str:
        return "(" + ", ".join(f"{c:.4g}" for c in p[:gdim]) + ")"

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
            f"eps = {eps:.2e} (target {opts.stiffness_floor:.1e}), state shown is that one"
        )
    )
    plastic = opts.yield_treatment == "plastic"
    if plastic and converged and report["yielded_volume_fraction"] > opts.plastic_volume_limit:
        return "yield", (
            f"the plastic treatment holds {report['yielded_volume_fraction']:.3g} of the volume "
            f"beyond the static yield surface (max Y = {report['max_Y']:.4g} at "
            f"{where(report['max_Y_at'])}), more than plastic_volume_limit = "
            f"{opts.plastic_volume_limit:g}: no stable elastic state, and too much of the "
            f"body in the continued energy to trust it, at load factor {lam:.4g}"
        )
    if report["max_Y"] > 1 + opts.yield_tolerance and not (plastic and converged):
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


_METHOD_LABEL = {"newton": "Newton", "lbfgs": "L-BFGS"}
# a load step that took at most this many iterations lets the next one grow (L-BFGS needs about
# twice Newton's: 8-9 against 4 at rtol 1e-9 on the gravity column, docs/performance.md)
_EASY_STEP = {"newton": 4, "lbfgs": 10}


class Continuation:
    """The solve strategy of one StaticProblem (see the module docstring). Its state is the log
    of the current solve's steps and the P1 problem of the degree sequencing, built once."""

    def __init__(self, problem: StaticProblem):
        self.problem = problem
        self.steps: list[dict[str, Any]] = []
        self._coarse: StaticProblem | None = None
        self._p1_seconds = 0.0

    # --- logging -------------------------------------------------------------------------

    def _say(self, msg: str) -> None:
        if self.problem.opts.verbose and self.problem.comm.rank == 0:
            print(msg, flush=True)

    def _log(
        self, kind: str, lam: float, newton: int, linear: int, conv: bool, rel: float, reason: int, t0: float
    ):
        self.steps.append(
            {
                "kind": kind,
                "load": lam,
                "stiffness_floor": self.problem.floor_value,
                "newton": newton,
                "linear": linear,
                "converged": bool(conv),
                "residual": rel,
                "reason": int(reason),
                "seconds": time.perf_counter() - t0,
            }
        )

    # --- predictors ----------------------------------------------------------------------

    def _p1_start(self, lam: float) -> bool:
        """Degree sequencing: the same problem with P1 on the same mesh (about a quarter of the
        unknowns in 2D, fewer in 3D), interpolated as the first iterate."""
        pb = self.problem
        if self._coarse is None:
            o = replace(
                pb.opts,
                degree=1,
                linear_solver=pb.requested_linear_solver,
                quadrature_degree=None,
                verbose=False,
                degree_sequencing=False,
                max_steps=8,
                rtol=pb.opts.p1_start_rtol or pb.opts.rtol,
                jacobian_lag=1,
                jacobian_reuse=0.0,
                strain_gradient=False,  # a P1 strain has no gradient: the start is local
            )
            self._coarse = type(pb).from_spec(pb.domain, pb.mat, pb.spec, o)
        t0 = time.perf_counter()
        res = self._coarse.solve(lam)
        self._p1_seconds += time.perf_counter() - t0
        self._log("p1 start", lam, res.newton_iterations, res.linear_iterations, res.ok, math.nan, 0, t0)
        self._say(f"  p1 start: {res.status}, {_METHOD_LABEL[res.method]} its {res.newton_iterations}")
        if not res.ok:
            return False
        pb.interpolate_from(self._coarse)
        return True

    def _predict(self, lam_old: float, lam_new: float, d_old: np.ndarray) -> None:
        pb = self.problem
        if lam_old == 0.0:
            pb.set_load(lam_new)
            o = pb.opts
            if not (o.degree_sequencing and o.degree > 1 and self._p1_start(lam_new)):
                pb.elastic_predictor()
            pb.start_walls()
            return
        scale = (lam_new / lam_old) ** (2.0 / 3.0) if pb.opts.predictor == "homogeneous" else 1.0
        pb.set_state(scale * d_old)
        pb.set_load(lam_new)

    # --- Newton and the floor homotopy ---------------------------------------------------

    def _attempt(self, kind: str, lam: float, max_it: int | None = None) -> bool:
        """One Newton solve from the current iterate, logged as a step."""
        t0 = time.perf_counter()
        fallbacks = self.problem.lbfgs_fallbacks
        out = self.problem.newton(max_it)
        method = _METHOD_LABEL[self.problem.active_method]
        if self.problem.lbfgs_fallbacks > fallbacks:
            method = "L-BFGS failed, Newton from its start (and for the rest of the solve): all"
        self._log(
            kind, lam, out.iterations, out.linear_iterations, out.converged, out.residual, out.reason, t0
        )
        eps = self.problem.floor_value
        label = f"load factor {lam:.4g}" if kind == "load" else f"floor eps {eps:.1e}"
        n = sum(st["kind"] != "p1 start" for st in self.steps)
        self._say(
            f"  {kind} step {n:3d}: {label}  {method} its {out.iterations:2d}  "
            f"|F|/|f| = {out.residual:.2e}  "
            f"{'ok' if out.converged else f'FAILED (reason {out.reason})'}"
        )
        return out.converged

    def _floor_homotopy(self, lam: float) -> tuple[bool, float]:
        """From a strongly stiffened problem (eps = 1, nearly linear elastic) down to the target
        floor, dividing eps by up to 10 per step. Returns (reached the target, last eps that
        converged); the iterate is left at that last converged state."""
        pb = self.problem
        target = pb.opts.stiffness_floor
        start = pb.state()
        eps_ok, factor = None, 10.0
        for eps0 in (1.0, 10.0, 100.0):
            pb.set_state(start)
            pb.set_floor(eps0)
            if self._attempt("homotopy", lam, max_it=20):
                eps_ok = eps0
                break
        if eps_ok is None:
            pb.set_floor(target)
            return False, math.inf
        good = pb.state()
        while eps_ok > target:
            eps_try = eps_ok / factor
            if eps_try < max(target, 1e-12):
                eps_try = target
            pb.set_floor(eps_try)
            if self._attempt("homotopy", lam, max_it=15):
                eps_ok, good = eps_try, pb.state()
                factor = min(10.0, factor * 2)
            else:
                pb.set_state(good)
                factor = math.sqrt(factor)
                if factor < 1.05:
                    break
        pb.set_state(good)
        pb.set_floor(eps_ok)
        return eps_ok == target, eps_ok

    def _homogeneous(self) -> bool:
        """True when w_Delta is homogeneous of degree 2.5 (no cap terms): the problem at load
        lam is the one at load 1 rescaled, so cutting the load step cannot help Newton."""
        m = self.problem.mat
        return m.D1 == 0 and m.D2 == 0 and m.D3 == 0

    # --- the two entry points ------------------------------------------------------------

    def solve(self, target: float = 1.0) -> StaticResult:
        """Load continuation from 0 to ``target`` with adaptive steps (module docstring)."""
        pb, o = self.problem, self.problem.opts
        clock = self._start()
        pb.set_floor(o.stiffness_floor)
        lam, step = 0.0, min(o.first_step, 1.0) * target
        lam_new = lam
        d_old = np.zeros_like(pb.state())
        status, message, report = "ok", "", {}
        if pb.p_ref == 0.0:
            pb.set_state(d_old)
            return self._result("ok", "no load: zero displacement", 0.0, pb.diagnose(), clock)
        while lam < target * (1 - 1e-12):
            if len(self.steps) >= o.max_steps:
                status = "diverged"
                message = f"load factor {lam:.4g} of {target} reached in {len(self.steps)} steps (max_steps)"
                break
            lam_new = min(target, lam + step)
            self._predict(lam, lam_new, d_old)
            conv = self._attempt("load", lam_new)
            if not conv and not self._homogeneous() and step / 2 >= o.min_step * target:
                step /= 2
                continue
            eps = o.stiffness_floor
            if not conv and o.homotopy:
                self._predict(lam, lam_new, d_old)
                conv, eps = self._floor_homotopy(lam_new)
            report = pb.diagnose()
            status, message = classify(report, lam_new, conv, eps, o, pb.domain.gdim)
            if not conv or status != "ok":
                break
            lam, d_old = lam_new, pb.state()
            if self.steps[-1]["newton"] <= _EASY_STEP[pb.active_method]:
                step = min(step * o.growth, target)
        if status == "ok":
            n = sum(st["kind"] != "p1 start" for st in self.steps)
            message = message.replace(";", f" in {n} step(s);", 1).rstrip(";")
        return self._result(status, message, lam_new if status != "ok" else lam, report, clock)

    def resolve(self) -> StaticResult:
        """Solve again at the current load from the current state after the problem changed (a
        new construction stage, a new angle): Newton, and the floor homotopy if it fails."""
        pb, o = self.problem, self.problem.opts
        clock = self._start()
        lam = pb.load_factor
        pb.set_floor(o.stiffness_floor)
        pb.start_walls()
        conv, eps = self._attempt("load", lam), o.stiffness_floor
        if not conv and o.homotopy:
            conv, eps = self._floor_homotopy(lam)
        report = pb.diagnose()
        status, message = classify(report, lam, conv, eps, o, pb.domain.gdim)
        return self._result(status, message.rstrip(";"), lam, report, clock)

    # --- bookkeeping ---------------------------------------------------------------------

    def _start(self) -> dict[str, float]:
        self.steps = []
        self._p1_seconds = 0.0
        self.problem.restore_method()
        return {
            "t": time.perf_counter(),
            "jacobians": self.problem.jacobian_assemblies,
            "fallbacks": self.problem.lbfgs_fallbacks,
            **self.problem.timers,
        }

    def _result(
        self, status: str, message: str, lam: float, report: dict[str, Any], clock: dict[str, float]
    ) -> StaticResult:
        total = time.perf_counter() - clock["t"]
        assembly = self.problem.timers["assembly"] - clock["assembly"]
        fine = [st for st in self.steps if st["kind"] != "p1 start"]
        timings = {
            "assembly": assembly,
            "linear_elastic_predictor": self.problem.timers["linear_elastic"] - clock["linear_elastic"],
            "p1_start": self._p1_seconds,
            "solve": total - assembly,
            "total_solve": total,
        }
        self._say(f"  status: {status}: {message}")
        pb = self.problem
        return StaticResult(
            status,
            message,
            lam,
            self.steps,
            sum(st["newton"] for st in fine),
            sum(st["linear"] for st in fine),
            report,
            timings,
            pb.method,
            pb.jacobian_assemblies - int(clock["jacobians"]),
            pb.lbfgs_fallbacks - int(clock["fallbacks"]),
        )
