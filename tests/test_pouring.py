"""Bodies poured stage by stage by the GSH dynamics (DynamicProblem staged, filling.fill)."""

import math

import numpy as np
import pytest
from mpi4py import MPI

from gsh_fem.conditions.boundary import Support
from gsh_fem.dynamic.filling import Filling, fill
from gsh_fem.dynamic.problem import DynamicProblem, isotropic_state
from gsh_fem.errors import InputError
from gsh_fem.fem.domain import box
from gsh_fem.material import load_material
from gsh_fem.meshes.pile import pile
from tests.test_scenes import scene

MAT = load_material("glass_beads_seed")  # the FEM verification set (tests of the default: below)


def test_one_stage_equals_the_one_go_filling():
    """A staged run with every cell in the first stage is the one-go filling: the confinement
    written as the volume term p_c div w equals the pressure on the slope, and the reaction is
    corrected for its share on the base."""
    how = Filling(p_surface=1000.0, verbose=False)
    runs = []
    for staged in (False, True):
        dom = pile(MPI.COMM_WORLD, 1.0, 30.0, 0.1, 2)
        imap = dom.mesh.topology.index_map(2)
        stages = [np.arange(imap.size_local + imap.num_ghosts)] if staged else None
        f = fill(dom, MAT, 1500.0, [Support("base"), Support("axis", (0,))], "surface", 1, how, stages)
        runs.append((f.problem.t, f.problem.reaction("base")[1], f.max_Y_end, f.problem.mass()))
    assert runs[1] == pytest.approx(runs[0], rel=1e-7)
    assert runs[0][1] == pytest.approx(9.81 * runs[0][3] + 1000.0 * 1.0, rel=1e-8)


def test_pile_poured_in_surface_layers_has_no_dip_on_one_and_two_ranks(tmp_path):
    """The seed's set, 30 deg, 8 surface-parallel layers poured one after the other onto a rigid
    rough base: the run ends static, the base carries the weight of what was poured plus the
    load on the slope, and the pressure (read off the nodal reactions in pairs of nodes) is
    largest under the apex, above the one-go pile's there (0.971 against 0.891 rho g H);
    1 and 2 ranks agree in every read-off, and the nodes' forces sum to the base force with
    the confinement's share."""
    args = (
        "--h",
        "0.08",
        "--slope",
        "30",
        "--method",
        "dynamic",
        "--surface-pressure",
        "1000",
        "--material",
        "glass_beads_seed",
    )
    out = {}
    for ranks in (1, 2):
        r, s = scene("pile", tmp_path / f"n{ranks}", *args, "--construction", "surface", ranks=ranks)
        assert r.returncode == 0 and s["status"] == "ok", (r.stderr[-2000:], s.get("message"))
        out[ranks] = s["results"]
    res = out[1]
    assert res["base_force"] == pytest.approx(res["weight"] + res["surface_load"], rel=1e-8)
    assert res["weight"] == pytest.approx(res["weight_exact_shape"], rel=1e-3)
    assert res["yield"]["static"] and res["yield"]["max_Y_end"] < 1.0
    assert res["read_off"] == "nodal reactions, pairs of nodes"
    R = res["height"] / math.tan(math.radians(30.0))  # the base radius
    assert res["dip_ratio"] == 1.0 and res["r_max_over_R"] == pytest.approx(res["profile"]["r"][0] / R)
    _, one_go = scene("pile", tmp_path / "one-go", *args)
    assert res["p_apex_over_rho_g_H"] > one_go["results"]["p_apex_over_rho_g_H"] + 0.05
    assert out[2]["base_force"] == pytest.approx(res["base_force"], rel=1e-9)
    assert res["base_pressure_integral"] == pytest.approx(res["base_force"], rel=1e-9)
    for key in ("base_pressure_nodes", "profile"):  # single nodes, pairs: same nodes and values
        np.testing.assert_allclose(out[2][key]["r"], res[key]["r"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(out[2][key]["p_base"], res[key]["p_base"], rtol=1e-6)
    cells, cells2 = res["base_pressure_cells"]["profile"], out[2]["base_pressure_cells"]["profile"]
    np.testing.assert_allclose(cells2["p_base"], cells["p_base"], rtol=1e-6)


def test_poured_cone_in_3d_reads_rings_that_match_the_axisymmetric_cone(tmp_path):
    """The seed's 20 deg cone built in one go by the dynamics, as a 3D quarter cone (h = R/8)
    and as the axisymmetric section (R/15): the 3D headline is the nodal reactions in rings
    about the axis, exact in sum (the base force), largest on the axis; gathered into the
    same three rings R/3 wide, the two models' base pressures agree to 3% (measured: -0.9,
    -1.2, +0.1%; a 3D read-off of the wrong component or radius is off by far more)."""
    from gsh_fem.io.exports import nodal_rings

    rings = {}
    for dim, h in (("3", "0.125"), ("axi", "0.0666667")):
        r, s = scene("pile", tmp_path / dim, "--dim", dim, "--h", h, "--material", "glass_beads_seed")
        assert r.returncode == 0 and s["status"] == "ok", (r.stderr[-2000:], s.get("message"))
        res = s["results"]
        assert res["base_pressure_integral"] == pytest.approx(res["base_force"], rel=1e-9)
        assert res["dip_ratio"] == 1.0 and np.all(np.diff(res["profile"]["p_base"]) < 0)
        nodes = res["base_pressure_nodes"]
        _, p = nodal_rings(*(np.asarray(nodes[k]) for k in ("r", "force", "share")), 1.0 / 3.0)
        rings[dim] = p
        if dim == "3":
            assert res["read_off"] == "nodal reactions, rings 0.25 m wide"
            shares = np.asarray(nodes["share"])
            assert np.sum(shares) == pytest.approx(math.pi / 4, rel=2e-2)  # the faceted quarter disc
    assert len(rings["3"]) == 3
    np.testing.assert_allclose(rings["3"], rings["axi"], rtol=0.03)


def test_staged_input_is_checked():
    dom = box(MPI.COMM_WORLD, [0.1, 0.1], [2, 2])
    state = isotropic_state(MAT, 1500.0, 1000.0, 1e-3)
    with pytest.raises(InputError, match="confinement"):
        DynamicProblem(dom, MAT, state, [Support("y0")], staged=True)
    pb = DynamicProblem(dom, MAT, state, [Support("y0")])
    with pytest.raises(InputError, match="staged=True"):
        pb.activate(np.array([0]))
    with pytest.raises(InputError, match="void_capacity"):
        Filling(void_capacity=1.0).validate()
