"""gsh_fem.io.exports: the scenes' shared observations (fits and tables mesh-free; one on a mesh)."""

import csv
import math

import numpy as np
import pytest

from gsh_fem.constants import G
from gsh_fem.io import exports


def test_janssen_fit_recovers_lambda_and_overload():
    depth = np.linspace(0.05, 1.8, 50)
    sigma = exports.janssen_stress(depth, 1500.0, 0.4, 2000.0)
    lam, rel_rms = exports.janssen_fit(depth, sigma, 1500.0, 2000.0)
    assert lam == pytest.approx(0.4, rel=1e-6)
    assert rel_rms < 1e-6
    # deep down the stress saturates at rho g lambda
    assert exports.janssen_stress(np.array([100.0]), 1500.0, 0.4)[0] == pytest.approx(1500.0 * G * 0.4)


def test_janssen_block_gives_K_from_lambda_and_the_wall_ratio():
    depth = np.linspace(0.0, 2.0, 61)[1:-1]
    fit = (depth > 0.1) & (depth < 1.8)
    mean = exports.janssen_stress(depth, 1500.0, 0.5)
    block = exports.JanssenFit(depth, fit, 1500.0, 0.0, 0.2, 2)(mean, 0.45 * mean, 0.4)
    assert block["lambda_fit"] == pytest.approx(0.5, rel=1e-6)
    assert block["K_janssen"] == pytest.approx(0.2 / (2 * 0.4 * 0.5), rel=1e-6)
    assert block["K_wall_mean"] == pytest.approx(0.45)
    assert exports.JanssenFit(depth, fit, 1500.0, 0.0, 0.2, 2)(mean, 0.45 * mean, None)["K_janssen"] is None


@pytest.mark.parametrize("dim", [2, 3])
def test_section_weights_sum_to_one_and_points_lie_in_the_section(dim):
    pts, w = exports.section_points(dim, 0.2)
    assert w.sum() == pytest.approx(1.0)
    if dim == 2:
        assert np.all((pts > 0) & (pts < 0.2))
    else:
        assert np.all(np.hypot(pts[:, 0], pts[:, 1]) < 0.1)
        # area weights: the mean of r^2 over the disc is R^2 / 2 (midpoint rule in r, close)
        assert np.sum(w * (pts[:, 0] ** 2 + pts[:, 1] ** 2)) == pytest.approx(0.1**2 / 2, rel=1e-2)


def test_response_summary_of_a_gaussian():
    x = np.linspace(0.0, 5.0, 2001)
    s = 0.5
    r = np.exp(-(x**2) / (2 * s**2)) / (s * math.sqrt(2 * math.pi))
    out = exports.response_summary(x, r, 2, 1.0)
    assert out["response_integral"] == pytest.approx(1.0, rel=1e-6)
    assert out["hwhm"] == pytest.approx(s * math.sqrt(2 * math.log(2)), abs=2e-3)
    assert out["std"] == pytest.approx(s, rel=1e-4)
    assert not out["double_peak"]


def test_power_excess_fit_finds_bagnold_exponent_and_log_slope():
    rates = [0.1, 1.0, 3.0, 10.0, 30.0]
    tau = [4e4 + 7.0 * v**2 for v in rates]
    fit = exports.power_excess_fit(rates, tau)
    assert fit["tau_c"] == 4e4 + 7.0 * 0.01
    assert fit["exponent"] == pytest.approx(2.0, abs=0.01)
    assert exports.log_slope([1.0, 2.0, 4.0], [3.0, 6.0, 12.0]) == pytest.approx(1.0)
    assert exports.log_slope([1.0], [3.0]) is None


def test_history_rows_columns_and_tables(tmp_path):
    class Clock:
        t = 0.0

    history = exports.History(lambda p: {"t": p.t, "twice": 2 * p.t})
    clock = Clock()
    for t in (0.0, 0.5, 1.0):
        clock.t = t
        history(clock)
    assert list(history.columns()["twice"]) == [0.0, 1.0, 2.0]
    history.save(tmp_path / "rows.json")
    again = exports.History(history.read)
    again.load(tmp_path / "rows.json")
    assert again.rows == history.rows
    path = exports.write_table(tmp_path, "h.csv", history.columns())
    rows = list(csv.reader(path.open()))
    assert rows[0] == ["t", "twice"] and rows[-1] == ["1.0", "2.0"]


def test_paired_nodes_keep_the_force_and_remove_the_alternation():
    """Nodal forces (traction x share) of a linear profile plus a node-to-node alternation of
    10%, on an uneven line with an odd number of nodes: each pair's force over its share keeps
    the total force to rounding, and on even spacing the alternation cancels (the pair's value
    is the linear profile at the pair's centroid)."""
    x = np.linspace(0.0, 1.0, 21)
    share = np.full(21, 0.05)
    share[[0, -1]] = 0.025  # trapezoid shares of P1 nodes
    t = (2.0 - x) * (1 + 0.1 * (-1.0) ** np.arange(21))
    xp, tp = exports.paired_nodes(x, t * share, share)
    assert len(xp) == 11 and xp[-1] == 1.0
    w = np.bincount(np.arange(21) // 2, share)
    assert np.sum(tp * w) == pytest.approx(np.sum(t * share), rel=1e-14)
    # interior pairs of equal shares: (2 - x_a)(1.1) + (2 - x_b)(0.9) over 2 is the line at the
    # centroid plus 0.1 (x_b - x_a)/2, i.e. 0.0025: the 10% alternation is gone
    np.testing.assert_allclose(tp[1:-1], 2.0 - xp[1:-1] + 0.0025, rtol=1e-12)
    rng = np.random.default_rng(1)
    xr = np.sort(rng.uniform(0, 1, 14))
    sr, tr = rng.uniform(0.01, 0.1, 14), rng.uniform(1, 2, 14)
    xq, tq = exports.paired_nodes(xr, tr * sr, sr)
    assert np.sum(tq * np.bincount(np.arange(14) // 2, sr)) == pytest.approx(np.sum(tr * sr), rel=1e-14)
    assert np.all(np.diff(xq) > 0)


def test_nodal_rings_keep_the_force_and_close_at_the_rim():
    """Nodes on a quarter disc of radius 1 (the rim's nodes at r = 1 to rounding): rings 0.25
    wide keep the total force to rounding, the rim joins the last ring (four rings, not a
    fifth of the rim alone), a traction constant within each ring comes back exactly, and a
    node-to-node scatter of +-10% about a constant comes back as the ring's share-weighted
    mean (the constant plus 10% of the ring's imbalance of shares)."""
    rng = np.random.default_rng(3)
    r = np.concatenate([[0.0], rng.uniform(0.0, 1.0, 200), np.full(9, 1.0 + 1e-15)])
    share = rng.uniform(0.5, 1.5, r.size) * np.maximum(r, 0.05) * 1e-3
    ring_value = np.array([4.0, 3.0, 2.0, 1.0])
    t = ring_value[np.minimum((r / 0.25).astype(int), 3)]
    rr, tt = exports.nodal_rings(r, t * share, share, 0.25)
    assert len(rr) == 4 and rr[-1] < 1.0
    np.testing.assert_allclose(tt, ring_value, rtol=1e-14)
    groups = np.minimum((r / 0.25).astype(int), 3)
    assert np.sum(tt * np.bincount(groups, share)) == pytest.approx(np.sum(t * share), rel=1e-14)
    scatter = 2.0 * (1 + 0.1 * (-1.0) ** np.arange(r.size))
    _, ts = exports.nodal_rings(r, scatter * share, share, 0.25)
    imbalance = np.bincount(groups, share * (-1.0) ** np.arange(r.size)) / np.bincount(groups, share)
    np.testing.assert_allclose(ts, 2.0 * (1 + 0.1 * imbalance), rtol=1e-13)
    with pytest.raises(ValueError, match="ring width must be > 0"):
        exports.nodal_rings(r, t * share, share, 0.0)


def test_profile_and_section_average_on_a_fem_mesh():
    """A linear field on a box: the profile and the section mean are exact."""
    import gsh_fem.dolfinx_env  # noqa: F401  (before dolfinx)

    from dolfinx import fem
    from mpi4py import MPI

    from gsh_fem.fem.domain import box

    dom = box(MPI.COMM_WORLD, [0.2, 1.0], [4, 10], name="profile")
    V = fem.functionspace(dom.mesh, ("Lagrange", 1))
    f = fem.Function(V)
    f.interpolate(lambda x: 3.0 * x[0] + x[1])
    z = np.array([0.25, 0.5, 0.75])
    along = exports.Profile(dom.mesh, z, 1, [0.1])(f)
    assert along == pytest.approx(0.3 + z)
    across = exports.Profile(dom.mesh, [0.05, 0.1], 0, [0.0, 0.5])(f)  # along x at y = 0.5
    assert across == pytest.approx([0.65, 0.8])
    with pytest.raises(ValueError, match="its entry 0"):
        exports.Profile(dom.mesh, [0.05, 0.1], 0, [0.5])  # meant y = 0.5: refused, not read at y = 0
    W = fem.functionspace(dom.mesh, ("Lagrange", 1, (3, 3)))
    g = fem.Function(W)
    g.interpolate(lambda x: np.tile(3.0 * x[0] + x[1], (9, 1)))
    mean = exports.SectionAverage(dom.mesh, z, 1, *exports.section_points(2, 0.2))(g, (1, 1))
    assert mean == pytest.approx(0.3 + z)


def test_straight_band_reads_angle_and_width_of_a_ridge():
    """A Gaussian ridge (sd s normal to a line 28 deg from the vertical) over a background of 1:
    the band reader finds the angle to 0.2 deg and the width normal to the band to 1% of its
    half-maximum width 2 sqrt(2 ln 2) s, also where the rows reach outside the body (NaN there);
    a uniform field has no band."""
    from gsh_fem.io import bands

    x = np.linspace(0.0, 0.04, 801)
    y = np.linspace(0.01, 0.03, 30)
    X, Y = np.meshgrid(x, y)
    beta, s = math.radians(28.0), 1.5e-3
    d = (X - 0.01 - math.tan(beta) * Y) * math.cos(beta)  # distance normal to the band
    ridge = 1 + 10 * np.exp(-0.5 * (d / s) ** 2)
    ridge[X > 0.036 - 0.2 * (Y - 0.01)] = np.nan  # outside a body whose side leans
    band = bands.straight_band(x, y, ridge)
    assert band is not None and band.rows == 30
    assert band.angle_deg == pytest.approx(28.0, abs=0.2)
    assert band.width == pytest.approx(2 * math.sqrt(2 * math.log(2)) * s, rel=0.01)
    assert (band.y_low, band.y_high) == (y[0], y[-1])
    # a fainter conjugate band crossing the upper rows (a quarter of the height) is left out
    d2 = (X - 0.03 + math.tan(beta) * (Y - 0.01)) * math.cos(beta)
    upper = np.where(Y > 0.025, 1.0, 0.0)
    both = 1 + 10 * np.exp(-0.5 * (d / s) ** 2) * (1 - upper) + 3 * np.exp(-0.5 * (d2 / s) ** 2) * upper
    band = bands.straight_band(x, y, both)
    assert band is not None and band.angle_deg == pytest.approx(28.0, abs=0.2) and band.y_high < 0.025
    assert bands.straight_band(x, y, np.ones_like(X)) is None


def test_a_band_against_a_wall_reads_as_its_mirror_image_inside():
    """Half of a Gaussian band (centre on the wall) reads the width of the whole band inside
    (2 sqrt(2 ln 2) s) at either end of the row; a band inside is not a wall band, nor is one
    centred near the wall and cut by it, nor a profile without a peak."""
    from gsh_fem.io import bands

    y = np.linspace(0.0, 0.02, 641)
    s, half_max = 1.2e-3, 2 * math.sqrt(2 * math.log(2)) * 1.2e-3
    for end, wall in ((-1, 0.0), (+1, 0.02)):
        rate = 0.1 + 10 * np.exp(-0.5 * ((y - wall) / s) ** 2)
        found = bands.wall_reading(y, rate)
        assert found is not None and found[0] == end
        assert found[1] == pytest.approx(half_max, rel=2e-3)
        assert bands.row_reading(y, rate) is None
    inside = 0.1 + 10 * np.exp(-0.5 * ((y - 0.01) / s) ** 2)
    assert bands.wall_reading(y, inside) is None
    cut = 0.1 + 10 * np.exp(-0.5 * ((y - 0.8 * s) / s) ** 2)  # centred near the wall, cut by it
    assert bands.wall_reading(y, cut) is None and bands.row_reading(y, cut) is None
    assert bands.row_reading(y, inside)[1] == pytest.approx(half_max, rel=2e-3)
    assert bands.wall_reading(y, np.ones_like(y)) is None


@pytest.mark.parametrize("degree", [0, 1, 2])
def test_fields_interpolated_together_equal_each_interpolated_alone(degree):
    """One compiled expression for several DG fields (scalar and tensor) gives each field's own
    interpolant, to round-off."""
    import gsh_fem.dolfinx_env  # noqa: F401  (before dolfinx)

    import ufl
    from dolfinx import fem
    from mpi4py import MPI

    from gsh_fem.fem.domain import box
    from gsh_fem.fem.pointfields import interpolate_together

    dom = box(MPI.COMM_WORLD, [0.2, 1.0], [3, 5], name="together")
    V = fem.functionspace(dom.mesh, ("Lagrange", 2, (2,)))
    v = fem.Function(V)
    v.interpolate(lambda x: np.vstack([np.sin(3 * x[0]) * x[1] ** 2, np.exp(x[0] - x[1])]))
    g = ufl.grad(v)
    exprs = {
        "t": ufl.as_tensor([[g[0, 0], g[0, 1], 0], [g[1, 0], g[1, 1], 0], [0, 0, ufl.sqrt(1 + v[0] ** 2)]]),
        "s": ufl.inner(g, g) + v[1],
        "r": ufl.exp(-v[0]),
    }
    shapes = {"t": (3, 3), "s": (), "r": ()}
    mine = {
        k: fem.Function(fem.functionspace(dom.mesh, ("DG", degree, sh) if sh else ("DG", degree)))
        for k, sh in shapes.items()
    }
    interpolate_together(mine, exprs)
    for k, e in exprs.items():
        ref = fem.Function(mine[k].function_space)
        ref.interpolate(fem.Expression(e, ref.function_space.element.interpolation_points))
        assert np.max(np.abs(mine[k].x.array - ref.x.array)) <= 1e-12 * np.max(np.abs(ref.x.array))
    with pytest.raises(ValueError, match="'r'"):
        wrong = dict(mine, r=fem.Function(fem.functionspace(dom.mesh, ("DG", degree + 1))))
        interpolate_together(wrong, exprs)
