"""The residual of one time step of a DynamicProblem, assembled from the pieces of forms.py.

Tested with (w, q, r, theta) it is: momentum (equilibrium with the total stress, the confinement,
gravity, tractions; inertia optionally) by p_scale/length, the elastic strain equations by
Delta_scale, mass by rho_scale, entropy (with heat conduction when T_g is diffusive) by s_scale:
dimensionless per unit volume, so one Newton tolerance fits all. A staged body (staging.py)
freezes the cells not yet built and gives them a faint viscous filler and no weight.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import ufl
from dolfinx import default_scalar_type, fem

from gsh_fem.conditions.boundary import AbsorbingWall, FrictionWall, GradientWall, Traction
from gsh_fem.dynamic import forms as df
from gsh_fem.dynamic.loading import TimeFunctions, friction_traction, traction_work
from gsh_fem.dynamic.options import DynamicOptions
from gsh_fem.dynamic.staging import Stages
from gsh_fem.fem import geometry, material_constants
from gsh_fem.fem import strain_gradient as sg
from gsh_fem.fem.domain import Domain
from gsh_fem.material import law
from gsh_fem.material.parameters import Material


@dataclass
class StepEquations:
    """The residual F, its exact Jacobian J, the volume measure, and the UFL fields of the
    unknown z: total stress, velocity gradient (3x3), elastic strain (3x3), rho and T_g."""

    F: Any
    J: Any
    dx: Any
    sigma: Any
    vrate: Any
    u: Any
    rho: Any
    T: Any
    momentum_scale: float  # factor of the momentum rows (length / p_scale)
    friction: dict  # boundary -> the friction wall's traction on the grains (UFL vector)


def split(z: fem.Function, key: int, T_prescribed: Any) -> tuple[Any, Any, Any, Any, Any]:
    """(v, u (3x3), strain components, rho, T_g) of a mixed state (strain components
    ``forms.COMPONENTS[key]``); T_g is ``T_prescribed`` when the space has no T_g field."""
    parts = ufl.split(z)
    v, c, rho = parts[0], parts[1], parts[2]
    T = parts[3] if len(parts) == 4 else T_prescribed
    return v, df.strain_from_components(c, key), c, rho, T


def strain_key(domain: Domain, opts: DynamicOptions) -> int:
    """Which strain components a problem carries (``forms.COMPONENTS``): 3 (all six) in 3D and
    with swirl, 2 (plane strain and axisymmetric: u_33 is the hoop strain) otherwise."""
    return 3 if opts.swirl else domain.gdim


def step_equations(
    states: tuple[fem.Function, fem.Function, fem.Function],
    domain: Domain,
    mat: Material,
    scales: df.Scales,
    opts: DynamicOptions,
    bdf: df.BDF,
    clock: TimeFunctions,
    tractions: Sequence[Traction],
    stages: Stages | None,
    weight_factor: Any = 1.0,
    absorbing: Sequence[AbsorbingWall] = (),
    rigid: tuple[Any, float] | None = None,
    friction: Sequence[FrictionWall] = (),
    gradient_walls: Sequence[GradientWall] = (),
) -> StepEquations:
    """The residual of a step from z_n (and z_nm1) to z, ``states`` = (z, z_n, z_nm1), for
    the BDF coefficients ``bdf`` (see the module docstring); ``weight_factor`` multiplies the
    grains' weight rho g (a heavier or lighter intruder); ``absorbing``: walls that take up
    T_g in proportion to it (diffusive T_g); ``rigid``: (indicator, eta) of a rigid inclusion
    (``conditions.inclusion``), the viscous stress -2 eta D(v) where the indicator is 1;
    ``friction``: walls along which the grains slip with Coulomb friction (their tractions are
    ``StepEquations.friction``, by boundary); ``gradient_walls``: the double tractions of the
    gradient energies (``GradientWall``; elsewhere none)."""
    z, z_n, z_nm1 = states
    key = strain_key(domain, opts)
    # the forms read the material's numbers as Constants (another material reuses the compiled
    # forms, fem/material_constants.py); Python decisions read the material itself
    material, mat = mat, material_constants.constants(mat, domain.mesh)
    # the scales enter as Constants: another pressure or size reuses the compiled forms
    c_ = lambda x: fem.Constant(domain.mesh, default_scalar_type(x))  # noqa: E731
    Delta_s, rho_s, s_s = c_(scales.Delta), c_(scales.rho), c_(scales.s)
    contact = c_(opts.contact_strain * scales.Delta) if opts.contact_strain > 0 else 0.0
    v, u, c, rho, T = split(z, key, clock.T_prescribed)
    v_n, _, c_n, rho_n, T_n = split(z_n, key, clock.T_prescribed)
    v_m, _, c_m, rho_m, T_m = split(z_nm1, key, clock.T_prescribed)
    gravity = geometry.padded(clock.gravity, v.ufl_shape[0])
    tests = ufl.TestFunctions(z.function_space)
    w, q, r = tests[0], tests[1], tests[2]
    qdeg = opts.quadrature_degree or max(2 * opts.degree, 2) + int(domain.axisymmetric)  # + the weight r
    dx, ds = domain.dx(qdeg), domain.ds()  # weighted by 2 pi r when axisymmetric
    Dt = bdf.Dt
    vrate = domain.strain(v)
    plastic = opts.yield_treatment == "plastic"
    sigma = df.total_stress(u, rho, T, vrate, mat, contact, plastic)

    # a confining pressure p_c on the body's whole boundary, written by the divergence
    # theorem as the volume term p_c div w: it then follows a staged body's changing free
    # surface (where supports hold the normal velocity it does no work)
    body = sigma - clock.confinement * ufl.Identity(3)
    # staged: cells not yet built have a frozen state, a faint viscous filler and no mass
    built, weight = (
        (stages.active, stages.weight * weight_factor) if stages is not None else (1.0, weight_factor)
    )
    if stages is not None:
        body = built * body - (1 - built) * stages.void_eta * vrate
    if rigid is not None:
        chi, eta = rigid
        body = body - 2 * c_(eta) * chi * vrate
    mom = -domain.virtual_work(body, w) * dx - weight * rho * ufl.dot(gravity, w) * dx
    if opts.strain_gradient:
        # the gradient energies' work in a virtual displacement w, whose strain is eps(w) and
        # whose density change is -rho div w: the strain energy [GSE3] through (1 - alpha)
        # pi_g (softened as pi is), the density energy (if the material has one) unsoftened
        delta = contact
        dS, grad = domain.dS(qdeg), domain.gradient  # weighted, with the hoop part when axisymmetric
        penalty = opts.gradient_penalty
        K, dK = sg.stiffness_and_slope(u, rho, mat, delta)
        q_u = built * (1 - law.softening(rho, df.positive(T), mat)[0]) * domain.strain(w)
        mom += sg.gradient_work(u, q_u, K, sg.strain_direction(dK, q_u), dx, dS, penalty, grad)
        if material.density_gradient > 0:
            K_r, dK_r = sg.density_stiffness_and_slope(u, rho, mat, delta)
            q_r = -built * rho * ufl.tr(domain.strain(w))
            mom += sg.gradient_work(rho, q_r, K_r, dK_r * q_r, dx, dS, penalty, grad)
        for held in gradient_walls:
            # a held normal gradient G = n.grad u: the boundary term -int K_g G : q ds of
            # int pi_g : q = -int K_g grad u : grad q + int K_g (n.grad u) : q ds
            ds_w = ds(domain.tag(held.boundary))
            G_u = ufl.as_matrix([[clock.constant(e) for e in row] for row in held.strain_gradient])
            mom -= K * ufl.inner(G_u, q_u) * ds_w
            if material.density_gradient > 0:
                mom -= K_r * clock.constant(held.density_gradient) * q_r * ds_w
    if opts.inertia:
        # with swirl the acceleration has the centripetal and Coriolis terms of the turning
        # basis (geometry.hoop_acceleration), taken at the new velocity
        accel, turning = Dt(v, v_n, v_m), domain.hoop_acceleration(v)
        mom += built * rho * ufl.dot(accel if turning is None else accel + turning, w) * dx
    if tractions:
        mom -= traction_work(tractions, domain, w, ds, clock)
    walls = {f.boundary: friction_traction(f, sigma, v, domain, clock) for f in friction}
    for boundary, t_f in walls.items():
        mom -= ufl.dot(t_f, w) * ds(domain.tag(boundary))
    momentum_scale = scales.length / scales.p
    F = c_(momentum_scale) * mom
    rhs = built * df.strain_rate_rhs(u, rho, T, vrate, mat)
    comps = df.COMPONENTS[key]
    F += sum((Dt(c[k], c_n[k], c_m[k]) - rhs[i, j]) * q[k] for k, (i, j) in enumerate(comps)) / Delta_s * dx
    F += (Dt(rho, rho_n, rho_m) + built * rho * ufl.tr(vrate)) * r / rho_s * dx
    if len(tests) == 4:
        th = tests[3]
        s = lambda rr, TT: df.entropy(rr, TT, mat)  # noqa: E731
        s_rhs = built * df.entropy_rhs(rho, T, vrate, clock.v_T, mat)
        # cells not yet built keep their T_g (a frozen share of void_capacity of their heat
        # capacity, so that a vertex on the body's surface follows the body's cells)
        cap = built + (1 - built) * opts.void_capacity if stages is not None else 1.0
        F += (cap * Dt(s(rho, T), s(rho_n, T_n), s(rho_m, T_m)) - s_rhs) * th / s_s * dx
        if opts.temperature == "diffusive":
            kappa = law.conductivity(rho, df.positive(T), mat)
            F += built * kappa * ufl.dot(ufl.grad(T), ufl.grad(th)) / s_s * dx
            for wall in absorbing:  # the flux kappa T_g / length out through the wall
                F += kappa * T / c_(wall.length) * th / s_s * ds(domain.tag(wall.boundary))
    J = ufl.derivative(F, z)
    return StepEquations(F, J, dx, sigma, vrate, u, rho, T, momentum_scale, walls)
