"""Checkpoint and restart of a DynamicProblem, independent of the number of ranks.

Values are stored per cell, keyed by the mesh's original (input) cell index: every dof of the
mixed space as the cell sees it, and the cell's vertex coordinates for each remembered
configuration. A restart on any partition of the same mesh puts every value back where it was,
so a restarted run continues exactly as the uninterrupted one. Rank 0 writes one ``.npz``
(atomically: a crash never leaves a half-written file); every rank reads it.

The run's counts so far (``stepping.RunCounts``: rejected steps, Newton and linear iterations,
seconds) and the scene's ``extras`` (JSON: what it has recorded, the name of its field file's
copy) go into the same file as the state, so they can never belong to another step; ``load``
returns both (the counts for ``stepping.run(counts=...)``).

``context``: what else decides the run (material, loads, the scene's options), a JSON-able
mapping saved with the state; a restart with a different context is refused, naming the keys
that changed, so a restart never mixes two runs.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gsh_fem.dynamic.history import Accepted
from gsh_fem.dynamic.problem import DynamicProblem

if TYPE_CHECKING:
    from gsh_fem.dynamic.stepping import RunCounts
from gsh_fem.errors import InputError


def _cells(problem: DynamicProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    msh = problem.domain.mesh
    tdim = msh.topology.dim
    n = msh.topology.index_map(tdim).size_local
    orig = np.asarray(msh.topology.original_cell_index[:n], dtype=np.int64)
    return orig, problem.W.dofmap.list[:n], msh.geometry.dofmaps[0][:n]


def save(
    problem: DynamicProblem,
    path: str | Path,
    context: Mapping[str, Any] | None = None,
    counts: RunCounts | None = None,
    extras: Mapping[str, Any] | None = None,
) -> Path:
    """Write the accepted state (and the step history BDF2 needs) to ``path``; a failed write
    leaves the previous checkpoint as it was."""
    if problem.staged:
        raise InputError("checkpoints of staged problems are not implemented (cell stages are not saved)")
    comm = problem.comm
    orig, dofs, geo = _cells(problem)
    local = {"orig": orig}
    for k, state in enumerate(problem.history):
        local[f"z{k}"] = state.z[dofs]
        if state.x is not None:
            local[f"x{k}"] = state.x[geo]
    parts = comm.gather(local, root=0)
    path = Path(path)
    if comm.rank == 0:
        data = {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
        order = np.argsort(data["orig"])
        data = {key: val[order] for key, val in data.items()}
        data["times"] = np.array([state.t for state in problem.history])
        dt_next, ceiling = problem.history.dt_next, problem.history.ceiling or (np.nan, -1)
        dt_next = np.nan if dt_next is None else dt_next
        data["scalars"] = np.array([problem.t, problem.steps, dt_next, *ceiling])
        data["signature"] = np.array(_signature(problem))
        data["context"] = np.array(_context_text(context))
        data["extras"] = np.array(_context_text(extras))
        if counts is not None:
            data["counts"] = np.array([counts.rejected, counts.newton, counts.linear, counts.seconds])
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".ckpt-", suffix=".npz")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, **data)  # type: ignore[arg-type]  # numpy stubs type **kwds as allow_pickle
            os.replace(tmp, path)
        except BaseException:  # a full disk, a signal: no half-written file, the old one kept
            Path(tmp).unlink(missing_ok=True)
            raise
    comm.barrier()
    return path


def _signature(problem: DynamicProblem) -> str:
    o = problem.opts
    return (
        f"cells={problem.domain.num_cells()} dofs={problem.num_dofs()} degree={o.degree} "
        f"temperature={o.temperature} lagrangian={o.lagrangian} frame_axes={o.frame_axes} scheme={o.scheme}"
        + (" yield=plastic" if o.yield_treatment == "plastic" else "")
        + (
            f" strain_gradient={problem.mat.gradient_length}d beta={o.gradient_penalty}"
            if o.strain_gradient
            else ""
        )
    )


def _context_text(context: Mapping[str, Any] | None) -> str:
    from gsh_fem.io.output import jsonable

    return json.dumps(jsonable(dict(context or {})), sort_keys=True)


def load(
    problem: DynamicProblem, path: str | Path, context: Mapping[str, Any] | None = None
) -> tuple[RunCounts, dict[str, Any]]:
    """Put a checkpoint's state into a freshly built problem of the same mesh and options;
    return the counts of the run up to it and the scene's extras saved with it."""
    from gsh_fem.dynamic.stepping import RunCounts

    path = Path(path)
    if not path.is_file():
        raise InputError(f"checkpoint '{path}' does not exist")
    try:
        data = np.load(path)
        saved = json.loads(str(data["context"])) if "context" in data else {}
    except (zipfile.BadZipFile, OSError, ValueError, KeyError, EOFError) as exc:
        raise InputError(f"checkpoint '{path}' cannot be read ({exc}); delete it to start afresh") from None
    now = json.loads(_context_text(context))
    changed = sorted(k for k in saved.keys() | now.keys() if saved.get(k) != now.get(k))
    if changed:
        raise InputError(
            f"checkpoint '{path}' belongs to another run: {', '.join(changed)} changed "
            "(restart with the same material and options, or delete the checkpoint)"
        )
    if str(data["signature"]) != _signature(problem):
        raise InputError(
            f"checkpoint '{path}' was written for '{data['signature']}', "
            f"not for this problem ('{_signature(problem)}')"
        )
    msh = problem.domain.mesh
    tdim = msh.topology.dim
    n_all = msh.topology.index_map(tdim).size_local + msh.topology.index_map(tdim).num_ghosts
    orig = np.asarray(msh.topology.original_cell_index[:n_all], dtype=np.int64)
    pos = np.searchsorted(data["orig"], orig)
    n_saved = len(data["orig"])
    if np.any(pos >= n_saved) or np.any(data["orig"][np.minimum(pos, n_saved - 1)] != orig):
        raise InputError(f"checkpoint '{path}' does not hold this mesh's cells")
    dofs, geo = problem.W.dofmap.list[:n_all], msh.geometry.dofmaps[0][:n_all]
    past = []
    for k, t in enumerate(data["times"]):
        z = np.zeros_like(problem.z.x.array)
        z[dofs] = data[f"z{k}"][pos]
        x = None
        if f"x{k}" in data:
            x = msh.geometry.x.copy()
            x[geo] = data[f"x{k}"][pos]
        past.append(Accepted(float(t), z, x))
    t, steps, dt_next, *ceiling = data["scalars"]  # the ceiling: since 2026-12-22
    kept = None if not ceiling or np.isnan(ceiling[0]) else (float(ceiling[0]), int(ceiling[1]))
    problem.history.replace(past, None if np.isnan(dt_next) else float(dt_next), kept)
    problem.t, problem.steps = float(t), int(steps)
    problem.restore()
    extras = json.loads(str(data["extras"])) if "extras" in data else {}
    if "counts" not in data:
        return RunCounts(), extras
    rejected, newton, linear, seconds = data["counts"]
    return RunCounts(int(rejected), int(newton), int(linear), float(seconds)), extras
