"""Sequences of static solves: a parameter search (e.g. the steepest stable slope of a layer) and
a construction in stages (a body built layer by layer)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any


def largest_passing(
    attempt: Callable[[float, bool], bool],
    start: float,
    step: float,
    tol: float,
    limit: float,
    state: Callable[[], Any],
    set_state: Callable[[Any], None],
) -> tuple[float, float | None]:
    """Largest value for which ``attempt(value, first)`` passes: raised from ``start`` by
    ``step`` (at most to ``limit``) until an attempt fails, then bisected to ``tol``. Each
    attempt continues from the state of the last one that passed (``state()`` saves it,
    ``set_state`` puts it back). Returns (largest passing value, smallest failing one, None if
    none failed); (start, start) if the first attempt fails."""
    if not attempt(start, True):
        return start, start
    lo, hi, value, good = start, None, start, state()
    while hi is None and value < limit:
        value = min(limit, value + step)
        if attempt(value, False):
            lo, good = value, state()
        else:
            hi = value
    while hi is not None and hi - lo > tol:
        mid = 0.5 * (lo + hi)
        set_state(good)
        if attempt(mid, False):
            lo, good = mid, state()
        else:
            hi = mid
    set_state(good)
    return lo, hi


def build_in_stages(
    problem: Any, stages: Sequence[Any] | None, say: Callable[[str], None] = print
) -> tuple[Any, list]:
    """Solve a static problem (public API: ``solve``, ``resolve``, ``activate``,
    ``deactivate_all_but``) in one go (``stages`` None) or stage by stage: the cells of the first
    stage solved alone, each next stage activated (stress-free on the deformed body) and solved
    from there, until one does not end ``ok``. Returns (last result, statuses of the stages)."""
    if stages is None:
        return problem.solve(), []
    problem.deactivate_all_but(stages[0])
    result = problem.solve()
    statuses = [result.status]
    for k, cells in enumerate(stages[1:], start=2):
        if result.status != "ok":
            break
        problem.activate(cells)
        say(f"  layer {k}/{len(stages)} added")
        result = problem.resolve()
        statuses.append(result.status)
    return result, statuses
