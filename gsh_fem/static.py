"""Static GSH equilibrium (T_g = 0, elastic strain = total strain) by energy minimisation.

    Pi[d] = int w_Delta(eps(d)) dx - lam int rho g.d dx - lam int t.d ds      [2a-1, 2b-2]

is minimised over displacements d with PETSc SNES: Newton with the critical-point line search
('cp': zero of the directional derivative of Pi, robust where an energy comparison drowns in
round-off), symmetric Jacobian = Hessian of Pi. The load factor lam ramps body force and tractions together;
prescribed displacements scale as lam^(2/3). Because w_Delta is homogeneous of degree 2.5 in
the strain, the solution for uniform loading then scales exactly as lam^(2/3): that is the
predictor between load steps, and the first step starts from a linear-elastic solve scaled to
minimise Pi along its ray.

Named numerical parameters (``StaticOptions``):
  stiffness_floor   eps: adds eps * (linear energy at the reference moduli) so the Hessian stays
                    regular where Delta -> 0 (free surfaces, tension). Results converge as
                    eps -> 0 (tests/test_static.py); default 1e-8 changes displacements ~1e-8.
  quadrature_degree rule for the non-polynomial energy (default 2(k-1), at least 1).
  tension_tolerance Delta < -tol * Delta_ref counts as tension.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem.petsc import LinearProblem, NonlinearProblem, assemble_jacobian, assemble_residual
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem import forms, solvers
from gsh_fem.domain import Domain
from gsh_fem.errors import InputError
from gsh_fem.material import law
from gsh_fem.material.parameters import Material
from gsh_fem.pointfields import QuadratureProbe, yield_and_tension

STATUSES = ("ok", "yield", "tension", "diverged", "error")


# --- Boundary conditions ---------------------------------------------------------------


@dataclass(frozen=True)
class Support:
    """Prescribed displacement on a boundary: all components (rough/clamped) or some
    (frictionless wall: the normal one). ``value`` is the displacement at full load: one
    number per component, or (all components only) a function x -> (gdim, n) array."""

    boundary: str | int
    components: tuple[int, ...] | None = None
    value: tuple[float, ...] | Callable[[np.ndarray], np.ndarray] | None = None


def fixed(boundary: str | int) -> Support:
    """No-slip (rough) rigid boundary."""
    return Support(boundary)


def roller(boundary: str | int, component: int) -> Support:
    """Frictionless rigid wall normal to axis ``component``: that displacement is zero."""
    return Support(boundary, (component,))


@dataclass(frozen=True)
class Traction:
    """Cauchy traction (tension positive, Pa) on a boundary at full load; ``pressure`` adds a
    compressive normal pressure p (traction -p n)."""

    boundary: str | int
    vector: tuple[float, ...] | None = None
    pressure: float = 0.0


def pressure(boundary: str | int, p: float) -> Traction:
    """Uniform compressive pressure p (Pa) on a boundary."""
    return Traction(boundary, None, p)


# --- Options and result ------------------------------------------------------------------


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
        need(self.quadrature_degree is None or qmin <= self.quadrature_degree <= 12,
             "quadrature_degree", f"None or an integer in [{qmin}, 12] for degree {self.degree}")
        need(self.linear_solver in solvers.LINEAR_SOLVERS, "linear_solver",
             f"one of {solvers.LINEAR_SOLVERS}")
        need(0 <= self.stiffness_floor < 1, "stiffness_floor", "in [0, 1)")
        need(0 <= self.tension_tolerance < 1, "tension_tolerance", "in [0, 1)")
        need(0 <= self.contact_strain < 1, "contact_strain", "in [0, 1)")
        need(0 < self.rtol < 1e-2, "rtol", "in (0, 1e-2)")
        need(self.max_newton >= 1, "max_newton", ">= 1")
        need(0 < self.min_step <= self.first_step <= 1, "first_step", "in [min_step, 1]")
        need(self.growth >= 1, "growth", ">= 1")
        need(self.predictor in ("homogeneous", "previous"), "predictor",
             "'homogeneous' or 'previous'")
        need(self.linesearch in ("bt", "basic", "cp", "l2"), "linesearch",
             "one of bt, basic, cp, l2")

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
        return {"load_steps": len(fine), "accepted_steps": sum(s["converged"] for s in fine),
                "newton_iterations": self.newton_iterations,
                "linear_iterations": self.linear_iterations,
                "p1_start_newton_iterations": sum(s["newton"] for s in p1), "steps": self.steps}

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


Density = float | Callable[[np.ndarray], np.ndarray] | fem.Function


class StaticProblem:
    """Static GSH equilibrium on a Domain. Knows nothing of a particular scene."""

    def __init__(self, domain: Domain, material: Material, density: Density,
                 gravity: Sequence[float] | None = None,
                 supports: Sequence[Support] = (), tractions: Sequence[Traction] = (),
                 options: StaticOptions | None = None,
                 body_force: Callable[[Any], Any] | None = None):
        self.domain, self.mat = domain, material
        self.opts = options or StaticOptions()
        self.opts.validate()
        self._args = (density, gravity, supports, tractions, body_force)  # for the P1 start
        self._coarse: StaticProblem | None = None
        msh = domain.mesh
        self.comm = msh.comm
        gdim = domain.gdim
        g = tuple(gravity) if gravity is not None else tuple([0.0] * (gdim - 1) + [-9.81])
        if len(g) != gdim or not all(math.isfinite(c) for c in g):
            raise InputError(f"gravity must be {gdim} finite numbers, got {gravity!r}")
        for s in supports:
            domain.tag(s.boundary)
            if s.components is not None and not all(0 <= c < gdim for c in s.components):
                raise InputError(f"support on '{s.boundary}': components must be in [0, {gdim})")
            if callable(s.value):
                if s.components is not None:
                    raise InputError(f"support on '{s.boundary}': a function value needs all components")
            elif s.value is not None and len(s.value) != (len(s.components) if s.components else gdim):
                raise InputError(f"support on '{s.boundary}': value needs one entry per component")
        for t in tractions:
            domain.tag(t.boundary)
            if t.vector is not None and len(t.vector) != gdim:
                raise InputError(f"traction on '{t.boundary}' needs {gdim} components")
        if not supports:
            raise InputError("a static problem needs at least one support (rigid-body motion)")

        self.V = fem.functionspace(msh, ("Lagrange", self.opts.degree, (gdim,)))
        self.disp = fem.Function(self.V, name="displacement")
        self.rho, self._rho_range = self._density(density)
        self._check_density()

        # constants that continuation and scaling change without recompiling
        self.load = fem.Constant(msh, PETSc.ScalarType(1.0))
        self.gravity = fem.Constant(msh, np.array(g, dtype=PETSc.ScalarType))
        rho_mean = self._mean(self.rho)
        self.B_ref = float(law.B_of_rho(rho_mean, material))
        B = forms.B_field(self.rho, material) if isinstance(self.rho, fem.Function) else \
            fem.Constant(msh, PETSc.ScalarType(law.B_of_rho(self.rho, material)))
        self.B = B

        self.supports, self.tractions = list(supports), list(tractions)
        self.bcs, self._bc_values = self._make_bcs()
        self.p_ref, self.Delta_ref = self._reference_scale(g)
        K_ref = 1.5 * self.B_ref * math.sqrt(self.Delta_ref)
        G_ref = self.B_ref / material.xi * math.sqrt(self.Delta_ref)
        self.K_ref, self.G_ref = K_ref, G_ref
        self.floor = fem.Constant(msh, PETSc.ScalarType(self.opts.stiffness_floor))
        self.delta = fem.Constant(msh, PETSc.ScalarType(self.opts.contact_strain * self.Delta_ref))
        delta = self.delta if self.opts.contact_strain > 0 else 0.0
        self._delta_ufl = delta

        self.strain = forms.strain_tensor(self.disp)
        dxq = ufl.dx(domain=msh, metadata={"quadrature_degree": self.opts.qdeg})
        ds = ufl.Measure("ds", domain=msh, subdomain_data=domain.facet_tags)
        w = forms.elastic_energy(self.strain, B, material, delta) + \
            self.floor * forms.linear_energy(self.strain, K_ref, G_ref)
        work = self.load * self.rho * ufl.dot(self.gravity, self.disp) * ufl.dx
        if body_force is not None:  # a UFL expression of x, e.g. a manufactured solution's
            dxf = ufl.dx(domain=msh, metadata={"quadrature_degree": 2 * self.opts.degree + 2})
            work += self.load * ufl.dot(body_force(ufl.SpatialCoordinate(msh)), self.disp) * dxf
        n = ufl.FacetNormal(msh)
        for t in self.tractions:
            vec = -t.pressure * n
            if t.vector is not None:
                vec = vec + ufl.as_vector(t.vector)
            work += self.load * ufl.dot(vec, self.disp) * ds(domain.tag(t.boundary))
        self.energy_ufl = w * dxq
        self.work_ufl = work
        Pi = self.energy_ufl - work
        v, du = ufl.TestFunction(self.V), ufl.TrialFunction(self.V)
        F = ufl.derivative(Pi, self.disp, v)
        J = ufl.derivative(F, self.disp, du)
        self._F_ufl, self._J_ufl = F, J
        self._energy = fem.form(self.energy_ufl)
        self._work = fem.form(work)
        self._load_vector = fem.form(ufl.derivative(work, self.disp, v))
        self._build_snes(F, J)
        self.probe = QuadratureProbe(msh, self.strain, self.rho, self.opts.qdeg)
        self._timers = {"assembly": 0.0, "linear_elastic": 0.0, "p1_start": 0.0}

    # --- set-up helpers -----------------------------------------------------------------

    def _density(self, density: Density) -> tuple[Any, tuple[float, float]]:
        if isinstance(density, fem.Function):
            a = density.x.array
            lo = self.comm.allreduce(float(a.min()) if a.size else np.inf, op=MPI.MIN)
            hi = self.comm.allreduce(float(a.max()) if a.size else -np.inf, op=MPI.MAX)
            return density, (lo, hi)
        if callable(density):
            Q = fem.functionspace(self.domain.mesh, ("Lagrange", 1))
            f = fem.Function(Q, name="density")
            f.interpolate(lambda x: np.asarray(density(x), dtype=float) * np.ones(x.shape[1]))
            return self._density(f)
        if isinstance(density, (int, float)) and math.isfinite(density):
            return float(density), (float(density), float(density))
        raise InputError(f"density must be a number, a function of x or a Function, got {density!r}")

    def _check_density(self) -> None:
        lo, hi = self._rho_range
        m = self.mat
        if not (m.rho_lp < lo and hi < m.rho_cp):
            raise InputError(
                f"density {lo:g}..{hi:g} kg/m^3 is outside the static range (rho_lp, rho_cp) = "
                f"({m.rho_lp:g}, {m.rho_cp:g}) of material '{m.name}': below rho_lp no elastic "
                "solution is stable, at rho_cp B diverges [2b-4]"
            )

    def _mean(self, rho: Any) -> float:
        if isinstance(rho, float):
            return rho
        vol = self.comm.allreduce(fem.assemble_scalar(fem.form(1.0 * ufl.dx(domain=self.domain.mesh))))
        return self.comm.allreduce(fem.assemble_scalar(fem.form(rho * ufl.dx))) / vol

    def _make_bcs(self) -> tuple[list[fem.DirichletBC], list[tuple[Any, Any]]]:
        """Dirichlet conditions and, for load scaling, (Constant or Function, full-load value)."""
        bcs, values = [], []
        fdim = self.domain.mesh.topology.dim - 1
        gdim = self.domain.gdim
        for s in self.supports:
            facets = self.domain.facets(s.boundary)
            if callable(s.value):
                g = fem.Function(self.V)
                g.interpolate(lambda x: np.asarray(s.value(x), dtype=float).reshape(gdim, -1))
                bcs.append(fem.dirichletbc(g, fem.locate_dofs_topological(self.V, fdim, facets)))
                values.append((g, g.x.array.copy()))
                continue
            comps = s.components if s.components is not None else tuple(range(gdim))
            vals = s.value if s.value is not None else (0.0,) * len(comps)
            for c, val in zip(comps, vals, strict=True):
                Vc = self.V.sub(c)
                dofs = fem.locate_dofs_topological(Vc, fdim, facets)
                const = fem.Constant(self.domain.mesh, PETSc.ScalarType(val))
                bcs.append(fem.dirichletbc(const, dofs, Vc))
                values.append((const, float(val)))
        return bcs, values

    def _max_prescribed(self) -> float:
        """Largest prescribed displacement magnitude (all ranks)."""
        local = max((float(np.max(np.abs(v))) if np.size(v) else 0.0 for _, v in self._bc_values),
                    default=0.0)
        return self.comm.allreduce(local, op=MPI.MAX)

    def _reference_scale(self, g: Sequence[float]) -> tuple[float, float]:
        """Characteristic pressure (weight of the column along g, tractions) and strain."""
        lo, hi = self.domain.bounding_box()
        gnorm = float(np.linalg.norm(g))
        p = 0.0
        if gnorm > 0:
            ghat = np.asarray(g) / gnorm
            p = self._rho_range[1] * gnorm * float(abs(np.dot(hi - lo, ghat)))
        for t in self.tractions:
            p = max(p, abs(t.pressure), float(np.linalg.norm(t.vector)) if t.vector else 0.0)
        if p > 0:
            return p, (p / self.B_ref) ** (2.0 / 3.0)
        D = self._max_prescribed() / float(np.max(hi - lo))
        return self.B_ref * D**1.5, D

    def _build_snes(self, F: Any, J: Any) -> None:
        # line-search tolerances must be scale free: dot(F, dx) is an energy, tiny in SI for
        # strains ~1e-4, and PETSc's absolute default (1e-15) would stop Newton at its start
        opts = {"snes_type": "newtonls", "snes_linesearch_type": self.opts.linesearch,
                "snes_linesearch_atol": 0.0, "snes_linesearch_ltol": 1e-12,
                "snes_max_it": self.opts.max_newton, "snes_max_funcs": 100000,
                **solvers.linear_solver_options(self.opts.linear_solver, self.domain.gdim)}
        opts.update(self.opts.petsc_options)
        self._prefix = solvers.unique_prefix("gsh_static")
        self.problem = NonlinearProblem(F, self.disp, bcs=self.bcs, petsc_options_prefix=self._prefix,
                                        petsc_options=opts)
        solvers.clear_options(self._prefix, opts)
        snes = self.problem.solver
        self.problem.A.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        if self.opts.linear_solver == "iterative":
            self.problem.A.setNearNullSpace(solvers.rigid_body_modes(self.V))
        fctx = {"u": self.disp, "residual": self.problem.F, "jacobian": self.problem.J, "bcs": self.bcs}
        jctx = {"u": self.disp, "jacobian": self.problem.J, "preconditioner": None, "bcs": self.bcs}

        def residual(s, x, b):
            t0 = time.perf_counter()
            assemble_residual(s, x, b, **fctx)
            self._timers["assembly"] += time.perf_counter() - t0

        def jacobian(s, x, A, P):
            t0 = time.perf_counter()
            assemble_jacobian(s, x, A, P, **jctx)
            self._timers["assembly"] += time.perf_counter() - t0

        snes.setFunction(residual, self.problem.b)
        snes.setJacobian(jacobian, self.problem.A, None)

    # --- energies ------------------------------------------------------------------------

    def elastic_energy(self) -> float:
        return self.comm.allreduce(fem.assemble_scalar(self._energy), op=MPI.SUM)

    def external_work(self) -> float:
        return self.comm.allreduce(fem.assemble_scalar(self._work), op=MPI.SUM)

    def total_energy(self) -> float:
        """Pi = elastic energy - work of the loads (minimised by the solve)."""
        return self.elastic_energy() - self.external_work()

    def force_scale(self) -> float:
        """max(|f_ext|, |reactions|) at the current load and iterate: the force scale of the
        absolute Newton tolerance (reactions matter where displacements drive the problem)."""
        norms = []
        for form in (self._load_vector, self.problem.F):
            b = fem.petsc.assemble_vector(form)
            b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            norms.append(b.norm())
            b.destroy()
        return max(norms)

    # --- load control ----------------------------------------------------------------------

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
        a = (self.K_ref * ufl.tr(e_du) * ufl.tr(e_v)
             + 2 * self.G_ref * ufl.inner(ufl.dev(e_du), ufl.dev(e_v))) * ufl.dx
        L = ufl.derivative(self.work_ufl, self.disp, v)
        prefix = solvers.unique_prefix("gsh_predictor")
        lopts = solvers.linear_solver_options(self.opts.linear_solver, self.domain.gdim)
        lp = LinearProblem(a, L, bcs=self.bcs, u=self.disp, petsc_options_prefix=prefix,
                           petsc_options=lopts)
        solvers.clear_options(prefix, lopts)
        lp.A.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        if self.opts.linear_solver == "iterative":
            lp.A.setNearNullSpace(solvers.rigid_body_modes(self.V))
        lp.solve()
        self.disp.x.scatter_forward()
        self._timers["linear_elastic"] += time.perf_counter() - t0
        if self.opts.predictor_scaling and self._max_prescribed() == 0.0:
            W, L_ = self.elastic_energy(), self.external_work()
            if W > 0 and L_ > 0:
                self.disp.x.array[:] *= (L_ / (2.5 * W)) ** (2.0 / 3.0)

    def _p1_predictor(self, lam: float) -> bool:
        """Degree sequencing: solve the same problem with P1 on the same mesh (about a quarter
        of the unknowns in 2D, fewer in 3D) and interpolate it as the first iterate."""
        if self._coarse is None:
            density, gravity, supports, tractions, body_force = self._args
            o = replace(self.opts, degree=1, quadrature_degree=None, verbose=False,
                        degree_sequencing=False, max_steps=8)
            self._coarse = StaticProblem(self.domain, self.mat, density, gravity, supports,
                                         tractions, o, body_force)
        t0 = time.perf_counter()
        res = self._coarse.solve(lam)
        self._timers["p1_start"] += time.perf_counter() - t0
        self._steps.append({"kind": "p1 start", "load": lam, "stiffness_floor": float(self.floor.value),
                            "newton": res.newton_iterations, "linear": res.linear_iterations,
                            "converged": res.status == "ok", "residual": float("nan"), "reason": 0,
                            "seconds": time.perf_counter() - t0})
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
            return
        scale = (lam_new / lam_old) ** (2.0 / 3.0) if self.opts.predictor == "homogeneous" else 1.0
        self.disp.x.array[:] = scale * d_old
        self.set_load(lam_new)

    def _newton(self, max_it: int | None = None) -> tuple[bool, int, int, float, int]:
        snes = self.problem.solver
        fnorm_ext = self.force_scale()
        atol = self.opts.rtol * max(fnorm_ext, 1e-300)
        snes.setTolerances(atol=atol, rtol=1e-14, stol=1e-14, max_it=max_it or self.opts.max_newton)
        # the iterate must satisfy the Dirichlet data (the energy line search sees no bc rows)
        for bc in self.bcs:
            bc.set(self.disp.x.array)
        self.disp.x.scatter_forward()
        try:
            self.problem.solve()
        except RuntimeError:
            pass
        reason = snes.getConvergedReason()
        its, lin = snes.getIterationNumber(), snes.getLinearSolveIterations()
        fnorm = snes.getFunctionNorm()
        converged = reason > 0 and math.isfinite(fnorm) and fnorm <= 10 * atol
        self.disp.x.scatter_forward()
        return converged, its, lin, fnorm / max(fnorm_ext, 1e-300), reason

    # --- solve -------------------------------------------------------------------------------

    def diagnose(self) -> dict[str, Any]:
        """Yield ratio, tension and their locations at the quadrature points of the energy."""
        report, self._cell_Y, self._cell_Delta = yield_and_tension(
            self.probe.sample(), self.mat, self.comm, self.opts.tension_tolerance * self.Delta_ref)
        return report

    def _classify(self, report: dict[str, Any], lam: float, converged: bool,
                  eps: float) -> tuple[str, str]:
        """Status of the state in hand: converged GSH equilibrium, or the last stable state of
        the floor homotopy (``eps`` > target) when the GSH problem itself did not converge."""
        def where(p):
            return "(" + ", ".join(f"{c:.4g}" for c in p[: self.domain.gdim]) + ")"

        if not converged and not math.isfinite(eps):
            return "diverged", (f"Newton diverged at load factor {lam:.4g}, even for the problem "
                                "stiffened by a linear-elastic floor (eps = 1..100)")
        ctx = "" if converged else (
            f"; no GSH equilibrium: the homotopy from the stiffened problem stalled at floor "
            f"eps = {eps:.2e} (target {self.opts.stiffness_floor:.1e}), state shown is that one")
        if report["max_Y"] > 1 + self.opts.yield_tolerance:
            return "yield", (
                f"static yield surface breached: max Y = {report['max_Y']:.4g} at "
                f"{where(report['max_Y_at'])}, yielded volume fraction "
                f"{report['yielded_volume_fraction']:.3g}, at load factor {lam:.4g}{ctx}")
        if report["tension_volume_fraction"] > 0:
            return "tension", (
                f"grains in tension (Delta < -{report['tension_strain']:.2g}) over volume fraction "
                f"{report['tension_volume_fraction']:.3g}, min Delta = {report['min_Delta']:.3g} at "
                f"{where(report['min_Delta_at'])}, at load factor {lam:.4g}{ctx}")
        if converged:
            return "ok", f"converged at load factor {lam:.4g}"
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
        self._steps.append({"kind": kind, "load": lam, "stiffness_floor": eps, "newton": its,
                            "linear": lin, "converged": bool(conv), "residual": rel,
                            "reason": int(reason), "seconds": time.perf_counter() - t0})
        label = f"load factor {lam:.4g}" if kind == "load" else f"floor eps {eps:.1e}"
        n = sum(st["kind"] != "p1 start" for st in self._steps)
        self._say(f"  {kind} step {n:3d}: {label}  Newton its {its:2d}  "
                  f"|F|/|f| = {rel:.2e}  {'ok' if conv else f'FAILED (reason {reason})'}")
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
                status, message = "diverged", (
                    f"load factor {lam:.4g} of {target} reached in {len(self._steps)} steps (max_steps)")
                break
            lam_new = min(target, lam + step)
            self._predict(lam, lam_new, d_old)
            conv = self._attempt("load", lam_new)
            if not conv and not self._homogeneous() and step / 2 >= self.opts.min_step * target:
                step /= 2
                continue
            eps = self.opts.stiffness_floor
            if not conv:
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
            message = f"converged at load factor {lam:.4g} in {n} step(s)"
        return self._result(status, message, lam_new if status != "ok" else lam, report, t_start)

    def _result(self, status, message, lam, report, t_start) -> StaticResult:
        total = time.perf_counter() - t_start
        steps = self._steps
        newton = sum(st["newton"] for st in steps if st["kind"] != "p1 start")
        linear = sum(st["linear"] for st in steps if st["kind"] != "p1 start")
        timings = {"assembly": self._timers["assembly"],
                   "linear_elastic_predictor": self._timers["linear_elastic"],
                   "p1_start": self._timers["p1_start"],
                   "solve": total - self._timers["assembly"], "total_solve": total}
        self._say(f"  status: {status}: {message}")
        return StaticResult(status, message, lam, steps, newton, linear, report, timings)

    # --- derived fields -------------------------------------------------------------------

    def stress(self) -> Any:
        """UFL elastic stress pi (compression positive), including the floor's part."""
        return forms.elastic_stress(self.strain, self.B, self.mat, self._delta_ufl) - self.floor * (
            self.K_ref * ufl.tr(self.strain) * ufl.Identity(3) + 2 * self.G_ref * ufl.dev(self.strain))

    def reaction(self, boundary: str | int) -> np.ndarray:
        """Force (N, or N/m in plane strain) the supports on ``boundary`` exert on the body, from
        the residual at their constrained dofs: exactly consistent with the discrete equilibrium,
        so a column's base reaction equals its weight to solver tolerance."""
        b = fem.petsc.assemble_vector(self.problem.F)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        arr = b.getArray(readonly=True)
        fdim = self.domain.mesh.topology.dim - 1
        facets = self.domain.facets(boundary)
        gdim, bs = self.domain.gdim, self.V.dofmap.index_map_bs
        n_owned = self.V.dofmap.index_map.size_local * bs
        constrained = set()
        for s in self.supports:
            if self.domain.tag(s.boundary) == self.domain.tag(boundary):
                constrained.update(s.components if s.components is not None else range(gdim))
        out = np.zeros(gdim)
        for c in sorted(constrained):
            dofs = fem.locate_dofs_topological(self.V.sub(c), fdim, facets)
            dofs = dofs[dofs < n_owned]
            out[c] = arr[dofs].sum()
        b.destroy()
        self.comm.Allreduce(MPI.IN_PLACE, out, op=MPI.SUM)
        return out

    def fields(self) -> dict[str, fem.Function]:
        """Output fields: displacement; stress pi, P = tr(pi)/3, pi_s = |dev pi| and Delta in
        DG(k-1) (exact for the strain, nodal for the stress); Y and min Delta per cell (DG0,
        from the quadrature points, so they match the reported yield/tension)."""
        msh, k = self.domain.mesh, max(self.opts.degree - 1, 0)
        pi = self.stress()
        P = ufl.tr(pi) / 3
        exprs = {"stress": pi, "P": P, "pi_s": ufl.sqrt(ufl.inner(ufl.dev(pi), ufl.dev(pi))),
                 "Delta": -ufl.tr(self.strain)}
        out = {"displacement": self.disp}
        for name, e in exprs.items():
            shape = e.ufl_shape
            W = fem.functionspace(msh, ("DG", k, shape) if shape else ("DG", k))
            f = fem.Function(W, name=name)
            f.interpolate(fem.Expression(e, W.element.interpolation_points))
            out[name] = f
        if not hasattr(self, "_cell_Y"):
            self.diagnose()
        Q = fem.functionspace(msh, ("DG", 0))
        for name, vals in (("Y", self._cell_Y), ("Delta_min", self._cell_Delta)):
            f = fem.Function(Q, name=name)
            n = len(vals)
            f.x.array[:n] = vals
            f.x.scatter_forward()
            out[name] = f
        return out

    def num_dofs(self) -> int:
        return self.V.dofmap.index_map.size_global * self.V.dofmap.index_map_bs

    def describe(self) -> dict[str, Any]:
        """Problem facts for summary.json."""
        return {"degree": self.opts.degree, "quadrature_degree": self.opts.qdeg,
                "dofs": self.num_dofs(), "p_ref": self.p_ref, "Delta_ref": self.Delta_ref,
                "density_range": list(self._rho_range), "options": {
                    k: v for k, v in asdict(self.opts).items() if k != "petsc_options"},
                "solver": solvers.solver_summary(self.problem.solver)}
