"""Plane and axisymmetric geometry: a Domain's kinematics and volume measure.

Plane: 2D meshes are plane strain (the 3x3 tensors keep their 33 entries, which do not vary
along the mesh), 3D meshes are the bodies themselves.

Axisymmetric (r, z): a 2D mesh in the half-plane r = x >= 0 (z = y, the vertical) stands for
the body of revolution about the axis r = 0, without swirl (u_theta = 0, nothing depends on
theta). The 3x3 tensors keep the plane-strain layout with the hoop direction as the third axis:

    eps(u) = [[d_r u_r,                (d_z u_r + d_r u_z)/2,  0      ],
              [(d_z u_r + d_r u_z)/2,   d_z u_z,               0      ],
              [0,                       0,                     u_r / r]]

(u_r / r is d_r u_r at points on the axis, where u_r = 0: ``strain(..., nodal=True)``).
With swirl (a hoop velocity v_theta: the annular shear cell) the strain rate also has
v_rt = (d_r v_t - v_t / r)/2 and v_zt = d_z v_t / 2 (``swirl_strain``); the tensors' cylindrical
components are advanced by their partial time derivative, which follows the basis as it turns
about the axis with the grains (no change under a rigid rotation). The velocity's are not: its
acceleration has the turning basis's centripetal and Coriolis terms, -v_t^2 / r radially and
v_r v_t / r along the hoop (``hoop_acceleration``).

so the law, the elastic strain's components (u_33 is u_theta_theta) and the stress are those of
plane strain with the hoop strain in the 33 entry. The virtual work of a stress in a virtual
displacement w is sigma : eps(w) (sigma is symmetric), the divergence of a vector is
tr eps, and the gradient of a scalar has no hoop component; that of a tensor has one,
(A u - u A)/r (``gradient``: the basis turns with theta), which the gradient energies need.
Integrals carry the weight 2 pi r: volumes, masses, energies and forces are those of the whole
body of revolution (a 3D quarter model carries a quarter of each). On the axis u_r = 0
(``axis_facets``); the problems hold it themselves.
"""

from __future__ import annotations

import math
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import mesh as dmesh
from mpi4py import MPI

from gsh_fem.errors import InputError
from gsh_fem.material import ufl_law


class WeightedMeasure:
    """A UFL measure whose integrands are multiplied by ``weight``: ``f * dxw`` is
    ``(weight f) * dx``; calling it (``dxw(tag)``, ``dxw(metadata=...)``) calls the measure."""

    def __init__(self, measure: ufl.Measure, weight: Any):
        self.measure, self.weight = measure, weight

    def __call__(self, *args: Any, **kwargs: Any) -> WeightedMeasure:
        return WeightedMeasure(self.measure(*args, **kwargs), self.weight)

    def __rmul__(self, integrand: Any) -> ufl.Form:
        return (self.weight * integrand) * self.measure

    def ufl_domain(self) -> Any:
        return self.measure.ufl_domain()


def revolution_weight(msh: dmesh.Mesh) -> Any:
    """2 pi r, r = x[0]: the volume of a ring per unit area of the (r, z) section."""
    return 2 * math.pi * ufl.SpatialCoordinate(msh)[0]


def measure(msh: dmesh.Mesh, kind: str, axisymmetric: bool, **kwargs: Any) -> Any:
    """``ufl.Measure(kind, domain=msh, **kwargs)``, weighted by 2 pi r when axisymmetric (on
    interior facets, "dS", by its value on the '+' side: r is continuous)."""
    m = ufl.Measure(kind, domain=msh, **kwargs)
    if not axisymmetric:
        return m
    weight = revolution_weight(msh)
    return WeightedMeasure(m, weight("+") if kind == "dS" else weight)


# A[theta, r] = 1, A[r, theta] = -1 in the (r, z, theta) layout: d/dtheta of the basis,
# d e_r = e_theta, d e_theta = -e_r
HOOP_TURN = ((0.0, 0.0, -1.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))


def gradient(f: Any, axisymmetric: bool, msh: dmesh.Mesh) -> Any:
    """The gradient of a scalar or a 3x3 tensor field, the derivative direction last: ufl.grad
    in plane strain and 3D; axisymmetric, in the (r, z, theta) layout, with the hoop
    direction's part: 0 for a scalar, (A u - u A)/r for a tensor u (the basis turning about the
    axis; A = ``HOOP_TURN``): e.g. (u_rr - u_tt)/r in its r-theta entries, u_rz/r in its z-theta
    ones. |gradient(u)|^2 is then the invariant |grad u|^2 of the body of revolution."""
    g = ufl.grad(f)
    if not axisymmetric:
        return g
    if f.ufl_shape == ():
        return ufl.as_vector([g[0], g[1], 0])
    r = ufl.SpatialCoordinate(msh)[0]
    A = ufl.as_matrix(HOOP_TURN)
    hoop = (A * f - f * A) / r
    return ufl.as_tensor([[[g[a, b, 0], g[a, b, 1], hoop[a, b]] for b in range(3)] for a in range(3)])


def strain(vec: Any, axisymmetric: bool, nodal: bool = False, msh: dmesh.Mesh | None = None) -> Any:
    """3x3 small strain of a vector field (tension positive): sym(grad vec), plane strain in
    2D; with the hoop strain vec_r / r in the 33 entry when axisymmetric. ``nodal``: for
    values at points that may lie on the axis (output fields), where vec_r / r is replaced by
    its limit d_r vec_r; not for forms (FFCx cannot factor a conditional of test functions).
    ``msh``: the mesh, when vec is not a Function or Argument (a part of a mixed function).
    An axisymmetric vector with three components (r, z, theta) has swirl: eps_rt =
    (d_r vec_t - vec_t / r)/2, eps_zt = d_z vec_t / 2 (``swirl_strain``)."""
    if not axisymmetric:
        return ufl_law.strain_tensor(vec)
    if vec.ufl_shape[0] == 3:
        return swirl_strain(vec, msh)
    if msh is None:
        msh = vec.ufl_function_space().mesh
    r = ufl.SpatialCoordinate(msh)[0]
    g = ufl.grad(vec)
    exy = 0.5 * (g[0, 1] + g[1, 0])
    hoop = vec[0] / r
    if nodal:
        hoop = ufl.conditional(ufl.gt(r, axis_tolerance(msh)), hoop, g[0, 0])
    return ufl.as_tensor([[g[0, 0], exy, 0], [exy, g[1, 1], 0], [0, 0, hoop]])


def swirl_strain(vec: Any, msh: dmesh.Mesh | None = None) -> Any:
    """3x3 strain of an axisymmetric vector (v_r, v_z, v_theta) with swirl, in the (r, z, theta)
    layout: the no-swirl strain of (v_r, v_z) plus the hoop shears (d_r v_t - v_t / r)/2 and
    d_z v_t / 2. A rigid rotation v_t = omega r has none."""
    if msh is None:
        msh = vec.ufl_function_space().mesh
    r = ufl.SpatialCoordinate(msh)[0]
    g = ufl.grad(vec)  # (3, 2): d/dr, d/dz of each component
    exy = 0.5 * (g[0, 1] + g[1, 0])
    ert = 0.5 * (g[2, 0] - vec[2] / r)
    ezt = 0.5 * g[2, 1]
    return ufl.as_tensor([[g[0, 0], exy, ert], [exy, g[1, 1], ezt], [ert, ezt, vec[0] / r]])


def hoop_acceleration(vec: Any, msh: dmesh.Mesh | None = None) -> Any:
    """The part of the acceleration that the turning basis adds to the partial time derivative
    of an axisymmetric velocity (v_r, v_z, v_theta) with swirl: (-v_t^2 / r, 0, v_r v_t / r),
    the centripetal and the Coriolis term. It is there in any (r, z) frame, fixed or following
    the grains in the section, as e_r and e_theta turn with theta; the in-plane convection
    (v_r d_r + v_z d_z) v is not part of it."""
    if msh is None:
        msh = vec.ufl_function_space().mesh
    r = ufl.SpatialCoordinate(msh)[0]
    return ufl.as_vector([-vec[2] * vec[2] / r, 0, vec[0] * vec[2] / r])


def virtual_work(stress: Any, test: Any, axisymmetric: bool, msh: dmesh.Mesh | None = None) -> Any:
    """sigma : grad w per unit volume for a symmetric 3x3 stress and a test vector w (plane:
    the in-plane block against grad w, as before; axisymmetric: sigma : eps(w), the hoop
    stress working on w_r / r)."""
    if axisymmetric:  # (with swirl: the hoop shears working on the hoop velocity)
        return ufl.inner(stress, strain(test, True, msh=msh))
    gdim = test.ufl_shape[0]
    block = stress if gdim == 3 else ufl.as_tensor([[stress[i, j] for j in range(gdim)] for i in range(gdim)])
    return ufl.inner(block, ufl.grad(test))


def axis_tolerance(msh: dmesh.Mesh) -> float:
    """Distance from r = 0 within which a vertex is on the axis (1e-8 of the mesh's extent)."""
    x = msh.geometry.x[:, :2]
    local = float(np.ptp(x, axis=0).max()) if len(x) else 0.0
    return 1e-8 * max(msh.comm.allreduce(local, op=MPI.MAX), 1e-300)


def check_half_plane(msh: dmesh.Mesh, name: str) -> None:
    """An axisymmetric mesh is 2D and lies in r = x >= 0: one clear error otherwise."""
    if msh.geometry.dim != 2:
        raise InputError(f"axisymmetric mesh '{name}' must be 2D (r, z); it is {msh.geometry.dim}D")
    x = msh.geometry.x[:, 0]
    r_min = msh.comm.allreduce(float(x.min()) if len(x) else math.inf, op=MPI.MIN)
    if r_min < -axis_tolerance(msh):
        raise InputError(
            f"axisymmetric mesh '{name}' crosses the axis: r = x reaches {r_min:.6g} m "
            "(the (r, z) section must lie in x >= 0, the axis at x = 0)"
        )


def axis_facets(msh: dmesh.Mesh) -> np.ndarray:
    """Local boundary facets on the axis r = 0 (every vertex within ``axis_tolerance``)."""
    tol = axis_tolerance(msh)
    tdim = msh.topology.dim
    msh.topology.create_connectivity(tdim - 1, tdim)
    return dmesh.locate_entities_boundary(msh, tdim - 1, lambda x: np.abs(x[0]) <= tol)


def check_axisymmetric_loads(gravity: Any, tractions: Any = (), swirl: bool = False) -> None:
    """Loads of a body of revolution: gravity along the axis (g_r = 0); traction vectors with
    (r, z) components, and a hoop one (3 components) only with swirl."""
    if gravity is not None and not callable(gravity[0]) and float(gravity[0]) != 0.0:
        raise InputError(
            f"axisymmetric: gravity must be along the axis (g_r = 0, g = (0, g_z)); got {tuple(gravity)}"
        )
    for t in tractions:
        if t.vector is not None and len(t.vector) != 2 + int(swirl):
            comps = "3 components (r, z, theta)" if swirl else "2 components (r, z)"
            raise InputError(f"axisymmetric traction on '{t.boundary}' needs {comps}")


def padded(vec: Any, n: int) -> Any:
    """A UFL vector with zeros appended up to n components (gravity or a facet normal against a
    velocity with a hoop component, swirl)."""
    m = vec.ufl_shape[0]
    return vec if m == n else ufl.as_vector([vec[i] for i in range(m)] + [0] * (n - m))
