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

Frames: ``lagrangian`` moves the mesh with the grains (frame.py), so d_t is the material
derivative and the triaxial sample shortens as a real one does; otherwise the mesh is fixed and
convective terms v.grad are dropped, which is exact for flows along the layers of a shear cell
(fields depending only on the coordinate across the flow). Rotational (Jaumann) terms of the
strain equations are neglected as in the paper's equations.

Quasi-static runs omit inertia (momentum = equilibrium with the viscous stress); ``inertia``
adds rho D_t v.

The house: options.py (what is asked), loading.py (supports, tractions and everything else
that depends on time), residual.py (the equations), newton.py (one solve), frame.py (the
moving mesh), history.py (accepted states), observables.py (what scenes measure); this module
ties them into steps. stepping.py drives the steps.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import basix.ufl
import numpy as np
from dolfinx import default_scalar_type, fem
from mpi4py import MPI

from gsh_fem import bdf
from gsh_fem.conditions.boundary import (
    AbsorbingWall,
    FrictionWall,
    GradientWall,
    HeldTemperature,
    Support,
    Traction,
)
from gsh_fem.conditions.constraints import Periodic
from gsh_fem.conditions.inclusion import RigidInclusion
from gsh_fem.dynamic import forms as df
from gsh_fem.dynamic import loading, staging
from gsh_fem.dynamic.frame import LagrangianFrame
from gsh_fem.dynamic.history import Accepted, StepHistory
from gsh_fem.dynamic.newton import NewtonSolver
from gsh_fem.dynamic.observables import Observables
from gsh_fem.dynamic.options import DynamicOptions, StepReport, UniformState, Value, isotropic_state  # noqa: F401
from gsh_fem.dynamic.residual import step_equations, strain_key
from gsh_fem.errors import InputError
from gsh_fem.fem import geometry
from gsh_fem.fem.domain import Domain
from gsh_fem.material import law
from gsh_fem.material.parameters import Material


class DynamicProblem:
    """GSH time stepping on a Domain; knows nothing of a particular scene.

    ``supports``: prescribed velocities (``Support``, values numbers or functions of time);
    ``tractions``: ``Traction``s (entries numbers or functions of time); ``temperatures``:
    ``HeldTemperature``s and ``AbsorbingWall``s (elsewhere no T_g flux crosses the boundary).
    ``advance(dt)`` takes one step (kept only if ``accept()`` follows); ``stepping.run`` drives
    adaptive steps, checkpoints and progress output. ``confinement``: a pressure p_c on the body's whole free
    boundary; ``staged``: the body is built cell group by cell group (``deactivate_all_but``,
    ``activate``), p_c acting on the boundary of what is built. ``observe`` measures the body
    (its methods are also the problem's: ``mass()``, ``reaction(boundary)``, ...).
    ``weight``: the grains' weight relative to rho g as a function of x (1 by default; above 1
    in an intruder of heavier grains at the same packing), cell by cell. ``rigid``: a region
    that moves rigidly (``RigidInclusion``, a penalty on its strain rate), cell by cell.
    ``friction``: ``FrictionWall``s, walls along which the grains slip with Coulomb friction
    (their force: ``friction_force(boundary)``). ``gradient_walls``: ``GradientWall``s, the
    double tractions of the gradient energies (``strain_gradient`` options; elsewhere none)."""

    def __init__(
        self,
        domain: Domain,
        material: Material,
        initial: UniformState,
        supports: Sequence[Support] = (),
        tractions: Sequence[Traction] = (),
        constraints: Sequence[Periodic] = (),
        gravity: Sequence[Value] | None = None,
        v_T: Value = 0.0,
        options: DynamicOptions | None = None,
        staged: bool = False,
        confinement: Value = 0.0,
        temperatures: Sequence[HeldTemperature | AbsorbingWall] = (),
        weight: Callable[[np.ndarray], np.ndarray] | None = None,
        rigid: RigidInclusion | None = None,
        friction: Sequence[FrictionWall] = (),
        gradient_walls: Sequence[GradientWall] = (),
    ):
        self.domain, self.mat = domain, material
        self.opts = opts = options or DynamicOptions()
        opts.validate()
        material.require("b0", "a", "transport")
        if opts.strain_gradient and material.gradient_length_m <= 0:
            raise InputError(
                f"strain_gradient: material '{material.name}' has no gradient_length (grain diameters, "
                "[elasticity]) and grain diameter d ([packing])"
            )
        msh = domain.mesh
        self.comm, self.gdim = msh.comm, domain.gdim
        if opts.swirl and not domain.axisymmetric:
            raise InputError("swirl (a hoop velocity) needs an axisymmetric domain (--dim axi)")
        self.vdim = self.gdim + int(opts.swirl)  # velocity components
        self.strain_key = strain_key(domain, opts)  # which elastic strain components (forms.COMPONENTS)
        if not material.rho_lp < initial.rho < material.rho_cp:
            raise InputError(f"initial density {initial.rho} must lie in (rho_lp, rho_cp)")
        if initial.T_g < 0:
            raise InputError(f"initial T_g must be >= 0, got {initial.T_g}")
        g = tuple(gravity) if gravity is not None else (0.0,) * self.gdim
        if len(g) != self.gdim:
            raise InputError(f"gravity needs {self.gdim} components, got {gravity!r}")
        if domain.axisymmetric:
            geometry.check_axisymmetric_loads(g)
        loading.check(domain, supports, tractions, opts.swirl, friction)
        if temperatures and opts.temperature != "diffusive":
            raise InputError(
                f"a held T_g on '{temperatures[0].boundary}' needs temperature = 'diffusive' "
                f"(a continuous T_g), not '{opts.temperature}'"
            )
        for held in temperatures:
            domain.tag(held.boundary)
        if gradient_walls and not opts.strain_gradient:
            raise InputError(
                f"a gradient wall on '{gradient_walls[0].boundary}' needs the gradient energies "
                "(strain_gradient = True, --strain-gradient)"
            )
        for wall in gradient_walls:
            domain.tag(wall.boundary)
        if staged and (callable(confinement) or not confinement > 0):
            raise InputError(
                f"a staged problem needs a constant confinement p_c > 0 Pa (the stress its "
                f"cells join at), got {confinement}"
            )
        self.supports, self.tractions, self.v_T = list(supports), list(tractions), v_T

        self._make_spaces()
        lo, hi = domain.bounding_box()
        self.scales = sc = df.Scales.of(initial.u, initial.rho, initial.T_g, material, float(np.max(hi - lo)))
        self.volume0 = domain.volume()
        frame = (msh, self.gdim, sc.length, opts.frame_axes, self.vdim)
        self.frame = LagrangianFrame(*frame) if opts.lagrangian else None

        # --- time and what depends on it --------------------------------------------------
        self.t, self.steps = 0.0, 0
        self.clock = clock = loading.TimeFunctions(msh, g, v_T, opts.T_prescribed, confinement)
        self.gravity, self.confinement = self.clock.gravity, self.clock.confinement
        c = [fem.Constant(msh, default_scalar_type(a)) for a in (1.0, -1.0, 0.0, 1.0)]
        self.bdf = df.BDF(*c)  # a0, a1, a2, dt of the step being taken
        self._a = (1.0, -1.0, 0.0)
        self.stages = staging.Stages(msh, opts.void_viscosity * self.scales.p) if staged else None
        self.bcs = loading.velocity_bcs(self.W.sub(0), domain, self.supports, self.clock)
        held_T = [c for c in temperatures if isinstance(c, HeldTemperature)]
        absorbing = [c for c in temperatures if isinstance(c, AbsorbingWall)]
        if held_T:
            self.bcs += loading.temperature_bcs(self.W.sub(3), domain, held_T, self.clock)

        states = (self.z, self.z_n, self.z_nm1)
        self.weight_factor = self._weight_factor(weight)
        self.rigid_cells = self._rigid_cells(rigid)
        eq = step_equations(
            states,
            domain,
            material,
            sc,
            opts,
            self.bdf,
            clock,
            self.tractions,
            self.stages,
            self.weight_factor,
            absorbing,
            None if rigid is None else (self.rigid_cells, rigid.viscosity),
            friction,
            gradient_walls,
        )
        self.friction_tractions = eq.friction
        self.F_ufl, self.J_ufl, self.dx = eq.F, eq.J, eq.dx
        self.sigma, self.vrate, self.u_ufl, self.rho_ufl, self.T_ufl = eq.sigma, eq.vrate, eq.u, eq.rho, eq.T
        self._set_initial(initial)
        self.solver = NewtonSolver(
            eq.F, eq.J, self.z, self.bcs, opts, self.volume0, self._inverse_scales(), domain, constraints
        )
        body = self.stages.active if self.stages is not None else None  # None: every cell
        pts = self.W.sub(1).collapse()[0].element.interpolation_points  # the strain's nodes
        residual = self.solver.residual_form
        self.observe = Observables(domain, eq, body, pts, self.confinement, self.supports, self.W, residual)
        self.history = StepHistory()  # accepted states, newest first; the next step size
        self.history.restart(self._accepted())
        self.timers = {"assembly+solve": 0.0, "steps": 0}

    # --- set-up ------------------------------------------------------------------------------
    def _make_spaces(self) -> None:
        msh, opts = self.domain.mesh, self.opts
        cell, k = msh.basix_cell(), opts.degree
        m = k - 1
        nc = len(df.COMPONENTS[self.strain_key])
        elements = [
            basix.ufl.element("Lagrange", cell, k, shape=(self.vdim,)),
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
        self.z_n, self.z_nm1 = fem.Function(self.W), fem.Function(self.W)  # the past states
        collapsed = [self.W.sub(i).collapse() for i in range(self.n_fields)]
        self._maps = [np.asarray(m).reshape(-1) for _, m in collapsed]  # sub-field dof -> mixed dof
        self._v = fem.Function(collapsed[0][0], name="velocity")  # velocity()'s copy
        self.n_owned = self.W.dofmap.index_map.size_local

    def _weight_factor(self, weight: Callable[[np.ndarray], np.ndarray] | None) -> Any:
        """1.0, or the DG0 Function of ``weight`` at the cell midpoints (checked: finite, >= 0)."""
        if weight is None:
            return 1.0
        f = fem.Function(fem.functionspace(self.domain.mesh, ("DG", 0)), name="weight_factor")
        f.interpolate(weight)
        values = f.x.array
        bad = self.comm.allreduce(int(np.sum(~np.isfinite(values) | (values < 0))))
        if bad:
            raise InputError(f"weight: {bad} cells with a weight factor that is negative or not finite")
        return f

    def _rigid_cells(self, rigid: RigidInclusion | None) -> fem.Function | None:
        """None, or the DG0 indicator of the inclusion's cells (checked: it holds one or more)."""
        if rigid is None:
            return None
        f = fem.Function(fem.functionspace(self.domain.mesh, ("DG", 0)), name="rigid")
        f.interpolate(lambda x: np.asarray(rigid.inside(x), dtype=float))
        n = f.function_space.dofmap.index_map.size_local
        if self.comm.allreduce(int(np.sum(f.x.array[:n] > 0.5))) == 0:
            raise InputError("rigid inclusion: no cell has its midpoint inside it (a smaller mesh size?)")
        return f

    def _inverse_scales(self) -> np.ndarray:
        """1/scale of each owned dof for Newton's state-update test (elastic strain, density,
        T_g; the velocity does not count)."""
        inv = np.zeros(self.n_owned)
        sc = self.scales
        T_s = max(sc.s / (float(law.b_of_rho(sc.rho, self.mat)) * sc.rho), 1e-6)
        for i, scale in ((1, sc.Delta), (2, sc.rho), (3, T_s)):
            if i < self.n_fields:
                m = self._maps[i]
                inv[m[m < self.n_owned]] = 1.0 / scale
        return inv

    def _set_initial(self, s: UniformState) -> None:
        comps = df.COMPONENTS[self.strain_key]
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
        """Start from the velocity field ``velocity(x)`` (shape (vdim, n)) instead of rest: a
        perturbation such as a standing wave. Only before the first step."""
        self.set_field(0, velocity)

    def set_field(self, i: int, values: Callable[[np.ndarray], np.ndarray] | fem.Function) -> None:
        """Replace the initial sub-field i (0 velocity, 1 elastic strain, 2 density, 3 T_g) by
        ``values(x)`` (or a Function, interpolated): a layered start (the strain's values are
        its components in the order of ``forms.COMPONENTS``, shape (n_components, n)) or
        perturbations of the uniform state (stability checks). Only before the first step."""
        if self.steps:
            raise InputError("set_field: the run has started; change the initial state before the first step")
        if i not in (0, 1, 2, 3) or i >= self.n_fields:
            raise InputError(
                f"set_field: field {i} must be 0 (v), 1 (u), 2 (rho) or 3 (T_g, if it is a field)"
            )
        V, vmap = self.W.sub(i).collapse()
        f = fem.Function(V)
        f.interpolate(values)
        f.x.scatter_forward()
        self.z.x.array[np.asarray(vmap).reshape(-1)] = f.x.array
        self.z.x.scatter_forward()
        self.z_n.x.array[:] = self.z.x.array
        self.z_nm1.x.array[:] = self.z.x.array
        self.history.restart(self._accepted())

    def set_profiles(
        self,
        axis: int,
        s: np.ndarray,
        velocity: np.ndarray | None = None,
        strain: np.ndarray | None = None,
        rho: np.ndarray | None = None,
        T_g: np.ndarray | None = None,
    ) -> None:
        """Start from fields that vary along one ``axis`` only, given at the increasing
        coordinates ``s`` (linear in between): the velocity (n, vdim), the elastic strain
        (n, 3, 3), the density and T_g (n): a layered body (an inclined layer from a closed
        form). Only before the first step."""
        comps = df.COMPONENTS[self.strain_key]
        along = lambda x, f: np.interp(x[axis], s, f)  # noqa: E731
        if strain is not None:
            self.set_field(1, lambda x: np.array([along(x, strain[:, i, j]) for i, j in comps]))
        if rho is not None:
            self.set_field(2, lambda x: along(x, rho))
        if T_g is not None:
            self.set_field(3, lambda x: along(x, T_g))
        if velocity is not None:
            self.set_field(0, lambda x: np.array([along(x, velocity[:, c]) for c in range(self.vdim)]))

    # --- staged bodies -----------------------------------------------------------------------
    @property
    def staged(self) -> bool:
        return self.stages is not None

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

    # --- state access ------------------------------------------------------------------------
    def field_dofs(self, i: int) -> np.ndarray:
        """Local dof indices (owned and ghost) of sub-field i (0 v, 1 u components, 2 rho, 3 T_g)
        in the mixed unknown's array."""
        return self._maps[i]

    def field_array(self, i: int, z: fem.Function | None = None) -> np.ndarray:
        """Owned dof values of sub-field i (0 v, 1 u components, 2 rho, 3 T_g)."""
        m = self._maps[i]
        return (self.z if z is None else z).x.array[m[m < self.n_owned]]

    def non_finite_fields(self) -> list[str]:
        """Names of the sub-fields holding NaN or inf on any rank (collective)."""
        names = ("velocity", "elastic strain", "density", "T_g")
        bits = sum(1 << i for i in range(self.n_fields) if not np.all(np.isfinite(self.field_array(i))))
        bits = self.comm.allreduce(bits, op=MPI.BOR)
        return [names[i] for i in range(self.n_fields) if bits >> i & 1]

    @property
    def unused_petsc_options(self) -> list[str]:
        """The user's PETSc options no solver read (known after the first step)."""
        return self.solver.unused_petsc_options

    def num_dofs(self) -> int:
        return int(self.W.dofmap.index_map.size_global)

    def _accepted(self) -> Accepted:
        x = self.frame.configuration() if self.frame is not None else None
        return Accepted(self.t, self.z.x.array.copy(), x)

    # --- one step ----------------------------------------------------------------------------
    @property
    def order(self) -> int:
        """Order of the next step's scheme (and, until accept(), of the step just taken):
        BDF2 once two accepted states are known, else backward Euler."""
        return 2 if self.opts.scheme == "bdf2" and len(self.history) >= 2 else 1

    def _set_coefficients(self, dt: float) -> None:
        h = self.history
        dt_prev = h[0].t - h[1].t if self.order == 2 else None
        a = bdf.coefficients(dt, dt_prev)
        for const, val in zip((self.bdf.a0, self.bdf.a1, self.bdf.a2, self.bdf.dt), (*a, dt), strict=True):
            const.value = val
        self._a = a

    def _update_time_functions(self, t: float) -> None:
        self.clock.update(t)
        if self.stages is not None:
            self.stages.update(t)

    def velocity(self) -> fem.Function:
        """The current velocity as a Function of its own space (one buffer, overwritten at each
        call: ``z.sub(0).collapse()`` without building a new space every time)."""
        self._v.x.array[:] = self.z.x.array[self._maps[0]]
        return self._v

    def _move_mesh(self, dt: float) -> None:
        if self.frame is not None:
            self.frame.move(self.velocity(), dt, self._a, self.history)

    def advance(self, dt: float) -> StepReport:
        """Try one step of size dt from the last accepted state (undone unless accept())."""
        t1 = self.t + dt
        self._set_coefficients(dt)
        self._update_time_functions(t1)
        h = self.history
        self.z_n.x.array[:] = h[0].z
        if self._a[2] != 0:
            self.z_nm1.x.array[:] = h[1].z
        npred = min(len(h), self.order + 1)
        pts = [(h[k].t, h[k].z) for k in range(npred)]
        pred = bdf.extrapolate(pts, t1) if npred > 1 else h[0].z.copy()
        self.z.x.array[:] = pred
        self._move_mesh(dt)  # predicted end-of-step configuration
        t0 = time.perf_counter()
        out = self.solver.solve()
        self.timers["assembly+solve"] += time.perf_counter() - t0
        its, lits = out.newton, out.linear
        if not out.converged:
            self.restore()
            return StepReport(False, its, lits, None, out.reason, out.reused)
        finite = bool(np.all(np.isfinite(self.z.x.array)))
        if not self.comm.allreduce(finite, op=MPI.LAND):  # every rank takes the same branch
            self.restore()
            self.solver.renew_jacobian()
            return StepReport(False, its, lits, None, "non-finite state", out.reused)
        bad = self._out_of_range()
        if bad:
            self.restore()
            self.solver.renew_jacobian()
            return StepReport(False, its, lits, None, bad, out.reused)
        self._move_mesh(dt)
        err = None
        if npred > 1:
            C = bdf.error_constant(self.order, npred, dt, self.t - self.history[1].t)
            err = C * self.scaled_difference(pred)
        self._dt_try = dt
        return StepReport(True, its, lits, err, "converged", out.reused)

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

    def _global_max(self, a: np.ndarray) -> float:
        return float(self.comm.allreduce(float(a.max()) if len(a) else 0.0, op=MPI.MAX))

    def field_range(self, i: int) -> tuple[float, float]:
        """(min, max) of sub-field i over all ranks (collective)."""
        a = self.field_array(i)
        lo = self.comm.allreduce(float(a.min()) if len(a) else math.inf, op=MPI.MIN)
        hi = self.comm.allreduce(float(a.max()) if len(a) else -math.inf, op=MPI.MAX)
        return float(lo), float(hi)

    def spread(self, i: int) -> float:
        """(max - min)/|mean of the extremes| of sub-field i over all ranks: how far the state is
        from uniform (a homogeneous test should keep this at round-off)."""
        lo, hi = self.field_range(i)
        return float((hi - lo) / max(abs(hi + lo) / 2, 1e-300))

    def accept(self) -> None:
        """Keep the step advance() took."""
        self.t += self._dt_try
        self.steps += 1
        self.history.push(self._accepted())

    def restore(self) -> None:
        """Put the newest accepted state back into the unknowns (and the mesh)."""
        newest = self.history.newest
        self.z.x.array[:] = newest.z
        if self.frame is not None and newest.x is not None:
            self.frame.put(newest.x)

    def continue_from(self, other: DynamicProblem) -> None:
        """Start from another problem's newest accepted state, time and step count: the same
        domain and unknowns, other options (e.g. a run that goes on without inertia). The step
        history starts afresh (one backward-Euler step first)."""
        if other.domain is not self.domain or other.z.x.array.shape != self.z.x.array.shape:
            raise InputError("continue_from needs a problem on the same domain with the same unknowns")
        newest = other.history.newest
        self.t, self.steps = other.t, other.steps
        self.history.restart(
            Accepted(newest.t, newest.z.copy(), None if newest.x is None else newest.x.copy())
        )
        self.restore()

    def settle(self, dt: float) -> StepReport:
        """Consistent initialisation of a quasi-static start: one backward-Euler step of dt,
        kept without an error estimate, the history restarted from it.

        Without inertia the fields must satisfy equilibrium at every instant. A start that is
        not an equilibrium of the discrete equations (a closed-form profile, which ignores the
        gradient energies' stress) jumps to one in its first step, by the same displacement w
        whatever the step's size: the error control cannot resolve that and shrinks the step
        without end. The jump's velocity w/dt heats the grains to T_g ~ eta1 (w/dt)^2 dt/(b rho)
        = eta1 w^2/(b rho dt) [2c-4]: dt should be long enough for that to be negligible (and
        short enough for Newton)."""
        if self.opts.inertia:
            raise InputError("settle: a start with inertia has no jump to settle (it rings instead)")
        if len(self.history) != 1 or self.steps != 0:
            raise InputError("settle: only a start (no step taken yet) is settled")
        rep = self.advance(dt)
        if rep.converged:
            self.accept()
            self.history.restart(self.history.newest)
        return rep

    def undo_last(self) -> None:
        """Forget the last accepted step (the start-up error check of stepping.run)."""
        self.history.drop_newest()
        self.t = self.history.newest.t
        self.steps -= 1
        self.restore()

    # --- observables (see observables.py) ----------------------------------------------------
    def integral(self, expr: Any) -> float:
        """Integral over the current configuration (cached per expression object)."""
        return self.observe.integral(expr)

    def volume(self) -> float:
        """Volume of the body (a staged body: of the cells built so far)."""
        return self.observe.volume()

    def mean(self, expr: Any) -> float:
        """Volume average over the current configuration (all cells, built or not)."""
        return self.observe.mean(expr)

    def mass(self) -> float:
        return self.observe.mass()

    def boundary_measure(self, boundary: str | int) -> float:
        """Length/area of a boundary in the current configuration."""
        return self.observe.boundary_measure(boundary)

    def boundary_integral(self, expr: Any, boundary: str | int) -> float:
        """Integral of expr over a boundary (current configuration; cached per expression)."""
        return self.observe.boundary_integral(expr, boundary)

    def reaction(self, boundary: str | int) -> np.ndarray:
        """Force (N; N/m in plane strain) the boundary's supports exert on the body."""
        return self.observe.reaction(boundary)

    def friction_force(self, boundary: str | int) -> np.ndarray:
        """Force (N; N/m in plane strain) a ``FrictionWall`` exerts on the body: its traction
        integrated over the boundary (the normal part is in ``reaction``)."""
        t_f = self.friction_tractions[boundary]
        return np.array([self.boundary_integral(t_f[i], boundary) for i in range(self.vdim)])

    def nodal_reactions(
        self, boundary: str | int, component: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The supports' nodal forces on ``boundary`` and the nodes' shares of it
        (``Observables.nodal_reactions``)."""
        return self.observe.nodal_reactions(boundary, component)
