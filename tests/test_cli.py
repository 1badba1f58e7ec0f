"""The gsh-fem command: the scenes listed, run through it as through their scripts."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT
from tests.test_mpi import mpirun


def cli(*args, ranks=None, timeout=300):
    exe = Path(sys.executable).parent / "gsh-fem"
    cmd = [str(exe)] if exe.exists() else [shutil.which("gsh-fem") or "gsh-fem"]
    if ranks:
        cmd = [mpirun(), "-n", str(ranks), *cmd]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=timeout)


def test_list_names_every_scene():
    r = subprocess.run([sys.executable, "-m", "gsh_fem", "list"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    names = [line.split()[0] for line in r.stdout.splitlines()]
    assert names == sorted(p.stem for p in (ROOT / "problems").glob("*.py") if not p.stem.startswith("_"))
    assert "Janssen" in r.stdout  # the silo's one-line description


@pytest.mark.mpi
def test_run_a_scene_on_two_ranks_as_its_script_does(tmp_path):
    """gsh-fem run column = python problems/column.py: same summary numbers, same exit codes."""
    r = cli("run", "column", "--h", "0.1", "--results", str(tmp_path / "cli"), "--quiet", ranks=2)
    assert r.returncode == 0, r.stderr
    assert "bad X server" not in r.stderr  # the off-screen pictures warn no more
    script = [mpirun(), "-n", "2", sys.executable, str(ROOT / "problems" / "column.py")]
    r2 = subprocess.run([*script, "--h", "0.1", "--results", str(tmp_path / "py"), "--quiet"], timeout=300)
    assert r2.returncode == 0
    a = json.loads((tmp_path / "cli" / "column" / "summary.json").read_text())["results"]
    b = json.loads((tmp_path / "py" / "column" / "summary.json").read_text())["results"]
    assert a["K_axis_mean"] == pytest.approx(b["K_axis_mean"], rel=1e-12)
    assert cli("run", "column", "--h", "0").returncode == 2
    bad = cli("run", "nope")
    assert bad.returncode == 2 and "no scene 'nope'" in bad.stderr and "silo" in bad.stderr


@pytest.mark.parametrize(
    "scene,shown",
    [
        ("column", ["kg/m^3 (default: 1500.0)", "(default: frictionless)"]),
        ("triaxial", ["(default: 100000.0)"]),
        ("element_tests", ["(default: triaxial)", "(default: 1440,1560)"]),
    ],
)
def test_help_shows_the_defaults(scene, shown):
    """--help states each option's default (the scene's own and the common ones), and no
    empty one (a repeatable --set starts empty)."""
    r = subprocess.run(
        [sys.executable, str(ROOT / "problems" / f"{scene}.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    text = " ".join(r.stdout.split())  # argparse wraps lines
    for s in shown:
        assert s in text, (s, r.stdout)
    assert "(default: [])" not in text and "(default: None)" not in text


@pytest.mark.parametrize("flags, expected", [(None, ["-O2", "-g0"]), ("-O1 -g0", ["-O1", "-g0"])])
def test_the_forms_compiler_flags_come_from_the_environment(flags, expected):
    """GSH_JIT_CFLAGS sets the C compiler's flags of every compiled form (the tests use -O1);
    without it, dolfinx's -O2 -g0."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "GSH_JIT_CFLAGS"}
    if flags is not None:
        env["GSH_JIT_CFLAGS"] = flags
    probe = "import gsh_fem.dolfinx_env, dolfinx.jit as j; print(j.get_options()['cffi_extra_compile_args'])"
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == str(expected)
