"""Inclined layer: the largest slope angle with a stable elastic GSH solution.

A layer of uniform thickness on a rough plane tilted by theta, periodic along the slope (and
across it in 3D), loaded by gravity. Frame: x along the slope (downhill), the last axis normal
to the plane. The angle is raised in steps from --start, the solution continued from the last
one; once the static yield surface is reached somewhere (max Y > 1) the angle is bisected to
--tol degrees: that is ``stability_angle_deg``. For the infinite layer GSH gives it in closed
form, tan(theta_S) = sqrt(4 xi - 4/3)/(2 xi + 4/3) (26.33 deg for xi = 5/3): the layer is in
uniaxial strain plus simple shear (u_xx = u_yy = 0), not the isotropic pressure the paper assumes
for its estimate tan(theta_S) = sqrt(A/B) [sb12] (37.76 deg).

    mpirun -n 2 python problems/incline.py [--dim 3] [--thickness 0.1] [--tol 0.01]
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.conditions.constraints import Periodic
from gsh_fem.constants import G
from gsh_fem.fem.domain import box
from gsh_fem.io import scene
from gsh_fem.material import pointwise
from gsh_fem.static.problem import StaticProblem, fixed


def cli():
    p = scene.parser(__doc__.split("\n")[0])
    p.add_argument("--dim", type=int, default=2, choices=(2, 3))
    p.add_argument("--thickness", type=float, default=0.1, help="layer thickness, m")
    p.add_argument("--cells", type=int, default=12, help="cells across the thickness")
    p.add_argument("--density", type=float, default=1500.0, help="kg/m^3")
    p.add_argument("--start", type=float, default=10.0, help="first angle, degrees")
    p.add_argument("--step", type=float, default=4.0, help="angle step, degrees")
    p.add_argument("--tol", type=float, default=0.01, help="bisection tolerance, degrees")
    return p


def closed_form_deg(xi: float) -> float:
    """Stability angle of the infinite layer (yield at u_s/Delta = sqrt(2 xi) [2b-3])."""
    return math.degrees(math.atan(math.sqrt(4 * xi - 4 / 3) / (2 * xi + 4 / 3)))


def main(args, petsc, out):
    comm = MPI.COMM_WORLD
    mat = scene.material_from_args(args)
    opts = scene.options_from_args(args, petsc)
    opts.homotopy = False  # beyond the stability angle a failed solve is the expected answer
    d, t = args.dim, args.thickness
    L = 4 * t / args.cells  # a few cells along the slope suffice: the layer is periodic
    n = args.cells
    lengths = [L] * (d - 1) + [t]
    domain = box(comm, lengths, [4] * (d - 1) + [n], name="incline")
    axes = "xyz"[: d - 1]
    constraints = [
        Periodic(
            lambda x, i=i: np.abs(x[i] - L) < 1e-9 * L,
            lambda x, i=i: x - L * np.eye(3)[i][:, None],
            name=f"periodic {axes[i]}",
        )
        for i in range(d - 1)
    ]
    up = d - 1

    def gravity(theta):
        g = np.zeros(d)
        g[0], g[up] = G * math.sin(math.radians(theta)), -G * math.cos(math.radians(theta))
        return g

    problem = StaticProblem(
        domain,
        mat,
        args.density,
        gravity=gravity(args.start),
        supports=[fixed(f"{'xyz'[up]}0")],
        options=opts,
        constraints=constraints,
    )
    history = []
    top_cell = t / n

    def attempt(theta, first=False):
        """Solve at theta; returns (converged, max Y everywhere, max Y below the top cell row)."""
        problem.gravity.value[:] = gravity(theta)
        res = problem.solve() if first else problem.resolve()
        conv = bool(res.steps) and res.steps[-1]["converged"]
        smp = problem.probe.sample()
        Y = pointwise.yield_ratio(smp.strain, smp.rho, mat)
        Y = np.where(np.isfinite(Y), Y, 0.0)  # points without contact (Delta <= 0) carry no Y
        inner = smp.x[..., up] < t - top_cell
        Y_all = comm.allreduce(float(Y.max()) if Y.size else 0.0, op=MPI.MAX)
        Y_in = comm.allreduce(float(Y[inner].max()) if inner.any() else 0.0, op=MPI.MAX)
        history.append(
            {
                "theta_deg": theta,
                "converged": conv,
                "max_Y": Y_all,
                "max_Y_below_top_cells": Y_in,
                "newton": res.newton_iterations,
            }
        )
        if comm.rank == 0 and not args.quiet:
            print(
                f"  theta = {theta:8.4f} deg: converged {conv}, max Y = {Y_all:.5f} "
                f"(below the top cells {Y_in:.5f})",
                flush=True,
            )
        return conv, Y_all, Y_in

    def bisect(which: int) -> tuple[float, float | None]:
        """Largest angle with max Y <= 1 (which = 1: everywhere, 2: below the top cells)."""
        problem.disp.x.array[:] = 0.0
        r = attempt(args.start, first=True)
        if not r[0] or r[which] > 1.0:
            return args.start, args.start
        lo, hi, theta, good = args.start, None, args.start, problem.disp.x.array.copy()
        while hi is None and theta < 89.0:
            theta = min(89.0, theta + args.step)
            r = attempt(theta)
            if r[0] and r[which] <= 1.0:
                lo, good = theta, problem.disp.x.array.copy()
            else:
                hi = theta
        while hi is not None and hi - lo > args.tol:
            mid = 0.5 * (lo + hi)
            problem.disp.x.array[:] = good
            r = attempt(mid)
            if r[0] and r[which] <= 1.0:
                lo, good = mid, problem.disp.x.array.copy()
            else:
                hi = mid
        problem.disp.x.array[:] = good
        problem.gravity.value[:] = gravity(lo)
        return lo, hi

    first_anywhere, _ = bisect(1)
    lo, hi = bisect(2)
    final = problem.resolve()
    fields = problem.fields()
    scene.write_fields(out, "incline", fields)
    exact = closed_form_deg(mat.xi)
    paper = math.degrees(math.atan(math.sqrt(1 / mat.xi)))
    results = {
        "stability_angle_deg": lo,
        "bracket_deg": [lo, hi],
        "closed_form_deg": exact,
        "first_yield_anywhere_deg": first_anywhere,
        "note_top_cells": "the row of cells at the free surface overestimates Y by a mesh-"
        "independent few per cent (the strain ~ depth^(2/3) is singular "
        "there); the stability angle is taken below that row",
        "paper_estimate_sb12_deg": paper,
        "relative_difference_to_closed_form": (lo - exact) / exact,
        "max_Y_at_stability_angle": final.diagnostics["max_Y"],
        "history": history,
        "explanation": "the infinite layer is in plane strain with u_xx = 0 (and u_yy = 0 in 3D), "
        "so sigma_xx != sigma_yy; [sb12] assumes an isotropic pressure",
    }

    def draw(path):
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4))
        th = [h["theta_deg"] for h in history]
        ax.plot(th, [h["max_Y"] for h in history], "o", label="max Y, all points")
        ax.plot(th, [h["max_Y_below_top_cells"] for h in history], "s", ms=3, label="below the top cells")
        ax.axhline(1.0, color="k", ls=":")
        ax.axvline(exact, color="g", ls="--", label=f"closed form {exact:.2f} deg")
        ax.axvline(paper, color="r", ls="--", label=f"paper estimate [sb12] {paper:.2f} deg")
        ax.set_xlabel("slope angle (deg)")
        ax.set_ylabel("max Y")
        ax.legend()
        ax.set_title(f"inclined layer {d}D: stability angle {lo:.3f} deg")
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    out.png("stability.png", draw)
    summary = scene.summary(problem, final, domain, mat, results)
    converged = bool(final.steps) and final.steps[-1]["converged"]
    return ("ok" if converged else final.status), summary


if __name__ == "__main__":
    sys.exit(scene.run("incline", main, cli()))
