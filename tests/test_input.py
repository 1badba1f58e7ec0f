"""Bad input: one clear error naming the culprit and the allowed range, before heavy work."""

import json
import subprocess
import sys

import pytest
from mpi4py import MPI

from gsh_fem.errors import InputError
from gsh_fem.fem.domain import box, read_msh
from gsh_fem.material import load_material
from gsh_fem.meshes.column import column
from gsh_fem.static.problem import StaticOptions, StaticProblem, Support, Traction, roller
from tests.conftest import ROOT

COMM = MPI.COMM_WORLD


def write(tmp_path, text, name="m.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD = """
name = "t"
[packing]
rho_g = 2500.0
rho_cp = 1600.0
rho_lp = 1360.0
[elasticity]
B0 = 1e9
"""


def test_material_file_typo_is_named(tmp_path):
    p = write(tmp_path, GOOD.replace("B0 = 1e9", "B0 = 1e9\nxsi = 1.6"))
    with pytest.raises(InputError, match=r"unknown key 'xsi'.*did you mean 'xi'"):
        load_material(p)
    p = write(tmp_path, GOOD.replace("[elasticity]", "[elastic]"))
    with pytest.raises(InputError, match="unknown key 'elastic'"):
        load_material(p)


def test_material_file_problems(tmp_path):
    assert load_material(write(tmp_path, GOOD)).B0 == 1e9
    with pytest.raises(InputError, match="does not exist"):
        load_material(tmp_path / "missing.toml")
    with pytest.raises(InputError, match="not valid TOML"):
        load_material(write(tmp_path, "[packing\nrho_g = 1"))
    with pytest.raises(InputError, match="required parameter 'B0' is missing"):
        load_material(write(tmp_path, GOOD.replace("B0 = 1e9", "")))
    with pytest.raises(InputError, match=r"rho_lp = 1700.0, rho_cp = 1600.0"):
        load_material(write(tmp_path, GOOD.replace("1360.0", "1700.0")))


def test_material_overrides_are_checked():
    with pytest.raises(InputError, match="unknown material parameter 'B_0'.*'B0'"):
        load_material(B_0=1e9)
    with pytest.raises(InputError, match="'B0' = -1.0 must be > 0"):
        load_material(B0=-1.0)


def test_mesh_arguments():
    with pytest.raises(InputError, match="'h' = -0.1"):
        column(COMM, 0.2, 1.0, -0.1)
    with pytest.raises(InputError, match="'width' = 0"):
        column(COMM, 0, 1.0, 0.1)
    with pytest.raises(InputError, match="larger than the geometry"):
        column(COMM, 0.2, 1.0, 5.0)
    with pytest.raises(InputError, match="does not exist"):
        read_msh("no/such/file.msh", COMM, 2)


def test_mesh_file_without_needed_groups(tmp_path):
    f = tmp_path / "c.msh"
    column(COMM, 0.2, 1.0, 0.2, msh_file=f)
    assert f.is_file()
    dom = read_msh(f, COMM, 2, required=("base", "top"))
    assert {"base", "walls_x", "top"} <= set(dom.boundaries)
    with pytest.raises(InputError, match="lacks the physical group.*apex"):
        read_msh(f, COMM, 2, required=("base", "apex"))


@pytest.mark.parametrize("rho", [1300.0, 1360.0, 1600.0, 1700.0, float("nan")])
def test_density_outside_static_range(mat, rho):
    dom = box(COMM, [1.0, 1.0], [2, 2])
    with pytest.raises(InputError, match=r"density|must be a number"):
        StaticProblem(dom, mat, rho, supports=[roller("y0", 1)], options=StaticOptions(verbose=False))


def test_density_field_partly_outside(mat):
    dom = box(COMM, [1.0, 1.0], [2, 2])
    with pytest.raises(InputError, match=r"density 1400.*1650.*\(1360, 1600\)"):
        StaticProblem(
            dom,
            mat,
            lambda x: 1400 + 250 * x[1],
            supports=[roller("y0", 1)],
            options=StaticOptions(verbose=False),
        )


def test_problem_set_up_errors(mat):
    dom = box(COMM, [1.0, 1.0], [2, 2])
    with pytest.raises(InputError, match="boundary 'base' is not in mesh.*x0, x1, y0, y1"):
        StaticProblem(dom, mat, 1500.0, supports=[roller("base", 1)])
    with pytest.raises(InputError, match="at least one support"):
        StaticProblem(dom, mat, 1500.0)
    with pytest.raises(InputError, match="gravity must be 2"):
        StaticProblem(dom, mat, 1500.0, gravity=[0, 0, -9.81], supports=[roller("y0", 1)])
    # a static support or traction is its value at full load: a function of time is a mistake
    with pytest.raises(InputError, match="support on 'y1'.*not functions of time"):
        StaticProblem(dom, mat, 1500.0, supports=[roller("y0", 1), Support("y1", (1,), (lambda t: t,))])
    with pytest.raises(InputError, match="traction on 'y1'.*not a function of time"):
        StaticProblem(
            dom, mat, 1500.0, supports=[roller("y0", 1)], tractions=[Traction("y1", pressure=lambda t: t)]
        )
    for bad, word in [
        ({"degree": 5}, "degree"),
        ({"stiffness_floor": -1.0}, "stiffness_floor"),
        ({"linear_solver": "magic"}, "linear_solver"),
        ({"rtol": 0.5}, "rtol"),
        ({"contact_strain": 2.0}, "contact_strain"),
    ]:
        with pytest.raises(InputError, match=word):
            StaticOptions(**bad).validate()


def run_scene(args, tmp_path):
    cmd = [sys.executable, str(ROOT / "problems" / "column.py"), "--results", str(tmp_path), "--quiet", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize(
    "args,word",
    [
        (["--h", "1e-9"], "would give about"),
        (["--density", "1200"], "outside the static range"),
        (["--set", "B0=-3"], "'B0' = -3.0 must be > 0"),
        (["--set", "rho_loose=5000"], "'rho_loose' = 5000.0 must be 0 (off) or in (rho_bar, rho_cp)"),
        (["--material", "nope.toml"], "does not exist"),
        (["--msh", "nope.msh"], "does not exist"),
    ],
)
def test_scene_reports_bad_input(tmp_path, args, word):
    """A scene with bad input exits non-zero, says why on stderr and in summary.json, and never
    starts solving (no 'snes' record)."""
    r = run_scene(args, tmp_path)
    assert r.returncode == 2  # bad input (1: the physics failed, 3: a crash)
    assert word in r.stderr
    summary = json.loads((tmp_path / "column" / "summary.json").read_text())
    assert summary["status"] == "error" and word in summary["message"]
    assert "snes" not in summary
    assert not list((tmp_path / "column").glob(".partial-*"))


def test_scene_passes_petsc_options(tmp_path):
    """PETSc options on the scene's command line reach the solver."""
    r = run_scene(["--h", "0.1", "-snes_monitor", "-ksp_type", "cg", "-pc_type", "gamg"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "SNES Function norm" in r.stdout
    assert "not used by the solver" not in r.stderr
    summary = json.loads((tmp_path / "column" / "summary.json").read_text())
    assert summary["problem"]["solver"]["ksp"] == "cg" and summary["problem"]["solver"]["pc"] == "gamg"


@pytest.mark.parametrize(
    "scene_name,args,word",
    [
        ("pile", ["--base-sag=-1e-5"], "--base-sag must be >= 0"),
        ("pile", ["--base-sag", "1e-5", "--base", "frictionless"], "--base-sag needs --base rough"),
        ("pile", ["--sag-radius", "1.5"], "--sag-radius is a fraction of the base radius, in (0, 1]"),
        ("pile", ["--construction", "surface", "--core", "1.0"], "--core is a fraction of the base radius"),
        ("pile", ["--base-stiffness=-1e9"], "--base-stiffness = -1000000000.0 must be > 0 Pa/m"),
        ("pile", ["--construction", "surface", "--layers", "1"], "needs 2 to 100 layers"),
        (
            "pile",
            ["--base-mu", "0.5", "--dim", "3"],
            "--base-mu = 0.5: a Coulomb base takes 0 < mu < 10, in 2D",
        ),
        ("pile", ["--method", "dynamic", "--void-capacity", "1"], "void_capacity = 1.0 must lie in"),
        ("biaxial", ["--h-band", "0.003"], "--h-band = 0.003 must lie below --h = 0.002 m"),
        ("biaxial", ["--h-band", "0.001", "--band-angle", "85"], "--band-angle = 85.0 must lie in (-80, 80)"),
        ("biaxial", ["--h-band", "0.001", "--msh", "any.msh"], "--h-band meshes the scene's own sample"),
        ("silo", ["--walls", "rough", "--grain-yield", "0"], "--grain-yield is a yield ratio in (0, 1]"),
        ("silo", ["--strain-gradient", "--degree", "1"], "'degree' = 1 must be >= 2 with strain_gradient"),
        (
            "column",
            ["--strain-gradient", "--gradient-penalty", "0.5"],
            "'gradient_penalty' = 0.5 must be in [1, 1e4]",
        ),
    ],
)
def test_new_scene_options_are_checked(tmp_path, scene_name, args, word):
    """The pile's sinking base and core, the silo's grain-limited walls: bad values stop the
    scene with one message naming the option and its range, before any solve."""
    cmd = [
        sys.executable,
        str(ROOT / "problems" / f"{scene_name}.py"),
        "--results",
        str(tmp_path),
        "--quiet",
        *args,
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode != 0
    assert word in r.stderr
    summary = json.loads((tmp_path / scene_name / "summary.json").read_text())
    assert summary["status"] == "error" and "snes" not in summary


def mpi_scene(name, ranks, args, timeout=120):
    from tests.test_mpi import mpirun

    cmd = [mpirun(), "-n", str(ranks), sys.executable, str(ROOT / "problems" / f"{name}.py"), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


@pytest.mark.mpi
@pytest.mark.parametrize(
    "name,args,word",
    [
        ("column", ["--h", "0"], "argument --h: 0 must be > 0"),
        ("column", ["--h", "abc"], "argument --h: 'abc' is not a number"),
        ("triaxial", ["--densities", "14x0"], "'14x0' is not a comma-separated list of numbers"),
        ("shear_cell", ["--rates", "1,abc"], "'1,abc' is not a comma-separated list of numbers"),
    ],
)
def test_command_line_mistakes_stop_every_rank_with_one_message(tmp_path, name, args, word):
    """A mistyped value on 2 ranks: exit code 2 and the message printed once (rank 0 only),
    not a traceback per rank, before anything is built."""
    r = mpi_scene(name, 2, ["--results", str(tmp_path), *args])
    assert r.returncode == 2
    assert r.stderr.count(word) == 1, r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.mpi
def test_help_prints_once_on_two_ranks():
    r = mpi_scene("silo", 2, ["--help"])
    assert r.returncode == 0 and r.stdout.count("usage: silo.py") == 1


@pytest.mark.mpi
def test_an_unwritable_results_folder_ends_every_rank(tmp_path):
    """--results pointing at a file: rank 0 cannot create the folder; every rank stops with one
    message (it used to leave rank 1 waiting for ever in a broadcast)."""
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    r = mpi_scene("column", 2, ["--results", str(blocker)], timeout=60)
    assert r.returncode == 2
    assert r.stderr.count("cannot write results to") == 1


def test_set_with_an_unknown_key_lists_the_valid_ones(tmp_path):
    r = run_scene(["--set", "foo=1"], tmp_path)
    assert r.returncode == 2
    assert "unknown material parameter 'foo'" in r.stderr and "B0" in r.stderr and "xi" in r.stderr


def test_summary_records_provenance_and_units_and_is_strict_json(tmp_path):
    """summary.json says which code made it (versions, git commit when run from a checkout, the
    start time) and in which units, and holds no non-JSON tokens (nan, inf become null)."""
    r = run_scene(["--h", "0.1"], tmp_path)
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "column" / "summary.json").read_text()

    def refuse(token):
        raise ValueError(f"non-JSON number {token}")

    s = json.loads(text, parse_constant=refuse)
    prov = s["provenance"]
    assert prov["dolfinx"].startswith("0.") and prov["gsh_fem"] and prov["started_utc"].endswith("+00:00")
    assert prov["git_commit"] is None or len(prov["git_commit"]) >= 40
    assert s["units"]["stress, pressure"] == "Pa"


@pytest.mark.mpi
def test_element_tests_scene_on_two_ranks_writes_once_with_a_summary(tmp_path):
    """The mesh-free element tests under mpirun: each line printed once, one summary.json
    with the samples' end states (both on one critical line at 30% strain)."""
    r = mpi_scene("element_tests", 2, ["--results", str(tmp_path), "--strain", "0.3"])
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("triaxial rho0 = 1440") == 1
    s = json.loads((tmp_path / "element_tests" / "summary.json").read_text())
    loose, dense = s["results"]["triaxial"]["1440"], s["results"]["triaxial"]["1560"]
    assert s["status"] == "ok" and loose["status"] == dense["status"] == "ok"
    assert abs(loose["rho_end"] - dense["rho_end"]) < 1.0


def test_a_misspelt_petsc_option_is_named(tmp_path):
    """-ksp_tpye (for -ksp_type) is read by no solver: one warning names it (it used to be
    ignored silently); the run itself goes on."""
    r = run_scene(["--h", "0.1", "-ksp_tpye", "cg"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("PETSc option(s) -ksp_tpye not used by the solver") == 1


def test_dynamic_layer_options_are_checked(mat):
    """An ALE frame needs the Lagrangian frame and an axis; a held T_g needs a continuous T_g;
    a frame axis outside the mesh is named."""
    from gsh_fem.conditions.boundary import HeldTemperature
    from gsh_fem.dynamic.options import DynamicOptions
    from gsh_fem.dynamic.problem import DynamicProblem, isotropic_state

    with pytest.raises(InputError, match=r"frame_axes \(1,\) needs lagrangian = True"):
        DynamicOptions(lagrangian=False, frame_axes=(1,)).validate()
    dom = box(MPI.COMM_WORLD, [0.01, 0.01], [2, 2])
    state = isotropic_state(mat, 1500.0, 1e4)
    with pytest.raises(InputError, match="held T_g on 'y0' needs temperature = 'diffusive'"):
        DynamicProblem(
            dom, mat, state, options=DynamicOptions(temperature="local"), temperatures=[HeldTemperature("y0")]
        )
    with pytest.raises(InputError, match=r"frame axes \(2,\) must lie in \[0, 2\)"):
        DynamicProblem(dom, mat, state, options=DynamicOptions(frame_axes=(2,)))
