"""Static scenes on small meshes, run as a user runs them: physics checks on summary.json."""

import json
import math
import subprocess
import sys

import pytest

from gsh_fem.material import closed_forms as cf
from gsh_fem.material import load_material
from tests.conftest import ROOT
from tests.test_mpi import mpirun

K0 = cf.K0(load_material())  # the default material's uniaxial stress ratio
SEED = ("--material", "glass_beads_seed")  # static pile studies: with the default a one-go pile
# yields at its apex above ~10 deg, so the solver features they test run on the seed's set
STATIC_SEED = ("--method", "static", "--slope", "25", *SEED)


def scene(name, tmp_path, *args, ranks=1):
    script = str(ROOT / "problems" / f"{name}.py")
    cmd = [sys.executable, script, "--results", str(tmp_path), "--quiet", *args]
    if ranks > 1:
        cmd = [mpirun(), "-n", str(ranks), *cmd]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    summary = json.loads((tmp_path / name / "summary.json").read_text())
    return r, summary


def test_silo_frictionless_is_uniaxial(tmp_path):
    r, s = scene("silo", tmp_path, "--walls", "frictionless", "--height", "1.0", "--h", "0.04")
    assert r.returncode == 0, r.stderr
    res = s["results"]
    assert res["K_axis_mean"] == pytest.approx(K0, rel=1e-3)
    assert res["K_wall_mean"] == pytest.approx(K0, rel=2e-3)
    assert res["sigma_avg_rel_error_max"] < 1e-2  # = rho g z (largest near the top: nodal DG stress)
    assert res["base_force"] == pytest.approx(res["weight"], rel=1e-8)


def test_silo_coulomb_saturates_like_janssen(tmp_path):
    """Wall friction carries the weight: the mean vertical stress saturates at rho g lambda,
    lambda = D/(2 mu K) with K the measured wall stress ratio; base + wall forces = weight."""
    r, s = scene("silo", tmp_path, "--walls", "coulomb", "--mu-w", "0.3", "--height", "2.0", "--h", "0.025")
    assert r.returncode == 0, r.stderr
    res = s["results"]
    assert res["base_force"] + res["wall_force"] == pytest.approx(res["weight"], rel=1e-8)
    assert res["base_fraction_of_weight"] < 0.3  # hydrostatic would be 1
    assert res["janssen_fit_rel_rms"] < 0.02
    assert res["K_janssen"] == pytest.approx(res["K_wall_mean"], rel=0.03)
    depth = res["profile"]["depth"]
    lam = res["lambda_fit"]
    assert depth[-1] > 3 * lam and res["saturation"] > 0.9
    assert res["wall_contact"]["slipping"] > 0.9 * res["wall_contact"]["wall_nodes"]


def test_silo_rough_walls_relaxed_by_the_gsh_dynamics(tmp_path):
    """No-slip walls: the one-step elastic solution ends as yield; filling by the GSH dynamics
    (gravity ramped, T_g from the wall shear relaxing the elastic strain) ends static (T_g
    decayed) inside the yield surface, the walls carrying part of the weight; base + wall
    forces = the weight of the (compacted) grains; frictionless walls give base force = weight,
    and every depth went through the oedometric element test of its own stress ramp. The seed's
    set: with the default one the free-surface corners at the no-slip walls leave the yield
    surface and the filling stops (docs/validation.md)."""
    common = ("--height", "0.8", "--h", "0.04", "--overload", "3000", *SEED)
    r, st = scene("silo", tmp_path / "s", "--walls", "no-slip", *common)
    assert st["status"] == "yield"
    r, s = scene("silo", tmp_path / "d", "--walls", "rough", "--method", "dynamic", *common)
    assert r.returncode == 0, r.stderr
    res = s["results"]
    assert res["base_force"] + res["wall_force"] == pytest.approx(res["weight"], rel=1e-6)
    assert res["base_fraction_of_weight"] < 0.9 and res["yield"]["max_Y_end"] < 1.0  # walls still carry
    assert res["yield"]["static"]  # T_g < 0.1 T_alpha everywhere: alpha = 0, stress = pi(u)
    r, f = scene("silo", tmp_path / "f", "--walls", "frictionless", "--method", "dynamic", *common)
    assert r.returncode == 0, r.stderr
    assert f["results"]["base_force"] == pytest.approx(f["results"]["weight"], rel=1e-6)
    # frictionless walls: every depth is an oedometric element test under its own stress ramp
    import numpy as np

    from gsh_fem.homogeneous.soil_tests import oedometric
    from gsh_fem.material import load_material

    prof = f["results"]["profile"]
    depth, s_zz, s_n = (np.array(prof[k]) for k in ("depth", "sigma_zz_wall", "sigma_n_wall"))
    for z in (0.2, 0.4, 0.6):
        i = int(np.argmin(np.abs(depth - z)))
        ramp = lambda t, s=s_zz[i]: 3000.0 + (s - 3000.0) * min(t, 1.0)  # noqa: E731 (--fill-time 1)
        t_end = f["results"]["yield"]["t_end"]
        K = oedometric(load_material("glass_beads_seed"), 1500.0, 3000.0, ramp, t_end, 1e-3)["K"][-1]
        assert s_n[i] / s_zz[i] == pytest.approx(K, rel=1e-3)


def test_a_p2_filling_is_the_oedometric_test_at_every_depth(tmp_path):
    """``--filling-degree 2`` (P2 velocity, DG1 strain): the frictionless silo filled by the
    dynamics carries its weight on the base, and at every depth the wall's stress ratio is the
    oedometric element test of that depth's stress ramp, as with P1 (uniform in each layer:
    both degrees are exact there)."""
    import numpy as np

    from gsh_fem.homogeneous.soil_tests import oedometric

    common = ("--height", "0.8", "--h", "0.08", "--overload", "3000", *SEED, "--method", "dynamic")
    r, f = scene("silo", tmp_path, "--walls", "frictionless", "--filling-degree", "2", *common)
    assert r.returncode == 0 and f["status"] == "ok", r.stderr[-2000:]
    res = f["results"]
    assert res["base_force"] == pytest.approx(res["weight"], rel=1e-6)
    prof = res["profile"]
    depth, s_zz, s_n = (np.array(prof[k]) for k in ("depth", "sigma_zz_wall", "sigma_n_wall"))
    for z in (0.2, 0.4, 0.6):
        i = int(np.argmin(np.abs(depth - z)))
        ramp = lambda t, s=s_zz[i]: 3000.0 + (s - 3000.0) * min(t, 1.0)  # noqa: E731 (--fill-time 1)
        K = oedometric(load_material("glass_beads_seed"), 1500.0, 3000.0, ramp, res["yield"]["t_end"], 1e-3)
        assert s_n[i] / s_zz[i] == pytest.approx(K["K"][-1], rel=1e-3)


def test_silo_3d_slip_walls_are_uniaxial(tmp_path):
    r, s = scene("silo", tmp_path, "--dim", "3", "--walls", "frictionless", "--height", "0.5", "--h", "0.08")
    assert r.returncode == 0, r.stderr
    res = s["results"]
    assert res["K_axis_mean"] == pytest.approx(K0, rel=5e-3)
    assert res["base_force"] == pytest.approx(res["weight"], rel=1e-8)


def test_pile_base_pressure_integrates_to_weight(tmp_path):
    """A static one-go pile of the default material at 8 deg: the base carries the weight, the
    profile integrates to it, the maximum is under the apex."""
    r, s = scene("pile", tmp_path, "--h", "0.08", "--method", "static", "--slope", "8")
    assert r.returncode == 0, r.stderr
    res = s["results"]
    assert res["base_force"] == pytest.approx(res["weight"], rel=1e-8)
    assert res["base_pressure_integral"] == pytest.approx(res["weight"], rel=0.02)
    assert res["weight"] == pytest.approx(res["weight_exact_shape"], rel=1e-9)
    assert res["dip_ratio"] > 0.999


def test_pile_of_the_default_material_yields_statically_and_stands_when_poured(tmp_path):
    """20 deg, 0.5 deg below the jamming angle: built in one go the elastic pile yields at its
    apex (more than the plastic treatment's 2% of the volume); poured by the GSH dynamics it
    ends static inside the yield surface, the base carrying weight plus the load on the slope,
    no dip, p(0) = 0.942 rho g H (0.944 at h = 0.05, the nodal reactions in pairs of nodes,
    which sum to the base force exactly). The cells on the base, constant-strain triangles,
    read 1.34 times the base force in sum and p(0) = 1.41: biased."""
    r, st = scene("pile", tmp_path / "s", "--h", "0.08", "--method", "static")
    assert st["status"] == "yield" and st["results"]["yield"]["yielded_volume_fraction"] > 0.02
    r, s = scene("pile", tmp_path / "d", "--h", "0.08")
    assert r.returncode == 0, r.stderr
    res = s["results"]
    assert res["base_force"] == pytest.approx(res["weight"] + res["surface_load"], rel=1e-8)
    assert res["yield"]["static"] and res["yield"]["max_Y_end"] < 1.0
    assert res["dip_ratio"] == 1.0 and res["p_apex_over_rho_g_H"] == pytest.approx(0.942, abs=0.005)
    assert res["base_pressure_integral"] == pytest.approx(res["base_force"], rel=1e-9)
    assert res["base_pressure_cells"]["base_pressure_integral"] > 1.3 * res["base_force"]


@pytest.mark.parametrize("construction, layers", [("horizontal", 4), ("surface", 8)])
def test_pile_layered_construction_runs_all_stages_without_a_dip(tmp_path, construction, layers):
    """15 deg, layers on a layer-conforming mesh: every stage converges, the base carries the
    weight, and the maximum stays under the apex (Vanel et al.: none for horizontal layers; a
    staircase of cells as the stage surface gave spurious 1-5% dips before)."""
    r, s = scene(
        "pile",
        tmp_path,
        "--h",
        "0.05",
        "--slope",
        "15",
        "--construction",
        construction,
        "--layers",
        str(layers),
        "--method",
        "static",
        *SEED,
    )
    assert r.returncode == 0, r.stderr
    res = s["results"]
    assert res["stage_status"] == ["ok"] * layers
    assert res["base_force"] == pytest.approx(res["weight"], rel=1e-8)
    assert res["dip_ratio"] > 0.999


def test_pile_on_an_elastic_base(tmp_path):
    """A Winkler base (traction -k u_z): the spring force carries the weight exactly, a stiff
    one gives back the rigid base's compression, and a uniform one gives no dip."""
    r, rigid = scene("pile", tmp_path / "rigid", "--h", "0.05", *STATIC_SEED)
    for k, rel in (("1e10", 0.01), ("1e9", 0.05)):
        r, s = scene("pile", tmp_path / k, "--h", "0.05", *STATIC_SEED, "--base-stiffness", k)
        assert r.returncode == 0, r.stderr
        res = s["results"]
        assert res["base_force"] == pytest.approx(res["weight"], rel=1e-8)
        assert res["axis_compression"] == pytest.approx(rigid["results"]["axis_compression"], rel=rel)
        assert res["dip_ratio"] > 0.999


def test_pile_on_a_coulomb_base(tmp_path):
    """A base with friction mu (started from no slip): at mu = 0.3 only the toe slips and the
    pile is the rough-based one (no dip, the weight on the base); at mu = 0.1 it slides (most
    of the base slips, the pile beyond the yield surface)."""
    _, rough = scene("pile", tmp_path / "rough", "--h", "0.05", *STATIC_SEED)
    r, s = scene("pile", tmp_path / "mu", "--h", "0.05", *STATIC_SEED, "--base-mu", "0.3")
    assert r.returncode == 0, r.stderr
    res, contact = s["results"], s["results"]["base_contact"]
    assert 0 < contact["slipping"] < contact["wall_nodes"] // 4
    assert res["base_force"] == pytest.approx(res["weight"], rel=1e-10)
    assert res["dip_ratio"] == 1.0
    assert res["p_apex_over_rho_g_H"] == pytest.approx(rough["results"]["p_apex_over_rho_g_H"], rel=1e-4)
    _, smooth = scene("pile", tmp_path / "smooth", "--h", "0.05", *STATIC_SEED, "--base-mu", "0.1")
    assert smooth["status"] == "yield"
    assert smooth["results"]["base_contact"]["slipping"] > 0.9 * contact["wall_nodes"]


def test_pile_on_a_sinking_base_has_a_dip(tmp_path):
    """A base sinking under the apex by 35% of the pile's own compression there (10 um over
    r < 0.3 R) moves the maximum off the axis to the rim of the sinking part, on 1 and 2 ranks
    alike; without it the maximum is on the axis."""
    r, flat = scene("pile", tmp_path / "flat", "--h", "0.05", *STATIC_SEED)
    assert flat["results"]["dip_ratio"] > 0.999
    runs = []
    for ranks in (1, 2):
        r, s = scene(
            "pile",
            tmp_path / f"sag{ranks}",
            "--h",
            "0.05",
            *STATIC_SEED,
            "--base-sag",
            "1e-5",
            "--sag-radius",
            "0.3",
            ranks=ranks,
        )
        assert r.returncode == 0, r.stderr
        runs.append(s["results"])
    res = runs[0]
    assert 0.6 < res["dip_ratio"] < 0.85
    assert 0.2 < res["r_max_over_R"] < 0.35
    assert res["base_force"] == pytest.approx(res["weight"], rel=1e-8)
    assert res["axis_compression"] == pytest.approx(flat["results"]["axis_compression"], rel=0.3)
    assert runs[1]["dip_ratio"] == pytest.approx(res["dip_ratio"], rel=1e-6)


def test_pile_steeper_than_the_stability_angle_stands_when_built_by_the_dynamics(tmp_path):
    """The seed's set: 30 deg > its static stability angle 26.3 deg: the elastic solve ends as
    yield (at the toe);
    built by the
    GSH dynamics (T_g relaxing the elastic strain while the grains move) the pile ends static
    inside the yield surface; the base carries the weight plus the load on the slope."""
    r, st = scene(
        "pile",
        tmp_path / "s",
        "--h",
        "0.08",
        "--slope",
        "30",
        "--yield-treatment",
        "none",
        "--method",
        "static",
        *SEED,
    )
    assert st["status"] == "yield"  # strictly elastic: beyond the yield surface at the toe
    r, s = scene("pile", tmp_path / "d", "--h", "0.08", "--slope", "30", "--method", "dynamic", *SEED)
    assert r.returncode == 0, r.stderr
    res = s["results"]
    assert res["base_force"] == pytest.approx(res["weight"] + res["surface_load"], rel=1e-8)
    assert res["weight"] == pytest.approx(res["weight_exact_shape"], rel=1e-6)  # mass conserved
    assert res["yield"]["max_Y_end"] < 1.0 and res["yield"]["T_g_max_end"] < 1e-3


def test_sheet_response_integrates_to_the_force(tmp_path):
    r, s = scene("sheet", tmp_path, "--thicknesses", "0.1", "--cells", "6")
    assert r.returncode == 0, r.stderr
    row = s["results"]["sheets"][0]
    assert row["base_reaction_change"] == pytest.approx(row["force"], rel=1e-7)
    assert row["response_integral"] == pytest.approx(row["force"], rel=0.01)
    # single-peaked, narrower than the isotropic tangent linear-elastic response (stress-induced
    # anisotropy); 0.495-0.51 h at this mesh (read on a grid of 0.005 h), 0.500 at the default one
    assert row["hwhm_over_h"] == pytest.approx(0.50, abs=0.011) and not row["double_peak"]
    assert row["hwhm"] < row["hwhm_linear"]


def test_incline_stability_angle_matches_closed_form(tmp_path):
    r, s = scene("incline", tmp_path, "--cells", "6", "--tol", "0.02")
    assert r.returncode == 0, r.stderr
    res = s["results"]
    xi = load_material().xi
    exact = math.degrees(math.atan(math.sqrt(4 * xi - 4 / 3) / (2 * xi + 4 / 3)))
    assert res["stability_angle_deg"] == pytest.approx(exact, rel=3e-3)  # the FEM bisection
    assert res["first_yield_anywhere_deg"] < res["stability_angle_deg"]  # the top row yields first
    assert res["paper_estimate_sb12_deg"] == pytest.approx(
        math.degrees(math.atan(1 / math.sqrt(xi))), abs=0.01
    )


def test_silo_rough_walls_hold_the_grains_up_to_their_yield(tmp_path):
    """Rough walls limited by the grains: the strictly no-slip wall puts the wall layer beyond
    yield (status yield); the grain-limited one converges, every wall node slips at the cap
    (the grains next to the wall at Y = 0.8, mobilised mu ~ 0.8 < tan(phi) = 1.22; the seed's
    set, whose numbers these are),
    the column saturates like Janssen's with lambda = D/(2 mu K) for the mobilised mu and the
    measured wall stress ratio, base + wall = weight; 1 and 2 ranks agree."""
    common = ("--height", "1.0", "--h", "0.04", *SEED)
    r, st = scene("silo", tmp_path / "s", "--walls", "no-slip", *common)
    assert st["status"] == "yield"
    r1, s1 = scene("silo", tmp_path / "n1", "--walls", "rough", *common)
    r2, s2 = scene("silo", tmp_path / "n2", "--walls", "rough", *common, ranks=2)
    assert r1.returncode == 0 and r2.returncode == 0, r2.stderr
    res = s1["results"]
    contact = res["wall_contact"]
    assert contact["slipping"] == contact["wall_nodes"]
    assert 0.75 < contact["grain_limited_mu"]["mean"] < 0.85
    assert res["base_force"] + res["wall_force"] == pytest.approx(res["weight"], rel=1e-8)
    assert res["K_janssen"] == pytest.approx(res["K_wall_mean"], rel=0.05)
    assert res["saturation"] > 0.9
    for key in ("lambda_fit", "base_force", "wall_force", "K_wall_mean"):
        assert s2["results"][key] == pytest.approx(res[key], rel=1e-6), key
    # an overload on top decays with the same lambda (Janssen: sigma = rho g lambda + (q -
    # rho g lambda) exp(-z/lambda))
    r, ov = scene("silo", tmp_path / "q", "--walls", "rough", "--overload", "2000", *common)
    assert r.returncode == 0, r.stderr
    assert ov["results"]["lambda_fit"] == pytest.approx(res["lambda_fit"], rel=0.02)


def test_silo_coulomb_one_vs_two_ranks(tmp_path):
    args = ("--walls", "coulomb", "--height", "1.0", "--h", "0.04")
    r1, s1 = scene("silo", tmp_path / "n1", *args)
    r2, s2 = scene("silo", tmp_path / "n2", *args, ranks=2)
    assert r1.returncode == 0 and r2.returncode == 0, r2.stderr
    for key in ("lambda_fit", "base_force", "wall_force", "K_wall_mean"):
        assert s2["results"][key] == pytest.approx(s1["results"][key], rel=1e-6), key


@pytest.mark.parametrize(
    "name,args,keys",
    [
        (
            "pile",
            ("--h", "0.1", "--method", "static", "--slope", "8"),
            ("base_force", "dip_ratio", "p_apex_over_rho_g_H"),
        ),
        ("incline", ("--cells", "4", "--tol", "0.05"), ("stability_angle_deg",)),
    ],
)
def test_scene_one_vs_two_ranks(tmp_path, name, args, keys):
    r1, s1 = scene(name, tmp_path / "n1", *args)
    r2, s2 = scene(name, tmp_path / "n2", *args, ranks=2)
    assert r1.returncode == 0 and r2.returncode == 0, r2.stderr
    for key in keys:
        assert s2["results"][key] == pytest.approx(s1["results"][key], rel=1e-6), key


def test_sheet_one_vs_two_ranks(tmp_path):
    args = ("--thicknesses", "0.1", "--cells", "4")
    r1, s1 = scene("sheet", tmp_path / "n1", *args)
    r2, s2 = scene("sheet", tmp_path / "n2", *args, ranks=2)
    assert r1.returncode == 0 and r2.returncode == 0, r2.stderr
    a, b = s1["results"]["sheets"][0], s2["results"]["sheets"][0]
    for key in ("base_reaction_change", "response_integral", "std"):
        assert b[key] == pytest.approx(a[key], rel=1e-6), key
