"""Scene outputs under ``results/<scene>/``: field files (``io.field_files``: XDMF, VTX), PNG
pictures (``io.pictures``) and profiles, summary.json.

Files are first written into a private temporary folder and moved into place only when
complete, so a crash never leaves a half-written file; a stale summary.json from an earlier
run is removed when a new run starts.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import socket
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from gsh_fem.errors import InputError

if TYPE_CHECKING:
    from gsh_fem.io.pictures import Line


def jsonable(obj: Any) -> Any:
    """Plain JSON types (non-finite numbers become null)."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None  # JSON has no nan/inf: null
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _remove_abandoned(folder: Path) -> None:
    """Remove the private folders of killed runs (SIGKILL, a crashed node): those whose owner
    process, on this host, is gone."""
    host = socket.gethostname()
    for tmp in folder.glob(".partial-*"):
        try:
            owner_host, pid = (tmp / "owner").read_text().split()
            if owner_host != host:
                continue
            os.kill(int(pid), 0)  # raises if no such process
        except ProcessLookupError:
            shutil.rmtree(tmp, ignore_errors=True)
        except (OSError, ValueError):  # no owner file (an older run) or not readable: leave it
            continue


class SceneOutput:
    """The result folder of one scene run (``results/<scene>`` unless told otherwise)."""

    def __init__(self, scene: str, comm: MPI.Comm, root: str | Path | None = None, pictures: bool = True):
        self.scene, self.comm, self.pictures = scene, comm, pictures
        base = Path(root) if root is not None else Path(os.environ.get("GSH_RESULTS", "results"))
        self.dir = base / scene
        tmp, failure = None, None
        if comm.rank == 0:
            try:
                self.dir.mkdir(parents=True, exist_ok=True)
                (self.dir / "summary.json").unlink(missing_ok=True)
                _remove_abandoned(self.dir)
                tmp = tempfile.mkdtemp(prefix=".partial-", dir=self.dir)
                (Path(tmp) / "owner").write_text(f"{socket.gethostname()} {os.getpid()}")
            except OSError as exc:
                failure = f"cannot write results to '{self.dir}': {exc.strerror or exc}"
        tmp, failure = comm.bcast((tmp, failure), root=0)  # every rank learns of a failure
        if failure is not None:
            raise InputError(failure)
        self.tmp = Path(tmp)
        self.files: list[str] = []
        # pictures: drawn when the run ends (draw_pictures), the ranks taking them in turn
        self._pictures: list[tuple[str, Callable[[Path], object]]] = []  # this rank's
        self._picture_names: list[str] = []  # every rank's

    def publish(self, names: Sequence[str]) -> None:
        """Move files written into ``tmp`` to the result folder (every rank waits; a file is
        either whole there or absent)."""
        self.comm.Barrier()
        if self.comm.rank == 0:
            for n in names:
                if (self.dir / n).is_dir():  # a VTX (.bp) folder of an earlier run
                    shutil.rmtree(self.dir / n)
                os.replace(self.tmp / n, self.dir / n)
        self.comm.Barrier()
        self.files.extend(n for n in names if n not in self.files)

    def write_fields(self, name: str, functions: Sequence[fem.Function], t: float = 0.0) -> Path:
        """``name``.xdmf (+h5; one grid, P1 and cell values) and ``name``.bp (VTX, the fields at
        their own degree): ``io.field_files.write_fields``."""
        from gsh_fem.io.field_files import write_fields

        write_fields(self, name, functions, t)
        return self.dir / f"{name}.xdmf"

    def png(self, name: str, draw: Callable[[Path], object]) -> Path | None:
        """The picture ``name``: ``draw(path)`` (matplotlib or pyvista) is called on one rank
        when the run ends (``draw_pictures``; the ranks take the pictures in turn, so they are
        drawn side by side): ``draw`` must hold its data and use no collectives. The file is
        published then (nothing is drawn, None, when the run has ``pictures`` off)."""
        if not self.pictures:
            return None
        self._defer(name, self._picture_rank(), draw)
        return self.dir / name

    def _picture_rank(self) -> int:
        return len(self._picture_names) % self.comm.size

    def _defer(self, name: str, rank: int, draw: Callable[[Path], object]) -> None:
        if self.comm.rank == rank:
            self._pictures.append((name, draw))
        self._picture_names.append(name)

    def draw_pictures(self) -> None:
        """Draw this rank's pictures, then publish every rank's (collective; ``write_summary``
        calls it)."""
        for name, draw in self._pictures:
            draw(self.tmp / name)
        self._pictures = []
        names, self._picture_names = self._picture_names, []
        if names:
            self.publish(names)

    def field_png(
        self,
        name: str,
        f: fem.Function,
        title: str,
        warp: fem.Function | None = None,
        scale: float = 0.0,
        lines: Sequence[Line] = (),
    ) -> Path | None:
        """Picture of a cell field (DG0) on the whole mesh, gathered now on the rank that will
        draw it, with axes, optionally deformed (``io.pictures``: the colour range clipped when
        a few cells stretch it), with ``lines`` (x, y, label) over it in 2D."""
        from gsh_fem.io.pictures import draw_cells, gather_cell_grid

        if not self.pictures:
            return None
        rank = self._picture_rank()
        grid = gather_cell_grid(f, warp, root=rank)

        def draw(path: Path) -> None:
            assert grid is not None  # drawn on the rank where the grid is gathered
            draw_cells(path, grid, title, self.scene, scale, lines)

        self._defer(name, rank, draw)
        return self.dir / name

    def write_summary(self, summary: Mapping[str, Any]) -> Path:
        """The pictures (``draw_pictures``), then summary.json, written atomically by rank 0
        (all ranks hold the same data)."""
        self.draw_pictures()
        if self.comm.rank == 0:
            data = jsonable({**summary, "files": sorted(self.files)})
            fd, tmp = tempfile.mkstemp(dir=self.dir, prefix=".summary-", suffix=".json")
            with os.fdopen(fd, "w") as fh:
                json.dump(data, fh, indent=2)
            os.chmod(tmp, 0o644)
            os.replace(tmp, self.dir / "summary.json")
        self.comm.Barrier()
        return self.dir / "summary.json"

    def close(self) -> None:
        self.comm.Barrier()
        if self.comm.rank == 0:
            shutil.rmtree(self.tmp, ignore_errors=True)
