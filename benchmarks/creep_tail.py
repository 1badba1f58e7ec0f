"""The creep tail next to a shear band ("Creep Motion"): T_g and the shear rate decay as
exp(-x/B) into a solid held below its critical stress.

A periodic layer (default material, rho0 1550: about the critical density at N, so that tau/N
spans u_s/u_c; normal stress N = 100 kPa, H = 20 mm, no-slip base, adiabatic for T_g) carries
on its top plate the shear stress tau (ramped up over 1 s) and has its T_g held there at T_b =
0.05 /s (raised from 1e-3 /s over 1 s; from 1e-4 the T_g front steepens until the steps fail):
the agitation a band next to it would supply. Below the critical stress the solid creeps: at
each depth the relaxation lambda T_g u_s is compensated by a shear rate ((1 - alpha) v_s =
lambda T_g u_s, [3b-7a]), whose heating eta1 v_s^2 = gamma1 h^2 T_g^2 u_s^2/u_c^2 offsets part
of the loss gamma1 h^2 T_g^2. The stationary T_g balance is

    div(kappa1 T_g grad T_g) = gamma1 h^2 (1 - u_s^2/u_c^2) T_g^2.

The seed linearises the flux (its T_g gradient "small") to kappa1 T_g lap T_g and gets
T_g ~ exp(-x/B) with B^-2 = (gamma1/kappa1) h^2 (1 - u_s^2/u_c^2) [creep motion]. With the flux
as the code has it, T_g T_g'' + T_g'^2 = 2 T_g^2/B'^2 for an exponential: the decay length is
B' = sqrt(2) B. Both are printed against the FEM's, fitted to ln T_g where T_g has fallen by
e^1 to e^3 below the plate at t = 10 s (later the creep has compacted the layer away from its
critical density), with u_s/u_c, h and the coefficients taken at that depth's state.
(The seed writes B ~ 1/sqrt(1 - sigma_s/sigma_c); its equation has u_s^2/u_c^2, which is
(sigma_s/sigma_c)^2 at fixed Delta: the closed form here uses the equation.)

    python -m benchmarks.creep_tail [--ny 80] [--ratios 0.15 0.25 0.35]
        -> results/benchmarks/creep_tail.csv
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from mpi4py import MPI

from benchmarks.common import RESULTS, write_csv
from gsh_fem.conditions.boundary import HeldTemperature, Support, Traction
from gsh_fem.conditions.constraints import Periodic
from gsh_fem.dynamic.problem import DynamicOptions, DynamicProblem, isotropic_state
from gsh_fem.dynamic.stepping import run
from gsh_fem.fem.domain import box
from gsh_fem.io.exports import Profile
from gsh_fem.material import closed_forms, load_material
from gsh_fem.material.parameters import Material

VERBOSE = False
N, H, RHO0, T_B, T0 = 1e5, 0.02, 1550.0, 0.05, 1e-3  # T0: the start, raised to T_B over 1 s


def creep_tail(mat: Material, ratio: float, ny: int = 80, t_end: float = 10.0) -> dict[str, float]:
    """The layer under tau = ratio N: the FEM decay length of T_g and the closed forms."""
    L = 2 * H / ny
    dom = box(MPI.COMM_WORLD, [L, H], [2, ny], name="creep_layer")
    periodic = Periodic(lambda x: np.isclose(x[0], L), lambda x: np.vstack([x[0] - L, x[1], x[2]]))
    tau = ratio * N
    top = Traction("y1", (lambda t: tau * min(1.0, t), 0.0), pressure=N)
    opts = DynamicOptions(lagrangian=False, rtol=1e-4, verbose=VERBOSE)
    state = isotropic_state(mat, RHO0, N, T0)
    pb = DynamicProblem(
        dom,
        mat,
        state,
        [Support("y0")],
        [top],
        constraints=[periodic],
        options=opts,
        temperatures=[HeldTemperature("y1", lambda t: T0 + (T_B - T0) * min(1.0, t))],
    )
    res = run(pb, t_end, 1e-3)
    y = np.linspace(0.0, H, 4 * ny + 1)
    across = Profile(dom.mesh, y, 1, [L / 2])
    T = across(pb.z.sub(3).collapse())
    depth = H - y
    window = (T < T_B * math.exp(-1)) & (T > T_B * math.exp(-3))
    slope = np.polyfit(depth[window], np.log(T[window]), 1)[0]
    mid = int(np.argmin(np.abs(np.log(T / T_B) + 2)))  # the state at e^-2 below the plate
    u = across(pb.z.sub(1).collapse())[mid]
    rho = float(across(pb.z.sub(2).collapse())[mid])
    comps = {(0, 0): u[0], (1, 1): u[1], (2, 2): u[2], (0, 1): u[3], (1, 0): u[3]}
    u3 = np.zeros((3, 3))
    for (i, j), c in comps.items():
        u3[i, j] = c
    cf = closed_forms.creep_decay_lengths(mat, u3, rho, float(T[mid]))
    return {
        "tau_over_N": ratio,
        "status": res.status,
        "B_fem": -1.0 / slope,
        **cf,
        "fem_over_B_flux": -1.0 / slope / cf["B_flux"],
        "points_in_fit": int(window.sum()),
        "rho_at_fit": rho,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--ny", type=int, default=80)
    p.add_argument("--ratios", type=float, nargs="+", default=[0.15, 0.25, 0.35])
    args = p.parse_args()
    mat = load_material()
    rows = []
    for r in args.ratios:
        row = creep_tail(mat, r, args.ny)
        rows.append(row)
        print(
            f"tau/N {r:.2f}: u_s/u_c {row['us_over_uc']:.3f}, B FEM {row['B_fem'] * 1e3:.3f} mm, seed "
            f"{row['B_seed'] * 1e3:.3f} mm, sqrt(2) B {row['B_flux'] * 1e3:.3f} mm (FEM / that "
            f"{row['fem_over_B_flux']:.3f}), {row['status']}",
            flush=True,
        )
    write_csv(RESULTS / "creep_tail.csv", rows)


if __name__ == "__main__":
    main()
