"""Inclined layer: the largest slope angle with a stable elastic GSH solution.

A layer of uniform thickness on a rough plane tilted by theta, periodic along the slope (and
across it in 3D), under gravity. The angle is raised from ``--start`` by ``--step`` degrees,
each solve continued from the last, and bisected to ``--tol`` degrees once the static yield
surface is reached below the top row of cells: ``stability_angle_deg``, compared with the
closed form of the infinite layer. Physics: docs/static_scenes.md, "The inclined layer".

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
from gsh_fem.fem.search import largest_passing
from gsh_fem.io import scene
from gsh_fem.io.exports import MaxYieldRatio
from gsh_fem.io.plots import lines_png
from gsh_fem.material import closed_forms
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


def main(args, petsc, out):
    d, t, n = args.dim, args.thickness, args.cells
    up = d - 1

    # geometry: a few cells along the slope suffice, the layer is periodic (x along the slope,
    # downhill; the last axis normal to the plane)
    L = 4 * t / n
    domain = box(MPI.COMM_WORLD, [L] * (d - 1) + [t], [4] * (d - 1) + [n], name="incline")
    periodic = [Periodic.along(i, L) for i in range(d - 1)]

    # material; conditions: the rough plane, gravity tilted by theta
    mat = scene.material_from_args(args)

    def gravity(theta):
        g = np.zeros(d)
        g[0], g[up] = G * math.sin(math.radians(theta)), -G * math.cos(math.radians(theta))
        return g

    # solve: raise the angle, then bisect where the yield surface is reached
    opts = scene.options_from_args(args, petsc)
    opts.homotopy = False  # beyond the stability angle a failed solve is the expected answer
    conditions = {
        "gravity": gravity(args.start),
        "supports": [fixed(f"{'xyz'[up]}0")],
        "constraints": periodic,
    }
    problem = StaticProblem(domain, mat, args.density, options=opts, **conditions)
    max_Y = MaxYieldRatio(problem, mat, up, below=t - t / n)  # max Y everywhere, below the top cells
    history = []

    def attempt(theta, first, which):
        """Solve at theta; passes if converged with max Y <= 1 (which = 1: everywhere, 2: below
        the top cells)."""
        problem.set_gravity(gravity(theta))
        res = problem.solve() if first else problem.resolve()
        conv = bool(res.steps) and res.steps[-1]["converged"]
        Y_all, Y_in = max_Y()
        row = {"theta_deg": theta, "converged": conv, "max_Y": Y_all, "max_Y_below_top_cells": Y_in}
        history.append({**row, "newton": res.newton_iterations})
        scene.say(
            args, f"  theta = {theta:8.4f} deg: converged {conv}, max Y = {Y_all:.5f} (below {Y_in:.5f})"
        )
        return conv and (Y_all, Y_in)[which - 1] <= 1.0

    def stability_angle(which: int) -> tuple[float, float | None]:
        """Largest angle passing ``attempt``, each bisection started from rest."""
        problem.set_state(np.zeros_like(problem.state()))
        search = (args.start, args.step, args.tol, 89.0, problem.state, problem.set_state)
        lo, hi = largest_passing(lambda theta, first: attempt(theta, first, which), *search)
        problem.set_gravity(gravity(lo))
        return lo, hi

    first_anywhere, _ = stability_angle(1)
    lo, hi = stability_angle(2)
    final = problem.resolve()

    # observe: the angles against the closed form and the seed's estimate
    scene.write_fields(out, "incline", problem.fields())
    exact = closed_forms.incline_stability_deg(mat, strict=False)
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
    th, Y_all, Y_in = ([h[k] for h in history] for k in ("theta_deg", "max_Y", "max_Y_below_top_cells"))
    panel = {
        "lines": [(th, Y_all, "o", {"label": "max Y, all points"})]
        + [(th, Y_in, "s", {"ms": 3, "label": "below the top cells"})],
        "hlines": [(1.0, {"color": "k", "ls": ":"})],
        "vlines": [
            (exact, {"color": "g", "ls": "--", "label": f"closed form {exact:.2f} deg"}),
            (paper, {"color": "r", "ls": "--", "label": f"paper estimate [sb12] {paper:.2f} deg"}),
        ],
        "xlabel": "slope angle (deg)",
        "ylabel": "max Y (log scale)",
        "scale": "semilogy",
        "legend": None,
        "title": f"inclined layer {d}D: stability angle {lo:.3f} deg",
    }
    out.png("stability.png", lambda path: lines_png(path, [panel], figsize=(6, 4)))
    summary = scene.summary(problem, final, domain, mat, results)
    converged = bool(final.steps) and final.steps[-1]["converged"]
    return ("ok" if converged else final.status), summary


if __name__ == "__main__":
    sys.exit(scene.run("incline", main, cli()))
