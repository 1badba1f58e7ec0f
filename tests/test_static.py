"""Static solver on small meshes: closed forms, convergence orders, regularisation, extremes."""

import math
from dataclasses import replace

import numpy as np
import pytest
from mpi4py import MPI

from gsh_fem.errors import InputError
from gsh_fem.fem.domain import box
from gsh_fem.fem.probe import Probe
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import law, pointwise
from gsh_fem.static import mms
from gsh_fem.static.problem import StaticOptions, StaticProblem, Support, Traction, fixed, pressure, roller

COMM = MPI.COMM_WORLD


def opts(**kw):
    kw.setdefault("verbose", False)
    return StaticOptions(**kw)


def uniaxial(mat, rho, q, dim=2, n=4, degree=2, **kw):
    """Column pressed by a surcharge q between frictionless walls, no gravity: uniform uniaxial
    strain, solvable in closed form."""
    dom = box(COMM, [1.0] * dim, [n] * dim)
    up = dim - 1
    names = "xyz"
    supports = [roller(f"{names[up]}0", up)] + [roller(f"{names[i]}{e}", i) for i in range(up) for e in "01"]
    pb = StaticProblem(
        dom,
        mat,
        rho,
        gravity=[0.0] * dim,
        supports=supports,
        tractions=[pressure(f"{names[up]}1", q)],
        options=opts(degree=degree, **kw),
    )
    return pb, pb.solve()


def field_values(pb, name):
    f = pb.fields()[name]
    return f.x.array.reshape(-1, *f.ufl_shape) if f.ufl_shape else f.x.array


@pytest.mark.parametrize("dim", [2, 3])
def test_uniaxial_strain_closed_form(both, dim):
    """sigma_zz = q everywhere and K0 = (1 - 1/(3 xi))/(1 + 5/(3 xi)) to solver tolerance,
    Delta = (q/c)^(2/3)."""
    mat = both
    q = 2e4
    pb, res = uniaxial(mat, 1500.0, q, dim=dim, n=3 if dim == 3 else 4, stiffness_floor=0.0)
    assert res.status == "ok", res.message
    s = field_values(pb, "stress")
    up = dim - 1
    np.testing.assert_allclose(s[:, up, up], q, rtol=1e-8)
    np.testing.assert_allclose(s[:, 0, 0] / s[:, up, up], cf.K0(mat), rtol=1e-8)
    np.testing.assert_allclose(
        s[:, 2 if dim == 2 else 1, 2 if dim == 2 else 1] / s[:, up, up], cf.K0(mat), rtol=1e-8
    )  # the out-of-plane stress too (plane strain)
    c = pointwise.stress(np.diag([0, 0, -1.0]), 1500.0, mat)[2, 2]
    np.testing.assert_allclose(field_values(pb, "Delta"), (q / c) ** (2 / 3), rtol=1e-8)
    assert res.newton_iterations <= 8


def test_isotropic_compression_closed_form(mat):
    """Cube pressed equally on three faces: P = B Delta^1.5, no shear."""
    p = 5e4
    dom = box(COMM, [1.0] * 3, [2] * 3)
    pb = StaticProblem(
        dom,
        mat,
        1450.0,
        gravity=[0, 0, 0],
        supports=[roller("x0", 0), roller("y0", 1), roller("z0", 2)],
        tractions=[pressure(b, p) for b in ("x1", "y1", "z1")],
        options=opts(stiffness_floor=0.0),
    )
    res = pb.solve()
    assert res.ok, res.message
    B = float(law.B_of_rho(1450.0, mat))
    np.testing.assert_allclose(field_values(pb, "Delta"), (p / B) ** (2 / 3), rtol=1e-9)
    np.testing.assert_allclose(field_values(pb, "P"), p, rtol=1e-9)
    assert np.max(np.abs(field_values(pb, "pi_s"))) < 1e-7 * p


@pytest.mark.parametrize(
    "dim,degree,ns", [(2, 1, [4, 8, 16, 32]), (2, 2, [4, 8, 16, 32]), (3, 1, [2, 4, 8]), (3, 2, [2, 4, 6])]
)
def test_manufactured_solution_orders(mat, dim, degree, ns):
    """Observed orders: L2 ~ k+1, H1 ~ k (default quadrature degree of the energy)."""
    rows = [mms.solve(COMM, dim, n, mat, 1500.0, opts(degree=degree, stiffness_floor=0.0)) for n in ns]
    assert all(r["status"] == "ok" for r in rows)
    l2, h1 = mms.observed_orders(rows, "L2"), mms.observed_orders(rows, "H1")
    slack = 0.15 if dim == 2 else 0.35  # the 3D meshes are coarse (pre-asymptotic)
    assert l2[-1] > degree + 1 - slack, l2
    assert h1[-1] > degree - slack, h1
    assert all(r["newton"] <= 7 for r in rows)  # L-BFGS on one factorisation (Newton: 2-3 steps)


def gravity_column(mat, floor, n=16, degree=2, walls="frictionless", rho=1500.0, **kw):
    dom = box(COMM, [0.25, 1.0], [max(1, n // 4), n])
    if walls == "frictionless":
        sup = [roller("y0", 1), roller("x0", 0), roller("x1", 0)]
    else:
        sup = [fixed("y0"), fixed("x0"), fixed("x1")]
    pb = StaticProblem(dom, mat, rho, supports=sup, options=opts(degree=degree, stiffness_floor=floor, **kw))
    return pb, pb.solve()


def test_regularisation_converges(mat):
    """The stiffness floor eps perturbs the solution by O(eps): the error against eps = 0
    falls by 10x per decade of eps (and the default 1e-8 is below 1e-7 relative)."""
    ref_pb, ref = gravity_column(mat, 0.0)
    assert ref.ok
    d0 = ref_pb.disp.x.array.copy()
    errs = []
    for eps in (1e-4, 1e-5, 1e-6, 1e-8):
        pb, res = gravity_column(mat, eps)
        assert res.ok
        errs.append(np.linalg.norm(pb.disp.x.array - d0) / np.linalg.norm(d0))
    rates = np.log10(np.array(errs[:-2]) / np.array(errs[1:-1]))
    np.testing.assert_allclose(rates, 1.0, atol=0.1)
    assert errs[-1] < 1e-7


def test_contact_strain_converges(mat):
    """The smooth positive part of Delta (contact_strain delta) perturbs the solution by
    O(delta^2) where grains are in contact: 100x per decade of delta."""
    ref_pb, ref = gravity_column(mat, 0.0, contact_strain=0.0)
    assert ref.ok
    d0 = ref_pb.disp.x.array.copy()
    errs = []
    for delta in (1e-1, 1e-2, 1e-3, 1e-4):
        pb, res = gravity_column(mat, 0.0, contact_strain=delta)
        assert res.ok
        errs.append(np.linalg.norm(pb.disp.x.array - d0) / np.linalg.norm(d0))
    rates = np.log10(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(rates > 1.5), (errs, rates)
    assert errs[-1] < 1e-7


def test_gravity_column_weight_and_K0(both):
    """Frictionless walls: base force = weight (conservation) and K = K0 away from the top."""
    mat = both
    pb, res = gravity_column(mat, 1e-8, n=20)
    assert res.ok
    weight = 1500 * 9.81 * 0.25 * 1.0
    np.testing.assert_allclose(pb.reaction("y0"), [0.0, weight], rtol=1e-8, atol=1e-8 * weight)
    z = np.linspace(0.05, 0.75, 8)
    pts = np.stack([np.full_like(z, 0.125), z, np.zeros_like(z)], axis=1)
    s = Probe(pb.domain.mesh, pts)(pb.fields()["stress"]).reshape(-1, 3, 3)
    np.testing.assert_allclose(s[:, 0, 0] / s[:, 1, 1], cf.K0(mat), rtol=2e-4)
    np.testing.assert_allclose(s[:, 1, 1], 1500 * 9.81 * (1 - z), rtol=2e-3)


def test_rough_walls_report_yield(mat):
    """No-slip walls hold the column by shear far beyond the friction cone next to them: there
    is no stable GSH equilibrium. The solver must say 'yield' and where (at a wall), not diverge
    silently or return a state that looks converged."""
    pb, res = gravity_column(mat, 1e-8, n=16, walls="rough")
    assert res.status == "yield", res.message
    x, y = res.diagnostics["max_Y_at"][:2]
    assert x < 0.02 or x > 0.23  # next to a wall
    assert 0.01 < res.diagnostics["yielded_volume_fraction"] < 0.5
    assert "yield" in res.message and "load factor" in res.message and "no GSH equilibrium" in res.message


@pytest.mark.parametrize("fraction,expected", [(0.43, "ok"), (0.95, "ok"), (1.04, "yield"), (1.73, "yield")])
def test_sheared_layer_yield_threshold(both, fraction, expected):
    """Prescribed uniform simple shear gamma with compression Delta (plane strain): the static
    yield surface u_s/Delta = sqrt(2 xi) sits at gamma/Delta = sqrt(4 xi - 4/3) (2.309 for
    xi = 5/3); a fraction of it on either side."""
    mat = both
    D = 1e-3
    gamma_over_Delta = fraction * math.sqrt(4 * mat.xi - 4 / 3)
    g = gamma_over_Delta * D
    dom = box(COMM, [1.0, 0.5], [4, 2])
    value = lambda x: np.array([g * x[1], -D * x[1]])  # noqa: E731
    sup = [Support(b, None, value) for b in ("x0", "x1", "y0", "y1")]
    pb = StaticProblem(dom, mat, 1500.0, gravity=[0.0, 0.0], supports=sup, options=opts())
    res = pb.solve()
    assert res.status == expected, res.message
    Y_exact = math.sqrt(2 / 3 + gamma_over_Delta**2 / 2) / math.sqrt(2 * mat.xi)
    assert res.diagnostics["max_Y"] == pytest.approx(Y_exact, rel=1e-6)
    if expected == "yield":
        assert res.diagnostics["yielded_volume_fraction"] == pytest.approx(1.0)


def test_pulling_reports_tension(mat):
    """A block pulled upward at its top has grains out of contact: 'tension'."""
    dom = box(COMM, [1.0, 1.0], [4, 4])
    pb = StaticProblem(
        dom,
        mat,
        1500.0,
        gravity=[0.0, 0.0],
        supports=[roller("y0", 1), roller("x0", 0)],
        tractions=[Traction("y1", (0.0, 1e3))],
        options=opts(stiffness_floor=1e-6),
    )
    res = pb.solve()
    assert res.status == "tension", res.message
    assert res.diagnostics["tension_volume_fraction"] > 0.5


@pytest.mark.parametrize(
    "case", ["near_rho_cp", "1e-3_kg_below_rho_cp", "just_above_rho_lp", "tiny_load", "stiff_B0"]
)
def test_extreme_cases_keep_closed_form(both, case):
    """Stiff and extreme parameters: the uniaxial closed form still holds to solver tolerance."""
    mat = both
    rho, q, m = 1500.0, 2e4, mat
    if case == "near_rho_cp":
        rho = mat.rho_cp * (1 - 1e-3)
    elif case == "1e-3_kg_below_rho_cp":
        rho = mat.rho_cp - 1e-3  # B is 7x larger than at rho = 1500
    elif case == "just_above_rho_lp":
        rho = mat.rho_lp * (1 + 1e-4)
    elif case == "tiny_load":
        B = float(law.B_of_rho(rho, mat))
        q = B * (1e-8) ** 1.5  # Delta ~ 1e-8
    elif case == "stiff_B0":
        m = mat.with_(B0=1e14)
    pb, res = uniaxial(m, rho, q, stiffness_floor=0.0)
    assert res.ok, res.message
    s = field_values(pb, "stress")
    np.testing.assert_allclose(s[:, 1, 1], q, rtol=1e-7)
    np.testing.assert_allclose(s[:, 0, 0] / s[:, 1, 1], cf.K0(mat), rtol=1e-7)
    if case == "tiny_load":
        assert np.mean(field_values(pb, "Delta")) == pytest.approx(1e-8 * 1.0, rel=0.5)


def test_iterative_matches_direct(mat):
    """CG + GAMG (rigid-body near-nullspace) gives the direct solution."""
    pd, rd = gravity_column(mat, 1e-8, n=12, method="newton")
    pi, ri = gravity_column(mat, 1e-8, n=12, linear_solver="iterative")
    assert rd.ok and ri.ok
    assert ri.linear_iterations > ri.newton_iterations  # really iterative
    d1, d2 = pd.disp.x.array, pi.disp.x.array
    assert np.linalg.norm(d1 - d2) / np.linalg.norm(d1) < 1e-7


def test_lbfgs_is_newtons_solution_on_one_factorisation(mat):
    """L-BFGS (the default with a direct solver and no walls) converges to Newton's state
    within the tolerance, assembling (and factorising) one Jacobian where Newton takes one
    per step; the P1 start of both is the same."""
    pn, rn = gravity_column(mat, 1e-8, n=32, method="newton")
    pl, rl = gravity_column(mat, 1e-8, n=32)
    assert rn.ok and rl.ok
    assert (rn.method, rl.method) == ("newton", "lbfgs")
    assert rl.jacobians == 1 and rn.jacobians == rn.newton_iterations >= 3
    assert rl.lbfgs_fallbacks == 0
    d1, d2 = pn.disp.x.array, pl.disp.x.array
    assert np.linalg.norm(d1 - d2) / np.linalg.norm(d1) < 1e-8


def test_a_failed_lbfgs_solve_is_redone_by_newton(mat):
    """Four iterations are too few for L-BFGS from the P1 start, enough for Newton: the solve
    still converges, by Newton from the same start, and says so; Newton stays for the rest of
    that solve. The next solve is L-BFGS again, with the line search's scale-free tolerances."""
    pn, rn = gravity_column(mat, 1e-8, n=32, method="newton", max_newton=4)
    pl, rl = gravity_column(mat, 1e-8, n=32, max_newton=4)
    assert rn.ok and rl.ok and rl.lbfgs_fallbacks == 1
    assert rl.newton_iterations == 4 + rn.newton_iterations
    d1, d2 = pn.disp.x.array, pl.disp.x.array
    assert np.linalg.norm(d1 - d2) / np.linalg.norm(d1) < 1e-12
    snes = pl.nonlinear.solver
    assert snes.getType() == "newtonls" and pl.active_method == "newton"
    pl.opts = replace(pl.opts, max_newton=30)
    again = pl.solve()
    assert again.ok and again.method == "lbfgs" and again.lbfgs_fallbacks == 0 and again.jacobians == 1
    assert snes.getType() == "qn" and snes.getLineSearch().getType() == "cp"
    assert snes.getLineSearch().getTolerances()[3:5] == (0.0, 1e-12)  # atol, ltol
    assert np.linalg.norm(pl.disp.x.array - d1) / np.linalg.norm(d1) < 1e-8


def test_auto_keeps_newton_where_its_options_or_the_users_ask_for_it(mat):
    """ "auto" is L-BFGS only on the plain problem: a Jacobian reuse or lag, the plastic
    continuation, a user's -snes_type or an iterative -ksp_type keep Newton."""
    _, plain = gravity_column(mat, 1e-8, n=8)
    assert plain.method == "lbfgs" and plain.linear_iterations == plain.newton_iterations
    for kw in (
        {"jacobian_reuse": 0.1},
        {"jacobian_lag": 2},
        {"yield_treatment": "plastic"},
        {"petsc_options": {"snes_type": "newtonls"}},
        {"petsc_options": {"ksp_type": "cg", "pc_type": "gamg"}},
    ):
        _, res = gravity_column(mat, 1e-8, n=8, **kw)
        assert res.ok and res.method == "newton", kw


def test_homogeneous_predictor_is_exact(mat):
    """w is homogeneous of degree 2.5: after the first step every further load step is solved
    by the lam^(2/3) predictor (no Newton iteration) when there is no stiffness floor."""
    _, res = gravity_column(mat, 0.0, n=8, first_step=0.25)
    assert res.ok
    load_steps = [s for s in res.steps if s["kind"] == "load"]
    assert len(load_steps) >= 3
    assert load_steps[0]["newton"] > 0
    assert all(s["newton"] == 0 for s in load_steps[1:]), res.steps


def test_prescribed_density_field(mat):
    """A density that varies with depth: base force still equals the weight."""
    dom = box(COMM, [0.25, 1.0], [4, 16])
    rho = lambda x: 1450.0 + 100.0 * (1.0 - x[1])  # noqa: E731
    pb = StaticProblem(
        dom, mat, rho, supports=[roller("y0", 1), roller("x0", 0), roller("x1", 0)], options=opts()
    )
    res = pb.solve()
    assert res.ok
    weight = 9.81 * 0.25 * (1450.0 + 50.0)
    assert pb.reaction("y0")[1] == pytest.approx(weight, rel=1e-8)
    # still uniaxial strain at every depth: u_s/Delta = sqrt(2/3), Y = 1/sqrt(3 xi) wherever the
    # grains are in contact, whatever the density
    Y = field_values(pb, "Y")
    assert np.median(Y) == pytest.approx(1 / math.sqrt(3 * mat.xi), rel=1e-4)
    assert 1 / math.sqrt(3 * mat.xi) < res.diagnostics["max_Y"] < 1.1 / math.sqrt(3 * mat.xi)  # the free top


@pytest.mark.parametrize("ordering", [0, 2, 4])
def test_a_mumps_option_reaches_the_factorisation(mat, ordering):
    """Options read when the factorisation is first set up (here MUMPS's ordering, ICNTL(7):
    0 AMD, 2 AMF, 4 PORD, built into every MUMPS, unlike METIS) reach it: MUMPS reports the
    ordering it used (INFOG(7)), and the option is not named as unused. They used to be
    removed before the first solve read them."""
    pb = StaticProblem(
        box(MPI.COMM_WORLD, [0.2, 1.0], [4, 20]),
        mat,
        1500.0,
        supports=[fixed("y0"), roller("x0", 0), roller("x1", 0)],
        options=StaticOptions(
            verbose=False, degree_sequencing=False, petsc_options={"mat_mumps_icntl_7": ordering}
        ),
    )
    assert pb.solve().ok
    factor = pb.nonlinear.solver.getKSP().getPC().getFactorMatrix()
    assert factor.getMumpsInfog(7) == ordering
    assert pb.unused_petsc_options == []


def test_auto_linear_solver_follows_the_measured_crossover(mat):
    """The choice "auto" takes CG+GAMG only for symmetric 3D problems from AUTO_ITERATIVE_DOFS
    unknowns (solved by Newton) or AUTO_ITERATIVE_DOFS_LBFGS (by L-BFGS; docs/performance.md),
    MUMPS otherwise; an explicit choice is kept; a small 3D problem resolves to MUMPS and
    records it in its options."""
    from gsh_fem.fem import solvers

    n = solvers.AUTO_ITERATIVE_DOFS
    assert solvers.choose_linear_solver("auto", 3, n, True) == "iterative"
    assert solvers.choose_linear_solver("auto", 3, n - 1, True) == "direct"
    assert solvers.choose_linear_solver("auto", 3, 10 * n, False) == "direct"  # Coulomb walls
    assert solvers.choose_linear_solver("auto", 2, 10 * n, True) == "direct"
    assert solvers.choose_linear_solver("direct", 3, 10 * n, True) == "direct"
    assert solvers.choose_linear_solver("iterative", 2, 10, True) == "iterative"
    m = solvers.AUTO_ITERATIVE_DOFS_LBFGS  # L-BFGS on one factorisation: direct up to larger sizes
    assert solvers.choose_linear_solver("auto", 3, m - 1, True, lbfgs=True) == "direct"
    assert solvers.choose_linear_solver("auto", 3, m, True, lbfgs=True) == "iterative"
    pb = StaticProblem(
        box(MPI.COMM_WORLD, [0.2, 0.2, 1.0], [2, 2, 8]),
        mat,
        1500.0,
        supports=[fixed("z0")],
        options=StaticOptions(verbose=False),
    )
    assert pb.requested_linear_solver == "auto" and pb.opts.linear_solver == "direct"


def test_jacobian_reuse_gives_the_same_static_solution(mat):
    """StaticOptions.jacobian_reuse = 0.1 (the Jacobian kept while Newton divides the residual by
    10): the gravity column's displacement equals the fresh-Newton one to the Newton tolerance;
    an option clash with jacobian_lag is refused."""
    sols, jacobians = {}, {}
    for reuse in (0.0, 0.1):
        pb = StaticProblem(
            box(MPI.COMM_WORLD, [0.2, 1.0], [4, 20]),
            mat,
            1500.0,
            supports=[roller("y0", 1), roller("x0", 0), roller("x1", 0)],
            options=StaticOptions(verbose=False, jacobian_reuse=reuse, method="newton"),
        )
        res = pb.solve()
        assert res.ok
        sols[reuse], jacobians[reuse] = pb.disp.x.array.copy(), res.jacobians
    scale = np.abs(sols[0.0]).max()
    assert np.abs(sols[0.1] - sols[0.0]).max() < 1e-7 * scale
    assert jacobians[0.1] < jacobians[0.0]
    with pytest.raises(InputError, match="jacobian_reuse"):
        StaticOptions(jacobian_reuse=0.1, jacobian_lag=2).validate()


def test_materials_that_differ_in_their_numbers_share_the_compiled_energy():
    """The static energy reads the material's numbers as Constants: the seed's set and the
    default material give one form (one compiled module) and their own closed forms."""
    from gsh_fem.material import load_material

    forms, strains = [], []
    for name in ("glass_beads_seed", "glass_beads"):
        mat = load_material(name)
        pb, res = uniaxial(mat, 1500.0, 2e4, n=2)
        assert res.ok
        forms.append(pb.energy_ufl.signature())
        strains.append(pb.disp.x.array.min())
    assert forms[0] == forms[1]
    assert strains[0] != pytest.approx(strains[1], rel=0.1)  # another stiffness: another settlement


def test_a_dropped_problem_is_freed_with_its_solver(mat):
    """The SNES's callbacks hold the problem weakly and, on one rank, the collector runs as a
    solver is made: a problem no longer referenced is freed, and with it its mesh's duplicated
    communicators. Before (2026-12-25), the PyPI wheel's petsc4py hid the callbacks' cycle from
    the collector, so every problem lived to the end, and a test worker that had made some 200
    ran out of MPICH's 2048 communicators and aborted."""
    import gc
    import weakref

    dom = box(MPI.COMM_SELF, [0.25, 1.0], [2, 4])
    walls = [fixed("y0"), roller("x0", 0), roller("x1", 0)]
    pb = StaticProblem(dom, mat, 1500.0, supports=walls, options=StaticOptions(verbose=False))
    assert pb.solve().status == "ok"
    gone = weakref.ref(pb)
    del pb
    gc.collect()
    assert gone() is None
