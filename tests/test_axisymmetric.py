"""Axisymmetric (r, z) domains: closed forms, the 2 pi r weights, the axis, against 3D, bad input."""

import math

import numpy as np
import pytest
from dolfinx import fem
from mpi4py import MPI

from gsh_fem.dynamic.options import DynamicOptions
from gsh_fem.dynamic.problem import DynamicProblem, isotropic_state
from gsh_fem.errors import InputError
from gsh_fem.fem import geometry
from gsh_fem.fem.domain import axisymmetric, box, tag_boundaries
from gsh_fem.material import closed_forms, load_material
from gsh_fem.meshes.triaxial import triaxial_sample
from gsh_fem.static.options import StaticOptions
from gsh_fem.static.problem import StaticProblem, fixed, pressure, roller

COMM = MPI.COMM_WORLD
MAT = load_material()
R, H = 0.05, 0.1


def boundary_integral(dom, expr, name):
    return COMM.allreduce(fem.assemble_scalar(fem.form(expr * dom.ds()(dom.tag(name)))))


def test_axisymmetric_weights_give_the_volumes_and_areas_of_the_cylinder():
    dom = axisymmetric(box(COMM, [R, H], [4, 8]))
    one = fem.Constant(dom.mesh, 1.0)
    assert dom.volume() == pytest.approx(math.pi * R**2 * H, rel=1e-13)
    assert boundary_integral(dom, one, "x1") == pytest.approx(2 * math.pi * R * H, rel=1e-13)  # mantle
    assert boundary_integral(dom, one, "y1") == pytest.approx(math.pi * R**2, rel=1e-13)  # top disc
    assert boundary_integral(dom, one, "x0") == pytest.approx(0.0, abs=1e-15)  # the axis has no area
    assert dom.describe()["geometry"] == "axisymmetric" and box(COMM, [R, H], [1, 1]).kind == "plane strain"


@pytest.mark.parametrize("gradient", [False, True])
def test_isotropic_compression_of_a_cylinder_is_uniform_with_the_hoop_stress(gradient):
    """Pressure p on the mantle and the top, a roller base: pi = p I everywhere, including the
    hoop stress (u_r / r) and the nodes on the axis; the base carries p pi R^2. With the
    gradient energy (P2, its hoop part) too: a uniform isotropic strain has no gradient, in
    cylindrical components as well (u_rr = u_tt)."""
    p = 1e5
    dom = axisymmetric(box(COMM, [R, H], [6, 12]))
    opts = StaticOptions(degree=2, strain_gradient=True) if gradient else None
    pb = StaticProblem(
        dom,
        MAT,
        1500.0,
        gravity=[0.0, 0.0],
        supports=[roller("y0", 1)],
        tractions=[pressure("x1", p), pressure("y1", p)],
        options=opts,
    )
    assert pb.solve().status == "ok"
    s = pb.fields()["stress"].x.array.reshape(-1, 3, 3)
    assert np.abs(s - p * np.eye(3)).max() < 1e-8 * p
    assert pb.reaction("y0")[1] == pytest.approx(p * math.pi * R**2, rel=1e-10)
    assert pb.solve().status == "ok"


def test_column_between_frictionless_walls_is_uniaxial_with_k0_and_its_weight_on_the_base():
    dom = axisymmetric(box(COMM, [R, 1.0], [3, 30]))
    rho = 1500.0
    pb = StaticProblem(dom, MAT, rho, supports=[roller("y0", 1), roller("x1", 0)])
    assert pb.solve().status == "ok"
    weight = rho * 9.81 * math.pi * R**2 * 1.0
    assert pb.reaction("y0")[1] == pytest.approx(weight, rel=1e-10)
    # at mid-height on the axis and at the wall: sigma_rr = sigma_tt = K0 sigma_zz
    from gsh_fem.io.exports import Profile

    s = Profile(dom.mesh, [0.5], 1, [0.0])(pb.fields()["stress"])[0]
    s_wall = Profile(dom.mesh, [0.5], 1, [R * (1 - 1e-9)])(pb.fields()["stress"])[0]
    K0 = closed_forms.K0(MAT)
    for t in (s, s_wall):  # the axis: 1.1e-3 off with the plane rule's quadrature degree
        assert t[0, 0] / t[1, 1] == pytest.approx(K0, rel=5e-5)
        assert t[2, 2] / t[1, 1] == pytest.approx(K0, rel=5e-5)


def _rough_based_cylinder(dim, h):
    """A cylinder (D = 2R, height H) on a rough base under p on the top and p/2 on the mantle,
    no gravity: the mean settlement of its top."""
    dom = triaxial_sample(COMM, 2 * R, H, h, 2 if dim == "axi" else 3)
    dom = axisymmetric(dom) if dim == "axi" else dom
    d = dom.gdim
    sup = [fixed("bottom"), roller("sym_x", 0)] + ([roller("sym_y", 1)] if d == 3 else [])
    loads = [pressure("top", 1e5), pressure("side", 0.5e5)]
    pb = StaticProblem(dom, MAT, 1500.0, gravity=[0.0] * d, supports=sup, tractions=loads)
    assert pb.solve().status == "ok"
    one = fem.Constant(dom.mesh, 1.0)
    return boundary_integral(dom, pb.disp[d - 1], "top") / boundary_integral(dom, one, "top")


def test_rough_based_cylinder_converges_to_the_same_settlement_as_its_3d_quarter():
    """Not uniform (the rough base holds the radial contraction): the axisymmetric settlement
    converges under refinement (order ~1.2: the base's edge), and the 3D quarter cylinder's
    approaches it (measured 0.20% at h = D/4, 0.07% at D/8)."""
    axi = [_rough_based_cylinder("axi", h) for h in (0.0125, 0.00625, 0.003125)]
    steps = np.abs(np.diff(axi))
    assert steps[1] < 0.6 * steps[0]
    reference = axi[-1] + (axi[-1] - axi[-2]) * steps[1] / (steps[0] - steps[1])  # geometric tail
    err3d = [abs(_rough_based_cylinder("3", h) / reference - 1) for h in (0.025, 0.0125)]
    assert err3d[1] < 0.5 * err3d[0] and err3d[1] < 1e-3
    assert abs(axi[-1] / reference - 1) < 2e-4


def test_the_axis_is_held_without_a_support_on_it():
    """No support on x = 0: the problem holds u_r = 0 there itself (the same state as with a
    roller on the axis)."""
    dom = axisymmetric(box(COMM, [R, H], [4, 8]))
    loads = [pressure("x1", 1e5), pressure("y1", 2e5)]
    a = StaticProblem(dom, MAT, 1500.0, gravity=[0.0, 0.0], supports=[fixed("y0")], tractions=loads)
    b = StaticProblem(
        dom, MAT, 1500.0, gravity=[0.0, 0.0], supports=[fixed("y0"), roller("x0", 0)], tractions=loads
    )
    assert a.solve().status == b.solve().status == "ok"
    assert np.abs(a.disp.x.array - b.disp.x.array).max() < 1e-12 + 1e-8 * np.abs(b.disp.x.array).max()
    dofs = fem.locate_dofs_topological(a.V.sub(0), 1, geometry.axis_facets(dom.mesh))
    assert len(dofs) > 0 and np.abs(a.disp.x.array[dofs]).max() == 0.0


def test_dynamic_uniform_triaxial_on_the_section_keeps_the_hoop_stress_equal_to_the_radial():
    """Isotropic start, smooth platens, the membrane pressure p0: drained compression of the
    (r, z) section stays uniform (the hoop strain rate v_r / r equals d_r v_r), so sigma_rr =
    sigma_tt = p0 everywhere while sigma_zz rises, and the platen's force over its area (both
    weighted by 2 pi r) is the mean sigma_zz."""
    from gsh_fem.conditions.boundary import Support, Traction
    from gsh_fem.homogeneous import soil_tests

    p0, rate = 1e5, 1e-3
    dom = axisymmetric(triaxial_sample(COMM, 2 * R, H, 0.025, 2))
    T0 = soil_tests.triaxial_T_g(MAT, 1500.0, p0, rate)
    platens = [Support("bottom", (1,)), Support("top", (1,), (-rate * H,))]
    opts = DynamicOptions(lagrangian=True)
    state = isotropic_state(MAT, 1500.0, p0, T0)
    pb = DynamicProblem(dom, MAT, state, platens, [Traction("side", pressure=p0)], options=opts)
    for _ in range(4):
        assert pb.advance(2.0).converged
        pb.accept()
    obs, sig = pb.observe, pb.sigma
    assert pb.spread(2) < 1e-10  # the density stays uniform
    szz = obs.mean(sig[1, 1])
    assert szz > p0 * (1 + 1e-3)
    assert obs.mean(sig[0, 0]) == pytest.approx(p0, rel=1e-7)
    assert obs.mean(sig[2, 2]) == pytest.approx(p0, rel=1e-7)
    assert obs.integral((sig[2, 2] - sig[0, 0]) ** 2) < (1e-7 * p0) ** 2 * obs.volume()
    force = -obs.reaction("top")[1]
    assert force / obs.boundary_measure("top") == pytest.approx(szz, rel=1e-7)


def test_axisymmetric_input_is_refused_with_one_clear_message():
    crossing = tag_boundaries(
        box(COMM, [2 * R, H], [2, 2]).mesh, {"x0": lambda x: np.isclose(x[0], 0.0)}, name="crossing"
    )
    crossing.mesh.geometry.x[:, 0] -= R
    with pytest.raises(InputError, match="crosses the axis: r = x reaches -0.05"):
        axisymmetric(crossing)
    dom = axisymmetric(box(COMM, [R, H], [2, 2]))
    with pytest.raises(InputError, match="gravity must be along the axis"):
        StaticProblem(dom, MAT, 1500.0, gravity=[1.0, -9.81], supports=[fixed("y0")])


def _annular_section(nr=20):
    import importlib.util

    from tests.conftest import ROOT

    spec = importlib.util.spec_from_file_location("annular_shear", ROOT / "problems" / "annular_shear.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    from types import SimpleNamespace

    return module, module.section(SimpleNamespace(inner_radius=0.06, gap=0.02, height=0.002, nr=nr))


def test_a_turning_ring_has_the_centripetal_and_coriolis_accelerations():
    """geometry.hoop_acceleration of v = (a, 0, omega r) on the annular section: the radial
    part integrates to the centripetal force per unit density, omega^2 2 pi H (R_o^3 - R_i^3)/3
    (with the 2 pi r weight), the hoop part to the Coriolis a omega times the volume; none
    without swirl."""
    import ufl

    _, dom = _annular_section()
    Ri, Ro, Hs, omega, a = 0.06, 0.08, 0.002, 3.0, 0.01
    x = ufl.SpatialCoordinate(dom.mesh)
    v = ufl.as_vector([a, 0.0, omega * x[0]])
    acc = geometry.hoop_acceleration(v, dom.mesh)
    integral = lambda f: COMM.allreduce(fem.assemble_scalar(fem.form(f * dom.dx(4))))  # noqa: E731
    volume = math.pi * (Ro**2 - Ri**2) * Hs
    assert integral(acc[0]) == pytest.approx(-(omega**2) * 2 * math.pi * Hs * (Ro**3 - Ri**3) / 3, rel=1e-12)
    assert integral(acc[2]) == pytest.approx(a * omega * volume, rel=1e-12)
    assert integral(acc[1]) == 0.0
    assert dom.hoop_acceleration(ufl.as_vector([a, 0.0])) is None


def test_swirl_the_elastic_couette_profile_and_the_torque_balance():
    """The first, elastic response of the gap to the turning inner cylinder: v_theta = a r + b/r
    (the elastic Couette closed form, no shear strain rate in a rigid rotation), the inner
    wall's torque equal to the outer's, no radial flow, and no vertical flow but a motion of
    the whole layer under the lid, the same at every r to 3e-4 (the sudden start's transient:
    T_g jumps from 1e-6 to 0.016 /s in the step; at mid-height v_z = -2.1e-3 m/s, +1.4e-3 m/s in
    the next step, 3e-12 without the rotation; read on the base until 2026-12-24, where v_z = 0
    is held)."""
    from gsh_fem.conditions.boundary import Support, Traction
    from gsh_fem.io.exports import Profile

    _, dom = _annular_section()
    Ri, Ro, omega = 0.06, 0.08, 0.1
    walls = [Support("inner", (0, 2), (0.0, omega * Ri)), Support("outer", (0, 2)), Support("bottom", (1,))]
    opts = DynamicOptions(lagrangian=False, swirl=True, verbose=False)
    state = isotropic_state(MAT, 1550.0, 1e4, 1e-6)
    pb = DynamicProblem(dom, MAT, state, walls, [Traction("top", pressure=1e4)], options=opts)
    assert pb.advance(1e-4).converged
    pb.accept()
    r = np.linspace(Ri, Ro, 11)
    v = Profile(dom.mesh, r, 0, [0.0, 0.001])(pb.velocity())  # at mid-height
    a, b = np.linalg.solve([[Ri, 1 / Ri], [Ro, 1 / Ro]], [omega * Ri, 0.0])
    assert np.abs(v[:, 2] - (a * r + b / r)).max() < 1e-3 * omega * Ri
    assert np.abs(v[:, 0]).max() < 1e-3 * omega * Ri
    assert np.ptp(v[:, 1]) < 1e-3 * omega * Ri
    inner, outer = pb.reaction("inner")[2] * Ri, pb.reaction("outer")[2] * Ro
    assert inner > 0 and outer == pytest.approx(-inner, rel=1e-10)
    with pytest.raises(InputError, match="swirl .* needs an axisymmetric domain"):
        DynamicProblem(box(COMM, [R, H], [2, 2]), MAT, state, options=opts)


def test_annular_shear_scene_band_at_the_inner_wall_and_the_creep_tail(tmp_path):
    """The default cell on a coarse mesh: the grains shear next to the turning cylinder and
    creep beyond it; T_g decays into the creeping grains over the closed form's length
    (sqrt 2 B of "Creep Motion" at the tail's state: 4% at nr 20, 1.4% at nr 40, measured);
    the torque is carried at a wall stress ratio near the critical one, and sigma_rt r^2 is the
    torque over 2 pi H across the gap (strip means: 8e-4). A rate of zero is refused before any
    mesh is built."""
    from tests.test_dynamic_scenes import scene

    rc, s = scene("annular_shear", 1, tmp_path, "--nr", "20", "--turns", "0.03")
    assert rc == 0 and s["status"] == "ok", s.get("message")
    run = s["results"]["runs"][0]
    band = run["band"]
    v = np.asarray(s["results"]["profile"]["v_theta"]) / run["wall_speed"]
    assert v[len(v) // 2] < 0.05 and band["half_speed_width_m"] < 0.002  # a band at the wall
    assert band["tail_points"] >= 10
    assert band["T_decay_length_m"] == pytest.approx(band["B_flux_closed_form_m"], rel=0.1)
    assert 0.3 < run["mu_wall"] < 0.45  # critical tau/N of the default material: 0.418
    assert run["torque_balance_deviation"] < 2e-3  # sigma_rt r^2 = torque / (2 pi H), strip by strip
    rc, s = scene("annular_shear", 1, tmp_path / "zero", "--rotation-rate", "0")
    assert rc == 2 and "a rate of zero" in s["message"]


def test_with_inertia_the_turning_grains_carry_their_centripetal_force_on_the_outer_wall(tmp_path):
    """--inertia at 10 rad/s under the default 100 kPa lid (nr 10, 0.1 turns, the wall's
    speed reached over 10 ms): the section's radial balance, the walls' radial forces against
    the hoop stress and the centripetal force int rho v_theta^2 / r dV, holds to 0.8% of the
    centripetal force (-0.0079: what the grains' radial acceleration still carries, measured);
    without inertia the walls carry none of it (imbalance 1 to round-off). At 0.06 g the
    torque hardly moves (1.65537 against 1.65460 N m, measured) and the outer torque balances
    the inner one to 6.5e-5 (the grains' angular momentum still changing)."""
    from tests.test_dynamic_scenes import scene

    common = ("--nr", "10", "--rotation-rate", "10", "--turns", "0.1")
    rc, quasi = scene("annular_shear", 1, tmp_path / "qs", *common)
    assert rc == 0, quasi.get("message")
    rc, inert = scene("annular_shear", 1, tmp_path / "in", *common, "--inertia", "--speed-ramp", "0.01")
    assert rc == 0, inert.get("message")
    q, i = quasi["results"]["runs"][0], inert["results"]["runs"][0]
    assert q["radial_imbalance_over_centripetal"] == pytest.approx(1.0, abs=1e-9)
    assert abs(i["radial_imbalance_over_centripetal"]) < 0.02
    assert i["centripetal_force"] == pytest.approx(q["centripetal_force"], rel=0.01)
    assert i["torque"] == pytest.approx(q["torque"], rel=2e-3)
    assert i["torque_outer"] == pytest.approx(-i["torque"], rel=3e-4)


def test_grains_at_rest_under_their_weight_start_from_their_total_stress(mat):
    """The uniaxial start of a cell under gravity carries N with the total stress [2c-2] at the
    starting T_g, where alpha ~ alpha_bar softens the elastic stress (the strain 2.15 times that
    of T_g = 0 at 1 kPa, 1450); at T_g = 0 it is the layer's strain at rest."""
    from gsh_fem.material import closed_forms as cf
    from gsh_fem.material import pointwise

    u0 = cf.uniaxial_strain_at_rest(mat, 1450.0, 0.0, 1000.0)
    assert np.allclose(u0, cf.layer_strain_at_rest(mat, 1450.0, 0.0, 1000.0), rtol=1e-12, atol=0)
    u = cf.uniaxial_strain_at_rest(mat, 1450.0, 0.85, 1000.0)
    s = pointwise.total_stress(u, 1450.0, 0.85, np.zeros((3, 3)), mat)
    assert s[1, 1] == pytest.approx(1000.0, rel=1e-10) and s[0, 0] == pytest.approx(s[2, 2], rel=1e-12)
    assert u[1, 1] / u0[1, 1] == pytest.approx(2.153, rel=1e-3)
    with pytest.raises(ValueError, match="must exceed the seismic pressure"):
        cf.uniaxial_strain_at_rest(mat, 1450.0, 1e3, 1.0)


def test_annular_cell_under_gravity_rests_on_its_base_and_shears_at_one_friction_at_every_height(tmp_path):
    """Henann & Kamrin's 15 mm of grains under gravity and a 1 kPa lid (``--gravity``; 1450, near
    the critical density at 1 kPa, 1452): the base carries the lid and the weight (exactly), the
    outer cylinder's torque balances the inner one's, and next to the turning wall the stress
    ratio sigma_rt/P is nearly the same at 0.2, 0.5 and 0.8 H (0.538 / 0.546 / 0.554) while P
    falls with height: rate-independent friction."""
    from tests.test_dynamic_scenes import scene

    cell = ("--gravity", "--normal-stress", "1000", "--height", "0.015", "--rho0", "1450")
    rc, s = scene("annular_shear", 1, tmp_path, *cell, "--nr", "10", "--turns", "0.01")
    assert rc == 0 and s["status"] == "ok", s.get("message")
    run = s["results"]["runs"][0]
    assert run["base_force"] == pytest.approx(run["lid_and_weight"], rel=1e-9)
    assert run["torque_outer"] == pytest.approx(-run["torque"], rel=1e-9)
    levels = run["bands_by_height"]
    P, mu = [h["P_wall"] for h in levels], [h["mu_wall"] for h in levels]
    assert P[0] > P[1] > P[2] > 1000.0 and max(mu) / min(mu) < 1.04


def test_with_the_loose_bound_the_annular_cell_runs_under_a_top_of_1_4_grains(tmp_path):
    """Henann & Kamrin's 15 mm of grains under gravity with 10 Pa on top (1.4 grain diameters of
    their weight: nearly their free top). glass_beads_loose_bound (rho0 1430, the critical
    density at 100 Pa) shears to 0.05 turns with one wall friction at 0.2, 0.5 and 0.8 H (0.359,
    within 1e-3; 0.357 on 20 cells) while P falls from 175 to 45 Pa, its base carrying the
    weight. The default material stops at once (6e-5 s): its critical density at 30 Pa is 1265
    (docs/dynamics.md)."""
    from tests.test_dynamic_scenes import scene

    cell = ("--gravity", "--normal-stress", "10", "--height", "0.015", "--rho0", "1430", "--nr", "10")
    rc, s = scene("annular_shear", 1, tmp_path, *cell, "--material", "glass_beads_loose_bound")
    assert rc == 0 and s["status"] == "ok", s.get("message")
    run = s["results"]["runs"][0]
    assert run["base_force"] == pytest.approx(run["lid_and_weight"], rel=1e-9)
    levels = run["bands_by_height"]
    P, mu = [h["P_wall"] for h in levels], [h["mu_wall"] for h in levels]
    assert P[0] > 3 * P[2] and P[2] > 10.0
    assert max(mu) / min(mu) < 1.002 and mu[1] == pytest.approx(0.3589, abs=1e-3)


def test_annular_walls_with_less_friction_than_the_grains_slip_instead_of_a_band(tmp_path):
    """Coulomb walls (``--mu-wall``, the regularised FrictionWall, in theta and z) with mu_w = 0.3,
    below the grains' critical tau/N (0.418): once the inner wall has reached its speed the grains
    slip along it instead of forming a band (slip 0.894 of its speed at rtol 1e-4 and 1e-5), at
    a wall stress ratio just under mu_w (0.284: the wall's sigma_rr is a little under the lid's
    pressure); the outer cylinder's torque balances the inner one's (no inertia; 1e-11). With
    no-slip walls (the test above) a band, the grains at the wall turning with it. A negative
    friction is refused before the mesh is built."""
    from tests.test_dynamic_scenes import scene

    walls = ("--nr", "10", "--turns", "0.01", "--mu-wall", "0.3", "--rtol", "1e-4")
    rc, s = scene("annular_shear", 1, tmp_path, *walls)
    assert rc == 0 and s["status"] == "ok", s.get("message")
    run = s["results"]["runs"][0]
    assert run["slip_inner"] > 0.85 and 0.27 < run["mu_wall"] < 0.3
    assert run["torque_outer"] == pytest.approx(-run["torque"], rel=1e-6)
    rc, s = scene("annular_shear", 1, tmp_path / "bad", "--mu-wall", "-1")
    assert rc == 2 and "--mu-wall -1.0: must be in [0, 10)" in s["message"]
    rc, s = scene("annular_shear", 1, tmp_path / "ramp", "--rotation-rate", "10", "--inertia")
    assert rc == 2 and "--speed-ramp 0.2 s: must be shorter than the shortest run (0.0314 s)" in s["message"]


def test_annular_band_with_the_gradient_energies_is_grains_wide(tmp_path):
    """With the gradient energies (axisymmetric: the gradient's hoop part, docs/theory.md) the
    band at the turning wall is set by l_g = 4 d, not by the mesh: at nr 20 v_theta falls to
    half the wall's speed 2.4 d from the wall and to a tenth 5.1 d from it (nr 40: 2.19 / 4.94 d,
    nr 80: see docs/dynamics.md; measured bands at walls 5-10 d), against 1.1 d without them
    (0.54 d at nr 80: a cell or two; the band of the test above); T_g still decays over the
    creep length (closed form to 10%)."""
    from tests.test_dynamic_scenes import REGULARISED, scene

    grad = ("--nr", "20", "--degree", "2", *REGULARISED, "--jacobian-reuse", "0.1")
    rc, s = scene("annular_shear", 1, tmp_path / "grad", *grad)
    assert rc == 0 and s["status"] == "ok", s.get("message")
    band = s["results"]["runs"][0]["band"]
    assert 2.0 < band["half_speed_width_d"] < 2.6 and 4.5 < band["tenth_speed_width_d"] < 5.6, band
    assert band["T_decay_length_m"] == pytest.approx(band["B_flux_closed_form_m"], rel=0.1)


@pytest.mark.mpi
def test_axisymmetric_scenes_agree_on_one_and_two_ranks(tmp_path):
    """The static silo section (Janssen fit) and the annular cell (torque, creep length) give
    the same numbers on 1 and 2 ranks."""
    from tests.test_dynamic_scenes import scene

    silo = ("--dim", "axi", "--h", "0.04")
    (rc1, s1), (rc2, s2) = (scene("silo", n, tmp_path / f"silo{n}", *silo) for n in (1, 2))
    assert rc1 == rc2 == 0
    for key in ("lambda_fit", "K_janssen", "base_force"):
        assert s2["results"][key] == pytest.approx(s1["results"][key], rel=1e-8), key
    cell = ("--nr", "16", "--turns", "0.02")
    (rc1, a1), (rc2, a2) = (scene("annular_shear", n, tmp_path / f"cell{n}", *cell) for n in (1, 2))
    assert rc1 == rc2 == 0
    r1, r2 = a1["results"]["runs"][0], a2["results"]["runs"][0]
    assert r2["torque"] == pytest.approx(r1["torque"], rel=1e-6)
    assert r2["band"]["T_decay_length_m"] == pytest.approx(r1["band"]["T_decay_length_m"], rel=1e-5)


def test_heavy_intruder_held_at_rest_sinks_with_the_remote_band_in_proportion_to_its_rate(tmp_path):
    """Nonlocal fluidization (intruder.py, a coarse cell): without rotation the heavy ring is
    held by the elastic stress (its excess speed < 1e-9 m/s); with the inner cylinder turning
    it sinks, at a speed proportional to the rotation rate (T_g at the intruder too: the seed's
    viscosity of order 1/T_g). An intruder reaching out of the section, and a stratification
    that would make the packing's weight negative, are refused."""
    from tests.test_dynamic_scenes import scene

    args = ("--nr", "10", "--rates", "0,0.1,0.2", "--turns", "0.004", "--time-at-rest", "0.2")
    rc, s = scene("intruder", 1, tmp_path, *args)
    assert rc == 0 and s["status"] == "ok", s.get("message")
    rest, slow, fast = s["results"]["runs"]
    assert abs(rest["excess_sinking_speed_late"]) < 1e-9
    assert slow["excess_sinking_speed_late"] > 100 * abs(rest["excess_sinking_speed_late"])
    assert fast["excess_sinking_speed_late"] / slow["excess_sinking_speed_late"] == pytest.approx(
        2.0, rel=0.02
    )
    assert fast["T_g_intruder_end"] / slow["T_g_intruder_end"] == pytest.approx(2.0, rel=0.02)
    rc, s = scene("intruder", 1, tmp_path / "outside", "--intruder-r", "0.0605")
    assert rc == 2 and "must lie inside the section" in s["message"]
    rc, s = scene("intruder", 1, tmp_path / "stratified", "--stratification", "2.5")
    assert rc == 2 and "--stratification must lie in (-2, 2)" in s["message"]


def test_an_agitated_intruder_sinks_above_the_level_of_equal_weight_and_rises_below(tmp_path):
    """A packing heavier downwards (weight 1 + S (H/2 - z)/H, S = 1) and an intruder of weight
    1.1: the level of equal weight is z_n = 4 mm. 0.8 mm above it the intruder sinks, 0.8 mm
    below it rises (half as fast: the fixed base 1.7 mm below its edge), and at z_n it hardly
    moves (3.5% of the speed above; the packing's weight varies by +-0.15 across the intruder):
    it would stop there, where the buoyancy balances."""
    from tests.test_dynamic_scenes import scene

    args = ("--nr", "10", "--turns", "0.004", "--stratification", "1", "--excess", "0.1")
    speeds = []
    for z0 in ("0.0048", "0.004", "0.0032"):
        rc, s = scene("intruder", 1, tmp_path / z0, *args, "--intruder-z", z0)
        assert rc == 0 and s["status"] == "ok", s.get("message")
        assert s["results"]["neutral_level_z"] == pytest.approx(0.004, rel=1e-12)
        speeds.append(s["results"]["runs"][0]["excess_sinking_speed_late"])
    above, level, below = speeds
    assert above > 0 > below and abs(level) < 0.05 * above  # measured 0.035
