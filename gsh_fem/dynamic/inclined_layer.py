"""A granular layer on a rough plane tilted by theta(t): the problem and its starting states.

Coordinates: x down the slope, y normal to the plane (z across the slope in 3D). The layer is
periodic along x (and z: a thin 3D slab), two cells along the slope, ``ny`` across; its mesh
follows the grains normal to the plane only (``DynamicOptions.frame_axes = (1,)``). The free
surface carries the weight of a thin layer of grains as a traction that follows the slope with
gravity, so that tau / sigma_yy = tan theta at every depth of a uniform layer (GSH has no
steady shear at zero pressure). ``Slope`` is the angle's schedule: ramps and holds, extended
while a run goes (a layer tilted back, held until it stops, tilted up again).

Starting states: built in one go at rest (``start_at_rest``: uniaxial strain plus shear, the
static solver's state, ``closed_forms.layer_strain_at_rest``), the local rheology's steady flow
(``start_flowing``), or built by the GSH dynamics (``fill``: gravity ramped up on grains poured
isotropic at the surface load with a small T_g, held until T_g has decayed; the physics of
``gsh_fem.dynamic.filling``, here with the layer's periodic constraints and tilted gravity).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from gsh_fem.conditions.boundary import (
    AbsorbingWall,
    GradientWall,
    HeldTemperature,
    Support,
    TimeValue,
    Traction,
)
from gsh_fem.conditions.constraints import Periodic
from gsh_fem.constants import G
from gsh_fem.dynamic.options import DynamicOptions, UniformState, isotropic_state
from gsh_fem.dynamic.problem import DynamicProblem
from gsh_fem.dynamic.stepping import RunResult, run
from gsh_fem.errors import InputError
from gsh_fem.fem.domain import Domain, box
from gsh_fem.material import closed_forms as cf
from gsh_fem.material.parameters import Material

# T_g at the base / the surface: no flux, held at zero, or absorbing (a flux kappa T_g / l_w
# out of the layer, l_w = Layer.wall_length_d grain diameters)
WALLS = ("adiabatic", "cold", "absorbing")


def gravity(theta: float, dim: int) -> list[float]:
    """Gravity (m/s^2) on a plane tilted by theta (deg): x downhill, y normal to the plane."""
    t = math.radians(theta)
    return [G * math.sin(t), -G * math.cos(t)] + [0.0] * (dim - 2)


class Slope:
    """theta(t) in degrees: linear ramps and holds. ``ramp(theta, rate, start)`` adds a ramp
    at ``rate`` deg/s from the angle at ``start`` (default: the end of the schedule); the angle
    is held after the last point."""

    def __init__(self, theta0: float):
        self.t, self.theta = [0.0], [float(theta0)]

    def __call__(self, t: float) -> float:
        return float(np.interp(t, self.t, self.theta))

    def ramp(self, theta: float, rate: float, start: float | None = None) -> float:
        """Append the ramp; returns the time it ends."""
        t0 = self.t[-1] if start is None else max(start, self.t[-1])
        th0 = self(t0)
        if t0 > self.t[-1]:
            self.t.append(t0)
            self.theta.append(th0)
        t1 = t0 + abs(theta - th0) / rate
        self.t.append(t1)
        self.theta.append(float(theta))
        return t1


@dataclass(frozen=True)
class Layer:
    """What the layer is: thickness h (m), cells across, dimension, density at rest, the
    surface load in grain diameters of grains at rho0, T_g conditions at base and surface."""

    h: float
    ny: int = 16
    dim: int = 2
    rho0: float = 1400.0
    surface_load_d: float = 2.0
    base_T: str = "adiabatic"
    surface_T: str = "adiabatic"
    wall_length_d: float = 1.0  # an absorbing wall's length l_w, grain diameters

    @property
    def period(self) -> float:
        """The periodic length along the slope (two cells of the layer's cell size)."""
        return 2 * self.h / self.ny

    def surface_load(self, mat: Material, theta: float) -> float:
        """Normal stress (Pa) of the load's weight at theta (deg)."""
        return self.surface_load_d * mat.required("d") * self.rho0 * G * math.cos(math.radians(theta))

    def domain(self, comm: MPI.Comm = MPI.COMM_WORLD) -> Domain:
        L, dim = self.period, self.dim
        dom = box(comm, [L, self.h, L][:dim], [2, self.ny, 2][:dim], name="incline_flow")
        dom.boundaries = {"bottom": dom.boundaries["y0"], "top": dom.boundaries["y1"], **dom.boundaries}
        return dom

    def problem(
        self,
        dom: Domain,
        mat: Material,
        angle: Callable[[float], float],
        options: DynamicOptions,
        N_s: float,
        fill_time: float = 0.0,
        initial: UniformState | None = None,
        gradient_walls: tuple[GradientWall, ...] = (),
    ) -> DynamicProblem:
        """The layer on the rough plane at angle(t), its surface load N_s (Pa) the weight of
        grains resting on it. ``fill_time`` > 0: gravity (and the load) ramped up from zero
        over that time (a layer built by the dynamics); ``initial``: the uniform start (else
        that of the mid-depth at rest, overwritten by a ``start_*``); ``gradient_walls``: the
        double tractions of the gradient energies at base and surface (``held_gradients``;
        none: the natural condition)."""
        dim = self.dim

        def on(t: float) -> float:  # the share of gravity at t
            return min(t / fill_time, 1.0) if fill_time > 0 else 1.0

        def g_i(i: int, ramped: bool) -> Callable[[float], float]:
            return lambda t: (on(t) if ramped else 1.0) * gravity(angle(t), dim)[i]

        g = [g_i(i, True) for i in range(dim)]
        mass = N_s / G / math.cos(math.radians(angle(0.0)))  # of the load, per unit area
        # the load's weight; while gravity is ramped up only its shear is (the grains start
        # isotropic at N_s: its normal part holds them from the first step)
        weight = [g_i(i, i == 0) for i in range(dim)]

        def load_i(w: Callable[[float], float]) -> Callable[[float], float]:
            return lambda t: mass * w(t)

        top = Traction("top", tuple(load_i(w) for w in weight))
        walls = (("bottom", self.base_T), ("top", self.surface_T))
        l_w = self.wall_length_d * mat.required("d")
        held: list[HeldTemperature | AbsorbingWall] = [HeldTemperature(b) for b, k in walls if k == "cold"]
        held += [AbsorbingWall(b, l_w) for b, k in walls if k == "absorbing"]
        periodic = [Periodic.along(0, self.period)] + ([Periodic.along(2, self.period)] if dim == 3 else [])
        if initial is None:
            mid = cf.layer_strain_at_rest(mat, self.rho0, 0.0, N_s + self.rho0 * G * self.h / 2)  # the scales
            initial = UniformState(mid, self.rho0, 0.0)
        return DynamicProblem(
            dom,
            mat,
            initial,
            [Support("bottom")],
            [top],
            periodic,
            g,
            options=options,
            temperatures=held,
            gradient_walls=gradient_walls,
        )


Profile = tuple[np.ndarray, np.ndarray, np.ndarray]  # y (ascending, m), u (n, 3, 3), rho (n)


def rest_profile(mat: Material, layer: Layer, theta: float, N_s: float) -> Profile:
    """The layer built in one go at rest at theta (closed_forms.layer_strain_at_rest) at its
    rho0, against the height y above the base."""
    y = np.linspace(0.0, layer.h, 81)
    c = math.cos(math.radians(theta))
    u = np.array(
        [cf.layer_strain_at_rest(mat, layer.rho0, theta, N_s + layer.rho0 * G * c * (layer.h - s)) for s in y]
    )
    return y, u, np.full_like(y, layer.rho0)


def flowing_profile(local: cf.LayerFlow) -> Profile:
    """The local rheology's steady layer against the height y above the base."""
    return (local.depth[-1] - local.depth)[::-1], local.u[::-1], local.rho[::-1]


def held_gradients(profile: Profile) -> tuple[GradientWall, GradientWall]:
    """Base and surface holding the normal gradients of u and rho of ``profile`` (second-order
    one-sided differences): the gradient energies then leave that state undisturbed at the
    walls, where the natural condition (n.grad u = 0) would flatten it over l_g and carry
    about rho g cos(theta) l_g of its weight in the gradient stress (docs/theory.md)."""
    (Gb, gb), (Gt, gt) = _normal_gradients(profile)
    return _wall("bottom", Gb, gb), _wall("top", Gt, gt)


def _normal_gradients(profile: Profile) -> tuple[tuple[np.ndarray, float], tuple[np.ndarray, float]]:
    """((n.grad u, n.grad rho) at the base, the same at the surface) of ``profile``."""
    y, u, rho = profile
    du, drho = np.gradient(u, y, axis=0, edge_order=2), np.gradient(rho, y, edge_order=2)
    at = lambda k, n: (n * 0.5 * (du[k] + du[k].T), float(n * drho[k]))  # noqa: E731  n: the normal's y
    return at(0, -1.0), at(-1, 1.0)


def _wall(name: str, G: np.ndarray | list, g: TimeValue) -> GradientWall:
    rows = tuple((G[i][0], G[i][1], G[i][2]) for i in range(3))
    return GradientWall(name, rows, g)


def held_gradients_along(
    angle: Callable[[float], float], table: list[tuple[float, Profile]]
) -> tuple[GradientWall, GradientWall]:
    """``held_gradients`` that follow the slope: at each time the gradients of the table's
    profiles (theta ascending, deg) interpolated linearly at angle(t), held at the table's ends
    outside it."""
    thetas = np.array([th for th, _ in table])
    if len(thetas) < 2 or np.any(np.diff(thetas) <= 0):
        raise InputError(f"held_gradients_along: need >= 2 ascending angles, got {thetas.tolist()}")
    ends = [_normal_gradients(p) for _, p in table]  # per angle: (base, top), each (G, g)

    def along(values: list[float]) -> Callable[[float], float]:
        v = np.array(values)
        return lambda t: float(np.interp(angle(t), thetas, v))

    def wall(name: str, k: int) -> GradientWall:
        G = [[along([float(e[k][0][i, j]) for e in ends]) for j in range(3)] for i in range(3)]
        return _wall(name, G, along([e[k][1] for e in ends]))

    return wall("bottom", 0), wall("top", 1)


def start_at_rest(
    pb: DynamicProblem, mat: Material, layer: Layer, theta: float, N_s: float, T_g: float
) -> None:
    """The layer built in one go at rest at theta (``rest_profile``), with the uniform T_g."""
    y, u, rho = rest_profile(mat, layer, theta, N_s)
    pb.set_profiles(1, y, strain=u, rho=rho, T_g=np.full_like(y, T_g))


def start_flowing(pb: DynamicProblem, local: cf.LayerFlow) -> None:
    """The local rheology's steady layer (profiles against depth -> against y)."""
    y, u, rho = flowing_profile(local)
    v = np.zeros((len(y), pb.gdim))
    v[:, 0] = local.velocity[::-1]
    pb.set_profiles(1, y, velocity=v, strain=u, rho=rho, T_g=local.T_g[::-1])


@dataclass(frozen=True)
class LayerFilling:
    """How a layer is built by the dynamics: gravity ramped over ``fill_time``, grains poured
    isotropic at the surface load with T_g = ``T0``, held (without inertia) until the largest
    T_g is below ``T_end_over_T_alpha`` T_alpha (alpha switched off: the static state) or
    ``hold_time``."""

    fill_time: float = 1.0  # s
    T0: float = 1e-3  # 1/s
    T_end_over_T_alpha: float = 0.1
    hold_time: float = 1e4  # s


def fill(
    dom: Domain,
    mat: Material,
    layer: Layer,
    theta: float,
    options: DynamicOptions,
    how: LayerFilling = LayerFilling(),
    slope: Slope | None = None,
    on_step: Callable[[DynamicProblem], bool | None] | None = None,
) -> tuple[DynamicProblem, RunResult, bool]:
    """Build the layer at theta by the dynamics (see the module): (problem, run, static). The
    problem follows ``slope`` (default: held at theta) and can be run on, e.g. tilted up."""
    slope = slope or Slope(theta)
    N_s = layer.surface_load(mat, theta)
    start = isotropic_state(mat, layer.rho0, N_s, how.T0)
    pb = layer.problem(dom, mat, slope, options, N_s, fill_time=how.fill_time, initial=start)
    T_end = how.T_end_over_T_alpha * mat.require_transport().T_alpha

    def step(p: DynamicProblem) -> bool:
        if on_step is not None:
            on_step(p)
        return p.t > how.fill_time and p.field_range(3)[1] < T_end

    res = run(pb, how.hold_time, 1e-4 * how.fill_time, on_step=step)
    return pb, res, res.status == "stopped"
