"""Static GSH equilibrium (T_g = 0, elastic strain = total strain) by energy minimisation.

    Pi[d] = int w_Delta(eps(d)) dx - lam int rho g.d dx - lam int t.d ds      [2a-1, 2b-2]

is minimised over displacements d (SNES Newton, symmetric Jacobian = Hessian of Pi); how the
minimum is reached (continuation, predictors, the homotopy on failure, diagnosis) lives in
``load_path.py``. This module sets the problem up: spaces, supports and loads, the energy with
its named regularisations, reactions and output fields.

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
from collections.abc import Callable, Sequence
from dataclasses import asdict
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem.petsc import NonlinearProblem, assemble_jacobian, assemble_residual
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem.conditions.boundary import Spring, Support, Traction, fixed, pressure, roller
from gsh_fem.conditions.constraints import Periodic, Slip, build_mpc
from gsh_fem.conditions.contact import CoulombWall, FrictionNodes
from gsh_fem.constants import G
from gsh_fem.errors import InputError
from gsh_fem.fem import solvers
from gsh_fem.fem.assembly import TransformedSystem, dirichlet_dofs
from gsh_fem.fem.domain import Domain
from gsh_fem.fem.pointfields import QuadratureProbe
from gsh_fem.fem.probe import Probe
from gsh_fem.material import law
from gsh_fem.material import ufl_law as forms
from gsh_fem.material.parameters import Material
from gsh_fem.static.continuation import STATUSES, LoadPath, StaticOptions, StaticResult

__all__ = [
    "STATUSES",
    "CoulombWall",
    "Periodic",
    "Slip",
    "StaticOptions",
    "StaticProblem",
    "Spring",
    "StaticResult",
    "Support",
    "Traction",
    "fixed",
    "pressure",
    "roller",
]

Density = float | Callable[[np.ndarray], np.ndarray] | fem.Function


class StaticProblem(LoadPath):
    """Static GSH equilibrium on a Domain. Knows nothing of a particular scene."""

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
        self._args = (density, gravity, supports, tractions, body_force, constraints, walls)  # P1 start
        self.springs = list(springs)
        self._coarse: StaticProblem | None = None
        msh = domain.mesh
        self.comm = msh.comm
        gdim = domain.gdim
        g = tuple(gravity) if gravity is not None else tuple([0.0] * (gdim - 1) + [-G])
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
        for sp in springs:
            domain.tag(sp.boundary)
            if not 0 <= sp.component < gdim:
                raise InputError(
                    f"spring on '{sp.boundary}': component must be in [0, {gdim}), got {sp.component}"
                )
            if not (0 < sp.stiffness < math.inf):
                raise InputError(
                    f"spring on '{sp.boundary}': stiffness = {sp.stiffness!r} must be "
                    "a positive finite number (Pa/m)"
                )
        for t in tractions:
            domain.tag(t.boundary)
            if t.vector is not None and len(t.vector) != gdim:
                raise InputError(f"traction on '{t.boundary}' needs {gdim} components")
        if not supports:
            raise InputError("a static problem needs at least one support (rigid-body motion)")
        if any(w.limited_by_grains for w in walls) and not (
            material.C_over_B == material.D1 == material.D2 == material.D3 == 0
        ):
            raise InputError(
                "walls limited by the grains need the Drucker-Prager energy (C_over_B = D1 = D2 "
                "= D3 = 0): their friction cap uses its yield cone"
            )

        self.V = fem.functionspace(msh, ("Lagrange", self.opts.degree, (gdim,)))
        self.disp = fem.Function(self.V, name="displacement")
        self.rho, self._rho_range = self._density(density)
        self._check_density()

        # constants that continuation and scaling change without recompiling
        self.load = fem.Constant(msh, PETSc.ScalarType(1.0))
        self.gravity = fem.Constant(msh, np.array(g, dtype=PETSc.ScalarType))
        rho_mean = self._mean(self.rho)
        self.B_ref = float(law.B_of_rho(rho_mean, material))
        B = (
            forms.B_field(self.rho, material)
            if isinstance(self.rho, fem.Function)
            else fem.Constant(msh, PETSc.ScalarType(law.B_of_rho(self.rho, material)))
        )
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
        active = 1.0
        if staged:  # construction in stages: cells join stress-free on the deformed body
            self.active = fem.Function(fem.functionspace(msh, ("DG", 0)), name="active")
            self.active.x.array[:] = 1.0
            k0 = max(self.opts.degree - 1, 0)
            self.eps0 = fem.Function(fem.functionspace(msh, ("DG", k0, (3, 3))), name="strain_at_birth")
            self.strain = self.strain - self.eps0  # elastic strain of each cell since it joined
            active = self.active
        dxq = ufl.dx(domain=msh, metadata={"quadrature_degree": self.opts.qdeg})
        ds = ufl.Measure("ds", domain=msh, subdomain_data=domain.facet_tags)
        self.plastic = self.opts.yield_treatment == "plastic"
        w = active * forms.elastic_energy(
            self.strain, B, material, delta, self.plastic
        ) + self.floor * forms.linear_energy(self.strain, K_ref, G_ref)
        work = self.load * active * self.rho * ufl.dot(self.gravity, self.disp) * ufl.dx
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
        self._spring_ds = ds
        # elastic supports: 1/2 k u_c^2 on their boundary (also the predictor's, via its Hessian)
        terms = [
            0.5 * sp.stiffness * self.disp[sp.component] ** 2 * ds(domain.tag(sp.boundary))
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
        self._build_snes(F, J, constraints, walls)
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
            p = max(p, abs(t.pressure), float(np.linalg.norm(t.vector)) if t.vector else 0.0)
        if p > 0:
            return p, (p / self.B_ref) ** (2.0 / 3.0)
        D = self._max_prescribed() / float(np.max(hi - lo))
        return self.B_ref * D**1.5, D

    def _build_snes(self, F: Any, J: Any, constraints: Sequence, walls: Sequence) -> None:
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
        self._prefix = solvers.unique_prefix("gsh_static")
        opts, extra = solvers.stage_user_options(self._prefix, opts, self.opts.petsc_options)
        self.problem = NonlinearProblem(
            F, self.disp, bcs=self.bcs, petsc_options_prefix=self._prefix, petsc_options=opts
        )
        self.unused_petsc_options = solvers.report_unused(self._prefix, extra, self.comm)
        solvers.clear_options(self._prefix, {**opts, **extra})
        snes = self.problem.solver
        self.problem.A.setOption(PETSc.Mat.Option.SYMMETRIC, symmetric)
        fixed = dirichlet_dofs(self.bcs)
        self.mpc = build_mpc(self.V, self.domain, constraints, fixed)
        self.friction = FrictionNodes(self.V, self.domain, walls, fixed) if walls else None
        self.system = None
        if self.mpc is not None or self.friction is not None:
            self.system = TransformedSystem(
                self.problem.F,
                self.problem.J,
                self.disp,
                self.bcs,
                self.problem.A,
                self.problem.b,
                self.mpc,
                self.friction,
            )
            matrix, res_fn, jac_fn = self.system.matrix(), self.system.residual, self.system.jacobian
            matrix.setOption(PETSc.Mat.Option.SYMMETRIC, symmetric)
        else:
            fctx = {"u": self.disp, "residual": self.problem.F, "jacobian": self.problem.J, "bcs": self.bcs}
            jctx = {"u": self.disp, "jacobian": self.problem.J, "preconditioner": None, "bcs": self.bcs}
            matrix = self.problem.A

            def res_fn(s, x, b):
                assemble_residual(s, x, b, **fctx)

            def jac_fn(s, x, A, P):
                assemble_jacobian(s, x, A, P, **jctx)

        if self.opts.linear_solver == "iterative":
            matrix.setNearNullSpace(solvers.rigid_body_modes(self.V))

        def residual(s, x, b):
            t0 = time.perf_counter()
            res_fn(s, x, b)
            self._timers["assembly"] += time.perf_counter() - t0

        def jacobian(s, x, A, P):
            t0 = time.perf_counter()
            jac_fn(s, x, A, P)
            self._timers["assembly"] += time.perf_counter() - t0

        snes.setFunction(residual, self.problem.b)
        snes.setJacobian(jacobian, matrix, None)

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

    # --- derived fields -------------------------------------------------------------------

    def stress(self) -> Any:
        """UFL elastic stress pi (compression positive), including the floor's part."""
        e = self.strain
        floor = self.K_ref * ufl.tr(e) * ufl.Identity(3) + 2 * self.G_ref * ufl.dev(e)
        return forms.elastic_stress(e, self.B, self.mat, self._delta_ufl, self.plastic) - self.floor * floor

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
        if not hasattr(self, "_wall_sigma"):
            msh, k = self.domain.mesh, max(self.opts.degree - 1, 0)
            f = fem.Function(fem.functionspace(msh, ("DG", k, (3, 3))))
            expr = fem.Expression(self.stress(), f.function_space.element.interpolation_points)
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
        e = forms.strain_tensor(self.disp)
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
        if self._coarse is not None:  # the P1 start knows nothing of stages
            self._coarse = None
        self.opts.degree_sequencing = False

    def reaction(self, boundary: str | int) -> np.ndarray:
        """Force (N, or N/m in plane strain) the boundary exerts on the body, from the residual
        at the dofs it holds: exactly consistent with the discrete equilibrium, so a column's
        base reaction equals its weight to solver tolerance. Held dofs are those of its supports
        and, on slip or Coulomb walls, every dof of its nodes not held by another support (the
        normal reaction and the friction force)."""
        b = fem.petsc.assemble_vector(self.problem.F)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        arr = b.getArray(readonly=True)
        fdim = self.domain.mesh.topology.dim - 1
        tag = self.domain.tag(boundary)
        facets = self.domain.facets(boundary)
        gdim, bs = self.domain.gdim, self.V.dofmap.index_map_bs
        n_owned = self.V.dofmap.index_map.size_local * bs
        held: set[int] = set()
        claimed: set[int] = set()  # a dof held by two supports counts for the first one only
        for sup in self.supports:
            sf = self.domain.facets(sup.boundary)
            for c in sup.components if sup.components is not None else range(gdim):
                d = fem.locate_dofs_topological(self.V.sub(c), fdim, sf)
                d = set(d[d < n_owned].tolist()) - claimed
                if self.domain.tag(sup.boundary) == tag:
                    held.update(d)
                claimed.update(d)
        _, _, _, _, _, constraints, walls = self._args
        if any(
            self.domain.tag(c.boundary) == tag
            for c in list(constraints) + list(walls)
            if hasattr(c, "boundary")
        ):
            nodes = fem.locate_dofs_topological(self.V, fdim, facets)
            held.update(
                k
                for node in nodes
                for k in range(node * bs, node * bs + bs)
                if k < n_owned and k not in claimed
            )
        out = np.zeros(gdim)
        for k in held:
            out[k % bs] += arr[k]
        b.destroy()
        for sp in self.springs:  # an elastic support pushes with -k u_c
            if self.domain.tag(sp.boundary) == tag:
                f = fem.form(-sp.stiffness * self.disp[sp.component] * self._spring_ds(tag))
                out[sp.component] += fem.assemble_scalar(f)
        self.comm.Allreduce(MPI.IN_PLACE, out, op=MPI.SUM)
        return out

    def fields(self) -> dict[str, fem.Function]:
        """Output fields: displacement; stress pi, P = tr(pi)/3, pi_s = |dev pi| and Delta in
        DG(k-1) (exact for the strain, nodal for the stress); Y and min Delta per cell (DG0,
        from the quadrature points, so they match the reported yield/tension)."""
        msh, k = self.domain.mesh, max(self.opts.degree - 1, 0)
        pi = self.stress()
        P = ufl.tr(pi) / 3
        exprs = {
            "stress": pi,
            "P": P,
            "pi_s": ufl.sqrt(ufl.inner(ufl.dev(pi), ufl.dev(pi))),
            "Delta": -ufl.tr(self.strain),
        }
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
            f.x.array[self.probe.cells] = vals
            f.x.scatter_forward()
            out[name] = f
        return out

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
            "solver": solvers.solver_summary(self.problem.solver),
        }
