"""What drives a DynamicProblem in time: prescribed velocities (``Support``), tractions
(``Traction``), walls with friction (``FrictionWall``), gravity, the agitation v_T, a
prescribed T_g and the confinement p_c.

Every entry is a number or a function of time t; each becomes a dolfinx Constant that
``TimeFunctions.update(t)`` sets before a step, so the compiled forms never change.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import default_scalar_type, fem
from dolfinx.mesh import Mesh

from gsh_fem.conditions.boundary import FrictionWall, HeldTemperature, Support, Traction, check_dynamic
from gsh_fem.dynamic.options import Value, value_at
from gsh_fem.errors import InputError
from gsh_fem.fem import geometry
from gsh_fem.fem.domain import Domain


def check(
    domain: Domain,
    supports: Sequence[Support],
    tractions: Sequence[Traction],
    swirl: bool = False,
    friction: Sequence[FrictionWall] = (),
) -> None:
    """InputError naming the boundary of a support, traction or friction wall a dynamic problem
    cannot take (``swirl``: the velocity has a third, hoop component)."""
    vdim = domain.gdim + int(swirl)
    check_dynamic(supports)
    for s in supports:
        domain.tag(s.boundary)
        comps = s.components if s.components is not None else tuple(range(vdim))
        if not all(0 <= c < vdim for c in comps):
            raise InputError(f"velocity on '{s.boundary}': components must be in [0, {vdim})")
        if isinstance(s.value, tuple) and len(s.value) != len(comps):
            raise InputError(f"velocity on '{s.boundary}': one value per component needed")
    for t in tractions:
        domain.tag(t.boundary)
        if t.vector is not None and len(t.vector) != vdim:
            raise InputError(f"traction on '{t.boundary}' needs {vdim} vector components")
    for f in friction:
        domain.tag(f.boundary)
        if f.velocity is not None and len(f.velocity) != vdim:
            raise InputError(f"friction wall on '{f.boundary}': its velocity needs {vdim} components")
        held = [s for s in supports if s.boundary == f.boundary]
        if not held or any(s.components is None or len(s.components) == vdim for s in held):
            raise InputError(
                f"friction wall on '{f.boundary}': hold its normal velocity, and only that, by a "
                "Support (e.g. Support(boundary, (normal component,)))"
            )
    if domain.axisymmetric:
        geometry.check_axisymmetric_loads(None, tractions, swirl)


class TimeFunctions:
    """The Constants of every time-dependent coefficient, with the values (numbers or functions
    of t) they take: ``update(t)`` sets them all."""

    def __init__(
        self, mesh: Mesh, gravity: Sequence[Value], v_T: Value, T_prescribed: Value, confinement: Value
    ):
        self.mesh = mesh
        self._pairs: list[tuple[fem.Constant, Value]] = []
        self.v_T = self.constant(v_T)
        self.T_prescribed = self.constant(T_prescribed)
        self._gravity_values = tuple(gravity)  # each a number or a function of time (a ramp)
        self.gravity = fem.Constant(
            mesh, np.array([value_at(g, 0.0) for g in self._gravity_values], dtype=default_scalar_type)
        )
        self.confinement = self.constant(confinement)

    def constant(self, value: Value) -> fem.Constant:
        """A Constant holding ``value`` (at t = 0 now; at t after update(t))."""
        const = fem.Constant(self.mesh, default_scalar_type(value_at(value, 0.0)))
        self._pairs.append((const, value))
        return const

    def update(self, t: float) -> None:
        for const, value in self._pairs:
            const.value = np.asarray(value_at(value, t))
        self.gravity.value[:] = [value_at(g, t) for g in self._gravity_values]


def velocity_bcs(
    V: fem.FunctionSpace, domain: Domain, supports: Sequence[Support], clock: TimeFunctions
) -> list[fem.DirichletBC]:
    """Dirichlet conditions on the velocity sub-space V (of the mixed space), one per held
    component, each value a Constant of ``clock``."""
    fdim = domain.mesh.topology.dim - 1
    bcs = []
    for s in supports:
        comps = s.components if s.components is not None else tuple(range(V.num_sub_spaces))
        vals = s.value if isinstance(s.value, tuple) else (0.0,) * len(comps)
        facets = domain.facets(s.boundary)
        for c, val in zip(comps, vals, strict=True):
            const = clock.constant(val)
            dofs = fem.locate_dofs_topological(V.sub(c), fdim, facets)
            bcs.append(fem.dirichletbc(const, dofs, V.sub(c)))
    if domain.axisymmetric:  # v_r = 0 on the axis (geometry.axis_facets)
        dofs = fem.locate_dofs_topological(V.sub(0), fdim, geometry.axis_facets(domain.mesh))
        bcs.append(fem.dirichletbc(clock.constant(0.0), dofs, V.sub(0)))
    return bcs


def temperature_bcs(
    T: fem.FunctionSpace, domain: Domain, held: Sequence[HeldTemperature], clock: TimeFunctions
) -> list[fem.DirichletBC]:
    """Dirichlet conditions on the (continuous) T_g sub-space T of the mixed space."""
    fdim = domain.mesh.topology.dim - 1
    return [
        fem.dirichletbc(
            clock.constant(h.value), fem.locate_dofs_topological(T, fdim, domain.facets(h.boundary)), T
        )
        for h in held
    ]


def traction_work(
    tractions: Sequence[Traction], domain: Domain, w: Any, ds: Any, clock: TimeFunctions
) -> Any:
    """sum over the tractions of the integral of t . w on their boundaries (t = -p n + vector),
    or 0 without tractions."""
    n = geometry.padded(ufl.FacetNormal(domain.mesh), w.ufl_shape[0])  # swirl: no hoop normal
    work: Any = 0
    for tr in tractions:
        tvec = -clock.constant(tr.pressure) * n
        if tr.vector is not None:
            tvec = tvec + ufl.as_vector([clock.constant(e) for e in tr.vector])
        work = work + ufl.dot(tvec, w) * ds(domain.tag(tr.boundary))
    return work


def friction_traction(wall: FrictionWall, sigma: Any, v: Any, domain: Domain, clock: TimeFunctions) -> Any:
    """The traction t = -mu sigma_n s / sqrt(|s|^2 + s0^2) of a ``FrictionWall`` on the grains
    (a UFL vector of the velocity's components): sigma_n = max(n.sigma.n, 0) from the grains'
    total stress (3x3, compression positive), s the tangential part of v minus the wall's
    velocity."""
    vdim = v.ufl_shape[0]
    n = ufl.FacetNormal(domain.mesh)
    n3, nv = geometry.padded(n, 3), geometry.padded(n, vdim)
    V = ufl.as_vector([clock.constant(e) for e in wall.velocity]) if wall.velocity else ufl.zero(vdim)
    rel = v - V
    s = rel - ufl.dot(rel, nv) * nv
    sigma_n = ufl.max_value(ufl.dot(n3, ufl.dot(sigma, n3)), 0)
    s0 = fem.Constant(domain.mesh, default_scalar_type(wall.slip_speed))
    mu = fem.Constant(domain.mesh, default_scalar_type(wall.mu))
    return -mu * sigma_n * s / ufl.sqrt(ufl.dot(s, s) + s0**2)
