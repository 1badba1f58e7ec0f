"""Time-stepped scenes: triaxial FEM = element test (1 and 2 ranks), shear-cell physics."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import ROOT
from tests.test_mpi import mpirun


def scene(name, ranks, out, *extra):
    cmd = [
        mpirun(),
        "-n",
        str(ranks),
        sys.executable,
        str(ROOT / "problems" / f"{name}.py"),
        "--results",
        str(out),
        "--quiet",
        *extra,
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    summary = json.loads((out / name / "summary.json").read_text())
    return r.returncode, summary


TRIAXIAL = ("--h", "0.025", "--strain", "0.06", "--densities", "1440,1560", "--rtol", "1e-5")


@pytest.mark.parametrize("dim", ["3", "2", "axi"])
def test_triaxial_scene_equals_element_test_on_one_and_two_ranks(tmp_path, dim, pictures):
    """Smooth platens keep the sample homogeneous: the lab readings (platen force / area,
    platen travel, volume) equal the element test; 1 and 2 ranks agree; the loose sample
    contracts, the dense one is stiffer and (3D, axisymmetric) peaks and dilates."""
    rc1, s1 = scene("triaxial", 1, tmp_path / "n1", "--dim", dim, *TRIAXIAL)
    # 2 ranks: the dense sample alone (it peaks and dilates; each sample is its own run)
    rc2, s2 = scene("triaxial", 2, tmp_path / "n2", "--dim", dim, *TRIAXIAL, "--densities", "1560")
    assert rc1 == rc2 == 0 and s1["status"] == s2["status"] == "ok", (s1.get("message"), s2.get("message"))
    for rho in ("1440", "1560"):
        assert s1["results"][rho]["element_test_q_deviation_over_p0"] < 2e-3  # the time error at rtol 1e-5
    r1, r2 = s1["results"]["1560"], s2["results"]["1560"]
    for key in ("rho_end", "q_over_p_end", "q_over_p_peak", "volumetric_strain_end"):
        assert r2[key] == pytest.approx(r1[key], rel=1e-6), key
    loose, dense = s1["results"]["1440"], s1["results"]["1560"]
    assert loose["volumetric_strain_end"] > 0 and not loose["dilates_after_compaction"]
    if dim != "2":  # in plane strain the dense sample still compacts at 6% (peak later)
        assert dense["dilates_after_compaction"] and dense["q_over_p_peak"] > dense["q_over_p_end"] + 0.05
    assert dense["q_over_p_peak"] > loose["q_over_p_peak"] + 0.3
    for f in ("triaxial.png", "curves_1560.csv", "fields_1560.xdmf", "fields_1560.h5"):
        assert (tmp_path / "n2" / "triaxial" / f).stat().st_size > 0


def test_shear_cell_bagnold_scaling(tmp_path):
    """Rate-controlled simple shear at constant normal stress: rate independent at low rate,
    tau - tau_c ~ rate^2 at high rate [3b-17]; T_g = v_s in the hypoplastic regime [TgVs]."""
    rc, s = scene("shear_cell", 1, tmp_path, "--rates", "0.01,100,200,400", "--ny", "4", "--strain", "1")
    assert rc == 0 and s["status"] == "ok"
    runs = s["results"]["runs"]
    assert runs[0]["T_g"] == pytest.approx(0.01 / 2**0.5, rel=2e-2)
    assert s["results"]["bagnold"]["exponent"] == pytest.approx(2.0, abs=0.1)
    # the homogeneous layer equals the element test of simple shear at constant normal stress
    from gsh_fem.homogeneous.soil_tests import simple_shear
    from gsh_fem.material import load_material

    rec = -simple_shear(load_material(), 1500.0, 1e5, 100.0, 1.0, rtol=1e-6)["tau"]
    assert runs[1]["tau"] == pytest.approx(rec[-1], rel=1e-3)
    # [3b-18a] at fixed normal stress: the density falls with the rate as the mesh-free steady shear's
    for run in runs[1:]:
        assert run["rho"] == pytest.approx(run["uniform"]["rho"], abs=2e-3)  # kg/m^3, after strain 1
    assert runs[-1]["rho"] < runs[1]["rho"] - 0.05
    prof = s["results"]["profile"]
    v = prof["v_x"]
    assert v[0] == pytest.approx(0.0, abs=1e-12) and v[-1] == pytest.approx(400 * 0.02, rel=1e-9)


def test_shear_cell_at_constant_volume_gives_the_bagnold_coefficients(tmp_path):
    """At fixed density (the critical density of 10 kPa) P - P_c and sigma_s - sigma_c grow as
    v_s^2 with e1, e2 of closed_forms.bagnold_coefficients [3b-17a] (within 1e-3: the closed form
    takes the hypoplastic T_g, the fit the cell's); every run's mean P and sigma_s equal the
    mesh-free critical state of its density and rate; the plate's normal stress is read off."""
    from gsh_fem.material import closed_forms as cf
    from gsh_fem.material import load_material

    rho = float(f"{cf.critical_density(load_material(), 1e4, cf.rate_tensor('simple_shear', 1e-2)):.10g}")
    sweep = ("--rates", "0.01,141.4,424.3,1414.2", "--ny", "2", "--length", "0.01")
    rc, s = scene(
        "shear_cell",
        1,
        tmp_path,
        "--constant-volume",
        "--rho0",
        f"{rho:.10g}",
        "--normal-stress",
        "1e4",
        *sweep,
    )
    assert rc == 0 and s["status"] == "ok", s.get("message")
    fit = s["results"]["bagnold_fixed_density"]
    assert fit["exponent_P"] == pytest.approx(2.0, abs=0.01) and fit["exponent_sigma_s"] == pytest.approx(
        2.0, abs=0.005
    )
    assert fit["e1"] == pytest.approx(fit["e1_closed_form"], rel=1.5e-3)
    assert fit["e2"] == pytest.approx(fit["e2_closed_form"], rel=1e-3)
    for run in s["results"]["runs"]:
        u = run["uniform"]
        assert run["rho"] == pytest.approx(rho, rel=1e-12)
        assert run["P"] == pytest.approx(u["P"], rel=1e-7) and run["sigma_s"] == pytest.approx(
            u["sigma_s"], rel=1e-7
        )
        assert run["mu"] == pytest.approx(u["mu"], rel=1e-7)  # tau over the plate's normal stress
    assert s["results"]["runs"][-1]["P"] > 2.9 * s["results"]["runs"][0]["P"]  # Bagnold dominates


@pytest.mark.parametrize("tau,creeps", [(3e4, True), (5e4, False)])
def test_shear_cell_creep_below_and_acceleration_above_critical_stress(tmp_path, tau, creeps):
    """Stress control: below the critical stress (0.42 p for the default material) the layer
    creeps to rest (T_g decays); above it the shear rate runs away [scs] to the Bagnold branch."""
    rc, s = scene(
        "shear_cell", 1, tmp_path, "--mode", "stress", "--tau", str(tau), "--time", "1", "--ny", "4"
    )
    assert s["status"] in ("ok", "runaway")
    rate = s["results"]["final_shear_rate"]
    if creeps:
        assert 0 <= rate < 1e-2 and s["results"]["runs"][0]["T_g"] < 2e-2  # from 0.71 at the start
    else:
        assert rate > 10.0


def test_element_tests_scene_runs_every_program(tmp_path):
    """problems/element_tests.py --test all on a loose sample: one CSV and PNG per program, the
    curves physically ordered (triaxial compaction, creep strain growing ever slower)."""
    import csv

    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "problems" / "element_tests.py"),
            "--test",
            "all",
            "--densities",
            "1440",
            "--results",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    out = tmp_path / "element_tests"
    for name in ("triaxial", "extension", "undrained", "isotropic", "simple-shear", "creep", "tapping"):
        assert (out / f"{name}.png").stat().st_size > 1000
        rows = list(csv.DictReader(open(out / f"{name}_1440.csv")))
        assert len(rows) > 10
    creep = list(csv.DictReader(open(out / "creep_1440.csv")))
    g = [float(row["shear_strain"]) for row in creep]
    t = [float(row["t"]) for row in creep]
    assert g[-1] > g[len(g) // 2] > 0
    rate_mid = (g[len(g) // 2] - g[len(g) // 2 - 1]) / (t[len(g) // 2] - t[len(g) // 2 - 1])
    rate_end = (g[-1] - g[-2]) / (t[-1] - t[-2])
    assert rate_end < 0.5 * rate_mid  # decelerating creep


CUT = ("--dim", "2", "--h", "0.025", "--strain", "0.03", "--densities", "1560")
CUT_CHECKPOINTS = ("--checkpoint-every", "15", "--write-every", "5")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The run the interrupted ones must reproduce (1 rank, checkpointed as they are)."""
    out = tmp_path_factory.mktemp("uninterrupted")
    rc, s = scene("triaxial", 1, out, *CUT, *CUT_CHECKPOINTS)
    assert rc == 0 and s["status"] == "ok"
    return out / "triaxial", s["results"]["1560"]


def _ranks_of(out):
    """The scene's python processes writing into ``out`` (mpirun's children or grandchildren)."""
    found = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True).stdout.split()
    exe = sys.executable.encode()
    ranks = sorted(int(q) for q in found if Path(f"/proc/{q}/cmdline").read_bytes().startswith(exe))
    assert ranks, found
    return ranks


def _open_mpi():
    version = subprocess.run([mpirun(), "--version"], capture_output=True, text=True)
    return "Open MPI" in version.stdout + version.stderr


def _start_and_stop(out, ranks, stop):
    """Start the checkpointed triaxial run, wait until step 20 is reported, then ``stop(proc)``."""
    import time

    cmd = [
        sys.executable,
        str(ROOT / "problems" / "triaxial.py"),
        *CUT,
        *CUT_CHECKPOINTS,
        "--results",
        str(out),
    ]
    if ranks > 1:
        cmd = [mpirun(), "-n", str(ranks), *cmd]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    for line in proc.stdout:  # wait until it is stepping, past the first periodic checkpoint
        if "step    20" in line or time.time() - t0 > 120:
            break
    stop(proc)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def _same_run(folder, reference):
    """The restarted run's results, counts and field file equal the uninterrupted run's."""
    ref_dir, ref = reference
    s = json.loads((folder / "summary.json").read_text())
    r = s["results"]["1560"]
    assert s["status"] == "ok"
    for key in ("rho_end", "q_over_p_end", "volumetric_strain_end"):
        assert r[key] == pytest.approx(ref[key], rel=1e-9), key
    for key in ("steps", "rejected_steps", "newton_iterations", "linear_iterations"):
        assert r[key] == ref[key], key
    steps = [
        (folder / "fields_1560.xdmf").read_text().count("<Time "),
        (ref_dir / "fields_1560.xdmf").read_text().count("<Time "),
    ]
    assert steps[0] == steps[1] > 10
    assert not list(folder.glob(".partial-*"))


@pytest.mark.parametrize("ranks,sig,again", [(1, "SIGTERM", 2), (2, "SIGINT", 1)])
def test_a_signal_stops_the_run_at_a_step_and_the_restart_continues_it(
    tmp_path, uninterrupted, ranks, sig, again
):
    """SIGTERM (a batch system's stop) or Ctrl-C (SIGINT to mpirun) in the middle of stepping:
    the step in progress is finished, every rank stops there (a checkpoint written at that
    step, not only at the periodic ones), exit code 130, summary.json says 'interrupted', no
    .partial-* folder; --restart, on another number of ranks, then gives the uninterrupted
    run's results, counts and field file (PETSc used to turn the signal into a failed step that
    the stepper retried)."""

    def stop(proc):
        if (
            ranks > 1 and _open_mpi()
        ):  # its mpirun kills the ranks itself: signal them, as a batch system does
            for pid in _ranks_of(tmp_path):
                os.kill(pid, getattr(signal, sig))
        else:  # MPICH's mpirun passes the signal on to every rank
            proc.send_signal(getattr(signal, sig))

    rc, err = _start_and_stop(tmp_path, ranks, stop)
    folder = tmp_path / "triaxial"
    assert rc == 130, err[-2000:]
    s = json.loads((folder / "summary.json").read_text())
    assert s["status"] == "interrupted"
    assert not list(folder.glob(".partial-*"))
    ck = np.load(folder / "checkpoint_1560.npz")
    assert int(ck["scalars"][1]) >= 20 and int(ck["scalars"][1]) % 15 != 0  # written at the stop
    rc, _ = scene("triaxial", again, tmp_path, *CUT, *CUT_CHECKPOINTS, "--restart")
    assert rc == 0
    _same_run(folder, uninterrupted)


def test_a_restart_never_mixes_two_runs(tmp_path, uninterrupted):
    """A restart with changed physics, loads or options, without a checkpoint, or from a
    truncated one is refused with exit code 2, naming what changed or the file."""
    import shutil

    shutil.copytree(uninterrupted[0], tmp_path / "triaxial")
    (tmp_path / "triaxial" / "summary.json").unlink()
    for change, named in (
        (("--p0", "9e4"), "p0"),
        (("--set", "B0=9e9"), "material"),
        (("--rtol", "3e-5"), "rtol"),
    ):
        rc, bad = scene("triaxial", 2, tmp_path, *CUT, *change, "--restart")
        assert rc == 2 and "belongs to another run" in bad["message"] and named in bad["message"], bad[
            "message"
        ]
    rc, none = scene("triaxial", 1, tmp_path / "fresh", *CUT, "--restart")
    assert rc == 2 and "no checkpoint" in none["message"]
    ck = tmp_path / "triaxial" / "checkpoint_1560.npz"
    ck.write_bytes(ck.read_bytes()[:100])  # truncated
    rc, broken = scene("triaxial", 1, tmp_path, *CUT, "--restart")
    assert rc == 2 and "cannot be read" in broken["message"] and str(ck) in broken["message"]


def test_a_killed_rank_loses_only_the_steps_after_the_last_checkpoint(tmp_path, uninterrupted):
    """SIGKILL of one rank mid-step (a node lost): mpirun ends the job, nothing half-written
    is published (the private folder stays behind); --restart removes that folder and, from
    the last periodic checkpoint, gives the uninterrupted run's results."""

    def kill_a_rank(proc):
        os.kill(_ranks_of(tmp_path)[-1], signal.SIGKILL)

    rc, _ = _start_and_stop(tmp_path, 2, kill_a_rank)
    folder = tmp_path / "triaxial"
    assert rc != 0 and not (folder / "summary.json").exists()
    assert not list(folder.glob("fields_*")) and not list(folder.glob("curves_*"))
    assert list(folder.glob(".partial-*"))  # the killed run's private folder
    rc, _ = scene("triaxial", 2, tmp_path, *CUT, *CUT_CHECKPOINTS, "--restart")
    assert rc == 0
    _same_run(folder, uninterrupted)


BIAXIAL_CUT = ("--width", "0.008", "--height", "0.024", "--h", "0.002", "--degree", "1", "--strain", "0.004")


def test_biaxial_restart_continues_a_stopped_run(tmp_path):
    """The biaxial scene's checkpoints: SIGTERM at step 20 of a small sample (1 rank) writes a
    checkpoint at that step and ends with 'interrupted'; --restart then gives the
    uninterrupted run's curves, localisation record, counts and field file; a restart without
    a checkpoint is refused before the mesh is built, and the scenes that write none do not
    offer the options."""
    import time

    args = (*BIAXIAL_CUT, "--checkpoint-every", "10", "--write-every", "5", "--no-pictures")
    rc, ref = scene("biaxial", 1, tmp_path / "a", *args)
    assert rc == 0 and ref["status"] == "ok"
    out = tmp_path / "b"
    cmd = [sys.executable, str(ROOT / "problems" / "biaxial.py"), *args, "--results", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    for line in proc.stdout:  # past the first periodic checkpoint
        if "step    20" in line or time.time() - t0 > 120:
            break
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=120)
    stopped = json.loads((out / "biaxial" / "summary.json").read_text())
    assert proc.returncode == 130 and stopped["status"] == "interrupted"
    rc, again = scene("biaxial", 1, out, *args, "--restart")
    assert rc == 0 and again["status"] == "ok"
    a, b = ref["results"], again["results"]
    for key in ("steps", "rejected_steps", "newton_iterations"):
        assert b[key] == a[key], key
    assert b["peak"]["q_over_p"] == pytest.approx(a["peak"]["q_over_p"], rel=1e-9)
    for name in ("curves.csv", "localisation.csv"):
        assert (out / "biaxial" / name).read_text() == (tmp_path / "a" / "biaxial" / name).read_text(), name
    times = [(f / "biaxial" / "fields.xdmf").read_text().count("<Time ") for f in (out, tmp_path / "a")]
    assert times[0] == times[1] > 10
    rc, none = scene("biaxial", 1, tmp_path / "fresh", *args, "--restart")
    assert rc == 2 and "no checkpoint" in none["message"]
    r = subprocess.run(
        [sys.executable, str(ROOT / "problems" / "shear_cell.py"), "--restart"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "unknown option(s): --restart" in r.stderr


REGULARISED = ("--strain-gradient", "--yield-treatment", "plastic")  # l_g, c_rho of the material file


def test_shear_cell_band_has_the_gradient_length_width(tmp_path):
    """A dense layer (1570) sheared at 1 /s under 100 kPa, seeded by a warmer layer at mid-height:
    with the lengths one band forms there, 8.3 d wide at half maximum (8.33 / 8.26 / 8.21 d on
    16 / 32 / 64 cells, benchmarks/shear_band.py; measured bands 5-10 d, Fenistein & van Hecke
    2003), looser than the solid outside (rho_F < rho_S [92]). (Without them the run is lost
    within 0.02 s: benchmarks/shear_band.py.)"""
    layer = ("--degree", "2", "--ny", "16", "--height", "0.02", "--length", "0.00125", "--rho0", "1570")
    layer += ("--hot-layer", "1", "--strain", "2", "--shear-rate", "1")
    rc, s = scene("shear_cell", 1, tmp_path / "lengths", *layer, *REGULARISED)
    assert rc == 0 and s["status"] == "ok", s.get("message")
    band = s["results"]["runs"][0]["band"]
    assert band["width_d"] == pytest.approx(8.33, rel=0.03)
    assert band["centre_m"] == pytest.approx(0.01, abs=5e-4)
    assert band["rho_band"] < band["rho_outside"] - 15


def test_at_given_volume_the_band_sits_at_a_plate_with_a_width_the_rate_leaves(tmp_path):
    """The same layer between plates at a fixed gap: the band forms against a plate (fixed-volume
    shear is unstable to density waves with their extremes at the plates: test_dynamic.py's
    plate dilation), 7.54 d wide at 1 /s read as its mirror image (bands.wall_reading) and 7.05
    d at 100 /s, where the shear stress has risen by a third (the seed: at given volume the
    width stays, sigma_s grows with the rate; under pressure control the band widens instead)."""
    layer = ("--degree", "2", "--ny", "16", "--height", "0.02", "--length", "0.00125", "--rho0", "1570")
    layer += ("--hot-layer", "1", "--strain", "2", "--rates", "1,100", "--constant-volume")
    rc, s = scene("shear_cell", 1, tmp_path / "volume", *layer, *REGULARISED)
    assert rc == 0 and s["status"] == "ok", s.get("message")
    slow, fast = s["results"]["runs"]
    for run, width in ((slow, 7.54), (fast, 7.05)):
        assert run["band"]["wall"] in ("bottom", "top")
        assert run["band"]["width_d"] == pytest.approx(width, rel=0.03)
        assert run["band"]["rho_band"] < run["band"]["rho_outside"] - 20
    assert fast["sigma_s"] / slow["sigma_s"] == pytest.approx(1.328, rel=0.02)
