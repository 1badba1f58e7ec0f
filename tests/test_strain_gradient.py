"""The strain-gradient energy [GSE3] on the FEM side (fem/strain_gradient.py): its interior-
penalty discretisation against a manufactured solution (orders), its work as the variation of
its energy, and no change where the strain is uniform."""

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from gsh_fem.dynamic.forms import strain_from_components
from gsh_fem.dynamic.problem import DynamicOptions
from gsh_fem.errors import InputError
from gsh_fem.fem import gradient_mms
from gsh_fem.fem.domain import box
from gsh_fem.fem.strain_gradient import gradient_energy, gradient_work, stiffness_and_slope, strain_direction
from gsh_fem.material import load_material
from tests.test_dynamic import MAT, TIGHT, drained_box, fem_vs_element

GRAD = load_material().with_(d=0.1, gradient_length=2.0)  # l_g = 0.2 m on the unit square


@pytest.mark.parametrize(("degree", "l2", "h1"), [(1, 2.0, 1.0), (2, 3.0, 2.0)])
def test_manufactured_solution_converges_at_the_interior_penalty_orders(degree, l2, h1):
    """k0 u - div(K_g grad u) - K_g'/2 |grad u|^2 I = f on DG_k: L2 error ~ h^(k+1), broken H1
    ~ h^k (measured from 8 to 16 cells: DG1 1.79 / 0.93, DG2 3.09 / 1.91; 2.0 / 1.0 and
    3.0 / 2.0 in the limit, benchmarks/gradient_mms.py). Newton converges in 4 iterations."""
    rows = [gradient_mms.solve(GRAD, n, degree) for n in (4, 8, 16)]
    assert all(r["converged"] and r["newton"] <= 5 for r in rows)
    o_l2, o_h1 = gradient_mms.orders(rows, "L2")[-1], gradient_mms.orders(rows, "H1")[-1]
    assert o_l2 == pytest.approx(l2, abs=0.25), rows
    assert o_h1 == pytest.approx(h1, abs=0.12), rows


def test_axisymmetric_manufactured_solution_converges_at_the_same_orders():
    """The ring r in [1, 2] (weighted measures, the gradient's hoop part (A u - u A)/r, whose
    adjoint gives the strong form's -K C(C(u))/r^2): DG1 L2 ~ h^2 and broken H1 ~ h (measured
    1.84 / 0.97 from 16 to 32 cells; DG2 L2 ~ h^3, 3.11 from 16 to 32, is not run here: 40 s).
    A hoop part of the wrong sign leaves an O(1) error that does not converge (its square in
    the energy, the sign in the strong form); the hoop part itself is checked against the 3D
    invariant (next test)."""
    rows = [gradient_mms.solve(GRAD, n, 1, axisymmetric=True) for n in (8, 16, 32)]
    assert all(r["converged"] and r["newton"] <= 5 for r in rows)
    assert gradient_mms.orders(rows, "L2")[-1] == pytest.approx(2.0, abs=0.25), rows
    assert gradient_mms.orders(rows, "H1")[-1] == pytest.approx(1.0, abs=0.12), rows


def test_axisymmetric_gradient_is_the_invariant_of_the_body_of_revolution():
    """For u_rr = r and u_rz = u_zr = r on the ring r in [1, 2], z in [0, 1], the 3D field
    U = u_rr e_r e_r + u_rz (e_r e_z + e_z e_r) has |grad U|^2 = 7 (derivatives in Cartesian
    coordinates at y = 0: 1 from d_x U_xx, 2 from d_x U_xz, 2 from d_y U_xy = u_rr/r, 2 from
    d_y U_yz = u_rz/r), so int |grad U|^2 dV = 7 * 2 pi * 3/2 = 21 pi: what the hoop part of
    ``Domain.gradient`` adds (without it: 3 * 3 pi)."""
    from gsh_fem.fem.domain import axisymmetric

    dom = box(MPI.COMM_WORLD, (1.0, 1.0), (4, 4))
    dom.mesh.geometry.x[:, 0] += 1.0
    dom = axisymmetric(dom)
    V = fem.functionspace(dom.mesh, ("DG", 1, (4,)))
    c = fem.Function(V)
    c.interpolate(lambda x: np.vstack([x[0], 0 * x[0], 0 * x[0], x[0]]))
    u = strain_from_components(c, 2)
    G = dom.gradient(u)
    total = dom.mesh.comm.allreduce(fem.assemble_scalar(fem.form(ufl.inner(G, G) * dom.dx(4))))
    assert total == pytest.approx(21 * np.pi, rel=1e-12)


def test_manufactured_solution_agrees_on_two_ranks():
    """The interior-facet terms across the ranks' boundary (ghosted shared facets): the DG1
    manufactured solution on 8 x 8 cells has the same errors and Newton count on 1 and 2 ranks."""
    import json
    import subprocess
    import sys

    from tests.conftest import ROOT
    from tests.test_mpi import mpirun

    code = (
        "import json; from mpi4py import MPI; from gsh_fem.fem import gradient_mms; "
        "from gsh_fem.material import load_material; "
        "r = gradient_mms.solve(load_material().with_(d=0.1, gradient_length=2.0), 8, 1); "
        "MPI.COMM_WORLD.rank == 0 and print(json.dumps(r))"
    )
    out = subprocess.run(
        [mpirun(), "-n", "2", sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    two = json.loads(out.stdout.strip().splitlines()[-1])
    one = gradient_mms.solve(GRAD, 8, 1, comm=MPI.COMM_SELF)
    assert two["newton"] == one["newton"] and two["dofs"] == one["dofs"]
    assert two["L2"] == pytest.approx(one["L2"], rel=1e-9)
    assert two["H1"] == pytest.approx(one["H1"], rel=1e-9)


def test_work_is_the_variation_of_the_energy():
    """gradient_work(u; q) = d/du gradient_energy(u)[q], K_g' terms on cells and facets included
    (a discontinuous, non-uniform DG1 strain on an unstructured-enough mesh)."""
    dom = box(MPI.COMM_WORLD, (1.0, 1.0), (3, 3))
    V = fem.functionspace(dom.mesh, ("DG", 1, (4,)))
    c = fem.Function(V)
    rng = np.random.default_rng(3)
    c.x.array[:] = np.tile([-4e-4, -3e-4, -3e-4, 0.0], len(c.x.array) // 4) * (
        1 + 0.2 * rng.random(len(c.x.array))
    )
    u, q = strain_from_components(c, 2), strain_from_components(ufl.TestFunction(V), 2)
    K, dK = stiffness_and_slope(u, 1550.0, GRAD)
    dx, dS = ufl.dx(domain=dom.mesh), ufl.dS(domain=dom.mesh)
    a = fem.assemble_vector(fem.form(gradient_work(u, q, K, strain_direction(dK, q), dx, dS, 10.0))).array
    b = fem.assemble_vector(fem.form(ufl.derivative(gradient_energy(u, K, dx, dS, 10.0), c))).array
    np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12 * np.abs(b).max())


def test_uniform_states_are_unchanged_by_the_gradient_energy():
    """The gradient stresses vanish on a uniform state: the homogeneous plane-strain sample with
    the gradient energies on (P2 velocity, DG1 strain and density, l_g = 4 d, c_rho = 10) still
    follows the element test to Newton tolerance, like the one without."""
    mat = MAT.with_(d=5e-4, gradient_length=4.0, density_gradient=10.0)
    dev = fem_vs_element(1570.0, mat=mat, degree=2, strain_gradient=True)
    assert all(dev[k] < TIGHT[k] for k in TIGHT), dev


def test_static_uniform_strain_keeps_its_closed_form_with_the_gradient_energy():
    """Static solver, uniaxial strain under a surcharge (no gravity): with the gradient energy on
    (P2, eps(d) in DG1, l_g = 0.2 m on the unit square) sigma_zz = q and K0 still hold to
    solver tolerance."""
    from gsh_fem.material import closed_forms as cf
    from tests.test_static import field_values, uniaxial

    pb, res = uniaxial(GRAD, 1500.0, 2e4, stiffness_floor=0.0, strain_gradient=True)
    assert res.status == "ok", res.message
    s = field_values(pb, "stress")
    np.testing.assert_allclose(s[:, 1, 1], 2e4, rtol=1e-8)
    np.testing.assert_allclose(s[:, 0, 0] / s[:, 1, 1], cf.K0(GRAD), rtol=1e-8)


def test_bad_input_is_refused():
    with pytest.raises(InputError, match="degree >= 2"):
        DynamicOptions(strain_gradient=True).validate()
    with pytest.raises(InputError, match="gradient_length"):
        drained_box(1500.0, 1e-3, degree=2, strain_gradient=True)
    with pytest.raises(InputError, match="grain diameter"):
        MAT.with_(gradient_length=2.0)
    from gsh_fem.static.options import StaticOptions

    with pytest.raises(InputError, match="strain_gradient"):
        StaticOptions(degree=1, strain_gradient=True).validate()
    with pytest.raises(InputError, match="gradient_penalty"):
        DynamicOptions(degree=2, strain_gradient=True, gradient_penalty=0.1).validate()
