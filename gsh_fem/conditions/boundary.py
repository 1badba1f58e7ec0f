"""Boundary conditions of the static and the dynamic problems: supports (Dirichlet), tractions
(Neumann) and springs (static).

One vocabulary for both solvers; what a value means depends on the solver. A static problem
(``StaticProblem``) prescribes displacements and tractions at full load (its load factor scales
them); a dynamic one (``DynamicProblem``) prescribes velocities and tractions at time t, each
entry a number or a function of time. Each solver refuses a value of the other kind, naming the
boundary (``check_dynamic`` here; the static one in static/spec.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from gsh_fem.errors import InputError

TimeValue = float | Callable[[float], float]  # a number, or a function of time t (s): dynamic only
FieldValue = Callable[[np.ndarray], np.ndarray]  # x -> (gdim, n) array: static only


@dataclass(frozen=True)
class Support:
    """Prescribed motion of a boundary: all components (rough/clamped) or some (frictionless
    wall: the normal one); ``value`` None holds them at zero.

    Static problem: ``value`` is the displacement (m) at full load, one number per component,
    or (all components only) a function x -> (gdim, n) array.
    Dynamic problem: ``value`` is the velocity (m/s), one entry per component, each a number or
    a function of time t (s). A rigid platen moving at V: Support("top", (2,), (V,))."""

    boundary: str | int
    components: tuple[int, ...] | None = None
    value: tuple[TimeValue, ...] | FieldValue | None = None


@dataclass(frozen=True)
class HeldTemperature:
    """Dynamic problem with a diffusive T_g: T_g held at ``value`` (1/s, a number or a function
    of time) on ``boundary``; 0 is a wall that takes up the agitation it receives. Where no
    T_g is held the boundary is adiabatic: kappa grad T_g . n = 0."""

    boundary: str | int
    value: TimeValue = 0.0


@dataclass(frozen=True)
class AbsorbingWall:
    """Dynamic problem with a diffusive T_g: a wall that takes up part of the agitation it
    receives, -kappa grad T_g . n = kappa T_g / ``length`` on ``boundary`` (T_g extrapolates to
    zero at ``length`` (m) beyond the wall): length -> 0 is a held T_g = 0 (``HeldTemperature``),
    length -> inf the adiabatic wall."""

    boundary: str | int
    length: float

    def __post_init__(self) -> None:
        if not (self.length > 0 and math.isfinite(self.length)):
            raise InputError(
                f"AbsorbingWall on '{self.boundary}': length must be > 0 m and finite, got {self.length}"
            )


@dataclass(frozen=True)
class FrictionWall:
    """Dynamic problem: a rigid wall on ``boundary``, moving at ``velocity`` (m/s, one entry per
    velocity component, each a number or a function of time; None: at rest), along which the
    grains slip with Coulomb friction ``mu``. Its traction on the grains is

        t = -mu sigma_n s / sqrt(|s|^2 + s0^2),

    s the grains' tangential velocity relative to the wall, sigma_n >= 0 the compressive normal
    stress of the grains there (zero where they pull), s0 = ``slip_speed`` (m/s) the
    regularisation: slipping faster than s0 the grains feel mu sigma_n against the slip; slower,
    a drag that grows with the slip (stuck to within s0). Where sigma_n -> 0 (at a free surface)
    the wall can no longer drag the grains. The wall's normal velocity must be held by a
    ``Support`` on its normal component. A law of sliding walls (shear cells): below s0 it is a
    viscous drag, so grains that come to rest against it are held by no shear at all (a silo's
    static wall friction is the static solver's ``contact.CoulombWall``)."""

    boundary: str | int
    mu: float
    slip_speed: float
    velocity: tuple[TimeValue, ...] | None = None

    def __post_init__(self) -> None:
        if not (0.0 <= self.mu < 10.0):
            raise InputError(f"FrictionWall on '{self.boundary}': mu = {self.mu!r} must be in [0, 10)")
        if not (self.slip_speed > 0 and math.isfinite(self.slip_speed)):
            raise InputError(
                f"FrictionWall on '{self.boundary}': slip_speed must be > 0 m/s and finite, got "
                f"{self.slip_speed!r}"
            )


def fixed(boundary: str | int) -> Support:
    """No-slip (rough) rigid boundary."""
    return Support(boundary)


def roller(boundary: str | int, component: int) -> Support:
    """Frictionless rigid wall normal to axis ``component``: that displacement (dynamic: that
    velocity) is zero."""
    return Support(boundary, (component,))


def sinking(boundary: str | int, sag: float, radius: float, gdim: int) -> Support:
    """Static: a rough boundary z = 0 that sinks under the vertical axis as w(r) = -sag (1 -
    r^2/a^2)^2 for r < a = ``radius`` (smooth at r = a; r from the axis x = 0, or x = y = 0 in
    3D), in proportion to the load: a yielding support (Savage's explanation of the dip under
    elastic sand piles)."""

    def value(x: np.ndarray) -> np.ndarray:
        r2 = x[0] ** 2 + (x[1] ** 2 if gdim == 3 else 0.0)
        out = np.zeros((gdim, x.shape[1]))
        out[gdim - 1] = -sag * np.clip(1.0 - r2 / radius**2, 0.0, None) ** 2
        return out

    return Support(boundary, None, value)


@dataclass(frozen=True)
class Spring:
    """Elastic (Winkler) support: on ``boundary`` the body feels the traction -k u_c along axis
    ``component`` (k = ``stiffness``, Pa/m): a compliant base or wall. Not scaled by the load."""

    boundary: str | int
    component: int
    stiffness: float


def base(
    boundary: str | int,
    gdim: int,
    rough: bool = True,
    mu: float = 0.0,
    stiffness: float = 0.0,
    sag: float = 0.0,
    sag_radius: float = 1.0,
) -> dict[str, list]:
    """Static: the conditions of a horizontal base z = 0 a body stands on, as the ``supports``,
    ``springs`` and ``walls`` keywords of a static problem: rigid and ``rough`` (no slip) or
    frictionless; elastic across it (a Winkler base of ``stiffness`` k > 0, rough along it);
    Coulomb friction ``mu`` > 0 along it (2D, started from no slip); or rough and sinking by
    ``sag`` under the axis (``sinking``, over r < ``sag_radius``)."""
    from gsh_fem.conditions.contact import CoulombWall

    up = gdim - 1
    out: dict[str, list] = {"supports": [], "springs": [], "walls": []}
    if stiffness:  # rough along the base, elastic across it
        out["supports"] = [roller(boundary, c) for c in range(up)]
        out["springs"] = [Spring(boundary, up, stiffness)]
    elif mu:  # Coulomb friction along the base, started from no slip

        def down(x: np.ndarray) -> np.ndarray:
            return np.vstack([np.zeros(x.shape[1]), -np.ones(x.shape[1])])

        out["supports"] = [roller(boundary, up)]
        out["walls"] = [CoulombWall(boundary, mu, 0, down, start_stuck=True)]
    elif sag:
        out["supports"] = [sinking(boundary, sag, sag_radius, gdim)]
    else:
        out["supports"] = [fixed(boundary) if rough else roller(boundary, up)]
    return out


@dataclass(frozen=True)
class Traction:
    """Cauchy traction ``vector`` (tension positive, Pa, gdim entries) on a boundary; ``pressure``
    adds a compressive normal pressure p (traction -p n).

    Static problem: numbers, the traction at full load.
    Dynamic problem: the traction at time t, each entry a number or a function of time t (s)
    (a ramp, a cyclic load)."""

    boundary: str | int
    vector: tuple[TimeValue, ...] | None = None
    pressure: TimeValue = 0.0


@dataclass(frozen=True)
class GradientWall:
    """Dynamic problem with the gradient energies: the double traction a wall exerts on them,
    phi_ijk n_k = K_g G_ij for the strain [GSE3] and K_rho g for the density, where
    ``strain_gradient`` G = n.grad u (3x3, 1/m) and ``density_gradient`` g = n.grad rho (kg/m^4)
    are the normal gradients the wall holds (n its outward normal), each entry a number or a
    function of time t (s). A boundary without one has no double traction (n.grad u = 0: the
    natural condition), which flattens u and rho over about l_g next to it, against any
    gradient the body needs there (gravity's: an error of about rho g l_g in the stress;
    docs/theory.md, "Gradient energies at a wall"). Holding the gradients of the state the wall
    should not disturb removes that boundary layer."""

    boundary: str | int
    strain_gradient: tuple[tuple[TimeValue, TimeValue, TimeValue], ...]
    density_gradient: TimeValue = 0.0

    def __post_init__(self) -> None:  # checked at t = 0
        at0 = lambda v: v(0.0) if callable(v) else v  # noqa: E731
        try:
            G = np.array([[at0(e) for e in row] for row in self.strain_gradient], dtype=float)
        except (TypeError, ValueError):
            G = np.full(1, np.nan)
        if G.shape != (3, 3) or not np.all(np.isfinite(G)) or not np.allclose(G, G.T):
            raise InputError(
                f"gradient wall '{self.boundary}': strain_gradient must be a finite symmetric 3x3 "
                f"tensor (1/m; entries numbers or functions of t), got {self.strain_gradient!r}"
            )
        if not math.isfinite(at0(self.density_gradient)):
            raise InputError(
                f"gradient wall '{self.boundary}': density_gradient must be finite (kg/m^4), "
                f"got {self.density_gradient}"
            )


def pressure(boundary: str | int, p: TimeValue) -> Traction:
    """Uniform compressive pressure p (Pa; dynamic problems: a number or a function of time)."""
    return Traction(boundary, None, p)


def check_dynamic(supports: Sequence[Support]) -> None:
    """InputError naming the boundary whose support value is a function of x (a static
    displacement field): a dynamic support prescribes velocities, each entry a number or a
    function of time t. (A Traction's callables are functions of time in either case.)"""
    for s in supports:
        if callable(s.value):
            raise InputError(
                f"support on '{s.boundary}': a function of x is a static displacement field; a dynamic "
                "support prescribes velocities, one per component, each a number or a function of time t"
            )
