"""SIGINT and SIGTERM: a scene stops cleanly, and a time-stepped run first finishes its step.

Outside a time-stepped run a signal raises ``KeyboardInterrupt`` at once (the scene reports
status ``interrupted``). Inside ``dynamic.stepping.run`` (``deferred()``) the first signal is
only noted: after the step in progress is accepted, every rank learns of it in one reduction
(``requested``), so all ranks stop at the same step, write the checkpoint where checkpointing is
on, and then raise ``KeyboardInterrupt`` together. A second signal raises at once (the user
insists; no checkpoint then, the last periodic one stays valid).
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from mpi4py import MPI

_state = {"defer": 0, "pending": 0}


def _handler(signum: int, frame: Any) -> None:
    if _state["defer"] and not _state["pending"]:
        _state["pending"] = signum
        return
    raise KeyboardInterrupt(f"signal {signum}")


def install() -> None:
    """SIGINT and SIGTERM -> this module's handler (PETSc's own, which turns a signal into a
    solver error that the stepper would retry, is removed)."""
    from petsc4py import PETSc

    try:
        PETSc.Sys.popSignalHandler()
    except Exception:  # no handler pushed (e.g. -no_signal_handler): nothing to remove
        pass
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _handler)


@contextmanager
def deferred() -> Iterator[None]:
    """Within: a first signal is noted, not raised (see ``requested``)."""
    _state["defer"] += 1
    try:
        yield
    finally:
        _state["defer"] -= 1


def requested(comm: MPI.Comm) -> bool:
    """Has any rank received a signal? (collective: every rank must call it at the same point)"""
    return bool(comm.allreduce(_state["pending"], op=MPI.MAX))


def clear() -> None:
    """Forget a noted signal (after it has been acted on)."""
    _state["pending"] = 0


def raise_now() -> None:
    """Act on a noted signal: clear it and raise KeyboardInterrupt."""
    signum = _state["pending"]
    clear()
    raise KeyboardInterrupt(f"signal {signum}")
