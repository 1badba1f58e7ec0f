"""The same scene on 1 and 2 MPI ranks gives the same answer to solver tolerance."""

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import ROOT


def mpirun() -> str:
    local = Path(sys.executable).parent / "mpirun"
    return str(local) if local.exists() else (shutil.which("mpirun") or "mpirun")


def run(ranks, out, extra):
    cmd = [
        mpirun(),
        "-n",
        str(ranks),
        sys.executable,
        str(ROOT / "problems" / "column.py"),
        "--results",
        str(out),
        "--quiet",
        *extra,
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    return json.loads((out / "column" / "summary.json").read_text())


@pytest.mark.parametrize(
    "extra",
    [
        ["--h", "0.05"],
        ["--dim", "3", "--h", "0.1", "--surcharge", "2000"],
        ["--h", "0.05", "--linear-solver", "iterative"],
    ],
)
def test_column_one_vs_two_ranks(tmp_path, extra, pictures):
    s1 = run(1, tmp_path / "n1", extra)
    s2 = run(2, tmp_path / "n2", extra)
    assert s1["ranks"] == 1 and s2["ranks"] == 2
    assert s1["status"] == s2["status"] == "ok"
    r1, r2 = s1["results"], s2["results"]
    for key in ("top_settlement", "base_sigma_zz_axis", "K_axis_mean"):
        assert r2[key] == pytest.approx(r1[key], rel=1e-7), key
    np.testing.assert_allclose(r2["profile"]["sigma_zz"], r1["profile"]["sigma_zz"], rtol=1e-7)
    assert r2["yield"]["max_Y"] == pytest.approx(r1["yield"]["max_Y"], rel=1e-7)
    assert s1["mesh"]["cells"] == s2["mesh"]["cells"]
    # the files a person opens are all there, and complete
    for f in ("column.xdmf", "column.h5", "P.png", "Y.png", "profiles.png", "summary.json"):
        assert (tmp_path / "n2" / "column" / f).stat().st_size > 0
    assert not list((tmp_path / "n2" / "column").glob(".partial-*"))
    for key in ("scene", "status", "parameters", "mesh", "ranks", "timings", "snes", "results"):
        assert key in s2
    for key in ("mesh", "assembly", "solve", "total"):
        assert key in s2["timings"]
    for key in ("load_steps", "newton_iterations", "linear_iterations"):
        assert key in s2["snes"]


def test_dropped_solvers_survive_a_collection_on_one_rank():
    """A garbage collection on rank 0 alone (as when it draws a picture) frees no dropped
    solver: freeing MUMPS is collective, and rank 1 waits in a barrier meanwhile (a hang on
    Debian's petsc4py, which shows the solvers' reference cycles to the collector)."""
    cmd = [mpirun(), "-n", "2", sys.executable, str(ROOT / "tests" / "solver_lifetime_mpi.py")]
    p = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        out, err = p.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)  # mpirun and both ranks (they spin in MPI)
        p.communicate()
        pytest.fail("hung: a solver was freed by the garbage collector on rank 0 alone")
    assert p.returncode == 0 and out.strip().endswith("ok"), out + err
