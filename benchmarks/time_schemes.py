"""Error against run time of the time schemes: backward Euler and BDF2, fixed and adaptive steps.

Problem: drained triaxial compression of a dense sample (rho0 = 1570, p0 = 100 kPa, 1e-3/s) to
6% axial strain through the peak, FEM in plane strain on the smallest homogeneous mesh (two
P1 / DG0 triangles: the time error alone, no spatial modes), Eulerian frame. Error =
|q(end) - q_ref| / p0, q_ref from BDF2 at dt = 1/4096 of the run. ``--ranks-only`` runs one
adaptive case (compare ``mpirun -n 2 python -m benchmarks.time_schemes --ranks-only``).

    python -m benchmarks.time_schemes        -> results/benchmarks/time_schemes.{csv,png}
"""

from __future__ import annotations

import csv
import math
import sys
import time

import gsh_fem.dolfinx_env  # noqa: F401

from mpi4py import MPI

from benchmarks.common import RESULTS
from gsh_fem.conditions.boundary import Support, Traction
from gsh_fem.dynamic.problem import DynamicOptions, DynamicProblem, isotropic_state
from gsh_fem.dynamic.stepping import run
from gsh_fem.fem.domain import box
from gsh_fem.homogeneous.soil_tests import triaxial_T_g
from gsh_fem.material import load_material

MAT = load_material()
RHO, P0, RATE, STRAIN = 1570.0, 1e5, 1e-3, 0.06


def sample(comm, scheme: str, rtol: float = 1e-4, cells: int = 1) -> DynamicProblem:
    T0 = triaxial_T_g(MAT, RHO, P0, RATE, plane_strain=True)
    dom = box(comm, [1.0, 1.0], [cells, cells])
    return DynamicProblem(
        dom,
        MAT,
        isotropic_state(MAT, RHO, P0, T0),
        [Support("x0", (0,)), Support("y0", (1,)), Support("y1", (1,), (-RATE,))],
        [Traction("x1", pressure=P0)],
        options=DynamicOptions(scheme=scheme, rtol=rtol, lagrangian=False, verbose=False),
    )


def final_q(comm, scheme: str, dt: float | None = None, rtol: float = 1e-4) -> tuple[float, float, int, int]:
    pb = sample(comm, scheme, rtol)
    t0 = time.perf_counter()
    t_end = STRAIN / RATE
    r = run(pb, t_end, dt or 1e-4 * t_end, fixed=dt is not None)
    assert r.status == "ok", r.message
    return -pb.reaction("y1")[1] - P0, time.perf_counter() - t0, r.steps, r.newton


def main() -> int:
    comm = MPI.COMM_WORLD
    t_end = STRAIN / RATE
    if "--ranks-only" in sys.argv:
        q, sec, steps, newton = final_q(comm, "bdf2", rtol=1e-5)
        if comm.rank == 0:
            print(f"{comm.size} rank(s): q = {q:.10g} Pa, {steps} steps, {newton} Newton, {sec:.2f} s")
        return 0
    q_ref, _, _, _ = final_q(comm, "bdf2", dt=t_end / 4096)
    rows = []
    for scheme in ("be", "bdf2"):
        for n in (16, 32, 64, 128, 256, 512):
            q, sec, steps, newton = final_q(comm, scheme, dt=t_end / n)
            rows.append(
                {
                    "scheme": scheme,
                    "steps_kind": "fixed",
                    "steps": steps,
                    "newton": newton,
                    "seconds": sec,
                    "error_over_p0": abs(q - q_ref) / P0,
                    "rtol": "",
                }
            )
        for rtol in (1e-3, 1e-4, 1e-5, 1e-6):
            q, sec, steps, newton = final_q(comm, scheme, rtol=rtol)
            rows.append(
                {
                    "scheme": scheme,
                    "steps_kind": "adaptive",
                    "steps": steps,
                    "newton": newton,
                    "seconds": sec,
                    "error_over_p0": abs(q - q_ref) / P0,
                    "rtol": rtol,
                }
            )
    if comm.rank == 0:
        RESULTS.mkdir(parents=True, exist_ok=True)
        with open(RESULTS / "time_schemes.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        for r in rows:
            print(
                f"{r['scheme']:5s} {r['steps_kind']:8s} rtol {str(r['rtol']):6s} {r['steps']:5d} steps "
                f"{r['newton']:5d} Newton {r['seconds']:6.2f} s  error {r['error_over_p0']:.2e} p0"
            )
        for scheme in ("be", "bdf2"):
            f = [r for r in rows if r["scheme"] == scheme and r["steps_kind"] == "fixed"]
            order = math.log2(f[-2]["error_over_p0"] / f[-1]["error_over_p0"])
            print(f"{scheme}: observed order {order:.2f} (last halving)")
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4.5))
        for scheme in ("be", "bdf2"):
            for kind, mk in (("fixed", "o-"), ("adaptive", "s--")):
                f = [r for r in rows if r["scheme"] == scheme and r["steps_kind"] == kind]
                ax.loglog(
                    [r["seconds"] for r in f], [r["error_over_p0"] for r in f], mk, label=f"{scheme} {kind}"
                )
        ax.set_xlabel("run time (s)")
        ax.set_ylabel("|q - q_ref| / p0 at 6% axial strain")
        ax.grid(alpha=0.3, which="both")
        ax.legend()
        fig.tight_layout()
        fig.savefig(RESULTS / "time_schemes.png", dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
