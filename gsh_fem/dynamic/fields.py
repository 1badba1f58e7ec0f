"""What a DynamicProblem shows: cell and nodal fields for files and pictures, and the yield
ratio of the elastic strain, kept apart from the stepping so a scene takes only what it needs."""

from __future__ import annotations

import math

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from gsh_fem.dynamic import forms as df
from gsh_fem.dynamic.problem import DynamicProblem


def yield_ratio(problem: DynamicProblem) -> float:
    """max over the sample of Y = (u_s/Delta)/sqrt(2 xi): Y > 1 means the elastic strain lies
    beyond the static yield surface [2b-3] (no stable elastic state there; the paper expects
    shear bands). From the strain dofs (DG: point values of the strain)."""
    comps = df.COMPONENTS[problem.gdim]
    c = problem.field_array(1).reshape(-1, len(comps))
    if len(c):
        u = np.zeros((len(c), 3, 3))
        for k, (i, j) in enumerate(comps):
            u[:, i, j] = u[:, j, i] = c[:, k]
        D = -np.trace(u, axis1=1, axis2=2)
        dev = u + D[:, None, None] / 3 * np.eye(3)
        us = np.sqrt(np.einsum("nij,nij->n", dev, dev))
        Y = np.where(D > 0, us / np.maximum(D, 1e-300), np.inf) / math.sqrt(2 * problem.mat.xi)
        local = float(Y.max())
    else:
        local = 0.0
    return problem.comm.allreduce(local, op=MPI.MAX)


class DynamicFields:
    """Velocity and displacement (P1) and cell values (DG0) of the total stress P = tr(sigma)/3
    and sigma_s = |dev sigma| [2c-2], Delta, Y, rho and T_g; ``update()`` refreshes them."""

    def __init__(self, problem: DynamicProblem):
        self.problem = pb = problem
        msh = pb.domain.mesh
        Q = fem.functionspace(msh, ("DG", 0))
        V1 = fem.functionspace(msh, ("Lagrange", 1, (pb.gdim,)))
        sig, u = pb.sigma, pb.u_ufl
        Delta = -ufl.tr(u)
        us = ufl.sqrt(ufl.inner(ufl.dev(u), ufl.dev(u)))
        zero = 0 * pb.rho_ufl
        exprs = {
            "P": ufl.tr(sig) / 3,
            "sigma_s": ufl.sqrt(ufl.inner(ufl.dev(sig), ufl.dev(sig))),
            "Delta": Delta,
            "Y": us / (ufl.max_value(Delta, 1e-300) * math.sqrt(2 * pb.mat.xi)),
            "rho": pb.rho_ufl,
            "T_g": pb.T_ufl + zero,
        }
        self._expr = {k: fem.Expression(e, Q.element.interpolation_points) for k, e in exprs.items()}
        self.functions = {"velocity": fem.Function(V1, name="velocity")}
        if pb.opts.lagrangian:
            self.functions["displacement"] = fem.Function(V1, name="displacement")
            self._X0 = V1.tabulate_dof_coordinates()[:, : pb.gdim].copy()
        for k in exprs:
            self.functions[k] = fem.Function(Q, name=k)

    def update(self) -> dict[str, fem.Function]:
        pb, f = self.problem, self.functions
        f["velocity"].interpolate(pb.z.sub(0).collapse())
        if "displacement" in f:
            x = f["displacement"].function_space.tabulate_dof_coordinates()[:, : pb.gdim]
            f["displacement"].x.array[:] = (x - self._X0).reshape(-1)
        for k, e in self._expr.items():
            f[k].interpolate(e)
        return f
