"""The accepted states of a time-stepped problem, newest first: what BDF2 and the predictor
read, what the start-up check takes back, what a checkpoint saves and restores, the step
size the stepper would try next and the ceiling a failed solve left on it. DynamicProblem
owns one; stepping and checkpoint use it through this interface only."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Accepted:
    """One accepted state: time, every local dof of the mixed unknown (owned and ghost), and
    the mesh geometry when the mesh moves with the grains (else None)."""

    t: float
    z: np.ndarray
    x: np.ndarray | None


class StepHistory:
    """At most ``depth`` accepted states, newest first (BDF2 needs two, its predictor three)."""

    def __init__(self, depth: int = 3):
        self.depth = depth
        self._states: list[Accepted] = []
        self.dt_next: float | None = None  # the step size the stepper would try next
        # a step size at which Newton failed, and the step count until which steps stay below it
        self.ceiling: tuple[float, int] | None = None

    def push(self, state: Accepted) -> None:
        self._states.insert(0, state)
        del self._states[self.depth :]

    def restart(self, state: Accepted) -> None:
        """The state jumped (a start, a stage joining): forget the past and the step size."""
        self._states = [state]
        self.dt_next = None
        self.ceiling = None

    def drop_newest(self) -> Accepted:
        """Forget the newest state (a step taken back); the one before becomes the newest."""
        if len(self._states) < 2:
            raise IndexError("the history has no state before its newest")
        return self._states.pop(0)

    def replace(
        self, states: Sequence[Accepted], dt_next: float | None, ceiling: tuple[float, int] | None = None
    ) -> None:
        """Put back a saved history (newest first), e.g. from a checkpoint."""
        if not states:
            raise ValueError("a history needs at least one state")
        self._states = list(states)[: self.depth]
        self.dt_next = dt_next
        self.ceiling = ceiling

    @property
    def newest(self) -> Accepted:
        return self._states[0]

    def __len__(self) -> int:
        return len(self._states)

    def __getitem__(self, k: int) -> Accepted:
        return self._states[k]

    def __iter__(self) -> Iterator[Accepted]:
        return iter(self._states)
