"""Variable-step backward-difference formulas shared by the FEM stepper and the element tests:
coefficients, the Lagrange predictor and the predictor-corrector (Milne) error constant."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def coefficients(dt: float, dt_prev: float | None) -> tuple[float, float, float]:
    """(a0, a1, a2) of D_t y = (a0 y + a1 y_n + a2 y_nm1)/dt: BDF2 for the step ratio
    w = dt/dt_prev, backward Euler when there is no previous step (dt_prev None)."""
    if dt_prev is None:
        return 1.0, -1.0, 0.0
    w = dt / dt_prev
    return (1 + 2 * w) / (1 + w), -(1 + w), w * w / (1 + w)


def extrapolate(points: Sequence[tuple[float, Any]], t: float) -> Any:
    """Lagrange polynomial through (t_i, y_i), evaluated at t (the predictor)."""
    out = 0.0
    for i, (ti, yi) in enumerate(points):
        li = 1.0
        for j, (tj, _) in enumerate(points):
            if j != i:
                li *= (t - tj) / (ti - tj)
        out = out + li * yi
    return out


def error_constant(order: int, npts: int, dt: float, dt_prev: float) -> float:
    """Local error / |corrector - predictor|: BDF2 against a quadratic predictor 2/11 (constant
    steps); otherwise (backward Euler, or a linear predictor) dt/(2 dt + dt_prev)."""
    if order == 2 and npts >= 3:
        return 2.0 / 11.0
    return dt / (2 * dt + dt_prev)
