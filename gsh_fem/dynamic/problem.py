"""Time-stepped GSH: velocity, elastic strain u_ij, density rho and granular temperature T_g.

Discretisation (why): one monolithic Newton solve per step on a mixed space
  v   continuous Lagrange P_k (vector),
  u   discontinuous P_{k-1} (the independent components of the 3x3 elastic strain),
  rho discontinuous P_{k-1},
  T_g discontinuous P_{k-1} ("local": no heat conduction), continuous P1 ("diffusive": with
      kappa = kappa1 T_g) or no field at all ("prescribed"),
with every coupling implicit: the relaxation terms lambda T_g u may be stiff by orders of
magnitude (lambda T_g dt >> 1), and backward Euler and BDF2 are L-stable (BE) and A-stable
with L-stable damping (BDF2) for them. u and rho in DG_{k-1} match grad v exactly, so a uniform
state (affine v) is represented without error and follows the element-test ODE (element.py):
the FEM of a homogeneous sample equals the element test to Newton tolerance. Newton's Jacobian
is UFL's exact derivative, not a guess.

Frames: ``lagrangian`` moves the mesh with the grains (x += dt v at the vertices, by the same
BDF formula), so d_t is the material derivative and the triaxial sample shortens as a real one
does; otherwise the mesh is fixed and convective terms v.grad are dropped, which is exact for
flows along the layers of a shear cell (fields depending only on the coordinate across the flow).
Rotational (Jaumann) terms of the strain equations are neglected as in the paper's equations.

Quasi-static runs omit inertia (momentum = equilibrium with the viscous stress); ``inertia``
adds rho D_t v.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem.petsc import NonlinearProblem, assign
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem import bdf
from gsh_fem.conditions.constraints import MPC, Periodic, periodic_rows_for
from gsh_fem.dynamic import forms as df
from gsh_fem.dynamic import staging
from gsh_fem.dynamic.history import Accepted, StepHistory
from gsh_fem.errors import InputError
from gsh_fem.fem import solvers
from gsh_fem.fem.assembly import TransformedSystem, dirichlet_dofs
from gsh_fem.fem.domain import Domain
from gsh_fem.material import law
from gsh_fem.material.parameters import Material

SCHEMES = ("be", "bdf2")
TEMPERATURE_MODES = ("local", "diffusive", "prescribed")
Value = float | Callable[[float], float]


def _at(value: Value, t: float) -> float:
    return float(value(t)) if callable(value) else float(value)


@dataclass(frozen=True)
class Velocity:
    """Prescribed velocity (m/s) on a boundary: all components or some; each entry a number or
    a function of time. A rigid platen moving at V is Velocity("top", (2,), (V,))."""

    boundary: str | int
    components: tuple[int, ...] | None = None
    value: tuple[Value, ...] | None = None


@dataclass(frozen=True)
class Load:
    """Cauchy traction on a boundary: a compressive pressure p (traction -p n) and/or a vector
    (tension positive); entries are numbers or functions of time."""

    boundary: str | int
    pressure: Value = 0.0
    vector: tuple[Value, ...] | None = None


@dataclass(frozen=True)
class UniformState:
    """Initial state: uniform elastic strain u (3x3, tension positive), density, T_g."""

    u: np.ndarray
    rho: float
    T_g: float


def isotropic_state(mat: Material, rho: float, p: float, T_g: float = 0.0) -> UniformState:
    """The isotropic elastic strain whose total stress at rest is p: (1 - alpha) B Delta^1.5 +
    P_T = p [2c-2], with T_g given (e.g. the stationary value of the coming shear rate)."""
    if not mat.rho_lp < rho < mat.rho_cp:
        raise InputError(f"density {rho} kg/m^3 must lie in (rho_lp, rho_cp) = ({mat.rho_lp}, {mat.rho_cp})")
    if not (p > 0 and math.isfinite(p)):
        raise InputError(f"pressure p must be > 0 Pa, got {p}")
    PT = law.seismic_pressure(rho, T_g, mat)
    if PT >= p:
        raise InputError(f"T_g = {T_g} /s gives a seismic pressure {PT:.3g} Pa >= p = {p} Pa")
    Delta = law.isotropic_compression(rho, p, T_g, mat)
    return UniformState(-Delta / 3 * np.eye(3), rho, T_g)


@dataclass
class DynamicOptions:
    """Numerical parameters of the time stepper (effects measured in benchmarks/time_schemes.py)."""

    degree: int = 1  # velocity P_k; elastic strain u in DG_{k-1}
    density: str = "cellwise"  # rho in DG_{k-1} ("cellwise": mass per cell) or P1 ("continuous")
    scheme: str = "bdf2"
    inertia: bool = False
    temperature: str = "diffusive"  # see the module docstring: "local" is unstable for dense samples
    T_prescribed: Value = 0.0  # T_g (1/s) when temperature = "prescribed"
    lagrangian: bool = True
    rtol: float = 1e-5  # local error per step, relative to the state scales
    T_floor: float = 1e-6  # 1/s: T_g below this counts as zero in the error norm
    v_floor: float = 1e-6  # m/s: so do velocities below this (inertial runs)
    dt_min: float = 1e-12  # s
    dt_max: float = math.inf
    growth: float = 2.0  # largest step-size ratio (BDF2 zero-stable below 2.414)
    max_newton: int = 15
    newton_tol: float = 1e-9  # scaled residual (relative strain/stress per unit volume)
    contact_strain: float = 0.0  # delta of forms.contact_compression (0 = exact law)
    void_viscosity: float = 1e-6  # staged runs: filler viscosity of unbuilt cells, in p_scale x 1 s
    void_capacity: float = 1e-6  # staged runs: heat capacity share of unbuilt cells (T_g frozen)
    linear_solver: str = "direct"
    quadrature_degree: int | None = None
    petsc_options: dict = field(default_factory=dict)
    verbose: bool = True

    def validate(self) -> None:
        if self.degree not in (1, 2, 3):
            raise InputError(f"degree must be 1, 2 or 3, got {self.degree}")
        if self.density not in ("continuous", "cellwise"):
            raise InputError(f"density '{self.density}' must be 'continuous' or 'cellwise'")
        if self.scheme not in SCHEMES:
            raise InputError(f"scheme '{self.scheme}' is unknown; choose one of {SCHEMES}")
        if self.temperature not in TEMPERATURE_MODES:
            raise InputError(
                f"temperature '{self.temperature}' is unknown; choose one of {TEMPERATURE_MODES}"
            )
        for name, lo, hi in (
            ("rtol", 1e-12, 0.5),
            ("growth", 1.0, 2.4),
            ("newton_tol", 1e-15, 1e-3),
            ("T_floor", 0.0, 1e3),
            ("v_floor", 0.0, 1e3),
            ("contact_strain", 0.0, 1e-2),
            ("void_viscosity", 1e-14, 1e-2),
            ("void_capacity", 1e-12, 1e-2),
        ):
            val = getattr(self, name)
            if not (lo <= val <= hi):
                raise InputError(f"option {name} = {val} must lie in [{lo}, {hi}]")
        if not 0 < self.dt_min <= self.dt_max:
            raise InputError(f"need 0 < dt_min <= dt_max, got {self.dt_min}, {self.dt_max}")
        if self.max_newton < 1:
            raise InputError(f"max_newton must be >= 1, got {self.max_newton}")


@dataclass
class StepReport:
    converged: bool
    newton: int
    linear: int
    error: float | None
    reason: str


class DynamicProblem:
    """GSH time stepping on a Domain; knows nothing of a particular scene.

    ``advance(dt)`` takes one step (kept only if ``accept()`` follows); ``stepping.run`` drives
    adaptive steps, checkpoints and progress output. ``confinement``: a pressure p_c on the
    body's whole free boundary; ``staged``: the body is built cell group by cell group
    (``deactivate_all_but``, ``activate``), p_c acting on the boundary of what is built."""

    def __init__(
        self,
        domain: Domain,
        material: Material,
        initial: UniformState,
        supports: Sequence[Velocity] = (),
        loads: Sequence[Load] = (),
        constraints: Sequence[Periodic] = (),
        gravity: Sequence[Value] | None = None,
        v_T: Value = 0.0,
        options: DynamicOptions | None = None,
        staged: bool = False,
        confinement: Value = 0.0,
    ):
        self.domain, self.mat = domain, material
        self.opts = opts = options or DynamicOptions()
        opts.validate()
        material.require("b0", "a", "transport")
        msh = domain.mesh
        self.comm, gdim = msh.comm, domain.gdim
        self.gdim = gdim
        if not material.rho_lp < initial.rho < material.rho_cp:
            raise InputError(f"initial density {initial.rho} must lie in (rho_lp, rho_cp)")
        if initial.T_g < 0:
            raise InputError(f"initial T_g must be >= 0, got {initial.T_g}")
        g = tuple(gravity) if gravity is not None else (0.0,) * gdim
        if len(g) != gdim:
            raise InputError(f"gravity needs {gdim} components, got {gravity!r}")
        for s in supports:
            domain.tag(s.boundary)
            comps = s.components if s.components is not None else tuple(range(gdim))
            if not all(0 <= c < gdim for c in comps):
                raise InputError(f"velocity on '{s.boundary}': components must be in [0, {gdim})")
            if s.value is not None and len(s.value) != len(comps):
                raise InputError(f"velocity on '{s.boundary}': one value per component needed")
        for ld in loads:
            domain.tag(ld.boundary)
            if ld.vector is not None and len(ld.vector) != gdim:
                raise InputError(f"load on '{ld.boundary}' needs {gdim} vector components")
        if opts.lagrangian and msh.geometry.cmaps[0].degree != 1:
            raise InputError("the Lagrangian frame needs an affine (degree-1) mesh geometry")

        # --- spaces ----------------------------------------------------------------------
        cell, k = msh.basix_cell(), opts.degree
        m = k - 1
        nc = len(df.COMPONENTS[gdim])
        elements = [
            basix.ufl.element("Lagrange", cell, k, shape=(gdim,)),
            basix.ufl.element("DG", cell, m, shape=(nc,)),
            basix.ufl.element("Lagrange", cell, 1)
            if opts.density == "continuous"
            else basix.ufl.element("DG", cell, m),
        ]
        if opts.temperature == "local":
            elements.append(basix.ufl.element("DG", cell, m))
        elif opts.temperature == "diffusive":
            elements.append(basix.ufl.element("Lagrange", cell, 1))
        self.W = fem.functionspace(msh, basix.ufl.mixed_element(elements))
        self.n_fields = len(elements)
        self.z = fem.Function(self.W, name="state")
        self.z_n = fem.Function(self.W)
        self.z_nm1 = fem.Function(self.W)
        self._maps = [np.asarray(self.W.sub(i).collapse()[1]).reshape(-1) for i in range(self.n_fields)]
        self.n_owned = self.W.dofmap.index_map.size_local

        # --- scales ----------------------------------------------------------------------
        Delta0 = max(-float(np.trace(initial.u)), 1e-8)
        p0 = float(law.B_of_rho(initial.rho, material)) * Delta0**1.5
        lo, hi = domain.bounding_box()
        L = float(np.max(hi - lo))
        T_s = max(initial.T_g, 1e-3)
        self.scales = df.Scales(
            p=p0,
            Delta=Delta0,
            rho=initial.rho,
            s=float(law.b_of_rho(initial.rho, material)) * initial.rho * T_s,
            length=L,
        )
        self.volume0 = domain.volume()

        # --- time, coefficients, loads ------------------------------------------------------
        self.t = 0.0
        self.steps = 0
        self._c = lambda v: fem.Constant(msh, PETSc.ScalarType(v))
        self.bdf = df.BDF(self._c(1.0), self._c(-1.0), self._c(0.0), self._c(1.0))
        self.v_T = v_T
        self._v_T = self._c(_at(v_T, 0.0))
        self._T_pres = self._c(_at(opts.T_prescribed, 0.0))
        self._gravity_values = g  # each a number or a function of time (a ramp)
        self.gravity = fem.Constant(msh, np.array([_at(gi, 0.0) for gi in g], dtype=PETSc.ScalarType))
        self.supports, self.loads = list(supports), list(loads)
        self._confinement_value = confinement
        self.confinement = self._c(_at(confinement, 0.0))
        self.stages = None  # staged construction (gsh_fem/dynamic/staging.py)
        if staged:
            if callable(confinement) or not confinement > 0:
                raise InputError(
                    f"a staged problem needs a constant confinement p_c > 0 Pa (the stress its "
                    f"cells join at), got {confinement}"
                )
            self.stages = staging.Stages(msh, opts.void_viscosity * self.scales.p)
        self.bcs, self._bc_values = self._make_bcs()
        self._load_values: list[tuple[fem.Constant, Value]] = []
        self._build_forms()
        self._set_initial(initial)
        self._build_solver(constraints)
        self._geometry_setup()
        self.history = StepHistory()  # accepted states, newest first; the next step size
        self.history.restart(self._accepted())
        self.timers = {"assembly+solve": 0.0, "steps": 0}

    # --- set-up ------------------------------------------------------------------------------
    def _make_bcs(self):
        fdim = self.domain.mesh.topology.dim - 1
        bcs, values = [], []
        Vv = self.W.sub(0)
        for s in self.supports:
            comps = s.components if s.components is not None else tuple(range(self.gdim))
            vals = s.value if s.value is not None else (0.0,) * len(comps)
            facets = self.domain.facets(s.boundary)
            for c, val in zip(comps, vals, strict=True):
                const = self._c(_at(val, 0.0))
                dofs = fem.locate_dofs_topological(Vv.sub(c), fdim, facets)
                bcs.append(fem.dirichletbc(const, dofs, Vv.sub(c)))
                values.append((const, val))
        return bcs, values

    def activate(self, cells: np.ndarray, ramp: float = 0.0) -> None:
        """Staged runs: these local cells (owned and ghost, the same on every rank that has
        them) join the body now, weightless at first (their weight ramps up over ``ramp``
        seconds: their pouring). Until now their state was frozen at the initial one (T_g of
        pouring included); they join unloaded (``staging.join_unloaded``; on the dofs they
        share with the body, T_g is the body's). The step history restarts (the state jumps)."""
        if self.stages is None:
            raise InputError("activate: the problem was not made with staged=True")
        new = self.stages.unbuilt(cells)
        if self.steps:
            staging.join_unloaded(self, new)
        self.stages.build(new, self.t, ramp)
        self.history.restart(self._accepted())

    def deactivate_all_but(self, cells: np.ndarray, ramp: float = 0.0) -> None:
        """Start of a staged run (before the first step): only these local cells are built."""
        if self.stages is None:
            raise InputError("deactivate_all_but: the problem was not made with staged=True")
        if self.steps:
            raise InputError("deactivate_all_but: the run has started")
        self.stages.clear()
        self.activate(cells, ramp)

    def _split(self, z: fem.Function):
        parts = ufl.split(z)
        v, c, rho = parts[0], parts[1], parts[2]
        T = parts[3] if self.n_fields == 4 else self._T_pres
        return v, df.strain_from_components(c, self.gdim), c, rho, T

    def _build_forms(self) -> None:
        msh, mat, sc, gdim = self.domain.mesh, self.mat, self.scales, self.gdim
        v, u, c, rho, T = self._split(self.z)
        v_n, _, c_n, rho_n, T_n = self._split(self.z_n)
        v_m, _, c_m, rho_m, T_m = self._split(self.z_nm1)
        tests = ufl.TestFunctions(self.W)
        w, q, r = tests[0], tests[1], tests[2]
        qdeg = self.opts.quadrature_degree or max(2 * self.opts.degree, 2)
        dx = ufl.dx(domain=msh, metadata={"quadrature_degree": qdeg})
        ds = ufl.Measure("ds", domain=msh, subdomain_data=self.domain.facet_tags)
        Dt = self.bdf.Dt
        vrate = df.forms.strain_tensor(v)
        delta = self.opts.contact_strain * sc.Delta
        sigma = df.total_stress(u, rho, T, vrate, mat, delta)
        self.sigma, self.vrate, self.u_ufl, self.rho_ufl, self.T_ufl = sigma, vrate, u, rho, T

        # a confining pressure p_c on the body's whole boundary, written by the divergence
        # theorem as the volume term p_c div w: it then follows a staged body's changing free
        # surface (where supports hold the normal velocity it does no work)
        body = sigma - self.confinement * ufl.Identity(3)
        # staged: cells not yet built have a frozen state, a faint viscous filler and no mass
        built, weight = (self.stages.active, self.stages.weight) if self.staged else (1.0, 1.0)
        if self.staged:
            body = built * body - (1 - built) * self.stages.void_eta * vrate
        mom = (
            -ufl.inner(df.in_plane(body, gdim), ufl.grad(w)) * dx
            - weight * rho * ufl.dot(self.gravity, w) * dx
        )
        if self.opts.inertia:
            mom += built * rho * ufl.dot(Dt(v, v_n, v_m), w) * dx
        n = ufl.FacetNormal(msh)
        for ld in self.loads:
            p = self._c(_at(ld.pressure, 0.0))
            self._load_values.append((p, ld.pressure))
            tvec = -p * n
            if ld.vector is not None:
                comps = [self._c(_at(e, 0.0)) for e in ld.vector]
                self._load_values.extend(zip(comps, ld.vector, strict=True))
                tvec = tvec + ufl.as_vector(comps)
            mom -= ufl.dot(tvec, w) * ds(self.domain.tag(ld.boundary))
        self._momentum_scale = sc.length / sc.p
        F = self._momentum_scale * mom
        rhs = built * df.strain_rate_rhs(u, rho, T, vrate, mat)
        comps = df.COMPONENTS[gdim]
        F += (
            sum((Dt(c[k], c_n[k], c_m[k]) - rhs[i, j]) * q[k] for k, (i, j) in enumerate(comps))
            / sc.Delta
            * dx
        )
        F += (Dt(rho, rho_n, rho_m) + built * rho * ufl.tr(vrate)) * r / sc.rho * dx
        if self.n_fields == 4:
            th = tests[3]
            s = lambda rr, TT: df.entropy(rr, TT, mat)  # noqa: E731
            s_rhs = built * df.entropy_rhs(rho, T, vrate, self._v_T, mat)
            # cells not yet built keep their T_g (a frozen share of void_capacity of their heat
            # capacity, so that a vertex on the body's surface follows the body's cells)
            cap = built + (1 - built) * self.opts.void_capacity if self.staged else 1.0
            F += (cap * Dt(s(rho, T), s(rho_n, T_n), s(rho_m, T_m)) - s_rhs) * th / sc.s * dx
            if self.opts.temperature == "diffusive":
                kappa = law.conductivity(rho, df.positive(T), mat)
                F += built * kappa * ufl.dot(ufl.grad(T), ufl.grad(th)) / sc.s * dx
        self.F_ufl = F
        self.J_ufl = ufl.derivative(F, self.z)
        self.dx = dx
        self._one = fem.Constant(msh, PETSc.ScalarType(1.0))
        self._body_ufl = built if self.staged else self._one  # integrates to the body's volume
        self._mass_ufl = self._body_ufl * rho
        self._forms: dict[Any, tuple[Any, fem.Form]] = {}

    def _set_initial(self, s: UniformState) -> None:
        comps = df.COMPONENTS[self.gdim]
        arr = self.z.x.array
        arr[self._maps[0]] = 0.0
        for k, (i, j) in enumerate(comps):
            arr[self._maps[1][k :: len(comps)]] = s.u[i, j]
        arr[self._maps[2]] = s.rho
        if self.n_fields == 4:
            arr[self._maps[3]] = s.T_g
        self.z.x.scatter_forward()
        self.z_n.x.array[:] = arr
        self.z_nm1.x.array[:] = arr

    def set_velocity(self, velocity: Callable[[np.ndarray], np.ndarray]) -> None:
        """Start from the velocity field ``velocity(x)`` (shape (gdim, n)) instead of rest: a
        perturbation such as a standing wave. Only before the first step."""
        self.set_field(0, velocity)

    def set_field(self, i: int, values: Callable[[np.ndarray], np.ndarray]) -> None:
        """Replace the initial sub-field i (0 velocity, 2 density, 3 T_g) by ``values(x)``:
        perturbations of the uniform state (stability checks). Only before the first step."""
        if self.steps:
            raise InputError("set_field: the run has started; change the initial state before the first step")
        if i not in (0, 2, 3) or i >= self.n_fields:
            raise InputError(f"set_field: field {i} must be 0 (v), 2 (rho) or 3 (T_g, if it is a field)")
        V, vmap = self.W.sub(i).collapse()
        f = fem.Function(V)
        f.interpolate(values)
        f.x.scatter_forward()
        self.z.x.array[np.asarray(vmap).reshape(-1)] = f.x.array
        self.z.x.scatter_forward()
        self.z_n.x.array[:] = self.z.x.array
        self.z_nm1.x.array[:] = self.z.x.array
        self.history.restart(self._accepted())

    def _build_solver(self, constraints: Sequence[Periodic]) -> None:
        o = self.opts
        opts = {
            "snes_type": "newtonls",
            "snes_linesearch_type": "basic",
            "snes_max_it": o.max_newton,
            "snes_rtol": 1e-14,
            "snes_stol": 0.0,
            "snes_atol": o.newton_tol * self.volume0 / math.sqrt(self.W.dofmap.index_map.size_global),
            **solvers.linear_solver_options(o.linear_solver, self.gdim, symmetric=False),
        }
        if o.linear_solver == "iterative":
            opts.update(
                {"ksp_type": "gmres", "pc_type": "ilu"}
                if self.comm.size == 1
                else {"ksp_type": "gmres", "pc_type": "bjacobi", "sub_pc_type": "ilu"}
            )
        self._prefix = solvers.unique_prefix("gsh_dynamic")
        opts, extra = solvers.stage_user_options(self._prefix, opts, o.petsc_options)
        self.problem = NonlinearProblem(
            self.F_ufl,
            self.z,
            bcs=self.bcs,
            J=self.J_ufl,
            petsc_options_prefix=self._prefix,
            petsc_options=opts,
        )
        self.unused_petsc_options = solvers.report_unused(self._prefix, extra, self.comm)
        solvers.clear_options(self._prefix, {**opts, **extra})
        self.snes = self.problem.solver
        self._set_convergence_test()
        self.mpc = None
        if constraints:
            subs = (0, 3) if o.temperature == "diffusive" else (0,)
            self.mpc = _mixed_mpc(self.W, self.domain, constraints, dirichlet_dofs(self.bcs), subs)
            self.system = TransformedSystem(
                self.problem.F,
                self.problem.J,
                self.z,
                self.bcs,
                self.problem.A,
                self.problem.b,
                self.mpc,
                None,
            )
            self.snes.setFunction(self.system.residual, self.problem.b)
            self.snes.setJacobian(self.system.jacobian, self.system.matrix(), None)

    def _set_convergence_test(self) -> None:
        """Newton stops when the scaled residual is below newton_tol, or when the last update
        of the state (elastic strain, density, T_g, each relative to its scale) is below
        1e-10: at tiny steps the residual's round-off floor (~eps/dt) can exceed any fixed
        tolerance while the state has long converged."""
        inv = np.zeros(self.n_owned)
        T_s = max(self.scales.s / (float(law.b_of_rho(self.scales.rho, self.mat)) * self.scales.rho), 1e-6)
        for i, scale in ((1, self.scales.Delta), (2, self.scales.rho), (3, T_s)):
            if i < self.n_fields:
                m = self._maps[i]
                inv[m[m < self.n_owned]] = 1.0 / scale
        atol = self.snes.getTolerances()[1]
        max_it = self.opts.max_newton
        R = PETSc.SNES.ConvergedReason

        def test(snes, it, norms):
            fnorm = norms[2]
            if not math.isfinite(fnorm):
                return R.DIVERGED_FNORM_NAN
            if fnorm <= atol:
                return R.CONVERGED_FNORM_ABS
            if it > 0:
                dx = snes.getSolutionUpdate().getArray(readonly=True)
                step = float(np.max(np.abs(dx[: self.n_owned]) * inv)) if self.n_owned else 0.0
                if self.comm.allreduce(step, op=MPI.MAX) < 1e-10:
                    return R.CONVERGED_SNORM_RELATIVE
            if it >= max_it:
                return R.DIVERGED_MAX_IT
            return R.ITERATING

        self.snes.setConvergenceTest(test)

    def _geometry_setup(self) -> None:
        if not self.opts.lagrangian:
            self._g2v = None
            return
        msh = self.domain.mesh
        self._Vg = fem.functionspace(msh, ("Lagrange", 1, (self.gdim,)))
        self._vg = fem.Function(self._Vg)
        g2v = np.empty(len(msh.geometry.x), dtype=np.int64)
        g2v[msh.geometry.dofmaps[0].reshape(-1)] = self._Vg.dofmap.list.reshape(-1)
        xv = self._Vg.tabulate_dof_coordinates()[g2v]
        if not np.allclose(xv, msh.geometry.x, atol=1e-12 * self.scales.length):
            raise RuntimeError("geometry nodes and P1 dofs do not coincide")
        self._g2v = g2v

    @property
    def staged(self) -> bool:
        return self.stages is not None

    # --- state access --------------------------------------------------------------------
    def field_dofs(self, i: int) -> np.ndarray:
        """Local dof indices (owned and ghost) of sub-field i (0 v, 1 u components, 2 rho, 3 T_g)
        in the mixed unknown's array."""
        return self._maps[i]

    def field_array(self, i: int, z: fem.Function | None = None) -> np.ndarray:
        """Owned dof values of sub-field i (0 v, 1 u components, 2 rho, 3 T_g)."""
        m = self._maps[i]
        return (self.z if z is None else z).x.array[m[m < self.n_owned]]

    def _vertex_velocity(self) -> np.ndarray:
        self._vg.interpolate(self.z.sub(0).collapse())
        self._vg.x.scatter_forward()
        vv = self._vg.x.array.reshape(-1, self.gdim)[self._g2v]
        out = np.zeros_like(self.domain.mesh.geometry.x)
        out[:, : self.gdim] = vv
        return out

    def _accepted(self) -> Accepted:
        x = self.domain.mesh.geometry.x.copy() if self._g2v is not None else None
        return Accepted(self.t, self.z.x.array.copy(), x)

    # --- one step --------------------------------------------------------------------------
    def _order(self) -> int:
        return 2 if self.opts.scheme == "bdf2" and len(self.history) >= 2 else 1

    def _set_coefficients(self, dt: float) -> None:
        h = self.history
        dt_prev = h[0].t - h[1].t if self._order() == 2 else None
        a = bdf.coefficients(dt, dt_prev)
        for const, val in zip((self.bdf.a0, self.bdf.a1, self.bdf.a2, self.bdf.dt), (*a, dt), strict=True):
            const.value = val
        self._a = a

    def _update_time_functions(self, t: float) -> None:
        for const, val in (*self._bc_values, *self._load_values):
            const.value = _at(val, t)
        self._v_T.value = _at(self.v_T, t)
        self._T_pres.value = _at(self.opts.T_prescribed, t)
        self.gravity.value[:] = [_at(gi, t) for gi in self._gravity_values]
        self.confinement.value = _at(self._confinement_value, t)
        if self.staged:
            self.stages.update(t)

    def _set_geometry(self, x_vel: np.ndarray, dt: float) -> None:
        """x_{n+1} from the BDF formula (a0 x + a1 x_n + a2 x_nm1)/dt = v."""
        a0, a1, a2 = self._a
        x_n = self.history[0].x
        x_m = self.history[1].x if a2 != 0 else 0.0
        self.domain.mesh.geometry.x[:] = (dt * x_vel - a1 * x_n - a2 * x_m) / a0

    def advance(self, dt: float) -> StepReport:
        """Try one step of size dt from the last accepted state (undone unless accept())."""
        t1 = self.t + dt
        self._set_coefficients(dt)
        self._update_time_functions(t1)
        h = self.history
        self.z_n.x.array[:] = h[0].z
        if self._a[2] != 0:
            self.z_nm1.x.array[:] = h[1].z
        npred = min(len(h), self._order() + 1)
        pts = [(h[k].t, h[k].z) for k in range(npred)]
        pred = bdf.extrapolate(pts, t1) if npred > 1 else h[0].z.copy()
        self.z.x.array[:] = pred
        if self._g2v is not None:
            self._set_geometry(self._vertex_velocity(), dt)  # predicted end-of-step configuration
        t0 = time.perf_counter()
        x = self.problem.x
        assign(self.z, x)
        try:
            self.snes.solve(None, x)
            reason = self.snes.getConvergedReason()
        except RuntimeError as exc:  # NaN/inf in assembly, PETSc error
            reason, msg = -100, str(exc).splitlines()[0]
        self.timers["assembly+solve"] += time.perf_counter() - t0
        its, lits = self.snes.getIterationNumber(), self.snes.getLinearSolveIterations()
        if reason <= 0:
            self.restore()
            # a failed factorisation (singular or non-finite Jacobian) leaves the direct
            # solver in an error state that fails every later solve: start it afresh
            self.snes.getKSP().reset()
            why = "Newton diverged" if reason != -100 else f"PETSc error in the solve ({msg})"
            if reason == PETSc.SNES.ConvergedReason.DIVERGED_LINEAR_SOLVE:
                why = "the linear solve failed (singular Jacobian: grains apart or a lost state?)"
            return StepReport(False, its, lits, None, f"{why} (SNES reason {reason})")
        if self.mpc is not None:
            self.system.set_state(x)
        else:
            x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
            assign(x, self.z)
            self.z.x.scatter_forward()
        if not np.all(np.isfinite(self.z.x.array)):
            self.restore()
            return StepReport(False, its, lits, None, "non-finite state")
        bad = self._out_of_range()
        if bad:
            self.restore()
            return StepReport(False, its, lits, None, bad)
        if self._g2v is not None:
            self._set_geometry(self._vertex_velocity(), dt)
        err = None
        if npred > 1:
            C = bdf.error_constant(self._order(), npred, dt, self.t - self.history[1].t)
            err = C * self.scaled_difference(pred)
        self._dt_try = dt
        return StepReport(True, its, lits, err, "converged")

    def _out_of_range(self) -> str:
        rho = self.field_array(2)
        lo = self.comm.allreduce(float(rho.min()) if len(rho) else np.inf, op=MPI.MIN)
        hi = self.comm.allreduce(float(rho.max()) if len(rho) else -np.inf, op=MPI.MAX)
        if hi >= self.mat.rho_cp or lo <= self.mat.rho_bar:
            return f"density left (rho_bar, rho_cp): range [{lo:.6g}, {hi:.6g}] kg/m^3"
        return ""

    def scaled_difference(self, other: np.ndarray) -> float:
        """max |z - other| over the state fields, each relative to its scale: elastic strain to
        its largest component, density to rho_scale, T_g to max(T_g, T_floor), and (with
        inertia) velocity to max(its largest value, v_floor)."""
        z = self.z.x.array
        norms = []
        for i in range(0 if self.opts.inertia else 1, self.n_fields):
            m = self._maps[i]
            m = m[m < self.n_owned]
            d = self._global_max(np.abs(z[m] - other[m]))
            size = self._global_max(np.abs(z[m]))
            scale = {
                0: max(size, self.opts.v_floor, 1e-30),
                1: max(size, 1e-12),
                2: self.scales.rho,
                3: max(size, self.opts.T_floor),
            }[i]
            norms.append(d / scale)
        return max(norms)

    def undo_last(self) -> None:
        """Forget the last accepted step (the start-up error check of stepping.run)."""
        self.history.drop_newest()
        self.t = self.history.newest.t
        self.steps -= 1
        self.restore()

    def spread(self, i: int) -> float:
        """(max - min)/|mean of the extremes| of sub-field i over all ranks: how far the state is
        from uniform (a homogeneous test should keep this at round-off)."""
        a = self.field_array(i)
        hi = self.comm.allreduce(float(a.max()) if len(a) else -math.inf, op=MPI.MAX)
        lo = self.comm.allreduce(float(a.min()) if len(a) else math.inf, op=MPI.MIN)
        return (hi - lo) / max(abs(hi + lo) / 2, 1e-300)

    def _global_max(self, a: np.ndarray) -> float:
        return self.comm.allreduce(float(a.max()) if len(a) else 0.0, op=MPI.MAX)

    def restore(self) -> None:
        """Put the newest accepted state back into the unknowns (and the mesh)."""
        newest = self.history.newest
        self.z.x.array[:] = newest.z
        if self._g2v is not None and newest.x is not None:
            self.domain.mesh.geometry.x[:] = newest.x

    def accept(self) -> None:
        self.t += self._dt_try
        self.steps += 1
        self.history.push(self._accepted())

    # --- observables -------------------------------------------------------------------
    def integral(self, expr: Any) -> float:
        """Integral over the current configuration (the compiled form is cached per expression
        object: keep the expression to evaluate it again cheaply)."""
        key = id(expr)
        if key not in self._forms:
            self._forms[key] = (expr, fem.form(expr * self.dx))
        return self.comm.allreduce(fem.assemble_scalar(self._forms[key][1]), op=MPI.SUM)

    def volume(self) -> float:
        """Volume of the body (a staged body: of the cells built so far)."""
        return self.integral(self._body_ufl)

    def mean(self, expr: Any) -> float:
        """Volume average over the current configuration (all cells, built or not)."""
        return self.integral(expr) / self.integral(self._one)

    def mass(self) -> float:
        return self.integral(self._mass_ufl)

    def boundary_measure(self, boundary: str | int) -> float:
        """Length/area of a boundary in the current configuration."""
        tag = self.domain.tag(boundary)
        key = ("ds", tag)
        if key not in self._forms:
            ds = ufl.Measure("ds", domain=self.domain.mesh, subdomain_data=self.domain.facet_tags)
            self._forms[key] = (None, fem.form(self._one * ds(tag)))
        return self.comm.allreduce(fem.assemble_scalar(self._forms[key][1]), op=MPI.SUM)

    def boundary_integral(self, expr: Any, boundary: str | int) -> float:
        """Integral of expr over a boundary (current configuration; cached per expression)."""
        tag = self.domain.tag(boundary)
        key = ("dsi", id(expr), tag)
        if key not in self._forms:
            ds = ufl.Measure("ds", domain=self.domain.mesh, subdomain_data=self.domain.facet_tags)
            self._forms[key] = (expr, fem.form(expr * ds(tag)))
        return self.comm.allreduce(fem.assemble_scalar(self._forms[key][1]), op=MPI.SUM)

    def reaction(self, boundary: str | int) -> np.ndarray:
        """Force (N; N/m in plane strain) the boundary's supports exert on the body: the
        residual at the velocity dofs they hold (consistent with the discrete balance), plus
        the confinement's share on them."""
        b = fem.petsc.assemble_vector(self.problem.F)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        arr = b.getArray(readonly=True)
        out = np.zeros(self.gdim)
        for c, dofs in self._held_dofs(self.domain.tag(boundary)):
            out[c] += arr[dofs].sum()
        b.destroy()
        self.comm.Allreduce(MPI.IN_PLACE, out, op=MPI.SUM)
        return out / self._momentum_scale + self._confinement_on(boundary)

    def _confinement_on(self, boundary: str | int) -> np.ndarray:
        """The confinement's volume term also acts on supported boundaries (where it does no
        work): the supports' true force is the residual's plus -p_c times the built part of the
        boundary's outward normal."""
        if self.confinement.value == 0.0:
            return np.zeros(self.gdim)
        tag = self.domain.tag(boundary)
        key = ("confinement", tag)
        if key not in self._forms:
            ds = ufl.Measure("ds", domain=self.domain.mesh, subdomain_data=self.domain.facet_tags)
            n = ufl.FacetNormal(self.domain.mesh)
            self._forms[key] = (
                None,
                [fem.form(-self.confinement * self._body_ufl * n[i] * ds(tag)) for i in range(self.gdim)],
            )
        forms_ = self._forms[key][1]
        return np.array([self.comm.allreduce(fem.assemble_scalar(f), op=MPI.SUM) for f in forms_])

    def _held_dofs(self, tag: int) -> list[tuple[int, np.ndarray]]:
        """(component, owned velocity dofs) the supports on boundary ``tag`` hold (a dof held
        by two supports counts for the first)."""
        if ("held", tag) not in self._forms:
            fdim = self.domain.mesh.topology.dim - 1
            claimed: set[int] = set()
            held = []
            for s in self.supports:
                comps = s.components if s.components is not None else tuple(range(self.gdim))
                for c in comps:
                    d = fem.locate_dofs_topological(
                        self.W.sub(0).sub(c), fdim, self.domain.facets(s.boundary)
                    )
                    d = set(d[d < self.n_owned].tolist()) - claimed
                    claimed |= d
                    if self.domain.tag(s.boundary) == tag:
                        held.append((c, np.array(sorted(d), dtype=np.int64)))
            self._forms[("held", tag)] = (None, held)
        return self._forms[("held", tag)][1]

    def num_dofs(self) -> int:
        return self.W.dofmap.index_map.size_global


def _mixed_mpc(
    W: fem.FunctionSpace,
    domain: Domain,
    constraints: Sequence[Periodic],
    dirichlet_local: np.ndarray,
    subs: Sequence[int],
) -> MPC:
    """Periodic constraints on the continuous sub-fields of a mixed space (velocity and a
    diffusive T_g); DG fields need none."""
    rows: dict[int, list[tuple[int, float]]] = {}
    for i in subs:
        periodic_rows_for(W, i, constraints, dirichlet_local, rows)
    return MPC(W, rows)
