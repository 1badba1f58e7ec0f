"""Simple shear of a granular layer between rough plates, periodic along the flow (FEM, GSH dynamics).

The layer (thickness H, periodic over a length L along x) sits on a fixed rough plate; the top
rough plate either moves at a given speed (rate control, at constant normal stress or constant
volume) or carries a given shear stress (stress control: creep below the critical stress, T_g
runaway above it [scs]). An optional ambient agitation v_T (tapping, sound) heats the grains.
``--rates`` sweeps shear rates at constant normal stress and fits the Bagnold scaling
sigma_s - sigma_c ~ v_s^2 [3b-17].

    mpirun -n 2 python problems/shear_cell.py [--mode rate|stress] [--shear-rate 1] [--tau 4e4]

Results in results/shear_cell/: history.csv (stress, strain, T_g against time), profiles.csv
(velocity and T_g across the layer), shear_cell.png, fields.xdmf, summary.json.
"""

from __future__ import annotations

import csv
import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.conditions.constraints import Periodic
from gsh_fem.dynamic.fields import DynamicFields
from gsh_fem.dynamic.problem import DynamicProblem, Load, Velocity, isotropic_state
from gsh_fem.dynamic.stepping import run
from gsh_fem.errors import InputError
from gsh_fem.fem.domain import box
from gsh_fem.fem.probe import Probe
from gsh_fem.io import scene
from gsh_fem.io.output import FieldSeries
from gsh_fem.material import law


def arguments():
    p = scene.dynamic_parser(__doc__.split("\n")[0])
    p.add_argument("--mode", default="rate", choices=("rate", "stress"))
    p.add_argument("--shear-rate", type=float, default=1.0, help="rate mode: plate speed / H, 1/s")
    p.add_argument("--tau", type=float, default=3e4, help="stress mode: shear stress on the plate, Pa")
    p.add_argument("--normal-stress", type=float, default=1e5, help="pressure on the top plate, Pa")
    p.add_argument("--constant-volume", action="store_true", help="rate mode: plates at fixed gap")
    p.add_argument("--rho0", type=float, default=1500.0, help="initial density, kg/m^3")
    p.add_argument("--v-T", type=float, default=0.0, help="ambient agitation as a shear rate, 1/s")
    p.add_argument("--strain", type=float, default=2.0, help="rate mode: total shear strain")
    p.add_argument("--time", type=float, default=1.0, help="stress mode: duration, s")
    p.add_argument("--height", type=float, default=0.02, help="layer thickness H, m")
    p.add_argument("--length", type=float, default=0.005, help="periodic length L, m")
    p.add_argument("--ny", type=int, default=8, help="cells across the layer")
    p.add_argument(
        "--rates", type=scene.float_list, default=None, help="Bagnold sweep: comma-separated shear rates, 1/s"
    )
    p.add_argument("--ramp-time", type=float, default=1e-3, help="stress mode: loading time of tau, s")
    p.add_argument(
        "--runaway-rate",
        type=float,
        default=1e3,
        help="stress mode: stop and report a runaway when the shear rate exceeds this, 1/s",
    )
    return p


def layer_problem(dom, mat, args, petsc, rate: float) -> DynamicProblem:
    H, L, p = args.height, args.length, args.normal_stress
    vs = abs(rate) / math.sqrt(2)
    T0 = float(law.stationary_T_g(args.rho0, max(vs, args.v_T), 0.0, mat))
    periodic = Periodic(lambda x: np.isclose(x[0], L), lambda x: np.vstack([x[0] - L, x[1], x[2]]))
    supports = [Velocity("bottom")]
    loads = []
    if args.mode == "rate":
        if args.constant_volume:
            supports.append(Velocity("top", None, (rate * H, 0.0)))
        else:
            supports.append(Velocity("top", (0,), (rate * H,)))
            loads.append(Load("top", p))
    else:  # the shear stress is ramped up over t_ramp (a sudden load is a jump in the state)
        ramp = args.ramp_time
        loads.append(Load("top", p, (lambda t: args.tau * min(1.0, t / ramp), 0.0)))
    opts = scene.dynamic_options_from_args(args, petsc, lagrangian=False)
    return DynamicProblem(
        dom,
        mat,
        isotropic_state(mat, args.rho0, p, T0),
        supports,
        loads,
        constraints=[periodic],
        v_T=args.v_T,
        options=opts,
    )


class Readings:
    """Plate force and speed, mean T_g, each step."""

    def __init__(self, pb: DynamicProblem, args):
        self.pb, self.args = pb, args
        self.vx_top = pb.z.sub(0).sub(0)
        self.rows: list[dict] = []
        self.strain = 0.0

    def __call__(self, pb: DynamicProblem) -> bool:
        a = self.args
        if a.mode == "rate":
            tau = pb.reaction("top")[0] / a.length
            rate = a.shear_rate_now
        else:
            tau = a.tau * min(1.0, pb.t / a.ramp_time)
            rate = pb.boundary_integral(self.vx_top, "top") / a.length / a.height
        if self.rows:
            self.strain += rate * (pb.t - self.rows[-1]["t"])
        self.rows.append(
            {
                "t": pb.t,
                "shear_strain": self.strain,
                "tau": tau,
                "shear_rate": rate,
                "mu": tau / a.normal_stress,
                "T_g": pb.mean(pb.T_ufl),
                "rho": pb.mean(pb.rho_ufl),
            }
        )
        return a.mode == "stress" and abs(rate) > a.runaway_rate


def profiles(pb: DynamicProblem, args, n: int = 41) -> dict[str, np.ndarray]:
    y = np.linspace(0, args.height, n)
    pts = np.c_[np.full(n, args.length / 2), y, np.zeros(n)]
    probe = Probe(pb.domain.mesh, pts)
    v = probe(pb.z.sub(0).collapse())
    T = probe(pb.z.sub(3).collapse()) if pb.n_fields == 4 else np.full((n, 1), np.nan)
    return {"y": y, "v_x": v[:, 0], "T_g": T[:, 0]}


def shear_once(dom, mat, args, petsc, out, rate: float, label: str):
    args.shear_rate_now = rate
    pb = layer_problem(dom, mat, args, petsc, rate)
    rd = Readings(pb, args)
    rd(pb)
    fields = DynamicFields(pb)
    series = FieldSeries(out, f"fields{label}", list(fields.update().values()))

    def on_step(p):
        stop = rd(p)
        if args.write_every and p.steps % args.write_every == 0:
            fields.update()
            series.write(p.t)
        return stop

    t_end = args.strain / abs(rate) if args.mode == "rate" else args.time
    res = run(pb, t_end, 1e-4 * t_end, on_step=on_step)
    fields.update()
    series.write(pb.t)
    series.close()
    return pb, rd, res


def main(args, petsc, out):
    mat = scene.material_from_args(args)
    mat.require("transport")
    if not mat.rho_lp < args.rho0 < mat.rho_cp:
        raise InputError(f"--rho0 {args.rho0} outside (rho_lp, rho_cp) = ({mat.rho_lp}, {mat.rho_cp})")
    for name in ("normal_stress", "height", "length", "strain", "time", "ramp_time"):
        if not getattr(args, name) > 0:
            raise InputError(f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name)}")
    if args.ny < 1:
        raise InputError(f"--ny must be >= 1, got {args.ny}")
    nx = max(1, round(args.length / (args.height / args.ny)))
    dom = box(MPI.COMM_WORLD, [args.length, args.height], [nx, args.ny], name="shear_cell")
    dom.boundaries = {"bottom": dom.boundaries["y0"], "top": dom.boundaries["y1"], **dom.boundaries}
    rates = args.rates or [args.shear_rate]
    if args.mode == "stress" and len(rates) > 1:
        raise InputError("--rates needs --mode rate")
    sweep, status = [], "ok"
    for k, rate in enumerate(rates):
        label = "" if len(rates) == 1 else f"_{k}"
        pb, rd, res = shear_once(dom, mat, args, petsc, out, rate, label)
        last = rd.rows[-1]
        sweep.append(
            {
                "shear_rate": rate,
                "tau": last["tau"],
                "mu": last["mu"],
                "T_g": last["T_g"],
                "rho": last["rho"],
                "steps": res.steps,
                "seconds": res.seconds,
                "status": res.status,
                "message": res.message,
            }
        )
        if res.status == "diverged":
            status = "diverged"
    prof = profiles(pb, args)
    results = {"runs": sweep, "profile": {k: v.tolist() for k, v in prof.items()}}
    if args.mode == "stress":
        runaway = res.status == "stopped"
        results["runaway"] = runaway
        results["final_shear_rate"] = rd.rows[-1]["shear_rate"]
        if runaway:
            status = "runaway"
            results["message"] = (
                f"T_g runaway: the shear rate passed {args.runaway_rate:g}/s at "
                f"t = {pb.t:.4g} s (stress {args.tau:g} Pa above the critical stress)"
            )
    if len(rates) >= 3:
        results["bagnold"] = bagnold_fit(sweep)
    keys = list(rd.rows[0])
    if out.comm.rank == 0:
        with open(out.tmp / "history.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, keys)
            w.writeheader()
            w.writerows(rd.rows)
        with open(out.tmp / "profiles.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(list(prof))
            w.writerows(zip(*prof.values(), strict=True))
    out.publish(["history.csv", "profiles.csv"])
    out.png("shear_cell.png", lambda path: draw(path, rd.rows, prof, sweep, args))
    if out.comm.rank == 0 and not args.quiet:
        for s in sweep:
            print(
                f"shear rate {s['shear_rate']:g}/s: tau = {s['tau']:.5g} Pa, mu = {s['mu']:.4f}, "
                f"T_g = {s['T_g']:.4g}/s, rho = {s['rho']:.2f} ({s['steps']} steps, {s['seconds']:.1f} s)"
            )
        if "bagnold" in results:
            b = results["bagnold"]
            print(f"Bagnold: tau - tau_c ~ rate^{b['exponent']:.3f} at high rate (2 expected)")
    return status, {
        "parameters": mat.as_dict(),
        "mesh": {**dom.describe(), "dofs": pb.num_dofs()},
        "results": results,
    }


def bagnold_fit(sweep) -> dict:
    """Exponent of tau - tau_c against the shear rate over the fastest half of the sweep,
    tau_c = the slowest run's stress (rate-independent hypoplastic plateau)."""
    r = np.array([s["shear_rate"] for s in sweep])
    tau = np.array([s["tau"] for s in sweep])
    tau_c = tau[np.argmin(r)]
    fast = r >= np.median(r)
    excess = tau[fast] - tau_c
    ok = excess > 0
    slope = float("nan")
    if ok.sum() >= 2:
        slope = float(np.polyfit(np.log(r[fast][ok]), np.log(excess[ok]), 1)[0])
    return {"tau_c": float(tau_c), "exponent": slope, "rates": r.tolist(), "tau": tau.tolist()}


def draw(path, rows, prof, sweep, args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    g = [r["shear_strain"] for r in rows]
    ax[0].plot(g, [r["mu"] for r in rows])
    ax[0].set_xlabel("shear strain")
    ax[0].set_ylabel("tau / normal stress")
    ax[1].plot(prof["v_x"], prof["y"], label="v_x (m/s)")
    ax[1].set_xlabel("v_x (m/s)")
    ax[1].set_ylabel("y (m)")
    ax1 = ax[1].twiny()
    ax1.plot(prof["T_g"], prof["y"], "r--")
    ax1.set_xlabel("T_g (1/s), dashed")
    if len(sweep) > 1:
        ax[2].loglog([s["shear_rate"] for s in sweep], [s["tau"] for s in sweep], "o-")
        ax[2].set_xlabel("shear rate (1/s)")
        ax[2].set_ylabel("tau (Pa)")
    else:
        ax[2].semilogy([r["t"] for r in rows], [max(r["T_g"], 1e-30) for r in rows])
        ax[2].set_xlabel("t (s)")
        ax[2].set_ylabel("mean T_g (1/s)")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(f"GSH shear cell ({args.mode} control), normal stress {args.normal_stress / 1e3:g} kPa")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(scene.run("shear_cell", main, arguments()))
