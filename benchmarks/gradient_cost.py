"""The cost of the strain-gradient energy in a time step, at equal dofs.

Drained plane-strain compression of a dense sample (default material, rho0 1570, 100 kPa, 1e-3
/s) on an n x 2n box mesh, P2 velocity / DG1 strain (the gradient needs it), 10 fixed backward
Euler steps of 0.1 s, with and without the gradient energy (l_g = 4 d): the same unknowns; the
gradient adds interior-facet integrals to the residual and the Jacobian. Reported per step:
wall time (median of the steps), Newton iterations, and the ratio with / without.

    python -m benchmarks.gradient_cost [--cells 8 16] [--jacobian-reuse 0.1]
    -> results/benchmarks/gradient_cost.csv
"""

from __future__ import annotations

import argparse
import statistics
import time

from mpi4py import MPI

from benchmarks.common import RESULTS, write_csv
from gsh_fem.conditions.boundary import Support, Traction
from gsh_fem.dynamic.problem import DynamicOptions, DynamicProblem, isotropic_state
from gsh_fem.fem.domain import box
from gsh_fem.homogeneous.soil_tests import triaxial_T_g
from gsh_fem.material import load_material

P0, RATE, RHO0, W, H = 1e5, 1e-3, 1570.0, 0.016, 0.032


def per_step(n: int, gradient: bool, reuse: float = 0.0) -> dict:
    mat = load_material().with_(gradient_length=4.0)
    dom = box(MPI.COMM_WORLD, [W, H], [n, 2 * n])
    sup = [Support("x0", (0,)), Support("y0", (1,)), Support("y1", (1,), (-RATE * H,))]
    opts = DynamicOptions(
        degree=2, scheme="be", strain_gradient=gradient, verbose=False, jacobian_reuse=reuse
    )
    T0 = triaxial_T_g(mat, RHO0, P0, RATE, plane_strain=True)
    pb = DynamicProblem(
        dom, mat, isotropic_state(mat, RHO0, P0, T0), sup, [Traction("x1", pressure=P0)], options=opts
    )
    times, newton = [], []
    for _ in range(10):
        t0 = time.perf_counter()
        rep = pb.advance(0.1)
        times.append(time.perf_counter() - t0)
        assert rep.converged, rep
        pb.accept()
        newton.append(rep.newton)
    return {
        "cells": dom.num_cells(),
        "dofs": pb.num_dofs(),
        "gradient": gradient,
        "jacobian_reuse": reuse,
        "seconds_per_step": statistics.median(times[1:]),  # the first includes set-up work
        "newton_per_step": sum(newton) / len(newton),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cells", type=int, nargs="+", default=[8, 16])
    p.add_argument("--jacobian-reuse", type=float, default=0.0, help="DynamicOptions.jacobian_reuse")
    args = p.parse_args()
    rows = []
    for n in args.cells:
        a, b = per_step(n, False, args.jacobian_reuse), per_step(n, True, args.jacobian_reuse)
        rows += [a, b]
        ratio = b["seconds_per_step"] / a["seconds_per_step"]
        print(
            f"{a['cells']:6d} cells {a['dofs']:7d} dofs: {a['seconds_per_step'] * 1e3:8.1f} ms/step "
            f"({a['newton_per_step']:.1f} Newton) without, {b['seconds_per_step'] * 1e3:8.1f} ms/step "
            f"({b['newton_per_step']:.1f} Newton) with the gradient: x{ratio:.2f}",
            flush=True,
        )
    write_csv(RESULTS / "gradient_cost.csv", rows)


if __name__ == "__main__":
    main()
