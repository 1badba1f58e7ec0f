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


_COMPILE_A_FORM = """
import sys, gsh_fem.dolfinx_env
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI
msh = mesh.create_unit_interval(MPI.COMM_WORLD, 2)
x = ufl.SpatialCoordinate(msh)
form = fem.form(({k}.0 + x[0] ** 3) * ufl.dx, jit_options={{"cache_dir": sys.argv[1], "timeout": 20}})
print(fem.assemble_scalar(form))
"""


def test_a_compile_killed_half_way_does_not_block_the_next_run(tmp_path):
    """A scene killed while FFCx compiles a form leaves the form's C file without its 'compiled'
    mark; the next run used to wait the whole JIT timeout for it and fail. Killed as soon as
    the C file appears, the next process compiles the form at once (gsh_fem/jit_lock.py)."""
    import signal
    import time

    k = time.time_ns() % 100000  # a form no cache holds
    code = _COMPILE_A_FORM.format(k=k)
    first = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)])
    start = time.time()
    while not list(tmp_path.glob("libffcx_forms_*.c")) and time.time() - start < 60:
        time.sleep(0.005)
    first.send_signal(signal.SIGKILL)
    first.wait()
    assert list(tmp_path.glob("libffcx_forms_*.c")) and not list(tmp_path.glob("*.c.cached"))
    start = time.time()
    r = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    assert float(r.stdout.split()[-1]) == pytest.approx(k + 0.25, rel=1e-12)
    assert time.time() - start < 18  # not the 20 s timeout


def test_a_form_another_process_compiles_is_waited_for(tmp_path):
    """While a process holds the compile lock of a form (it compiles it), another waits for
    the lock, then reads the compiled form instead of compiling it again."""
    import fcntl
    import time

    from gsh_fem import jit_lock

    holder = (
        "import fcntl, sys, time, pathlib; d = pathlib.Path(sys.argv[1]); "
        "f = open(d / 'm.compiling', 'w'); fcntl.flock(f, fcntl.LOCK_EX); (d / 'm.c').write_text(''); "
        "print('held', flush=True); time.sleep(1.5); (d / 'm.c.cached').write_text('')"
    )
    p = subprocess.Popen([sys.executable, "-c", holder, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "held"
    seen = []

    def original(module_name, names, cache_dir, timeout):
        seen.append((tmp_path / "m.c.cached").exists())
        return ("compiled",), "module"

    start = time.time()
    assert jit_lock.cached_module(original, "m", [], tmp_path, 10) == (("compiled",), "module")
    assert time.time() - start > 1.0 and seen == [True] and (tmp_path / "m.c").exists()
    p.wait()
    lock = open(tmp_path / "m.compiling", "w")
    fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # released: a reader keeps no lock
    lock.close()


def test_a_c_file_without_the_lock_is_left_to_its_compiler_unless_older_than_the_timeout(tmp_path):
    """A C file that a process without the compile lock is writing (no lock file) is left for
    FFCx to wait on; one older than the JIT timeout is a dead compile and is removed; a form
    already compiled is read without taking the lock."""
    import os
    import time

    from gsh_fem import jit_lock

    def original(module_name, names, cache_dir, timeout):
        return ((tmp_path / f"{module_name}.c").exists(),), "module"

    (tmp_path / "young.c").write_text("")
    assert jit_lock.cached_module(original, "young", [], tmp_path, 60)[0] == (True,)
    (tmp_path / "old.c").write_text("")
    os.utime(tmp_path / "old.c", (time.time() - 120, time.time() - 120))
    assert jit_lock.cached_module(original, "old", [], tmp_path, 60)[0] == (False,)
    (tmp_path / "done.c").write_text("")
    (tmp_path / "done.c.cached").write_text("")
    assert jit_lock.cached_module(original, "done", [], tmp_path, 60)[0] == (True,)
    assert not (tmp_path / "done.compiling").exists()
