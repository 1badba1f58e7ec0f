"""Flow down an incline: the closed forms of the layer (at rest, local steady flow, the steepest
steady friction) and the FEM scene (starts on the local steady state, conserves mass, localizes
as the plane-wave analysis predicts, 1 and 2 ranks agree, the held T_g)."""

import csv
import math

import numpy as np
import pytest

from gsh_fem.constants import G
from gsh_fem.errors import InputError
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import pointwise
from tests.test_dynamic_scenes import scene


@pytest.mark.parametrize("theta", [0.0, 10.0, 23.0])
def test_layer_at_rest_carries_the_weight_and_its_shear(mat, theta):
    u = cf.layer_strain_at_rest(mat, 1450.0, theta, 250.0)
    s = pointwise.stress_one(u, 1450.0, mat)
    assert s[1, 1] == pytest.approx(250.0, rel=1e-10)
    assert -s[0, 1] / s[1, 1] == pytest.approx(math.tan(math.radians(theta)), abs=1e-12)
    assert u[0, 0] == u[2, 2] == 0.0  # built in one go: no strain along the plane


def test_no_layer_at_rest_beyond_the_stability_angle(mat):
    with pytest.raises(ValueError, match="static yield surface is reached at 23.19"):
        cf.layer_strain_at_rest(mat, 1450.0, 23.3, 250.0)


def test_a_layer_at_rest_starts_past_its_yield_angle_where_its_friction_peaks(mat):
    """Along the one-go strain ray the friction -sigma_xy/sigma_yy rises past the yield ray
    (Y = 1, 23.19 deg) to a maximum (23.83 deg): the layer's elastic state ends there."""
    gmax = math.sqrt(4 * mat.xi - 4 / 3)
    g = np.linspace(0.5, 3.0, 5001) * gmax
    u = np.zeros((len(g), 3, 3))
    u[:, 0, 1] = u[:, 1, 0] = g / 2
    u[:, 1, 1] = -1.0
    s = pointwise.stress(u, 1400.0, mat)
    brute = math.degrees(math.atan(np.max(-s[:, 0, 1] / s[:, 1, 1])))
    assert cf.layer_start_deg(mat) == pytest.approx(brute, abs=2e-4)
    assert cf.layer_start_deg(mat) - cf.incline_stability_deg(mat) == pytest.approx(0.634, abs=0.002)


def test_local_layer_flow_has_friction_tan_theta_and_the_weight_of_its_density(mat):
    theta, h, N0 = 23.0, 0.01, 12.0
    f = cf.local_layer_flow(mat, theta, h, N0, n=11)
    mu = [cf.simple_shear_at_normal_stress(mat, N, r).mu for N, r in zip(f.N, f.shear_rate, strict=True)]
    assert mu == pytest.approx([math.tan(math.radians(theta))] * len(mu), abs=1e-9)
    weight = N0 + G * math.cos(math.radians(theta)) * np.trapezoid(f.rho, f.depth)
    assert f.N[-1] == pytest.approx(weight, rel=1e-12)
    assert f.velocity[-1] == 0.0 and np.all(np.diff(f.velocity) < 0)  # zero at the base
    # GSH's rate at a given friction hardly depends on the pressure: no Bagnold profile
    beta = np.polyfit(np.log(f.N[1:]), np.log(f.shear_rate[1:]), 1)[0]
    assert 0.0 < beta < 0.15


def test_the_steady_friction_at_low_pressure_has_a_maximum(mat):
    """At 100 Pa the flow dilates with the rate, and the friction passes a maximum (tan 25.2
    deg, near 90 /s): no steady state on steeper planes at that pressure."""
    mu_max, rate = cf.largest_steady_friction(mat, 100.0)
    assert math.degrees(math.atan(mu_max)) == pytest.approx(25.24, abs=0.02)
    for r in (0.7 * rate, 1.3 * rate):
        assert cf.simple_shear_at_normal_stress(mat, 100.0, r).mu < mu_max - 1e-3


def test_at_a_few_pascals_the_friction_falls_and_rises_again_before_the_branch_ends(mat):
    """At 16 Pa mu(rate) has a local maximum (40 /s), a minimum (47 /s: the seed's "Shear
    Stress Minimum" under pressure control) and rises again to the end of the steady branch
    (56 /s, the density at rho_bar), which holds the largest friction."""
    mu = {r: cf.simple_shear_at_normal_stress(mat, 16.1, r).mu for r in (40.0, 47.5, 55.5)}
    assert mu[40.0] > mu[47.5] + 3e-4 and mu[55.5] > mu[40.0] + 1e-3
    mu_max, rate = cf.largest_steady_friction(mat, 16.1)
    assert rate == pytest.approx(56.4, abs=0.3) and mu_max > mu[55.5]
    with pytest.raises(ValueError, match="no steady simple shear"):
        cf.simple_shear_at_normal_stress(mat, 16.1, 1.01 * rate)
    # a friction above the local maximum is reached near the end of the branch
    s = cf.local_rate_of_friction(mat, 16.1, 0.4320)
    assert s.mu == pytest.approx(0.4320, abs=1e-12) and 2 * s.v[0, 1] > 50.0


def test_incline_flow_starts_steady_conserves_mass_and_localizes(tmp_path):
    """22.9 deg, 1 cm: the FEM started on the local rheology's steady state keeps it (surface
    speed to 1.3% after 0.05 s), conserves mass (ALE normal to the plane), then localizes (the
    local state is linearly unstable: growth 6.2 /s at wavelength 2 h)."""
    rc, s = scene("incline_flow", 1, tmp_path, "--angles", "22.9", "--ny", "8", "--time", "1")
    assert rc == 0
    r = s["results"]["runs"][0]
    assert r["growth_rate_2h"] == pytest.approx(6.18, abs=0.02)
    assert abs(r["mass_change"]) < 1e-5
    assert r["outcome"] == "localized" and r["rate_spread"] > 10
    rows = list(csv.DictReader(open(tmp_path / "incline_flow" / "history.csv")))
    early = min(rows, key=lambda row: abs(float(row["t"]) - 0.05))
    # 8 cells and the T_g diffusion (length 2.5 mm, in 1 cm) move the surface speed by 1.3%
    assert float(early["u_surface"]) == pytest.approx(r["local_u_surface"], rel=2e-2)


def test_incline_flow_on_two_ranks_and_in_3d_agrees(tmp_path):
    """The same layer on 1 and 2 ranks (to 1e-8) and as a 3D slab periodic across the slope
    (1.1e-3 at 4 cells: tetrahedra against triangles)."""
    args = ("--angles", "22.9", "--ny", "4", "--time", "0.1")
    runs = [
        scene("incline_flow", n, tmp_path / f"{n}{d}", *args, "--dim", d)
        for n, d in ((1, "2"), (2, "2"), (1, "3"))
    ]
    assert all(rc == 0 for rc, _ in runs)
    r1, r2, r3 = (s["results"]["runs"][0] for _, s in runs)
    for key in ("u_surface", "rate_spread", "density_range", "mass_change"):
        assert r2[key] == pytest.approx(r1[key], rel=1e-8, abs=1e-12), key
    for key in ("u_surface", "u_mean", "T_g", "rho"):
        assert r3[key] == pytest.approx(r1[key], rel=2e-3), key


def test_tilted_layers_start_stop_and_restart_later_the_longer_they_rest(tmp_path):
    """Tilted up at 1 deg/s (quasi-static): a layer built in one go starts within 0.02 deg of
    closed_forms.layer_start_deg (23.83 deg, 0.63 deg past the yield angle); one built by the
    dynamics (gravity ramped on grains poured at the surface load, 1e4 s of relaxation) holds
    6 deg longer (29.82 deg: the relaxed state, near the mesh-free crept layer's 29.20). The
    flow at 23.1 deg tilted back to 22.5 deg (below the jamming angle) halves its speed within
    1.5 s and falls below 1 mm/s 25 s after the tilt ends, its mass kept; tilted up again it
    restarts above the jamming angle, and the later the longer it has rested (24.41 deg after
    5 s, 28.27 deg after 500 s: its T_g decays as 1/t), below the relaxed layer."""
    tilt = ("--mode", "tilt", "--ny", "8", "--tilt-rate", "1")
    rc, s = scene("incline_flow", 1, tmp_path / "short", *tilt, "--rest", "5")
    rc2, s2 = scene("incline_flow", 1, tmp_path / "long", *tilt, "--rest", "500", "--no-pictures")
    assert rc == rc2 == 0, (s.get("message"), s2.get("message"))
    res = s["results"]
    start, filled, stop = res["start"], res["start_filled"], res["stop"]
    assert start["started"] and start["start_angle_deg"] == pytest.approx(start["closed_form_deg"], abs=0.02)
    assert start["start_angle_deg"] > res["yield_angle_deg"] + 0.5
    assert filled["started"] and filled["start_angle_deg"] == pytest.approx(29.82, abs=0.05)
    assert abs(filled["start_angle_deg"] - stop["restart"]["mesh_free_crept_deg"]) < 1.0
    assert stop["stopped"] and stop["half_speed_time"] < 1.5 and 20 < stop["stop_time_after_tilt_s"] < 30
    assert abs(stop["mass_change"]) < 1e-5
    early, late = stop["restart"], s2["results"]["stop"]["restart"]
    assert early["started"] and late["started"]
    assert res["jamming_angle_deg"] + 1 < early["start_angle_deg"] < late["start_angle_deg"] - 3
    assert late["start_angle_deg"] < filled["start_angle_deg"]
    assert (tmp_path / "short" / "incline_flow" / "history_restart.csv").stat().st_size > 0


def test_a_layer_far_above_its_stability_angle_accelerates_until_it_dilates_to_rho_bar(tmp_path):
    """At 30 deg (no steady state: the local rheology's steepest is 23.4 deg) the layer
    accelerates (surface 0.31 -> 0.50 m/s in 0.09 s, from the local steady layer at 23.27 deg)
    until its surface dilates to rho_bar, the end of GSH's dense branch: the run ends there and
    says so (not a solver failure)."""
    rc, s = scene("incline_flow", 1, tmp_path, "--angles", "30", "--ny", "8", "--time", "0.5")
    assert rc == 0 and s["status"] == "ok"
    run = s["results"]["runs"][0]
    assert run["outcome"] == "rho_bar" and run["state_when_stopped"] == "accelerating"
    assert (
        run["rho_bar_at_y"] > 0.009
        and 0.05 < run["t"] < 0.15
        and run["u_surface"] > 1.5 * run["local_u_surface"]
    )


def test_an_absorbing_base_stops_a_thin_layer_above_the_jamming_angle(tmp_path):
    """A 2 mm layer at 22.9 deg (above the jamming angle 22.71) flows on an adiabatic base but
    stops within 1 s on one that takes up T_g (T_g + l dT_g/dn = 0, l = 1 d): a finite h_stop
    from the wall's loss of agitation; with l = 1e6 d the wall is adiabatic again."""
    layer = ("--angles", "22.9", "--thicknesses", "0.002", "--ny", "8", "--no-pictures")
    runs = {}
    for name, base in (
        ("adiabatic", ()),
        ("absorbing", ("--base-T", "absorbing")),
        ("far", ("--base-T", "absorbing", "--wall-length", "1e6")),
    ):
        rc, s = scene("incline_flow", 1, tmp_path / name, *layer, *base)
        assert rc == 0, s.get("message")
        runs[name] = s["results"]["runs"][0]
    assert runs["absorbing"]["outcome"] == "stopped" and runs["absorbing"]["u_surface"] < 1e-3
    assert runs["adiabatic"]["outcome"] != "stopped" and runs["adiabatic"]["u_surface"] > 0.02
    # the accelerating flow amplifies any difference (here 2e-3 from a flux of 1e-6 of l = 1 d's)
    assert runs["far"]["u_surface"] == pytest.approx(runs["adiabatic"]["u_surface"], rel=1e-2)


def test_the_gradient_energies_keep_an_incline_flow_from_localizing(tmp_path):
    """With the strain- and density-gradient energies (l_g = 4 d, c_rho = 10; P2, 16 cells; a
    surface load of 20 d; walls holding the starting layer's gradients) the 1 cm layer at 22.9
    deg of the default material shears uniformly (shear-rate spread 1.004, density range 25
    kg/m^3 against the local layer's 36), where without them it forms a dilated basal band
    (spread 6 after 0.5 s); the surface speed is that of 32 cells to 2e-4 (0.2514; the local
    layer's 0.2034, unstable at this angle: docs/dynamics.md)."""
    layer = ("--degree", "2", "--ny", "16", "--surface-load", "20", "--time", "0.5", "--no-pictures")
    rc, s = scene("incline_flow", 1, tmp_path, *layer, "--strain-gradient", "--jacobian-reuse", "0.3")
    assert rc == 0, s.get("message")
    run = s["results"]["runs"][0]
    assert run["rate_spread"] < 1.05 and run["density_range"] < 30
    assert run["u_surface"] == pytest.approx(0.25144, rel=1e-3)


def test_with_the_loose_bound_a_layer_flows_steadily_at_28_deg_with_bagnold_s_profile(tmp_path):
    """glass_beads_loose_bound (docs/validation.md, "The loose bound"): at 28 deg, 5 deg above the
    jamming angle and inside the stable window of its steady shear (from I = 0.117, 25.9 deg at
    100 Pa, to 34.3 deg), a 1 cm layer flows steadily with the gradient energies as without them
    (Fr 1.2520 against P1's 1.25245 on the same cells, 2.2% above the local rheology's 1.2255:
    T_g diffusion), the shear rate growing as N^0.575 (P1: 0.568; Bagnold: 0.5), packing 0.572 (slow
    glass-bead flows: 0.57-0.60). The default material has no steady flow there (it accelerates
    until it dilates to rho_bar: steepest local flow 23.4-25.2 deg)."""
    layer = ("--material", "glass_beads_loose_bound", "--angles", "28", "--thicknesses", "0.01", "--ny", "8")
    opts = ("--degree", "2", "--strain-gradient", "--surface-load", "10", "--time", "0.5", "--no-pictures")
    rc, s = scene("incline_flow", 1, tmp_path, *layer, *opts, "--jacobian-reuse", "0.3")
    assert rc == 0, s.get("message")
    run = s["results"]["runs"][0]
    assert run["outcome"] == "steady" and abs(run["mass_change"]) < 1e-5
    assert run["Fr"] == pytest.approx(run["local_Fr"], rel=0.03)
    assert run["Fr"] == pytest.approx(1.25245, rel=1e-3)
    assert run["bagnold_beta"] == pytest.approx(0.575, abs=0.015)  # P1, 16 cells, 4 s: 0.568
    assert run["rho"] / 2500 == pytest.approx(0.572, abs=0.001)
    assert s["results"]["steepest_local_flow_deg"] > 33.0


def test_a_layer_of_the_flow_material_at_28_deg_flows_inside_pouliquen_s_band(tmp_path):
    """Validation: glass_beads_flow (the loose bound with T_g's stresses / 4, fitted to Jop et
    al.'s I at 27 deg, docs/validation.md): a 1 cm layer at 28 deg flows steadily with Fr 2.506,
    Bagnold's rule at GSH's I (0.31) to 1.5%, and inside Pouliquen's (1999) Fr = 0.136 h/h_stop
    for L = 1-2 (1.81-3.62); the loose bound's layer has 1.252, below the band."""
    layer = ("--material", "glass_beads_flow", "--angles", "28", "--thicknesses", "0.01")
    rc, s = scene("incline_flow", 1, tmp_path, *layer, "--surface-load", "10", "--time", "1", "--no-pictures")
    assert rc == 0, s.get("message")
    run = s["results"]["runs"][0]
    assert run["outcome"] == "steady" and abs(run["mass_change"]) < 1e-6
    assert run["Fr"] == pytest.approx(2.5061, rel=1e-3)
    phi, d, c = run["rho"] / 2500, 0.0005, math.cos(math.radians(28))
    N_s = 10 * d * 1400.0 * G * c
    N_mid = N_s + run["rho"] * G * c * 0.005
    from gsh_fem.material import load_material

    m = load_material("glass_beads_flow")
    st = cf.local_rate_of_friction(m, N_mid, math.tan(math.radians(28)))
    I = cf.inertial_number(m, 2 * st.v[0, 1], N_mid)
    bagnold = cf.bagnold_layer_froude(I, phi, 0.01, N_s / (phi * 2500 * G * c), d)
    assert I == pytest.approx(0.306, abs=0.005) and run["Fr"] == pytest.approx(bagnold, rel=0.015)
    t, t1, t2 = (math.tan(math.radians(a)) for a in (28.0, 20.9, 32.8))
    pouliquen = [0.136 * 0.01 / (L * d * (t2 - t) / (t - t1)) for L in (2.0, 1.0)]
    assert pouliquen[0] < run["Fr"] < pouliquen[1]


def test_a_wall_without_double_traction_carries_rho_g_l_g_of_the_weight_and_held_gradients_do_not(tmp_path):
    """The gradient energies' natural condition at a wall, n.grad u = 0, flattens u and rho over
    about l_g against the gradient gravity needs: in a 3 mm layer at 28 deg (glass_beads_loose_bound,
    l_g = 2 mm, 10 d of surface load, P2, 8 cells, 0.1 s) the local sigma_yy at the surface / base
    is off the weight above by +0.73 / -0.82 w, w = rho g cos(theta) l_g = 25 Pa, and the layer
    runs 12% slower than the local rheology's (docs/theory.md, "Gradient energies at a wall").
    Walls that hold the starting layer's normal gradients (``--gradient-walls held``, the
    default) leave it at +0.15 / +0.13 w, and Fr within 0.8% of the local layer's."""
    layer = ("--material", "glass_beads_loose_bound", "--angles", "28", "--thicknesses", "0.003")
    opts = ("--degree", "2", "--strain-gradient", "--surface-load", "10", "--time", "0.1", "--ny", "8")
    ends, fr = {}, {}
    for walls in ("held", "natural"):
        rc, s = scene(
            "incline_flow", 1, tmp_path / walls, *layer, *opts, "--gradient-walls", walls, "--no-pictures"
        )
        assert rc == 0, s.get("message")
        run = s["results"]["runs"][0]
        assert run["gradient_walls"] == walls
        with open(tmp_path / walls / "incline_flow" / "profiles.csv") as f:
            rows = list(csv.DictReader(f))
        y, rho, s_yy = (np.array([float(r[k]) for r in rows]) for k in ("y", "rho", "sigma_yy"))
        c = math.cos(math.radians(28.0))
        above = [run["surface_load_Pa"] + G * c * np.trapezoid(rho[y >= yk], y[y >= yk]) for yk in y]
        w = rho.mean() * G * c * 0.002
        ends[walls] = ((s_yy[-1] - above[-1]) / w, (s_yy[0] - above[0]) / w)
        fr[walls] = run["Fr"] / run["local_Fr"] - 1
    (top_h, base_h), (top_n, base_n) = ends["held"], ends["natural"]
    assert abs(top_h) < 0.25 and abs(base_h) < 0.25, ends
    assert top_n > 0.5 and base_n < -0.6, ends
    assert abs(fr["held"]) < 0.02 and fr["natural"] < -0.08, fr


def test_the_gradient_energies_give_an_h_stop_near_the_jamming_angle(tmp_path):
    """glass_beads_loose_bound with the gradient energies (l_g = 2 mm), adiabatic base, 8 cells:
    a 1 mm layer at 23 deg, where the local rheology flows (Fr 0.063), stops within 0.5 s
    (h_stop 2.4-3.1 mm at 16 cells; Pouliquen: 2.6-5.2 mm for L = 1-2), while at 25 deg it
    flows steadily at Fr 0.1826 against the local layer's 0.1793 (h_stop below one grain there;
    Pouliquen 1.05-2.1 mm): `benchmarks/incline_hstop_lengths.py`, docs/dynamics.md."""
    layer = ("--material", "glass_beads_loose_bound", "--thicknesses", "0.001", "--ny", "8")
    opts = ("--degree", "2", "--strain-gradient", "--surface-load", "10", "--time", "0.5", "--no-pictures")
    runs = {}
    for theta in ("23", "25"):
        rc, s = scene("incline_flow", 1, tmp_path / theta, *layer, *opts, "--angles", theta)
        assert rc == 0, s.get("message")
        runs[theta] = s["results"]["runs"][0]
    assert runs["23"]["outcome"] == "stopped" and runs["23"]["local_Fr"] > 0.06
    assert runs["25"]["outcome"] == "steady"
    assert runs["25"]["Fr"] == pytest.approx(0.1826, rel=3e-3)


def test_with_the_loose_bound_the_steady_flow_of_a_3d_slab_on_two_ranks_is_the_2d_one(tmp_path):
    """P1 without the gradient energies, 28 deg, 1 cm, 8 cells, 0.5 s: the 3D slab periodic
    across the slope on 2 ranks gives the 2D layer's Fr on 1 rank to 1e-5 (1.25245: 2.2% above
    the local rheology's 1.2255, T_g diffusion)."""
    args = ("--material", "glass_beads_loose_bound", "--surface-load", "10", "--time", "0.5")
    args += ("--jacobian-reuse", "0.1", "--angles", "28", "--ny", "8", "--no-pictures")
    runs = [scene("incline_flow", n, tmp_path / d, *args, "--dim", d) for n, d in ((1, "2"), (2, "3"))]
    assert all(rc == 0 for rc, _ in runs), [s.get("message") for _, s in runs]
    r2, r3 = (s["results"]["runs"][0] for _, s in runs)
    assert r2["outcome"] == r3["outcome"] == "steady"
    assert r3["Fr"] == pytest.approx(r2["Fr"], rel=1e-5) and r2["Fr"] == pytest.approx(1.25245, rel=1e-4)
    assert r3["rho"] == pytest.approx(r2["rho"], rel=1e-6)


def test_a_top_row_that_loses_contact_names_the_surface_load(tmp_path):
    """glass_beads_loose_bound under the default 2 d of surface load: the 1 cm layer at 28 deg
    loses contact in its top row within 4 ms (5 d holds it, docs/dynamics.md); the run says so
    and names the option, with the height where Delta went through zero."""
    args = ("--material", "glass_beads_loose_bound", "--angles", "28", "--time", "0.1", "--no-pictures")
    rc, s = scene("incline_flow", 1, tmp_path, *args, "--jacobian-reuse", "0.1")
    assert rc == 1 and s["status"] == "diverged"
    run = s["results"]["runs"][0]
    assert run["t"] < 0.01 and run["lost_contact_at_y"] > 0.0094
    assert "the top row lost contact under 2 d of surface load: a larger --surface-load" in run["message"]


def test_with_the_loose_bound_a_thin_flow_tilted_back_stops_at_the_jamming_angle(tmp_path):
    """--mode stop, glass_beads_loose_bound: a 2 mm layer (held steady by the gradient energies
    below 26 deg; base and surface holding the local steady layer's gradients at the slope's
    angle) flowing at 28 deg, tilted back at 2 deg/s, stops (surface below 1 mm/s) at 22.59
    deg, 0.13 deg past the jamming angle tan^-1(sigma_c/(sqrt 2 P_c)) = 22.71 deg, below which no
    steady flow exists (with the natural wall condition: at 22.79 deg, before it); left 0.5 s,
    then tilted up again, it restarts at 29.40 deg, against the 29.20 deg at which the mesh-free
    layer that crept to rest loses its static state (hysteresis 6.8 deg; measured 1-5, Daerr &
    Douady 1999). A 1 cm layer loses contact at 25.4 deg instead, where its steady shear turns
    unstable (docs/dynamics.md)."""
    layer = ("--material", "glass_beads_loose_bound", "--mode", "stop", "--thicknesses", "0.002", "--ny", "8")
    tilt = ("--top", "28", "--tilt-from", "22.5", "--tilt-rate", "2", "--hold", "3", "--rest", "0.5")
    opts = ("--degree", "2", "--strain-gradient", "--surface-load", "10", "--jacobian-reuse", "0.3")
    rc, s = scene("incline_flow", 1, tmp_path, *layer, *tilt, *opts, "--no-pictures")
    assert rc == 0, s.get("message")
    stop, jam = s["results"]["stop"], s["results"]["jamming_angle_deg"]
    assert stop["stopped"] and abs(stop["stop_angle_deg"] - jam) < 0.2
    assert stop["stop_angle_deg"] == pytest.approx(22.586, abs=0.02)
    again = stop["restart"]
    assert again["started"] and again["start_angle_deg"] == pytest.approx(
        again["mesh_free_crept_deg"], abs=0.4
    )


def test_a_cold_base_holds_T_g_at_zero(tmp_path):
    rc, s = scene(
        "incline_flow", 1, tmp_path, "--angles", "23.0", "--ny", "4", "--time", "0.004", "--base-T", "cold"
    )
    assert rc == 0
    prof = list(csv.DictReader(open(tmp_path / "incline_flow" / "profiles.csv")))
    T = [float(p["T_g"]) for p in prof]
    assert T[0] < 0.5 * T[-1]  # the bottom row's midpoint lies between the base (0) and the bulk


@pytest.mark.parametrize(
    "extra, message",
    [
        (("--angles", "70"), "slope angles must lie in (0, 60) deg, got 70"),
        (("--temperature", "local"), "incline_flow needs --temperature diffusive"),
        (("--surface-load", "0"), "--surface-load must be > 0"),
        (("--thicknesses", "0.0004"), "--thicknesses must be >= one grain diameter d = 0.0005 m, got 0.0004"),
    ],
)
def test_incline_flow_refuses_bad_input(tmp_path, extra, message):
    rc, s = scene("incline_flow", 1, tmp_path, *extra)
    assert rc == 2 and message in s["message"]


def _one_go_layer(ny: int = 4, jacobian_reuse: float = 0.0):
    """A 5 mm loose-bound layer built in one go at 22.5 deg, P2 with the gradient energies and
    the natural condition, quasi-static (the tilt mode's start from rest)."""
    from gsh_fem.dynamic import inclined_layer as il
    from gsh_fem.dynamic.options import DynamicOptions
    from gsh_fem.material import load_material

    loose = load_material("glass_beads_loose_bound")
    layer = il.Layer(0.005, ny, 2, 1400.0, 10.0)
    opts = DynamicOptions(
        degree=2,
        strain_gradient=True,
        lagrangian=True,
        frame_axes=(1,),
        verbose=False,
        jacobian_reuse=jacobian_reuse,
    )
    N_s = layer.surface_load(loose, 22.5)
    pb = layer.problem(layer.domain(), loose, lambda t: 22.5, opts, N_s)
    il.start_at_rest(pb, loose, layer, 22.5, N_s, 0.0)
    return pb


@pytest.mark.parametrize("reuse", [0.0, 0.1])
def test_a_dropped_time_stepped_problem_is_freed_with_its_solver(reuse):
    """The SNES holds the Newton solver's convergence test and (with Jacobian reuse) its
    Jacobian weakly: a problem no longer referenced is freed on one rank (before, never)."""
    import gc
    import weakref

    pb = _one_go_layer(jacobian_reuse=reuse)
    assert pb.settle(1e-2).converged
    gone = [weakref.ref(pb), weakref.ref(pb.solver), weakref.ref(pb.z.function_space.mesh)]
    del pb
    gc.collect()
    assert [g() for g in gone] == [None, None, None]


def test_a_layer_built_in_one_go_settles_into_the_gradient_energies_equilibrium():
    """The closed-form layer at rest ignores the gradient stress: without inertia its first
    step jumps, by the same strain whatever its size: Newton fails, or the error control
    shrinks the step, down to dt_min. ``settle`` takes that jump alone: the settled strain is
    the same for steps of 1e-2 and 1e-1 s (to the 1/dt share of the T_g it makes), and from it
    the layer at rest steps on in steps of its own time scale (before: 1e-8 s steps)."""
    from gsh_fem.dynamic.stepping import run

    pb = _one_go_layer()
    res = run(pb, 0.1, 1e-3)
    assert res.status == "diverged" and pb.t == 0.0 and "fell below dt_min" in res.message
    u0 = _one_go_layer().field_array(1)
    settled = {}
    for dt in (1e-2, 1e-1):
        pb = _one_go_layer()
        rep = pb.settle(dt)
        assert rep.converged and pb.t == dt and len(pb.history) == 1
        settled[dt] = (pb.field_array(1), pb.field_range(3)[1])
    (u_a, T_a), (u_b, T_b) = settled[1e-2], settled[1e-1]
    jump = np.abs(u_b - u0).max() / np.abs(u0).max()
    assert jump == pytest.approx(0.139, abs=0.01)  # the closed form's distance from equilibrium
    assert np.abs(u_a - u_b).max() < 1e-3 * np.abs(u_b - u0).max()
    assert T_a < 1e-9 and T_b == pytest.approx(T_a / 10, rel=0.02)  # the jump's velocity makes it: 1/dt
    res = run(pb, pb.t + 1.0, 1e-3)
    assert res.status == "ok" and res.steps < 20
    assert np.abs(pb.field_array(1) - u_b).max() < 1e-4 * np.abs(u_b - u0).max()  # at rest
    with pytest.raises(InputError, match="only a start"):
        pb.settle(1e-2)


@pytest.mark.parametrize(("material", "I_end"), [("glass_beads", 0.354), ("glass_beads_loose_bound", 0.354)])
def test_steady_shear_never_passes_the_largest_inertial_number(material, I_end):
    """sigma_yy >= the T_g pressure e1 gamma_dot^2/2, so I <= d sqrt(2 rho_g/e1(rho)); the
    loose end of the steady states at 100 Pa, where the elastic part vanishes, reaches it."""
    from gsh_fem.material import load_material

    m = load_material(material)

    def ratio(rate: float) -> tuple[float, float] | None:  # (I/I_max, I_max), None past the end
        try:
            s = cf.simple_shear_at_normal_stress(m, 100.0, rate)
        except ValueError:
            return None
        I_max = cf.largest_inertial_number(m, s.rho)
        return cf.inertial_number(m, rate, 100.0) / I_max, I_max

    rates = np.geomspace(1.0, 3000.0, 40)
    ratios = [r for r in map(ratio, rates) if r is not None]
    assert max(r for r, _ in ratios) <= 1.0 + 1e-6 and ratios[0][0] < 0.05  # (1e-6: the solve)
    lo, hi = rates[len(ratios) - 1], rates[len(ratios)]
    for _ in range(25):  # to the loose end of the branch
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ratio(mid) is not None else (lo, mid)
    end, I_max = ratio(lo)
    assert end == pytest.approx(1.0, abs=3e-3)
    assert I_max == pytest.approx(I_end, abs=0.002)  # Jop et al.'s mu(I) still rises there (I_0 0.279)


@pytest.mark.parametrize(("theta", "I_gsh"), [(27.0, 0.136), (28.0, 0.152), (30.0, 0.182)])
def test_a_thick_local_layer_follows_bagnold_s_flow_rule_at_gsh_s_inertial_number(theta, I_gsh):
    """Under the loose bound a steady layer's I hardly depends on the pressure, so the layer
    has Bagnold's profile and Fr = bagnold_layer_froude(I(theta)): Pouliquen's flow rule, but
    with GSH's I(theta), 0.42-0.53 of Jop et al.'s at 27-28 deg and 0.23 at 30 deg (the FEM
    grid of benchmarks/incline_loose_bound follows the same formula to 0.6-1.7% at 10-20 mm)."""
    from gsh_fem.calibration.targets import jop_inertial_number, jop_mu
    from gsh_fem.material import load_material

    m = load_material("glass_beads_loose_bound")
    d, c = m.required("d"), math.cos(math.radians(theta))
    N_s = 10 * d * 1400.0 * G * c  # the benchmark's surface load of 10 grains
    for h in (0.01, 0.02):
        f = cf.local_layer_flow(m, theta, h, N_s, n=21)
        Fr = np.trapezoid(f.velocity, f.depth) / h / math.sqrt(G * h * c)
        phi = float(np.mean(f.rho)) / m.rho_g
        I = float(f.I[len(f.I) // 2])
        assert I == pytest.approx(I_gsh, abs=0.004)
        assert Fr == pytest.approx(
            cf.bagnold_layer_froude(I, phi, h, N_s / (phi * m.rho_g * G * c), d), rel=0.015
        )
    I_jop = jop_inertial_number(math.tan(math.radians(theta)))
    assert jop_mu(I_jop) == pytest.approx(math.tan(math.radians(theta)), rel=1e-12)
    assert I / I_jop < 0.55  # the flow rule's slope is GSH's mu(I), not the measured one
