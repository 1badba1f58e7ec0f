"""Static GSH equilibrium (T_g = 0, elastic strain = total strain) by energy minimisation.

    Pi[d] = int w_Delta(eps(d)) dx - lam int rho g.d dx - lam int t.d ds      [2a-1, 2b-2]

is minimised over displacements d (SNES: L-BFGS on the factorised Jacobian of its first iterate,
or Newton; symmetric Jacobian = Hessian of Pi, ``StaticOptions.method``); how the
minimum is reached (continuation, predictors, the homotopy on failure, diagnosis) lives in
``continuation.py``. This module sets the problem up from a ``StaticSpec`` (density, gravity and
the conditions): spaces, supports and loads, the energy with its named regularisations; it
offers the continuation its state (load factor, floor, iterate, Newton solve, predictor,
diagnosis) and the user reactions and output fields.

Named numerical parameters (``StaticOptions``, effects measured in tests/ and the README):
  stiffness_floor   eps: + eps * (linear energy at the reference moduli) keeps the Hessian regular
                    where Delta -> 0 (free surfaces, tension); displacements change ~1.1 eps.
  contact_strain    delta/Delta_ref: Delta -> (Delta + sqrt(Delta^2 + delta^2))/2 in the energy
                    keeps u_s^2/sqrt(Delta) terms bounded; displacements change ~0.3 delta^2.
  quadrature_degree rule for the non-polynomial energy (default 2(k-1), at least 1).
"""

from __future__ import annotations

import math
import time
import weakref
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any, cast

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem.petsc import LinearProblem, NonlinearProblem, assemble_jacobian, assemble_residual
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem.conditions.boundary import Spring, Support, Traction, fixed, pressure, roller
from gsh_fem.conditions.constraints import Periodic, Slip, build_mpc
from gsh_fem.conditions.contact import CoulombWall, FrictionNodes
from gsh_fem.errors import InputError
from gsh_fem.fem import geometry, material_constants, solvers
from gsh_fem.fem.assembly import TransformedSystem, constrained_linear_solve, dirichlet_dofs
from gsh_fem.fem.domain import Domain
from gsh_fem.fem.pointfields import QuadratureProbe, yield_and_tension
from gsh_fem.fem.probe import Probe
from gsh_fem.fem.strain_gradient import gradient_energy, stiffness_and_slope
from gsh_fem.material import law
from gsh_fem.material import ufl_law as forms
from gsh_fem.material.parameters import Material
from gsh_fem.static import observe
from gsh_fem.static.continuation import Continuation
from gsh_fem.static.options import STATUSES, StaticOptions, StaticResult
from gsh_fem.static.spec import Density, StaticSpec, check_spec

__all__ = [
    "STATUSES",
    "CoulombWall",
    "Periodic",
    "Slip",
    "StaticOptions",
    "StaticProblem",
    "StaticSpec",
    "Spring",
    "StaticResult",
    "Support",
    "Traction",
    "fixed",
    "pressure",
    "roller",
]


@dataclass(frozen=True)
class NewtonOutcome:
    """One Newton (or L-BFGS) solve (with Coulomb walls: the whole active-set loop): converged, iteration
    counts, residual relative to the force scale, and SNES's reason (-100: the active set did
    not settle)."""

    converged: bool
    iterations: int
    linear_iterations: int
    residual: float
    reason: int


_SCALAR: Any = PETSc.ScalarType  # the real type of this PETSc build (float64)

# L-BFGS scaled by the Jacobian of its first iterate (SNESQN). The step is d_k = -H_k F(x_k),
# where H_k approximates the inverse Hessian of Pi: it starts from H_0 = J(x_0)^-1 (the one
# factorisation) and is corrected by the last m pairs s_i = x_(i+1) - x_i, y_i = F(x_(i+1)) -
# F(x_i) so that H y_i = s_i (the secant condition; the two-loop recursion, 4m vector
# operations and one triangular solve a step). For a symmetric positive definite Hessian close
# to J(x_0) it converges superlinearly. Never restarted, so the factorisation serves the whole
# solve; its line search is the problem's, as Newton's.
_LBFGS_OPTIONS = {
    "snes_type": "qn",
    "snes_qn_type": "lbfgs",
    "snes_qn_scale_type": "jacobian",
    "snes_qn_restart_type": "none",
}


class StaticProblem:
    """Static GSH equilibrium on a Domain. Knows nothing of a particular scene. ``solve()`` and
    ``resolve()`` hand the problem to its ``Continuation``."""

    def __init__(
        self,
        domain: Domain,
        material: Material,
        density: Density,
        gravity: Sequence[float] | None = None,
        supports: Sequence[Support] = (),
        tractions: Sequence[Traction] = (),
        options: StaticOptions | None = None,
        body_force: Callable[[Any], Any] | None = None,
        constraints: Sequence[Periodic | Slip] = (),
        walls: Sequence[CoulombWall] = (),
        staged: bool = False,
        springs: Sequence[Spring] = (),
    ):
        self.domain, self.mat = domain, material
        self.opts = options or StaticOptions()
        self.opts.validate()
        if domain.axisymmetric and self.opts.quadrature_degree is None:
            # the weight 2 pi r raises the integrands' degree by one: without it the column's K
            # on the axis is 1.1e-3 off at 3 cells across (1.9e-5 with it; tests/test_axisymmetric.py)
            self.opts = replace(self.opts, quadrature_degree=self.opts.qdeg + 1)
        self.spec = StaticSpec(
            density,
            None if gravity is None else tuple(gravity),
            tuple(supports),
            tuple(tractions),
            body_force,
            tuple(constraints),
            tuple(walls),
            tuple(springs),
            staged,
        )
        self.springs = list(springs)
        self.timers = {"assembly": 0.0, "linear_elastic": 0.0}
        self.continuation = Continuation(self)
        self._cell_Y: np.ndarray | None = None
        self._cell_Delta: np.ndarray | None = None
        msh = domain.mesh
        self.comm = msh.comm
        gdim = domain.gdim
        g = check_spec(self.spec, domain, material)

        self.V = fem.functionspace(msh, ("Lagrange", self.opts.degree, (gdim,)))
        self.disp = fem.Function(self.V, name="displacement")
        self.rho, self._rho_range = self._density(density)
        self._check_density()

        # constants that continuation and scaling change without recompiling
        self.load = fem.Constant(msh, _SCALAR(1.0))
        self.gravity = fem.Constant(msh, np.array(g, dtype=PETSc.ScalarType))
        rho_mean = self._mean(self.rho)
        self.B_ref = float(law.B_of_rho(rho_mean, material))
        # the material's numbers as Constants in the forms: another material reuses them
        self.mat_forms = material_constants.constants(material, msh)
        B = (
            forms.B_field(self.rho, self.mat_forms)
            if isinstance(self.rho, fem.Function)
            else fem.Constant(msh, _SCALAR(law.B_of_rho(self.rho, material)))
        )
        self.B = B
        rho_ufl = self.rho if isinstance(self.rho, fem.Function) else fem.Constant(msh, _SCALAR(self.rho))

        self.supports, self.tractions = list(supports), list(tractions)
        self.bcs, self._bc_values = self._make_bcs()
        self.p_ref, self.Delta_ref = self._reference_scale(g)
        K_ref = 1.5 * self.B_ref * math.sqrt(self.Delta_ref)
        G_ref = self.B_ref / material.xi * math.sqrt(self.Delta_ref)
        self.K_ref, self.G_ref = K_ref, G_ref
        # as Constants in the forms: a new geometry or load reuses the compiled forms
        self.K_lin = fem.Constant(msh, _SCALAR(K_ref))
        self.G_lin = fem.Constant(msh, _SCALAR(G_ref))
        self.floor = fem.Constant(msh, _SCALAR(self.opts.stiffness_floor))
        self.delta = fem.Constant(msh, _SCALAR(self.opts.contact_strain * self.Delta_ref))
        delta = self.delta if self.opts.contact_strain > 0 else 0.0
        self._delta_ufl = delta

        self.strain = domain.strain(self.disp)
        self.nodal_strain = domain.strain(self.disp, nodal=True)  # for output fields (on the axis)
        active: Any = 1.0
        if staged:  # construction in stages: cells join stress-free on the deformed body
            self.active = fem.Function(fem.functionspace(msh, ("DG", 0)), name="active")
            self.active.x.array[:] = 1.0
            k0 = max(self.opts.degree - 1, 0)
            self.eps0 = fem.Function(fem.functionspace(msh, ("DG", k0, (3, 3))), name="strain_at_birth")
            self.strain = self.strain - self.eps0  # elastic strain of each cell since it joined
            self.nodal_strain = self.nodal_strain - self.eps0
            active = self.active
        dxq, ds = domain.dx(self.opts.qdeg), domain.ds()  # weighted by 2 pi r when axisymmetric
        self.plastic = self.opts.yield_treatment == "plastic"
        w = active * forms.elastic_energy(
            self.strain, B, self.mat_forms, delta, self.plastic
        ) + self.floor * forms.linear_energy(self.strain, self.K_lin, self.G_lin)
        work = self.load * active * rho_ufl * ufl.dot(self.gravity, self.disp) * domain.dx()
        if body_force is not None:  # a UFL expression of x, e.g. a manufactured solution's
            dxf = domain.dx(2 * self.opts.degree + 2)
            work += self.load * ufl.dot(body_force(ufl.SpatialCoordinate(msh)), self.disp) * dxf
        n = ufl.FacetNormal(msh)
        for t in self.tractions:
            vec = -fem.Constant(msh, _SCALAR(cast(float, t.pressure))) * n  # a number (check_spec)
            if t.vector is not None:
                vec = vec + ufl.as_vector(t.vector)
            work += self.load * ufl.dot(vec, self.disp) * ds(domain.tag(t.boundary))
        self.energy_ufl = w * dxq
        if self.opts.strain_gradient:  # [GSE3], interior penalty on the broken strain eps(d)
            if material.gradient_length_m <= 0:
                raise InputError(
                    f"strain_gradient: material '{material.name}' has no gradient_length and grain diameter d"
                )
            K, _ = stiffness_and_slope(self.strain, rho_ufl, self.mat_forms, delta)
            dS = domain.dS(self.opts.qdeg)  # weighted, and the gradient's hoop part, when axisymmetric
            self.energy_ufl += gradient_energy(
                self.strain, active * K, dxq, dS, self.opts.gradient_penalty, domain.gradient
            )
        self.work_ufl = work
        Pi = self.energy_ufl - work
        self.ds = ds
        # elastic supports: 1/2 k u_c^2 on their boundary (also the predictor's, via its Hessian)
        terms = [
            0.5
            * fem.Constant(msh, _SCALAR(sp.stiffness))
            * self.disp[sp.component] ** 2
            * ds(domain.tag(sp.boundary))
            for sp in self.springs
        ]
        self.spring_energy_ufl = sum(terms[1:], terms[0]) if terms else None
        if self.spring_energy_ufl is not None:
            Pi = Pi + self.spring_energy_ufl
        v, du = ufl.TestFunction(self.V), ufl.TrialFunction(self.V)
        F = ufl.derivative(Pi, self.disp, v)
        J = ufl.derivative(F, self.disp, du)
        self._F_ufl, self._J_ufl = F, J
        self._energy = fem.form(self.energy_ufl)
        self._work = fem.form(work)
        self._load_vector = fem.form(ufl.derivative(work, self.disp, v))
        # "auto" becomes the measured faster solver for this size (the P1 start chooses its own)
        self.requested_linear_solver = self.opts.linear_solver
        dofs = self.V.dofmap.index_map.size_global * self.V.dofmap.index_map_bs
        # L-BFGS keeps one factorisation: the direct solver pays off up to larger 3D problems
        lbfgs = self._lbfgs_candidate(walls)
        chosen = solvers.choose_linear_solver(self.opts.linear_solver, domain.gdim, dofs, not walls, lbfgs)
        self.opts = replace(self.opts, linear_solver=chosen)
        wanted = "lbfgs" if lbfgs and (self.opts.method == "lbfgs" or chosen == "direct") else "newton"
        self._build_snes(F, J, constraints, walls, wanted)
        self.probe = QuadratureProbe(msh, self.strain, self.rho, self.opts.qdeg, domain.axisymmetric)

    @classmethod
    def from_spec(
        cls, domain: Domain, material: Material, spec: StaticSpec, options: StaticOptions | None = None
    ) -> StaticProblem:
        """The problem a StaticSpec describes (the P1 start of the degree sequencing is one)."""
        s = spec
        return cls(
            domain,
            material,
            s.density,
            s.gravity,
            s.supports,
            s.tractions,
            options,
            s.body_force,
            s.constraints,
            s.walls,
            s.staged,
            s.springs,
        )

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
        vol = self.domain.volume()
        return self.comm.allreduce(fem.assemble_scalar(fem.form(rho * self.domain.dx()))) / vol

    def _make_bcs(self) -> tuple[list[fem.DirichletBC], list[tuple[Any, Any]]]:
        """Dirichlet conditions and, for load scaling, (Constant or Function, full-load value)."""
        bcs: list[fem.DirichletBC] = []
        values: list[tuple[Any, Any]] = []
        fdim = self.domain.mesh.topology.dim - 1
        gdim = self.domain.gdim
        for s in self.supports:
            facets = self.domain.facets(s.boundary)
            if callable(s.value):
                g = fem.Function(self.V)
                fx = s.value
                g.interpolate(lambda x, fx=fx: np.asarray(fx(x), dtype=float).reshape(gdim, -1))
                bcs.append(fem.dirichletbc(g, fem.locate_dofs_topological(self.V, fdim, facets)))
                values.append((g, g.x.array.copy()))
                continue
            comps = s.components if s.components is not None else tuple(range(gdim))
            vals = s.value if s.value is not None else (0.0,) * len(comps)
            for c, val in zip(comps, vals, strict=True):
                Vc = self.V.sub(c)
                dofs = fem.locate_dofs_topological(Vc, fdim, facets)
                const = fem.Constant(self.domain.mesh, _SCALAR(val))
                bcs.append(fem.dirichletbc(const, dofs, Vc))
                values.append((const, float(cast(float, val))))
        if self.domain.axisymmetric:  # u_r = 0 on the axis (geometry.axis_facets)
            dofs = fem.locate_dofs_topological(self.V.sub(0), fdim, geometry.axis_facets(self.domain.mesh))
            bcs.append(fem.dirichletbc(fem.Constant(self.domain.mesh, _SCALAR(0.0)), dofs, self.V.sub(0)))
        return bcs, values

    def _max_prescribed(self) -> float:
        """Largest prescribed displacement magnitude (all ranks)."""
        local = max(
            (float(np.max(np.abs(v))) if np.size(v) else 0.0 for _, v in self._bc_values), default=0.0
        )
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
            vec = cast(tuple[float, ...] | None, t.vector)
            p = max(p, abs(cast(float, t.pressure)), float(np.linalg.norm(vec)) if vec else 0.0)
        if p > 0:
            return p, (p / self.B_ref) ** (2.0 / 3.0)
        D = self._max_prescribed() / float(np.max(hi - lo))
        return self.B_ref * D**1.5, D

    def _build_snes(self, F: Any, J: Any, constraints: Sequence, walls: Sequence, method: str) -> None:
        symmetric = not walls  # friction rows make the Jacobian non-symmetric
        # line-search tolerances must be scale free: dot(F, dx) is an energy, tiny in SI for
        # strains ~1e-4, and PETSc's absolute default (1e-15) would stop Newton at its start
        opts = {
            "snes_type": "newtonls",
            "snes_linesearch_type": self.opts.linesearch,
            "snes_linesearch_atol": 0.0,
            "snes_linesearch_ltol": 1e-12,
            "snes_max_it": self.opts.max_newton,
            "snes_max_funcs": 100000,
            **solvers.linear_solver_options(self.opts.linear_solver, self.domain.gdim, symmetric),
        }
        if self.opts.jacobian_lag > 1:
            opts["snes_lag_jacobian"] = self.opts.jacobian_lag
        if method == "lbfgs":
            opts.update(_LBFGS_OPTIONS)
        # what a switch of method between Newton and L-BFGS sets again (_set_snes_type): the
        # line search (PETSc makes a new one) and the user's options for either
        user = self.opts.petsc_options
        self._switch_options: dict[str, Any] = {
            k: v for k, v in opts.items() if k.startswith("snes_linesearch_")
        }
        self._switch_options |= {
            k: v for k, v in user.items() if k.startswith(("snes_linesearch_", "snes_qn_"))
        }
        self._prefix = solvers.unique_prefix("gsh_static")
        opts, extra = solvers.stage_user_options(self._prefix, opts, self.opts.petsc_options)
        self.method = "lbfgs" if opts["snes_type"] == "qn" else "newton"  # a user's -snes_type wins
        self.nonlinear = NonlinearProblem(
            F, self.disp, bcs=self.bcs, petsc_options_prefix=self._prefix, petsc_options=opts
        )
        self.residual_form = self.nonlinear.F  # the residual of Pi: reactions are read from it
        # options read when the factorisation is first set up (-mat_mumps_*) wait for it
        self._setup_options = solvers.SetupOptions(self._prefix, opts, extra)
        self.unused_petsc_options: list[str] = []
        self.lbfgs_fallbacks = 0  # L-BFGS solves that failed and were redone by Newton
        self._lbfgs_off = False  # Newton after an L-BFGS failure, until restore_method()
        self.jacobian_assemblies = 0  # each one a factorisation with the direct solver
        snes = self.nonlinear.solver
        self.nonlinear.A.setOption(PETSc.Mat.Option.SYMMETRIC, symmetric)  # type: ignore[arg-type]
        fixed = dirichlet_dofs(self.bcs)
        self.mpc = build_mpc(self.V, self.domain, constraints, fixed)
        self.friction = FrictionNodes(self.V, self.domain, walls, fixed) if walls else None
        self.system = None
        if self.mpc is not None or self.friction is not None:
            self.system = TransformedSystem(
                self.nonlinear.F,
                self.nonlinear.J,
                self.disp,
                self.bcs,
                self.nonlinear.A,
                self.nonlinear.b,
                self.mpc,
                self.friction,
            )
            matrix, res_fn, jac_fn = self.system.matrix(), self.system.residual, self.system.jacobian
            matrix.setOption(PETSc.Mat.Option.SYMMETRIC, symmetric)  # type: ignore[arg-type]
        else:
            fctx = {
                "u": self.disp,
                "residual": self.nonlinear.F,
                "jacobian": self.nonlinear.J,
                "bcs": self.bcs,
            }
            jctx = {"u": self.disp, "jacobian": self.nonlinear.J, "preconditioner": None, "bcs": self.bcs}
            matrix = self.nonlinear.A

            def res_fn(s, x, b):
                assemble_residual(s, x, b, **fctx)

            def jac_fn(s, x, A, P):
                assemble_jacobian(s, x, A, P, **jctx)

        if self.opts.linear_solver == "iterative":
            matrix.setNearNullSpace(solvers.rigid_body_modes(self.V))

        me = weakref.ref(self)  # the SNES holds these closures: no cycle back to the problem

        def residual(s, x, b):
            t0 = time.perf_counter()
            res_fn(s, x, b)
            pb = me()
            if pb is not None:
                pb.timers["assembly"] += time.perf_counter() - t0

        fnorms: list[float] = []  # this solve's residual norms (jacobian_reuse)
        reuse = self.opts.jacobian_reuse

        def jacobian(s, x, A, P):
            k = s.getIterationNumber()
            if reuse > 0 and 0 < k < len(fnorms) and fnorms[k] <= reuse * fnorms[k - 1]:
                return  # the factorised Jacobian still contracts: keep it (no new factorisation)
            t0 = time.perf_counter()
            jac_fn(s, x, A, P)
            pb = me()
            if pb is not None:
                pb.timers["assembly"] += time.perf_counter() - t0
                pb.jacobian_assemblies += 1

        def monitor(s, it, fnorm):
            if it == 0:
                fnorms.clear()
            fnorms.append(fnorm)

        snes.setFunction(residual, self.nonlinear.b)
        snes.setJacobian(jacobian, matrix, None)
        if reuse > 0:
            snes.setMonitor(monitor)
        # on several ranks freed collectively at exit, never by the collector
        solvers.keep_until_exit(self.nonlinear)

    # --- the state the continuation drives --------------------------------------------

    def solve(self, target: float = 1.0) -> StaticResult:
        """Load continuation from 0 to ``target`` (``Continuation.solve``)."""
        return self.continuation.solve(target)

    def resolve(self) -> StaticResult:
        """Solve again at the current load after the problem changed (``Continuation.resolve``)."""
        return self.continuation.resolve()

    def set_load(self, lam: float) -> None:
        """Loads x lam, prescribed displacements and the contact strain delta x lam^(2/3) (so
        the regularised problem stays homogeneous: its solution scales as lam^(2/3))."""
        self.load.value = lam  # type: ignore[assignment]
        scale = lam ** (2.0 / 3.0)
        self.delta.value = self.opts.contact_strain * self.Delta_ref * scale
        for obj, val in self._bc_values:
            if isinstance(obj, fem.Function):
                obj.x.array[:] = val * scale
            else:
                obj.value = val * scale

    @property
    def load_factor(self) -> float:
        return float(self.load.value)

    def set_gravity(self, g: Sequence[float]) -> None:
        """Gravity (m/s^2, gdim components), e.g. a plane tilted to a new angle; the reference
        scales are those of the set-up."""
        if len(g) != self.domain.gdim or not all(math.isfinite(c) for c in g):
            raise InputError(f"gravity must be {self.domain.gdim} finite numbers, got {g!r}")
        self.gravity.value[:] = g

    def set_floor(self, eps: float) -> None:
        """The stiffness floor eps of the energy (the homotopy's parameter)."""
        self.floor.value = eps  # type: ignore[assignment]

    @property
    def floor_value(self) -> float:
        return float(self.floor.value)

    def state(self) -> np.ndarray:
        """A copy of the displacement dofs (owned and ghost)."""
        return self.disp.x.array.copy()

    def set_state(self, values: np.ndarray) -> None:
        """Displacement dofs from an array of ``state()``'s layout."""
        self.disp.x.array[:] = values
        self.disp.x.scatter_forward()

    def interpolate_from(self, other: StaticProblem) -> None:
        """The displacement of another problem on the same mesh (e.g. its P1 solution)."""
        self.disp.interpolate(other.disp)
        self.disp.x.scatter_forward()

    def elastic_predictor(self) -> None:
        """Linear-elastic solve at the reference moduli, then the factor c minimising
        Pi(c d) (exact for homogeneous data: c^1.5 = work / (2.5 elastic energy))."""
        t0 = time.perf_counter()
        du, v = ufl.TrialFunction(self.V), ufl.TestFunction(self.V)
        e_du, e_v = self.domain.strain(du), self.domain.strain(v)
        a = (
            self.K_lin * ufl.tr(e_du) * ufl.tr(e_v) + 2 * self.G_lin * ufl.inner(ufl.dev(e_du), ufl.dev(e_v))
        ) * self.domain.dx()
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
        keep = solvers.SetupOptions(prefix, lopts, {})  # factorisation options wait for the solve
        lp.A.setOption(PETSc.Mat.Option.SYMMETRIC, True)  # type: ignore[arg-type]
        if self.opts.linear_solver == "iterative":
            lp.A.setNearNullSpace(solvers.rigid_body_modes(self.V))
        a_form, L_form = lp.a, lp.L
        assert isinstance(a_form, fem.Form) and isinstance(L_form, fem.Form)
        if self.mpc is None:
            lp.solve()
        else:
            constrained_linear_solve(a_form, L_form, list(lp.bcs), self.mpc, self.disp)
        keep.settle(self.comm)
        self.disp.x.scatter_forward()
        self.timers["linear_elastic"] += time.perf_counter() - t0
        if self.opts.predictor_scaling and self._max_prescribed() == 0.0:
            W, L_ = self.elastic_energy(), self.external_work()
            if W > 0 and L_ > 0:
                self.disp.x.array[:] *= (L_ / (2.5 * W)) ** (2.0 / 3.0)

    def _stuck_wall_bcs(self) -> list[fem.DirichletBC]:
        """The predictor holds the friction axis of walls that start stuck (no-slip)."""
        fdim = self.domain.mesh.topology.dim - 1
        out = []
        for w in (w for w in self.spec.walls if w.start_stuck):
            Vc = self.V.sub(w.tangent)
            dofs = fem.locate_dofs_topological(Vc, fdim, self.domain.facets(w.boundary))
            out.append(fem.dirichletbc(_SCALAR(0.0), dofs, Vc))
        return out

    def start_walls(self) -> None:
        """Coulomb walls: their stick/slip states from the current iterate, and the caps of
        walls limited by the grains from its stress (nothing without walls)."""
        if self.friction is not None:
            self.friction.start(self.disp.x.array)
            self._limit_walls()

    def newton(self, max_it: int | None = None) -> NewtonOutcome:
        """Newton from the current iterate; with Coulomb walls inside an active-set loop (the
        walls' states updated between solves until none changes)."""
        if self.friction is None:
            return self._newton_once(max_it)
        its = lin = 0
        for _ in range(self.opts.max_active_set):
            out = self._newton_once(max_it)
            its, lin = its + out.iterations, lin + out.linear_iterations
            if not out.converged:
                return replace(out, iterations=its, linear_iterations=lin)
            assert self.system is not None
            F = self.system.full_residual(with_friction=False)
            scale = max(self.force_scale(), 1e-300)
            umax = self.comm.allreduce(float(np.max(np.abs(self.disp.x.array), initial=0.0)), op=MPI.MAX)
            changes = self.friction.update(F, self.disp.x.array, self.opts.rtol * scale, 1e-9 * umax)
            changes += self._limit_walls(F)
            if changes == 0:
                return replace(out, iterations=its, linear_iterations=lin)
        return NewtonOutcome(False, its, lin, out.residual, -100)

    def _limit_walls(self, F: np.ndarray | None = None) -> int:
        """Walls limited by the grains: their friction caps from the current stress; the
        number that moved (F: residual without friction; None at a start: no count)."""
        if self.friction is None or not self.friction.any_limited:
            return 0
        return self.friction.limit_by_grains(self.wall_stress(), self.mat.xi, self.opts.wall_mu_rtol, F)

    @property
    def active_method(self) -> str:
        """The method the next SNES solve uses: ``method``, or Newton after an L-BFGS failure
        until ``restore_method``."""
        return "newton" if self._lbfgs_off else self.method

    def restore_method(self) -> None:
        """L-BFGS again after a fallback (the continuation calls it when a solve starts)."""
        if self._lbfgs_off:
            self._set_snes_type("lbfgs")
            self._lbfgs_off = False

    def _newton_once(self, max_it: int | None = None) -> NewtonOutcome:
        """One SNES solve from the current iterate. An L-BFGS solve that fails is repeated by
        Newton from the same start (its iterations are counted in both), and Newton stays for
        the rest of that continuation: a problem hard enough to fail L-BFGS once (yield, the
        floor homotopy) would fail it again and pay twice."""
        if self.active_method != "lbfgs":
            return self._snes_solve(max_it)
        start = self.disp.x.array.copy()
        out = self._snes_solve(max_it)
        if out.converged:
            return out
        self.disp.x.array[:] = start
        self.disp.x.scatter_forward()
        self._set_snes_type("newton")
        self._lbfgs_off = True
        again = self._snes_solve(max_it)
        self.lbfgs_fallbacks += 1
        return replace(
            again,
            iterations=out.iterations + again.iterations,
            linear_iterations=out.linear_iterations + again.linear_iterations,
        )

    def _lbfgs_candidate(self, walls: Sequence) -> bool:
        """Whether StaticOptions.method allows L-BFGS here: asked for, or "auto" on a symmetric
        Jacobian (no Coulomb walls) without the plastic continuation, Jacobian lag or reuse
        (Newton's options), and with the PETSc options leaving SNES and the direct solve be."""
        o = self.opts
        if o.method != "auto":
            return o.method == "lbfgs"
        user = o.petsc_options
        plain = not walls and o.yield_treatment == "none" and o.jacobian_lag == 1 and o.jacobian_reuse == 0
        return plain and "snes_type" not in user and user.get("ksp_type", "preonly") == "preonly"

    def _set_snes_type(self, method: str) -> None:
        """Switch the SNES between Newton and L-BFGS, with this problem's line search."""
        snes = self.nonlinear.solver
        chosen = {
            **(_LBFGS_OPTIONS if method == "lbfgs" else {"snes_type": "newtonls"}),
            **self._switch_options,
        }
        db = PETSc.Options()
        for k, v in chosen.items():
            db.setValue(f"{self._prefix}{k}", "" if v is None else v)
        snes.setFromOptions()
        for k in chosen:
            db.delValue(f"{self._prefix}{k}")

    def _snes_solve(self, max_it: int | None = None) -> NewtonOutcome:
        snes = self.nonlinear.solver
        fnorm_ext = self.force_scale()
        atol = self.opts.rtol * max(fnorm_ext, 1e-300)
        snes.setTolerances(atol=atol, rtol=1e-14, stol=1e-14, max_it=max_it or self.opts.max_newton)
        # the iterate must satisfy the Dirichlet data (the energy line search sees no bc rows)
        for bc in self.bcs:
            bc.set(self.disp.x.array)
        self.disp.x.scatter_forward()
        self.nonlinear.solve()
        if not self._setup_options.settled:
            self.unused_petsc_options = self._setup_options.settle(self.comm)
        if self.system is not None:  # slave dofs of x are dummies: u = P x
            self.system.set_state(self.nonlinear.x)
        reason = int(snes.getConvergedReason())  # type: ignore[call-overload]
        its, lin = snes.getIterationNumber(), snes.getLinearSolveIterations()
        if snes.getType() == "qn" and snes.getKSP().getType() == "preonly":
            lin = its  # SNESQN does not count its solves: one triangular solve an iteration
        fnorm = snes.getFunctionNorm()
        converged = reason > 0 and math.isfinite(fnorm) and fnorm <= 10 * atol
        if reason <= 0:  # a failed factorisation would fail every later solve: start afresh
            snes.getKSP().reset()
        self.disp.x.scatter_forward()
        return NewtonOutcome(bool(converged), its, lin, fnorm / max(fnorm_ext, 1e-300), reason)

    def diagnose(self) -> dict[str, Any]:
        """Yield ratio, tension and their locations at the quadrature points of the energy."""
        report, self._cell_Y, self._cell_Delta = yield_and_tension(
            self.probe.sample(), self.mat, self.comm, self.opts.tension_tolerance * self.Delta_ref
        )
        return report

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
        for form in (self._load_vector, self.nonlinear.F):
            b = fem.petsc.assemble_vector(form)
            b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type]
            norms.append(float(b.norm()))  # type: ignore[arg-type]
            b.destroy()
        return max(norms)

    # --- derived fields -------------------------------------------------------------------

    def stress(self, nodal: bool = False) -> Any:
        """UFL elastic stress pi (compression positive), including the floor's part
        (``nodal``: of ``nodal_strain``, for values at points that may lie on the axis)."""
        e = self.nodal_strain if nodal else self.strain
        floor = self.K_lin * ufl.tr(e) * ufl.Identity(3) + 2 * self.G_lin * ufl.dev(e)
        pi = forms.elastic_stress(e, self.B, self.mat_forms, self._delta_ufl, self.plastic)
        return pi - self.floor * floor

    def contact_report(self) -> dict[str, Any] | None:
        """The Coulomb walls' state at the current solution (stuck and slipping nodes, forces,
        the grain-limited friction per node; ``contact.FrictionNodes.report``), None without
        walls."""
        if self.friction is None or self.system is None:
            return None
        return self.friction.report(self.system.full_residual(False))

    def wall_stress(self) -> np.ndarray:
        """Stress pi (compression positive) at the owned Coulomb-wall nodes, (m, 3, 3): the
        DG(k-1) interpolant evaluated just inside the wall (1e-6 of the body's size along the
        inward normal, a third of that along the friction axis), so that each node reads one
        cell whatever the partition (the DG stress jumps between the cells at a node)."""
        fr = self.friction
        assert fr is not None, "wall_stress needs Coulomb walls"
        if not hasattr(self, "_wall_sigma"):
            msh, k = self.domain.mesh, max(self.opts.degree - 1, 0)
            f = fem.Function(fem.functionspace(msh, ("DG", k, (3, 3))))
            expr = fem.Expression(self.stress(nodal=True), f.function_space.element.interpolation_points)
            lo, hi = self.domain.bounding_box()
            d = 1e-6 * float(np.max(hi - lo))
            pts = fr.x[:, : self.domain.gdim] - d * fr.normal
            pts[np.arange(len(pts)), fr.tangent] -= d / 3
            every = self.comm.allgather(pts)
            start = sum(len(p) for p in every[: self.comm.rank])
            probe = Probe(msh, np.concatenate(every))
            cells = np.unique(probe.cells[probe.mine]).astype(np.int32)  # only these are read
            self._wall_sigma = (f, expr, probe, cells, slice(start, start + len(pts)))
        f, expr, probe, cells, mine = self._wall_sigma
        f.interpolate(expr, cells0=cells)
        return probe(f)[mine].reshape(-1, 3, 3)

    def activate(self, cells: np.ndarray) -> None:
        """Staged construction: the given local cells (owned and ghost) join the body now,
        stress-free in the current deformed state (their strain so far is frozen as eps0)."""
        new = cells[self.active.x.array[cells] == 0]
        e = self.domain.strain(self.disp, nodal=True)
        self.eps0.interpolate(
            fem.Expression(e, self.eps0.function_space.element.interpolation_points),
            cells0=new.astype(np.int32),
        )
        self.eps0.x.scatter_forward()
        self.active.x.array[new] = 1.0
        self.active.x.scatter_forward()
        n_owned = self.domain.mesh.topology.index_map(self.domain.mesh.topology.dim).size_local
        self.probe.cells = np.nonzero(self.active.x.array[:n_owned] > 0)[0].astype(np.int32)
        self._cells_changed()

    def deactivate_all_but(self, cells: np.ndarray) -> None:
        """Start of a staged construction: only these local cells are part of the body."""
        self.active.x.array[:] = 0.0
        self.eps0.x.array[:] = 0.0
        self.activate(cells)

    def _cells_changed(self) -> None:
        # the P1 start knows nothing of stages: no degree sequencing from now on
        self.opts = replace(self.opts, degree_sequencing=False)

    def reaction(self, boundary: str | int) -> np.ndarray:
        """Force (N, or N/m in plane strain) the boundary exerts on the body
        (``observe.reaction``)."""
        return observe.reaction(self, boundary)

    def fields(self) -> dict[str, fem.Function]:
        """Output fields (``observe.output_fields``)."""
        return observe.output_fields(self)

    def cell_diagnostics(self) -> tuple[np.ndarray, np.ndarray]:
        """Yield ratio Y and min Delta per owned active cell (from the quadrature points, so they
        match the reported yield/tension; ``diagnose()`` first if not yet done)."""
        if self._cell_Y is None or self._cell_Delta is None:
            self.diagnose()
        assert self._cell_Y is not None and self._cell_Delta is not None
        return self._cell_Y, self._cell_Delta

    def tangent_linear_response(self, tractions: Sequence[Traction]) -> tuple[fem.Function, fem.Function]:
        """Linear elasticity at the current tangent moduli under ``tractions`` alone: its
        displacement and stress (``observe.tangent_linear_response``)."""
        return observe.tangent_linear_response(self, tractions)

    def num_dofs(self) -> int:
        return self.V.dofmap.index_map.size_global * self.V.dofmap.index_map_bs

    def describe(self) -> dict[str, Any]:
        """Problem facts for summary.json."""
        return {
            "degree": self.opts.degree,
            "quadrature_degree": self.opts.qdeg,
            "dofs": self.num_dofs(),
            "p_ref": self.p_ref,
            "Delta_ref": self.Delta_ref,
            "density_range": list(self._rho_range),
            "options": {k: v for k, v in asdict(self.opts).items() if k != "petsc_options"},
            "solver": solvers.solver_summary(self.nonlinear.solver),
        }
