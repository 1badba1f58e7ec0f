"""What a dynamic run is asked for: the numerical options of the time stepper, the initial
state, and what one step reports. No mesh, no PETSc: a scene can build and check these first."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gsh_fem.errors import InputError
from gsh_fem.material import law
from gsh_fem.material.parameters import Material

SCHEMES = ("be", "bdf2")
TEMPERATURE_MODES = ("local", "diffusive", "prescribed")
# MUMPS, GMRES + ILU, or the velocity Schur-complement preconditioner (fem/block_preconditioner.py)
LINEAR_SOLVERS = ("direct", "iterative", "schur")
Value = float | Callable[[float], float]  # a number or a function of time t (s)


def value_at(value: Value, t: float) -> float:
    """A number, or a function of time evaluated at t."""
    return float(value(t)) if callable(value) else float(value)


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
    temperature: str = "diffusive"  # see dynamic/problem.py: "local" is unstable for dense samples
    T_prescribed: Value = 0.0  # T_g (1/s) when temperature = "prescribed"
    lagrangian: bool = True
    frame_axes: tuple[int, ...] | None = None  # Lagrangian: axes the mesh follows (None: all)
    # axisymmetric domains: a hoop velocity v_theta as third velocity component (swirl; six
    # elastic strain components), for flows around the axis (the annular shear cell)
    swirl: bool = False
    rtol: float = 1e-5  # local error per step, relative to the state scales
    T_floor: float = 1e-6  # 1/s: T_g below this counts as zero in the error norm
    v_floor: float = 1e-6  # m/s: so do velocities below this (inertial runs)
    dt_min: float = 1e-12  # s
    dt_max: float = math.inf
    growth: float = 2.0  # largest step-size ratio (BDF2 zero-stable below 2.414)
    max_newton: int = 15
    newton_tol: float = 1e-9  # scaled residual (relative strain/stress per unit volume)
    # Jacobian reuse (newton.py): the factorised Jacobian is kept across Newton iterations and
    # steps while each iteration shrinks the residual at least this much (|F_k|/|F_k-1|);
    # a slower iteration rebuilds it. 0: rebuilt at every iteration
    jacobian_reuse: float = 0.0  # 0.1: 1.8x at 14k dofs, same steps (docs/performance.md)
    contact_strain: float = 0.0  # delta of forms.contact_compression (0 = exact law)
    # "plastic": beyond the static yield ray the elastic energy is continued convexly (Hencky
    # perfect plasticity at the yield surface, the static solver's option): no loss of
    # convexity where a stress concentration pushes the elastic strain past Y = 1
    yield_treatment: str = "none"
    strain_gradient: bool = False  # the material's gradient energy [GSE3] (fem/strain_gradient.py)
    gradient_penalty: float = 10.0  # its interior-penalty beta (benchmarks/gradient_mms.py)
    void_viscosity: float = 1e-6  # staged runs: filler viscosity of unbuilt cells, in p_scale x 1 s
    void_capacity: float = 1e-6  # staged runs: heat capacity share of unbuilt cells (T_g frozen)
    linear_solver: str = "direct"
    quadrature_degree: int | None = None
    petsc_options: dict[str, Any] = field(default_factory=dict)
    verbose: bool = True

    def validate(self) -> None:
        """Raise InputError naming the first option out of its range."""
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
            ("gradient_penalty", 1.0, 1e4),
            ("jacobian_reuse", 0.0, 0.9),
        ):
            val = getattr(self, name)
            if not (lo <= val <= hi):
                raise InputError(f"option {name} = {val} must lie in [{lo}, {hi}]")
        if not 0 < self.dt_min <= self.dt_max:
            raise InputError(f"need 0 < dt_min <= dt_max, got {self.dt_min}, {self.dt_max}")
        if self.frame_axes is not None and (not self.lagrangian or not self.frame_axes):
            raise InputError(f"frame_axes {self.frame_axes} needs lagrangian = True and one axis or more")
        if self.linear_solver not in LINEAR_SOLVERS:
            raise InputError(
                f"linear_solver '{self.linear_solver}' is unknown; choose one of {LINEAR_SOLVERS}"
            )
        if self.yield_treatment not in ("none", "plastic"):
            raise InputError(f"yield_treatment '{self.yield_treatment}' must be 'none' or 'plastic'")
        if self.strain_gradient and self.degree < 2:
            raise InputError(
                f"strain_gradient needs degree >= 2 (an elastic strain in DG1 or higher: its gradient), "
                f"got degree {self.degree}"
            )
        if self.max_newton < 1:
            raise InputError(f"max_newton must be >= 1, got {self.max_newton}")


@dataclass
class StepReport:
    """What one attempted step did: Newton converged?, its iterations, the linear ones, the
    local error estimate (None without history), why it failed (or "converged") and how many
    of its iterations reused an older Jacobian."""

    converged: bool
    newton: int
    linear: int
    error: float | None
    reason: str
    reused: int = 0  # Newton iterations on a kept (not rebuilt) Jacobian
