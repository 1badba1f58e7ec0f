"""What a scene measures on a DynamicProblem: integrals and means over the current
configuration, boundary lengths and integrals, support reactions, the elastic strain at its
nodes. ``DynamicProblem.observe`` is one; it is given what it reads and changes nothing.

Compiled forms are cached per expression object (keep an expression to evaluate it again
cheaply) and per boundary.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import default_scalar_type, fem
from dolfinx.fem.petsc import assemble_vector
from mpi4py import MPI
from petsc4py import PETSc

from gsh_fem.conditions.boundary import Support
from gsh_fem.dynamic.residual import StepEquations
from gsh_fem.fem.domain import Domain


class Observables:
    """Measures of the body on ``domain``.

    ``equations`` give the volume measure, rho, the 3x3 elastic strain and the momentum rows'
    factor; ``body`` is the UFL indicator of the built body (a staged body's ``active``; None:
    every cell); ``strain_points`` the reference points of the strain's nodes; ``confinement``
    the Constant p_c; ``supports`` and ``mixed`` (the mixed space, its first sub-space the velocity)
    say which dofs reactions sum, in the compiled ``residual``."""

    def __init__(
        self,
        domain: Domain,
        equations: StepEquations,
        body: Any,
        strain_points: np.ndarray,
        confinement: fem.Constant,
        supports: Sequence[Support],
        mixed: fem.FunctionSpace,
        residual: fem.Form,
    ):
        self.domain, self.comm, self.gdim = domain, domain.mesh.comm, domain.gdim
        self.mixed, velocity = mixed, mixed.sub(0)
        self.vdim = velocity.num_sub_spaces  # gdim, or 3 with swirl (the hoop component)
        self.one = fem.Constant(domain.mesh, default_scalar_type(1.0))
        self.dx, self.momentum_scale = equations.dx, equations.momentum_scale
        self.body = self.one if body is None else body  # integrates to the body's volume
        self.confinement, self.supports = confinement, list(supports)
        self.velocity, self.residual = velocity, residual
        self.n_owned = velocity.dofmap.index_map.size_local  # the mixed space's owned dofs
        self._mass = self.body * equations.rho
        self._strain = (equations.u, equations.rho, strain_points)
        self._forms: dict[Any, Any] = {}

    def _sum(self, form: fem.Form) -> float:
        return float(self.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM))

    def _ds(self) -> Any:
        return self.domain.ds()

    def integral(self, expr: Any) -> float:
        """Integral over the current configuration (the compiled form is cached per expression
        object: keep the expression to evaluate it again cheaply)."""
        key = id(expr)
        if key not in self._forms:
            self._forms[key] = (expr, fem.form(expr * self.dx))
        return self._sum(self._forms[key][1])

    def volume(self) -> float:
        """Volume of the body (a staged body: of the cells built so far)."""
        return self.integral(self.body)

    def mean(self, expr: Any) -> float:
        """Volume average over the current configuration (all cells, built or not)."""
        return self.integral(expr) / self.integral(self.one)

    def mass(self) -> float:
        """Mass of the body (kg; kg/m in plane strain)."""
        return self.integral(self._mass)

    def boundary_measure(self, boundary: str | int) -> float:
        """Length/area of a boundary in the current configuration."""
        tag = self.domain.tag(boundary)
        key = ("ds", tag)
        if key not in self._forms:
            self._forms[key] = (None, fem.form(self.one * self._ds()(tag)))
        return self._sum(self._forms[key][1])

    def boundary_integral(self, expr: Any, boundary: str | int) -> float:
        """Integral of expr over a boundary (current configuration; cached per expression)."""
        tag = self.domain.tag(boundary)
        key = ("dsi", id(expr), tag)
        if key not in self._forms:
            self._forms[key] = (expr, fem.form(expr * self._ds()(tag)))
        return self._sum(self._forms[key][1])

    def reaction(self, boundary: str | int) -> np.ndarray:
        """Force (N; N/m in plane strain) the boundary's supports exert on the body: the
        residual at the velocity dofs they hold (consistent with the discrete balance), plus
        the confinement's share on them."""
        b = assemble_vector(self.residual)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type]
        arr = b.getArray(readonly=True)
        out = np.zeros(self.vdim)
        for c, dofs in self.held_dofs(self.domain.tag(boundary)):
            out[c] += arr[dofs].sum()
        b.destroy()
        self.comm.Allreduce(MPI.IN_PLACE, out, op=MPI.SUM)
        return out / self.momentum_scale + self.confinement_on(boundary)

    def nodal_reactions(
        self, boundary: str | int, component: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The supports' force on the body along ``component`` at each node they hold on
        ``boundary`` (``reaction``'s, node by node, with the confinement's share,
        ``confinement_on``), and the node's share int phi_i ds of the boundary (weighted by 2
        pi r when axisymmetric): the forces sum to the reaction exactly, whatever the cell
        values of the stress do next to the boundary, and force over share is the node's
        traction. (A P2 vertex of a triangle face has no share: int phi_i = 0 there, so
        only groups of nodes have a traction in 3D with P2.) (coordinates (m, gdim), forces
        (m,), shares (m,)) of every rank's nodes, on every rank, by x."""
        tag = self.domain.tag(boundary)
        key = ("share", tag, component)
        if key not in self._forms:
            W = self.mixed
            test = ufl.split(ufl.TestFunction(W))[0][component]
            Vc, collapsed = self.velocity.sub(component).collapse()
            to_mixed = np.asarray(collapsed).reshape(-1)  # collapsed dof -> mixed dof
            where = np.full(W.dofmap.index_map.size_local * W.dofmap.index_map_bs, -1)
            owned = to_mixed < len(where)
            where[to_mixed[owned]] = np.nonzero(owned)[0]
            ds, n = self._ds()(tag), ufl.FacetNormal(self.domain.mesh)
            share = fem.form(test * ds)
            confined = fem.form(-self.confinement * self.body * n[component] * test * ds)
            self._forms[key] = (None, (share, confined, Vc.tabulate_dof_coordinates(), where))
        share_form, confined, coords, where = self._forms[key][1]
        dofs = np.concatenate([d for c, d in self.held_dofs(tag) if c == component] or [np.zeros(0, int)])
        arrays = []
        for form in (self.residual, share_form, confined):
            b = assemble_vector(form)
            b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type]
            arrays.append(b.getArray(readonly=True)[dofs].copy())
            b.destroy()
        force, share, confinement = arrays
        x = coords[where[dofs], : self.gdim]
        f = force / self.momentum_scale + confinement
        xs, fs = np.concatenate(self.comm.allgather(x)), np.concatenate(self.comm.allgather(f))
        ss = np.concatenate(self.comm.allgather(share))
        order = np.argsort(xs[:, 0], kind="stable")
        return xs[order], fs[order], ss[order]

    def confinement_on(self, boundary: str | int) -> np.ndarray:
        """The confinement's volume term also acts on supported boundaries (where it does no
        work): the supports' true force is the residual's plus -p_c times the built part of the
        boundary's outward normal."""
        if self.confinement.value == 0.0:
            return np.zeros(self.vdim)
        tag = self.domain.tag(boundary)
        key = ("confinement", tag)
        if key not in self._forms:
            ds, n = self._ds(), ufl.FacetNormal(self.domain.mesh)
            self._forms[key] = (
                None,
                [fem.form(-self.confinement * self.body * n[i] * ds(tag)) for i in range(self.gdim)],
            )
        return np.array([self._sum(f) for f in self._forms[key][1]] + [0.0] * (self.vdim - self.gdim))

    def held_dofs(self, tag: int) -> list[tuple[int, np.ndarray]]:
        """(component, owned velocity dofs) the supports on boundary ``tag`` hold (a dof held
        by two supports counts for the first)."""
        if ("held", tag) not in self._forms:
            fdim = self.domain.mesh.topology.dim - 1
            claimed: set[int] = set()
            held = []
            for s in self.supports:
                comps = s.components if s.components is not None else tuple(range(self.vdim))
                for c in comps:
                    d = fem.locate_dofs_topological(
                        self.velocity.sub(c), fdim, self.domain.facets(s.boundary)
                    )
                    new = set(d[d < self.n_owned].tolist()) - claimed
                    claimed |= new
                    if self.domain.tag(s.boundary) == tag:
                        held.append((c, np.array(sorted(new), dtype=np.int64)))
            self._forms[("held", tag)] = (None, held)
        held_dofs: list[tuple[int, np.ndarray]] = self._forms[("held", tag)][1]
        return held_dofs

    def strain_at_nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """(elastic strain (n, 3, 3), density (n,)) at the nodes of the strain's DG space in the
        owned cells (point values: the strain dofs)."""
        if "strain" not in self._forms:  # one compiled expression: the nine components and rho
            strain, rho, pts = self._strain
            both = ufl.as_vector([strain[i, j] for i in range(3) for j in range(3)] + [rho])
            self._forms["strain"] = (None, fem.Expression(both, pts))
        expr = self._forms["strain"][1]
        msh = self.domain.mesh
        cells = np.arange(msh.topology.index_map(msh.topology.dim).size_local, dtype=np.int32)
        values = expr.eval(msh, cells).reshape(-1, 10)
        return values[:, :9].reshape(-1, 3, 3), values[:, 9].copy()
