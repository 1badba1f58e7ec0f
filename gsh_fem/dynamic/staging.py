"""Staged construction in the GSH dynamics (bodies poured part by part, e.g. piles).

``Stages`` holds which cells are built (DG0 ``active``: 1 built, 0 not yet) and the share of
gravity each carries (DG0 ``weight``, ramped up from a cell's birth over its pouring time).
DynamicProblem's forms multiply by them: cells not yet built keep their initial state (strain,
density and T_g frozen), carry no weight and fill space with a faint viscous filler, so that
their vertices follow the body in the Lagrangian frame. ``join_unloaded`` gives a joining cell
the elastic strain at which it starts in balance with the confinement.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import default_scalar_type, fem, la
from dolfinx.mesh import Mesh

from gsh_fem.dynamic import forms as df
from gsh_fem.errors import InputError
from gsh_fem.material import law

if TYPE_CHECKING:
    from gsh_fem.dynamic.problem import DynamicProblem


class Stages:
    """Built cells and their weight; ``void_eta`` is the filler viscosity (Pa s) of the rest."""

    def __init__(self, mesh: Mesh, void_eta: float):
        V0 = fem.functionspace(mesh, ("DG", 0))
        self.active, self.weight = (fem.Function(V0, name=n) for n in ("active", "weight"))
        self.active.x.array[:] = 1.0
        self.weight.x.array[:] = 1.0
        n = len(self.active.x.array)
        self.birth, self.ramp = np.zeros(n), np.zeros(n)
        self.void_eta = fem.Constant(mesh, default_scalar_type(void_eta))
        self.join_cache: tuple[list[Any], np.ndarray, np.ndarray] | None = (
            None  # join_unloaded's forms, dof maps
        )

    def unbuilt(self, cells: np.ndarray) -> np.ndarray:
        """Those of the (local) cells not built yet."""
        cells = np.asarray(cells, dtype=np.int32)
        return cells[self.active.x.array[cells] == 0]

    def build(self, cells: np.ndarray, t: float, ramp: float) -> None:
        """The cells are built from time t, their weight ramped up over ``ramp`` seconds."""
        self.active.x.array[cells] = 1.0
        self.birth[cells], self.ramp[cells] = t, ramp
        self.update(t)

    def clear(self) -> None:
        self.active.x.array[:] = 0.0
        self.weight.x.array[:] = 0.0

    def update(self, t: float) -> None:
        """The weights at time t."""
        share = np.clip((t - self.birth) / np.maximum(self.ramp, 1e-300), 0.0, 1.0)
        self.weight.x.array[:] = self.active.x.array * np.where(self.ramp > 0, share, 1.0)


def join_unloaded(pb: DynamicProblem, cells: np.ndarray) -> None:
    """Set the isotropic elastic strain of the joining cells whose stress, averaged over each
    cell as the momentum residual sees it (P1 velocity: the cell mean), is the confinement p_c
    at rest: <(1 - alpha) B> Delta^1.5 + <P_T> = p_c [2c-2], with the cells' T_g and rho as they
    are. Without it a joining cell is a sudden load, under which the quasi-static GSH heats
    without bound as dt -> 0 (Newton fails at every step size)."""
    st = pb.stages
    if st is None:
        raise InputError("join_unloaded: the problem was not made with staged=True")
    if st.join_cache is None:
        rho, Tp = pb.rho_ufl, df.positive(pb.T_ufl)
        stiff = (1 - law.softening(rho, Tp, pb.mat)[0]) * law.B_of_rho(rho, pb.mat)
        v0 = ufl.TestFunction(st.active.function_space)
        forms = [fem.form(e * v0 * pb.dx) for e in (1.0, stiff, law.seismic_pressure(rho, Tp, pb.mat))]
        V1, vmap = pb.W.sub(1).collapse()
        st.join_cache = (forms, V1.dofmap.list.copy(), np.asarray(vmap).reshape(-1))
    compiled, strain_cells, strain_dofs = st.join_cache
    integrals = []
    for form in compiled:
        vec = fem.assemble_vector(form)
        vec.scatter_reverse(la.InsertMode.add)  # ghost cells: integrated by their owner
        vec.scatter_forward()
        integrals.append(vec.array[cells])
    vol, k, PT = integrals
    p_c = float(pb.confinement.value)
    if np.any(PT / vol >= p_c):
        raise InputError(f"cells joining with P_T >= the confinement p_c = {p_c} Pa: raise p_c")
    Delta = ((p_c - PT / vol) / (k / vol)) ** (2.0 / 3.0)
    comps = df.COMPONENTS[pb.strain_key]
    blocks = strain_cells[cells] * len(comps)  # (cells, dofs per cell)
    for m, (i, j) in enumerate(comps):
        pb.z.x.array[strain_dofs[blocks + m]] = (-Delta / 3)[:, None] if i == j else 0.0
