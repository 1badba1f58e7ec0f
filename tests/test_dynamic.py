"""FEM time stepping of GSH against the element tests and the paper's closed forms."""

import math

import numpy as np
import pytest
from mpi4py import MPI

from gsh_fem.conditions.boundary import GradientWall, Support, Traction
from gsh_fem.dynamic import checkpoint
from gsh_fem.dynamic.history import Accepted
from gsh_fem.dynamic.problem import DynamicOptions, DynamicProblem, isotropic_state
from gsh_fem.dynamic.stepping import run
from gsh_fem.errors import InputError
from gsh_fem.fem.domain import box
from gsh_fem.homogeneous.element_test import ElementState, ElementTest
from gsh_fem.homogeneous.soil_tests import drained_triaxial, triaxial_T_g
from gsh_fem.material import law, load_material

MAT = load_material("glass_beads_seed")  # the FEM verification set (tests of the default: below)
P0 = 1e5


def stationary(rho, vs):
    return float(law.stationary_T_g(rho, vs, 0.0, MAT))


def drained_box(rho, rate, dim=2, cells=2, top=None, mat=MAT, rigid=None, **opts):
    """Sample [0,1]^d (height 1): smooth platens, symmetry planes, lateral pressure P0; the top
    platen moves at -rate (or at ``top(t)``); ``rigid``: a RigidInclusion in it."""
    T0 = triaxial_T_g(mat, rho, P0, rate, plane_strain=dim == 2)  # as the element test starts
    dom = box(MPI.COMM_WORLD, [1.0] * dim, [cells] * dim)
    up = "yz"[dim - 2]
    sup = [Support(f"{ax}0", (i,)) for i, ax in enumerate("xyz"[:dim])]
    sup.append(Support(f"{up}1", (dim - 1,), (top or -rate,)))
    loads = [Traction(f"{ax}1", pressure=P0) for ax in "xyz"[: dim - 1]]
    o = {"verbose": False, **opts}
    state = isotropic_state(mat, rho, P0, T0)
    return DynamicProblem(dom, mat, state, sup, loads, options=DynamicOptions(**o), rigid=rigid), T0


def components(pb):
    return pb.field_array(1).reshape(-1, 4 if pb.gdim == 2 else 6)


def fem_vs_element(rho, cells=2, mat=MAT, **opts):
    """A homogeneous plane-strain sample (Eulerian, backward Euler, 12 fixed steps) and the element
    test's backward-Euler steps under the same mixed control: the largest relative deviations
    over all ranks (strain / Delta0, rho, T_g, the lateral and the platen reaction)."""
    rate, dt = 1e-2, 0.05
    pb, T0 = drained_box(rho, rate, cells=cells, scheme="be", lagrangian=False, mat=mat, **opts)
    et = ElementTest(mat, [("stress", P0), ("rate", -rate)] + [("rate", 0.0)] * 4)
    s = ElementState(isotropic_state(mat, rho, P0, T0).u, rho, T0)
    D0 = -np.trace(s.u)
    w = np.zeros(1)
    for n in range(12):
        rep = pb.advance(dt)
        assert rep.converged, rep
        pb.accept()
        s, w = et.step(s, w, n * dt, dt)
    ref = np.array([s.u[0, 0], s.u[1, 1], s.u[2, 2], s.u[0, 1]])
    worst = lambda a: pb.comm.allreduce(float(np.abs(a).max()) if a.size else 0.0, op=MPI.MAX)  # noqa: E731
    sig = et.stress(s, et.rates(w, 12 * dt))
    return {
        "u": worst(components(pb) - ref) / D0,
        "rho": worst(pb.field_array(2) - s.rho) / rho,
        "T_g": worst(pb.field_array(3) - s.T_g) / T0,
        "lateral": abs(pb.reaction("x0")[0] / P0 - 1),  # carries exactly the confining force
        "platen": abs(-pb.reaction("y1")[1] / sig[1, 1] - 1),
    }


TIGHT = {"u": 1e-9, "rho": 1e-10, "T_g": 1e-9, "lateral": 1e-9, "platen": 1e-8}


@pytest.mark.parametrize("rho", [1420.0, 1570.0])
def test_fem_equals_element_test_step_by_step(rho):
    dev = fem_vs_element(rho)
    assert all(dev[k] < TIGHT[k] for k in TIGHT), dev


def test_fem_equals_element_test_step_by_step_on_two_ranks():
    import json
    import subprocess
    import sys

    from tests.conftest import ROOT
    from tests.test_mpi import mpirun

    r = subprocess.run(
        [mpirun(), "-n", "2", sys.executable, str(ROOT / "tests" / "fem_vs_element_mpi.py"), "1570"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    dev = json.loads(r.stdout.strip().splitlines()[-1])
    assert all(dev[k] < TIGHT[k] for k in TIGHT), dev


def test_fem_approach_to_critical_state_closed_form():
    """Isochoric pure shear at constant rate from T_g stationary: u_s and Delta of the FEM follow
    [3b-6] (adaptive BDF2)."""
    rho, rate = 1500.0, 1e-2
    vs = math.sqrt(2) * rate
    c = law.critical_state(rho, vs, MAT)
    T, Lam, Lam1, u_c, D_c = c["T_g"], c["Lambda"], c["Lambda1"], c["u_c"], c["Delta_c"]
    D0 = 1e-3
    dom = box(MPI.COMM_WORLD, [1.0, 1.0], [2, 2])
    sup = [
        Support("x0", (0,)),
        Support("y0", (1,)),
        Support("x1", (0,), (rate,)),
        Support("y1", (1,), (-rate,)),
    ]
    from gsh_fem.dynamic.problem import UniformState

    pb = DynamicProblem(
        dom,
        MAT,
        UniformState(-D0 / 3 * np.eye(3), rho, T),
        sup,
        options=DynamicOptions(rtol=1e-6, lagrangian=False, verbose=False),
    )
    rec = []

    def on(p):
        c = components(p)[0]
        u = np.array([[c[0], c[3], 0], [c[3], c[1], 0], [0, 0, c[2]]])
        D = -np.trace(u)
        rec.append((p.t, D, np.linalg.norm(u + D / 3 * np.eye(3))))

    r = run(pb, 6 / (Lam1 * vs), 1e-3, on_step=on)
    assert r.status == "ok"
    t, D, us = (np.array(c) for c in zip(*rec, strict=True))
    eps = vs * t
    f1, f2 = Lam1 / (Lam - Lam1), D0 / D_c - Lam / (Lam - Lam1)
    np.testing.assert_allclose(us, u_c * (1 - np.exp(-Lam * eps)), rtol=2e-4, atol=1e-6 * u_c)
    np.testing.assert_allclose(D, D_c * (1 + f1 * np.exp(-Lam * eps) + f2 * np.exp(-Lam1 * eps)), rtol=2e-4)
    np.testing.assert_allclose(pb.field_array(3), T, rtol=1e-7)


@pytest.mark.parametrize("rho", [1440.0, 1560.0])
def test_default_material_lagrangian_triaxial_matches_element_test(rho):
    """The default material, loose and dense (phi 0.576, 0.624), 3D sample in the moving frame:
    platen force / area - confining pressure = q of the element test to 3e-3 p0 through the
    loose sample's fast contraction and the dense one's peak at about 1.3%; mass conserved."""
    mat = load_material()
    rate, eps_end = 1e-3, 0.05
    pb, _ = drained_box(
        rho, rate, dim=3, cells=1, rtol=1e-5, top=lambda t: -rate * math.exp(-rate * t), mat=mat
    )
    m0 = pb.mass()
    rec = []
    r = run(
        pb,
        eps_end / rate,
        1e-2,
        on_step=lambda p: rec.append((p.t, -p.reaction("z1")[2] / p.boundary_measure("z1"))),
    )
    assert r.status == "ok", r.message
    t, s_ax = (np.array(c) for c in zip(*rec, strict=True))
    c = drained_triaxial(mat, rho, P0, rate, eps_end, rtol=1e-6)
    q_el = np.interp(rate * t, c["axial_strain"], c["q"])
    assert np.abs(s_ax - P0 - q_el).max() < 3e-3 * P0
    assert abs(pb.mass() / m0 - 1) < 2e-5  # the time error of a 7% compaction (1e-6 at 0.3%)


def test_jacobian_reuse_keeps_the_run_and_saves_factorisations():
    """jacobian_reuse = 0.1 (a kept Jacobian while each iteration divides the residual by 10):
    through the dense sample's peak the same platen force (to the Newton tolerance) in as many
    steps, with a third fewer Jacobians built (the 2D box is small: few iterations per step)."""
    rho, rate, eps_end = 1570.0, 1e-3, 0.03
    runs = {}
    for reuse in (0.0, 0.1):
        pb, _ = drained_box(rho, rate, dim=2, cells=2, rtol=1e-5, jacobian_reuse=reuse)
        rec = []
        r = run(pb, eps_end / rate, 1e-2, on_step=lambda p, rec=rec: rec.append(-p.reaction("y1")[1]))
        assert r.status == "ok", r.message
        built = sum(h["newton"] - h["reused"] for h in r.history)
        runs[reuse] = (r.steps, np.array(rec), built, sum(h["reused"] for h in r.history))
    (steps0, f0, built0, reused0), (steps1, f1, built1, reused1) = runs[0.0], runs[0.1]
    assert reused0 == 0 and reused1 > 0
    assert abs(steps1 - steps0) <= 2  # the step sizes follow error estimates equal to ~1e-9
    assert abs(f1[-1] / f0[-1] - 1) < 1e-6  # at t_end: 1e-7, where the steps differ (rtol 1e-5)
    assert abs(f1.max() / f0.max() - 1) < 1e-4  # the peak, sampled at slightly different steps
    assert built1 < 0.75 * built0, (built0, built1)  # 78 against 117


def test_the_velocity_schur_preconditioner_gives_the_direct_solvers_run():
    """linear_solver = "schur" (fem/block_preconditioner.py: the state fields eliminated by
    ILU, the velocity's Schur complement by AMG, FGMRES to 1e-8) on a dense 3D sample to 3%:
    the same steps and platen force as MUMPS to the Newton tolerance (8e-7 here), in few
    Krylov iterations per Newton step (10.5 here: the Schur approximation holds)."""
    rho, rate, eps_end = 1570.0, 1e-3, 0.03
    runs = {}
    for solver in ("direct", "schur"):
        pb, _ = drained_box(rho, rate, dim=3, cells=3, rtol=1e-5, linear_solver=solver)
        rec = []
        r = run(pb, eps_end / rate, 1e-2, on_step=lambda p, rec=rec: rec.append(-p.reaction("z1")[2]))
        assert r.status == "ok", r.message
        runs[solver] = (r.steps, np.array(rec), r.newton, r.linear)
    (s0, f0, n0, _), (s1, f1, n1, lin1) = runs["direct"], runs["schur"]
    assert s1 == s0 and abs(n1 - n0) <= 2
    assert np.abs(f1 / f0 - 1).max() < 2e-6, np.abs(f1 / f0 - 1).max()
    assert lin1 < 12 * n1, (lin1, n1)


def test_drained_triaxial_lagrangian_matches_element_test():
    """3D sample in the moving (Lagrangian) frame: platen force / current area - confining
    pressure = q of the element test; mass is conserved; dense samples peak."""
    rho, rate, eps_end = 1570.0, 1e-3, 0.06
    # constant true strain rate: the platen speed follows the current height H0 exp(-rate t)
    pb, _ = drained_box(rho, rate, dim=3, cells=1, rtol=1e-5, top=lambda t: -rate * math.exp(-rate * t))
    m0 = pb.mass()
    rec = []
    r = run(
        pb,
        eps_end / rate,
        1e-2,
        on_step=lambda p: rec.append(
            (
                p.t,
                -p.reaction("z1")[2] / p.boundary_measure("z1"),
                p.reaction("x0")[0] / p.boundary_measure("x0"),
            )
        ),
    )
    assert r.status == "ok"
    t, s_ax, s_lat = (np.array(c) for c in zip(*rec, strict=True))
    np.testing.assert_allclose(s_lat, P0, rtol=1e-8)
    c = drained_triaxial(MAT, rho, P0, rate, eps_end, rtol=1e-6)
    q_el = np.interp(rate * t, c["axial_strain"], c["q"])
    assert np.abs(s_ax - P0 - q_el).max() < 3e-3 * P0
    assert abs(pb.mass() / m0 - 1) < 1e-6
    q = s_ax - P0
    assert q.max() > 1.2 * P0 and q[-1] < q.max()  # a peak: the dense sample dilates


def test_dense_sample_stays_uniform():
    """Default discretisation (P1 / DG0 / continuous T_g): a dense plane-strain sample on a
    multi-cell mesh stays homogeneous (a cell-wise rho-T_g mode grows with DG T_g)."""
    pb, _ = drained_box(1570.0, 1e-3, cells=3)
    r = run(pb, 20.0, 0.1)
    assert r.status == "ok"
    c = components(pb)
    assert np.ptp(c, axis=0).max() < 1e-9 * np.abs(c).max()


def _final_q(scheme, dt):
    pb, _ = drained_box(1570.0, 1e-2, scheme=scheme, lagrangian=False)
    r = run(pb, 1.0, dt, fixed=True)
    assert r.status == "ok" and r.rejected == 0
    return -pb.reaction("y1")[1] - P0


def test_time_scheme_orders():
    """Fixed steps: backward Euler converges at first order, BDF2 at second."""
    ref = _final_q("bdf2", 1 / 1024)
    for scheme, order in (("be", 1), ("bdf2", 2)):
        e1, e2 = (abs(_final_q(scheme, dt) - ref) for dt in (1 / 32, 1 / 64))
        assert math.log2(e1 / e2) == pytest.approx(order, abs=0.25), scheme


def test_checkpoint_restart_reproduces_the_run(tmp_path):
    """Stop, write a checkpoint, build a new problem, load it: the continued run ends where the
    uninterrupted one does, to the last digit, and reports the same totals (the counts and the
    scene's records travel in the checkpoint)."""
    ck = tmp_path / "state.npz"
    full, _ = drained_box(1570.0, 1e-3, cells=2)
    whole = run(
        full, 8.0, 0.1, checkpoint=ck, checkpoint_every=11, on_checkpoint=lambda p: {"steps": p.steps}
    )
    fresh, _ = drained_box(1570.0, 1e-3, cells=2)
    counts, extras = checkpoint.load(fresh, ck)
    steps_at_ck = fresh.steps
    assert 0 < steps_at_ck < full.steps and extras == {"steps": steps_at_ck}
    assert 0 < counts.newton < whole.newton
    rest = run(fresh, 8.0, 0.1, counts=counts)
    assert fresh.steps == full.steps and fresh.t == full.t
    np.testing.assert_array_equal(fresh.z.x.array, full.z.x.array)
    assert (rest.newton, rest.linear, rest.rejected) == (whole.newton, whole.linear, whole.rejected)


def test_a_checkpoint_write_failing_half_way_keeps_the_previous_one(tmp_path, monkeypatch):
    """A write that fails half-way (a full disk, simulated: the archive is cut after part of
    its data) leaves the previous checkpoint whole and no temporary file behind."""
    ck = tmp_path / "state.npz"
    pb, _ = drained_box(1570.0, 1e-3, cells=2)
    run(pb, 1.0, 0.1, checkpoint=ck, checkpoint_every=3)
    before = ck.read_bytes()
    real_savez = np.savez

    def failing_savez(fh, **data):
        real_savez(fh, **data)
        fh.truncate(len(before) // 2)
        raise OSError(28, "No space left on device (simulated)")

    monkeypatch.setattr(checkpoint.np, "savez", failing_savez)
    with pytest.raises(OSError, match="No space left"):
        run(pb, 2.0, 0.1, checkpoint=ck, checkpoint_every=1)
    assert ck.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["state.npz"]
    monkeypatch.undo()
    fresh, _ = drained_box(1570.0, 1e-3, cells=2)
    checkpoint.load(fresh, ck)  # still readable
    assert 0 < fresh.t <= 1.0


def test_a_non_finite_state_fails_the_step_with_a_reason():
    """A NaN reaching the solver (here in the state, as a bad initial field from a script
    would) ends the run at once with status diverged and names it, instead of shrinking the
    step down to dt_min."""
    pb, _ = drained_box(1500.0, 1e-3)
    pb.set_field(3, lambda x: np.where(x[0] > 0.5, np.nan, 1.0))
    r = run(pb, 1.0, 0.1)
    assert r.status == "diverged" and "not finite in T_g" in r.message, r.message
    assert r.steps == r.rejected == 0


def test_bad_input_is_refused_early():
    with pytest.raises(InputError, match="scheme"):
        drained_box(1500.0, 1e-3, scheme="rk4")
    with pytest.raises(InputError, match="density"):
        isotropic_state(MAT, 1650.0, P0)
    with pytest.raises(InputError, match="growth"):
        drained_box(1500.0, 1e-3, growth=5.0)
    with pytest.raises(InputError, match="linear_solver 'amg' is unknown; choose one of"):
        drained_box(1500.0, 1e-3, linear_solver="amg")
    pb, _ = drained_box(1500.0, 1e-3)
    with pytest.raises(InputError, match="dt0"):
        run(pb, 1.0, 1e-14)
    with pytest.raises(InputError, match="strain_gradient must be a finite symmetric 3x3"):
        GradientWall("y0", ((0.0, 1.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    with pytest.raises(InputError, match="density_gradient must be finite"):
        GradientWall("y0", ((0.0,) * 3,) * 3, math.nan)
    dom = box(MPI.COMM_WORLD, [1.0, 1.0], [1, 1])
    wall = GradientWall("y0", ((0.0,) * 3,) * 3)
    with pytest.raises(InputError, match="gradient wall on 'y0' needs the gradient energies"):
        DynamicProblem(dom, MAT, isotropic_state(MAT, 1500.0, P0), gradient_walls=[wall])


def test_a_rigid_inclusion_does_not_deform_up_to_its_penalty():
    """A square inclusion (the middle ninth) of a drained plane-strain sample compressed by 0.5%:
    its mean strain rate against the sample's falls as 1/eta once eta is far above the grains'
    stiffness times the loading time (about 1e8 Pa s here): the penalty converges to a rigid
    body at first order, and the far field is that of a sample with a stiff core."""
    import ufl

    from gsh_fem.conditions.inclusion import RigidInclusion

    def relative_rate(eta):
        core = RigidInclusion(lambda x: (np.abs(x[0] - 0.5) < 1 / 6) & (np.abs(x[1] - 0.5) < 1 / 6), eta)
        pb, _ = drained_box(1500.0, 1e-3, cells=6, rigid=core)
        assert run(pb, 5.0, 0.5, fixed=True).status == "ok"
        chi, D = pb.rigid_cells, pb.vrate
        inside = pb.observe.integral(chi * ufl.inner(D, D)) / pb.observe.integral(chi + 0 * D[0, 0])
        return math.sqrt(inside / pb.observe.mean(ufl.inner(D, D)))

    r10, r12 = relative_rate(1e10), relative_rate(1e12)  # measured 1.06e-2, 1.07e-4 (1e7: 0.98)
    assert r12 < 2e-4
    assert r10 / r12 == pytest.approx(100, rel=0.02)
    with pytest.raises(InputError, match="viscosity must be > 0"):
        RigidInclusion(lambda x: x[0] < 0.5, -1.0)
    with pytest.raises(InputError, match="no cell has its midpoint inside it"):
        drained_box(1500.0, 1e-3, rigid=RigidInclusion(lambda x: x[0] > 2.0))


def sliding_layer(mu_wall, slip_speed, V=1e-3, N=1e5, L=0.01):
    """A loose layer (1500, default material, 4 x 4 cells, L x L, periodic along x) under a lid
    held along x carrying N; its base is a FrictionWall moving at V (reached over 0.1 s)."""
    from gsh_fem.conditions.boundary import FrictionWall
    from gsh_fem.conditions.constraints import Periodic

    mat = load_material()
    dom = box(MPI.COMM_WORLD, [L, L], [4, 4])
    per = Periodic(lambda x: np.isclose(x[0], L), lambda x: np.vstack([x[0] - L, x[1], x[2]]))
    moving = (lambda t: V * math.sin(0.5 * math.pi * min(t / 0.1, 1.0)) ** 2, 0.0)
    base = FrictionWall("y0", mu_wall, slip_speed, moving)
    state = isotropic_state(mat, 1500.0, N, 1e-2)  # T_g > 0: at T_g = 0 the entropy rows are singular
    sup, lid = [Support("y0", (1,)), Support("y1", (0,))], [Traction("y1", pressure=N)]
    opts = DynamicOptions(verbose=False)
    pb = DynamicProblem(dom, mat, state, sup, lid, constraints=[per], options=opts, friction=[base])
    assert run(pb, 2.0, 1e-4).status == "ok"
    ratio = pb.friction_force("y0")[0] / (N * L)
    balance = abs(pb.friction_force("y0")[0] + pb.reaction("y1")[0]) / (N * L)
    slip = V - pb.boundary_integral(pb.velocity()[0], "y0") / L
    return ratio, balance, slip


def test_a_friction_wall_drags_the_grains_with_mu_sigma_n_or_holds_them_to_within_its_slip_speed():
    """The regularised Coulomb wall t = -mu sigma_n s / sqrt(|s|^2 + s0^2) under a sheared layer.
    mu = 0.2, below what the grains carry: the base slips under the creeping layer (the grains
    at 0.33 V), and the traction is mu N s/sqrt(s^2 + s0^2) at the mean slip s (to 1e-9;
    1.1e-4 below mu N at s0 = 1e-5 m/s, s = 0.67 V). mu = 0.8: the grains shear instead (tau/N
    0.26) and the wall holds them to within a slip s set by the regularisation,
    s / sqrt(s^2 + s0^2) = tau / (mu N) (measured to 1e-5). The wall's force balances the
    lid's reaction exactly in both."""
    from gsh_fem.conditions.boundary import FrictionWall

    s0 = 1e-5
    ratio, balance, slip = sliding_layer(0.2, s0)
    assert ratio == pytest.approx(0.2 * slip / math.hypot(slip, s0), rel=1e-9)
    assert ratio == pytest.approx(0.2, rel=2e-4) and 0.5e-3 < slip < 0.9e-3 and balance < 1e-9
    ratio, balance, slip = sliding_layer(0.8, s0)
    r = ratio / 0.8
    assert 0.2 < ratio < 0.35 and balance < 1e-9
    assert slip == pytest.approx(s0 * r / math.sqrt(1 - r * r), rel=1e-3)
    with pytest.raises(InputError, match="mu = 12"):
        FrictionWall("y0", 12.0, s0)
    with pytest.raises(InputError, match="slip_speed must be > 0"):
        FrictionWall("y0", 0.2, 0.0)
    dom = box(MPI.COMM_WORLD, [1.0, 1.0], [2, 2])
    state = isotropic_state(MAT, 1500.0, P0, 1e-2)
    with pytest.raises(InputError, match="friction wall on 'y0': hold its normal velocity"):
        DynamicProblem(dom, MAT, state, [Support("y0")], friction=[FrictionWall("y0", 0.2, s0)])


@pytest.mark.parametrize("ramp", [None, 0.02])
def test_inertia_free_fall_is_exact(ramp):
    """With inertia and no supports, a uniformly compressed sample (held by a pressure) falls freely:
    v = g t everywhere (BDF2 is exact for it), the elastic state untouched; with gravity ramped
    up as g t/tau, v = g t^2/(2 tau) (to the first backward-Euler step's error)."""
    from gsh_fem.dynamic.problem import UniformState

    dom = box(MPI.COMM_WORLD, [1.0, 1.0], [2, 2])
    g = -9.81 if ramp is None else (lambda t: -9.81 * t / ramp)
    pb = DynamicProblem(
        dom,
        MAT,
        UniformState(-1e-3 / 3 * np.eye(3), 1500.0, 0.0),
        tractions=[
            Traction(b, pressure=float(law.B_of_rho(1500.0, MAT)) * 1e-3**1.5)
            for b in ("x0", "x1", "y0", "y1")
        ],
        gravity=(0.0, g),
        options=DynamicOptions(inertia=True, verbose=False),
    )
    r = run(pb, 0.01, 1e-4)
    assert r.status == "ok"
    v = pb.field_array(0).reshape(-1, 2)
    exact = -9.81 * pb.t if ramp is None else -9.81 * pb.t**2 / (2 * ramp)
    np.testing.assert_allclose(v[:, 1], exact, rtol=1e-8 if ramp is None else 1e-3)
    np.testing.assert_allclose(v[:, 0], 0.0, atol=1e-10)
    c = components(pb)
    np.testing.assert_allclose(c[:, :3], -1e-3 / 3, rtol=1e-8)


def test_dense_uniform_state_loses_uniformity_as_the_plane_wave_analysis_predicts():
    """waves.modes: drained compression at rho0 = 1580 is unstable (Re s ~ 1e3 /s), at 1570 not.
    FEM on a 4x4 box from a uniform start, fixed BDF2 steps of 0.01 s: round-off grows until the
    1580 sample is far from uniform, the 1570 one stays uniform. With steps of 0.1 s (s dt >> 1)
    BDF2 damps the growing modes and 1580 stays uniform too: the implicit scheme, not the
    physics, keeps long-step runs of unstable states homogeneous."""

    def spread_history(rho, dt):
        pb, _ = drained_box(rho, 1e-3, cells=4)
        hist = []
        res = run(pb, 3.0, dt, fixed=True, on_step=lambda p: hist.append(p.spread(3)) or hist[-1] > 1e-3)
        return res, max(hist)

    res, s = spread_history(1580.0, 0.01)
    assert res.status in ("stopped", "diverged")  # far from uniform within 3 s
    res, s = spread_history(1570.0, 0.01)
    assert res.status == "ok" and s < 1e-8
    res, s = spread_history(1580.0, 0.1)
    assert res.status == "ok" and s < 1e-8


def test_a_stalled_run_stops_and_says_why():
    """If from some time on only tiny steps succeed (here: beyond t = 0.05 s any step above 1e-9 s
    is made to fail), the run does not crawl on for ever: after STALL_STEPS accepted steps that
    barely move t it stops with the reason."""
    from gsh_fem.dynamic.problem import StepReport
    from gsh_fem.dynamic.stepping import STALL_STEPS

    pb, _ = drained_box(1500.0, 1e-3)
    real = pb.advance

    def advance(dt):
        ok = pb.t < 0.05 or dt <= 1e-9
        return real(dt) if ok else StepReport(False, 1, 1, None, "made to fail")

    pb.advance = advance
    res = run(pb, 10.0, 1e-3)
    assert res.status == "diverged" and "stalled" in res.message and "made to fail" in res.message
    assert res.steps < 2 * STALL_STEPS + 100
    # and where the state stands: the extremes of the last accepted state (a uniform sample)
    import re

    found = re.search(
        r"largest Y ([-\d.e+]+) at \(([^)]*)\), smallest Delta ([-\d.e+]+) at .*smallest rho ([\d.e+]+)",
        res.message,
    )
    assert found, res.message
    Y, D, rho = float(found[1]), float(found[3]), float(found[4])
    assert rho == pytest.approx(pb.mean(pb.rho_ufl), rel=1e-4) and 0 < D < 1e-2 and 0 <= Y < 1
    assert all(0 <= float(c) <= 1 for c in found[2].split(","))  # a midpoint inside the unit box


def test_a_long_hold_with_moderate_steps_is_not_a_stall():
    """The stall rule is relative to t, not to t_end: steps held at 1e-3 s early in a run that
    is to last 1e7 s (a silo's hold) move t by 0.2 s per STALL_STEPS and go on."""
    from gsh_fem.dynamic.problem import StepReport

    pb, _ = drained_box(1500.0, 1e-3)
    real = pb.advance

    def advance(dt):
        return real(dt) if dt <= 1e-3 else StepReport(False, 1, 1, None, "too long")

    pb.advance = advance
    res = run(pb, 1e7, 1e-4, on_step=lambda p: p.t > 0.5)
    assert res.status == "stopped" and res.steps > 500


def test_a_failed_step_size_is_not_tried_again_at_once(tmp_path):
    """Where Newton fails above a step size (here: any step above 1e-3 s is made to fail), the
    steps stay below 0.7 of the size that failed for 25 accepted steps instead of growing back
    into it: at most one failure per 10 accepted steps (without the ceiling one per two), and
    the ceiling travels in a checkpoint."""
    from gsh_fem.dynamic.problem import StepReport
    from gsh_fem.dynamic.stepping import CEILING_FRACTION, CEILING_STEPS

    pb, _ = drained_box(1500.0, 1e-3)
    real = pb.advance

    def advance(dt):
        return real(dt) if dt <= 1e-3 else StepReport(False, 1, 1, None, "too long")

    pb.advance = advance
    ck = tmp_path / "state.npz"
    res = run(pb, 0.2, 1e-4, checkpoint=ck, checkpoint_every=1)
    assert res.status == "ok" and res.steps > 100
    assert res.rejected <= res.steps / 10, (res.rejected, res.steps)
    assert max(h["dt"] for h in res.history) <= 1e-3
    ceiling = pb.history.ceiling
    assert ceiling is not None and ceiling[1] - pb.steps <= CEILING_STEPS
    assert pb.history.dt_next <= CEILING_FRACTION * ceiling[0]
    fresh, _ = drained_box(1500.0, 1e-3)
    checkpoint.load(fresh, ck)
    assert fresh.history.ceiling == ceiling


def test_a_failed_linear_solve_does_not_poison_later_steps():
    """A step whose Jacobian is singular (every cell in tension: no stiffness) fails with that
    reason; the direct solver is then reset, so the next step from a sound state converges
    (without the reset MUMPS stays in its error state and every later step fails)."""
    pb, _ = drained_box(1500.0, 1e-3, cells=1)
    assert pb.advance(1e-3).converged
    pb.accept()
    good = list(pb.history)
    z = good[0].z.copy()
    z[pb.field_dofs(1)] *= -1.0  # elastic strain reversed: grains apart, zero stiffness
    z[pb.field_dofs(3)] = 0.0
    pb.history.replace([Accepted(good[0].t, z, good[0].x), *good[1:]], pb.history.dt_next)
    rep = pb.advance(1e-3)
    assert not rep.converged and "linear solve failed" in rep.reason
    pb.history.replace(good, pb.history.dt_next)
    assert pb.advance(1e-3).converged


def test_boundary_values_of_the_other_solver_are_refused_naming_the_boundary():
    """One vocabulary (conditions.boundary) for both solvers: a dynamic Support prescribes
    velocities (numbers or functions of t), so a function of x (a static displacement field) is
    refused; a static problem has no time, so functions of t are refused there."""
    from gsh_fem.static.problem import StaticProblem

    dom = box(MPI.COMM_WORLD, [1.0, 1.0], [1, 1])
    state = isotropic_state(MAT, 1500.0, P0, 1e-3)
    field = Support("y1", None, lambda x: np.zeros((2, x.shape[1])))
    with pytest.raises(InputError, match="support on 'y1': a function of x"):
        DynamicProblem(dom, MAT, state, [Support("y0"), field], options=DynamicOptions(verbose=False))
    ramp = lambda t: 1e-3 * t  # noqa: E731
    for supports, tractions, where in (
        ([Support("y0"), Support("y1", (1,), (ramp,))], [], "support on 'y1'"),
        ([Support("y0")], [Traction("x1", pressure=ramp)], "traction on 'x1'"),
        ([Support("y0")], [Traction("x1", (0.0, ramp))], "traction on 'x1'"),
    ):
        with pytest.raises(InputError, match=f"{where}.*time"):
            StaticProblem(dom, MAT, 1500.0, supports=supports, tractions=tractions)


def test_the_order_is_the_problems():
    """problem.order: backward Euler until two accepted states are known, then BDF2 (the step
    controller reads the same property)."""
    pb, _ = drained_box(1500.0, 1e-3, cells=1)
    assert pb.order == 1
    assert pb.advance(1e-3).converged
    assert pb.order == 1  # the step just taken, not accepted yet
    pb.accept()
    assert pb.order == 2
    be, _ = drained_box(1500.0, 1e-3, cells=1, scheme="be")
    assert be.advance(1e-3).converged
    be.accept()
    assert be.order == 1


def test_yield_ratio_is_the_static_one_with_caps():
    """The dynamic Y (its maximum and the output field) is material.pointwise.yield_ratio, so a
    material with the third-invariant term C/B [2b-6] gets its own yield surface, not the
    Drucker-Prager cone (C/B = 0.1 widens it in triaxial compression: Y falls)."""
    from gsh_fem.dynamic.fields import DynamicFields, yield_ratio
    from gsh_fem.material import pointwise

    mat = MAT.with_(C_over_B=0.1)
    pb, _ = drained_box(1500.0, 1e-2, mat=mat, cells=1)
    for _ in range(5):
        assert pb.advance(0.1).converged
        pb.accept()
    c = components(pb)
    u = np.zeros((len(c), 3, 3))
    for k, (i, j) in enumerate(((0, 0), (1, 1), (2, 2), (0, 1))):
        u[:, i, j] = u[:, j, i] = c[:, k]
    Y = pointwise.yield_ratio(u, 1500.0, mat)
    worst = pb.comm.allreduce(float(Y.max()) if Y.size else 0.0, op=MPI.MAX)
    assert yield_ratio(pb) == pytest.approx(worst, rel=1e-12)
    Y_field = DynamicFields(pb).update()["Y"].x.array
    assert pb.comm.allreduce(float(Y_field.max()), op=MPI.MAX) == pytest.approx(worst, rel=1e-12)
    Delta = -np.trace(u, axis1=1, axis2=2)
    us = np.linalg.norm(u + Delta[:, None, None] / 3 * np.eye(3), axis=(1, 2))
    assert np.all(Y < us / Delta / mat.yield_strain_ratio)  # below the Drucker-Prager value


def test_creep_tail_decays_over_the_closed_form_length():
    """[creep motion] A layer held below its critical stress, its T_g held at the top plate: T_g
    decays into it exponentially. The decay length grows with u_s/u_c as the closed form's
    B ~ 1/sqrt(1 - u_s^2/u_c^2) does (the ratio between tau/N = 0.15 and 0.35 to 3%); it is the
    sqrt(2) B of the code's flux div(kappa1 T grad T) to 20% (11-15% measured at 10 s, the tail
    still spreading), not the seed's linearised B (50% shorter)."""
    from benchmarks.creep_tail import creep_tail

    mat = load_material()
    lo, hi = (creep_tail(mat, r, ny=40) for r in (0.15, 0.35))
    assert lo["status"] == hi["status"] == "ok"
    assert hi["us_over_uc"] > 2 * lo["us_over_uc"]
    assert hi["B_fem"] / lo["B_fem"] == pytest.approx(hi["B_flux"] / lo["B_flux"], rel=0.03)
    for r in (lo, hi):
        assert 1.0 < r["fem_over_B_flux"] < 1.2
        assert r["B_fem"] > 1.35 * r["B_seed"]


def test_at_given_volume_the_plates_dilate_at_the_plane_wave_rate():
    """Why the shear cell's band goes to a plate at given volume: uniform simple shear at
    constant volume is unstable to density waves normal to the layer, and between plates that
    hold v_y = 0 its modes cos(n pi y/H) have their density extremes at the plates. The dense
    layer's n = 2 mode (wavelength H, seeded by the symmetric hot layer) grows in the FEM as the
    plane wave of that length at the uniform path's state of each time (benchmarks/
    plate_dilation.py: 15.7 / 11.3 / 7.8 /s at 0.116 / 0.195 / 0.292 s against 16.0 / 11.5 /
    8.1, the same on 32 cells): amplified by e^3.02 from 0.1 to 0.42 s against e^3.11; the
    antisymmetric n = 1 mode, seeded only by the mesh's asymmetry, stays at 2.6e-5 of it."""
    from benchmarks.plate_dilation import compare

    r = compare(load_material(), ny=16)
    assert r["status"] == "ok"
    assert r["fem_amplification"] == pytest.approx(r["predicted_amplification"], rel=0.05)
    assert r["fem_amplification"] > 2.5  # the density difference grew twelvefold or more
    for row in r["rows"]:
        if 0.1 < row["t"] < 0.35:
            assert row["fem_rate"] == pytest.approx(row["plane_wave_rate_H"], rel=0.05), row
    assert r["antisymmetric_over_symmetric"] < 1e-4


def test_materials_that_differ_in_their_numbers_share_the_compiled_forms():
    """The forms read the material's numbers as Constants (fem/material_constants.py): the seed's
    set, the default (calibrated) material and a variant with other transport numbers give one
    residual (the same UFL signature: one compiled module); a term that a zero removed (the third
    invariant C/B) gives another. That the numbers still act is what the closed-form tests of
    both materials assert."""
    from dataclasses import replace

    def signature(mat):
        return drained_box(1500.0, 1e-3, mat=mat)[0].F_ufl.signature()

    default = load_material()
    sheared = default.with_(transport=replace(default.require_transport(), eta1=0.1, lambda_=300.0))
    base = signature(MAT)
    assert signature(default) == base and signature(sheared) == base
    assert signature(MAT.with_(C_over_B=0.3)) != base
