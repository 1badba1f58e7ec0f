"""Simple shear of a granular layer between rough plates, periodic along the flow (FEM, GSH dynamics).

The top plate moves at ``--shear-rate`` (``--mode rate``; ``--constant-volume``) or carries the
shear stress ``--tau`` (``--mode stress``: creep, or T_g runaway); ``--rates`` sweeps shear rates
(Bagnold's scaling). Results: history.csv, profiles.csv, shear_cell.png, fields.xdmf,
summary.json. Physics and options: docs/dynamics.md, "The shear cell (shear_cell.py)".

    mpirun -n 2 python problems/shear_cell.py [--mode rate|stress] [--shear-rate 1] [--tau 4e4]
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.conditions.boundary import Support, Traction
from gsh_fem.conditions.constraints import Periodic
from gsh_fem.dynamic.fields import DynamicFields
from gsh_fem.dynamic.problem import DynamicProblem, isotropic_state
from gsh_fem.dynamic.stepping import run
from gsh_fem.fem.domain import box
from gsh_fem.io import bands, exports, scene
from gsh_fem.io.plots import shear_cell_png
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import law


def arguments():
    p = scene.dynamic_parser(__doc__.split("\n")[0])
    p.add_argument("--mode", default="rate", choices=("rate", "stress"))
    p.add_argument("--shear-rate", type=float, default=1.0, help="rate mode: plate speed / H, 1/s")
    p.add_argument("--tau", type=float, default=3e4, help="stress mode: shear stress on the plate, Pa")
    p.add_argument("--normal-stress", type=float, default=1e5, help="pressure on the top plate, Pa")
    p.add_argument("--constant-volume", action="store_true", help="rate mode: plates at fixed gap")
    p.add_argument("--rho0", type=float, default=1500.0, help="initial density, kg/m^3")
    p.add_argument(
        "--hot-layer",
        type=float,
        default=0.0,
        help="relative excess of the initial T_g in a layer at mid-height (H/10 wide): a band's seed",
    )
    p.add_argument("--v-T", type=float, default=0.0, help="ambient agitation as a shear rate, 1/s")
    p.add_argument("--strain", type=float, default=2.0, help="rate mode: total shear strain")
    p.add_argument("--time", type=float, default=1.0, help="stress mode: duration, s")
    p.add_argument("--height", type=float, default=0.02, help="layer thickness H, m")
    p.add_argument("--length", type=float, default=0.005, help="periodic length L, m")
    p.add_argument("--ny", type=int, default=8, help="cells across the layer")
    p.add_argument("--rates", type=scene.float_list, default=None, help="Bagnold sweep: shear rates, 1/s")
    p.add_argument("--ramp-time", type=float, default=1e-3, help="stress mode: loading time of tau, s")
    p.add_argument("--runaway-rate", type=float, default=1e3, help="stress mode: stop above this rate, 1/s")
    return p


def layer_problem(dom, mat, args, petsc, rate: float) -> DynamicProblem:
    H, L, p = args.height, args.length, args.normal_stress
    vs = abs(rate) / math.sqrt(2)
    T0 = float(law.stationary_T_g(args.rho0, max(vs, args.v_T), 0.0, mat))
    if T0 > 0:  # fast runs start cooler (seismic pressure P_T <= p/2), then heat up
        T0 = min(T0, T0 * math.sqrt(0.5 * p / float(law.seismic_pressure(args.rho0, T0, mat))))
    periodic = Periodic(lambda x: np.isclose(x[0], L), lambda x: np.vstack([x[0] - L, x[1], x[2]]))
    supports = [Support("bottom")]
    loads = []
    if args.mode == "rate":
        if args.constant_volume:
            supports.append(Support("top", None, (rate * H, 0.0)))
        else:
            supports.append(Support("top", (0,), (rate * H,)))
            loads.append(Traction("top", pressure=p))
    else:  # the shear stress is ramped up over t_ramp (a sudden load is a jump in the state)
        ramp = args.ramp_time
        loads.append(Traction("top", (lambda t: args.tau * min(1.0, t / ramp), 0.0), pressure=p))
    opts = scene.dynamic_options_from_args(args, petsc, lagrangian=False)
    state, extra = isotropic_state(mat, args.rho0, p, T0), {"v_T": args.v_T, "options": opts}
    pb = DynamicProblem(dom, mat, state, supports, loads, constraints=[periodic], **extra)
    if args.hot_layer > 0:  # T_g barely enters the stress at rest (P_T ~ T_g^2): still at rest
        y = np.linspace(0.0, H, 8 * args.ny + 1)
        pb.set_profiles(1, y, T_g=T0 * (1 + args.hot_layer * np.exp(-(((y - H / 2) / (0.05 * H)) ** 2))))
    return pb


def band_across(pb, args, mat) -> dict | None:
    """The shear band in the rate dv_x/dy across the layer (gsh_fem.io.bands: half-maximum
    width above the median; None without one), inside the layer or against a plate (``wall``,
    its width mirrored at the plate: ``bands.wall_reading``), its density against the outside's
    and the seed's rho_F = rho_cp/(1 + a) [5-8]."""
    y = np.linspace(0, args.height, 16 * args.ny + 1)
    across = exports.Profile(pb.domain.mesh, y, 1, [args.length / 2])
    rate = np.abs(np.gradient(across(pb.velocity())[:, 0], y))
    found, wall = bands.row_reading(y, rate), None
    if found is None:
        at_wall = bands.wall_reading(y, rate)
        if at_wall is None:
            return None
        end, width, contrast = at_wall
        wall, centre = ("bottom", 0.0) if end < 0 else ("top", float(y[-1]))
    else:
        centre, width, contrast = found
    rho = across(pb.z.sub(2).collapse())
    outside = np.abs(y - centre) > width
    return {
        "centre_m": centre,
        "wall": wall,
        "width_m": width,
        "width_d": width / mat.required("d"),
        "contrast": contrast,
        "rho_band": float(np.interp(centre, y, rho)),
        "rho_outside": float(np.median(rho[outside])) if outside.any() else float("nan"),
        "rho_F_seed_5_8": mat.rho_cp / (1 + mat.required("a")),
    }


def against_uniform(pb, mat, args, rate: float, rho: float) -> dict:
    """The run's mean P and sigma_s = |dev sigma| [3b-17a] next to the mesh-free steady simple
    shear of the same density and rate (constant volume) or normal stress and rate."""
    sigma = exports.mean_stress(pb)
    P, s_s = float(np.trace(sigma)) / 3, float(np.linalg.norm(sigma - np.trace(sigma) / 3 * np.eye(3)))
    try:
        if args.constant_volume:
            ref = cf.critical_state(mat, rho, cf.rate_tensor("simple_shear", abs(rate)))
        else:
            ref = cf.simple_shear_at_normal_stress(mat, args.normal_stress, abs(rate))
    except ValueError:
        return {"P": P, "sigma_s": s_s, "uniform": None}
    uniform = {"rho": ref.rho, "P": ref.P, "sigma_s": ref.sigma_s, "mu": ref.mu}
    return {"P": P, "sigma_s": s_s, "uniform": uniform}


def bagnold_at_fixed_density(mat, sweep: list[dict]) -> dict:
    """[3b-17a] at constant volume: P - P_c and sigma_s - sigma_c against v_s = rate/sqrt 2 over
    the fastest half of the sweep (exponent; e1, e2 at exponent 2) against bagnold_coefficients
    at the mean density."""
    v_s = [abs(s["shear_rate"]) / math.sqrt(2) for s in sweep]
    fit_P = exports.power_excess_fit(v_s, [s["P"] for s in sweep])
    fit_s = exports.power_excess_fit(v_s, [s["sigma_s"] for s in sweep])
    rho = float(np.mean([s["rho"] for s in sweep]))
    e1, e2 = cf.bagnold_coefficients(mat, rho)
    return {
        "rho": rho,
        "exponent_P": fit_P["exponent"],
        "exponent_sigma_s": fit_s["exponent"],
        "e1": fit_P["coefficient_2"],
        "e2": fit_s["coefficient_2"],
        "e1_closed_form": e1,
        "e2_closed_form": e2,
    }


def shear_once(dom, mat, args, petsc, out, rate: float, label: str):
    """One run at the shear rate (or the stress) of the options: (problem, history, run result)."""
    pb = layer_problem(dom, mat, args, petsc, rate)
    L, H, p = args.length, args.height, args.normal_stress
    if args.mode == "rate":
        history = exports.ShearReadings(pb, L, H, p, rate=rate, constant_volume=args.constant_volume)
    else:
        history = exports.ShearReadings(pb, L, H, p, tau=args.tau, ramp_time=args.ramp_time)
    history(pb)
    update = DynamicFields(pb).update
    fields = exports.FieldsOverTime(out, f"fields{label}", update, args.write_every, picture="v_s")

    def on_step(p):
        row = history(p)
        fields(p)
        return args.mode == "stress" and abs(row["shear_rate"]) > args.runaway_rate

    t_end = args.strain / abs(rate) if args.mode == "rate" else args.time
    res = run(pb, t_end, 1e-4 * t_end, on_step=on_step)
    fields.close(pb.t)
    return pb, history, res


def main(args, petsc, out):
    mat = scene.dynamic_material(args, args.rho0)
    scene.require(0 <= args.hot_layer <= 10, f"--hot-layer must lie in [0, 10], got {args.hot_layer}")
    scene.require_positive(args, "normal_stress", "height", "length", "strain", "time", "ramp_time")
    rates = args.rates or [args.shear_rate]
    scene.require(args.ny >= 1, f"--ny must be >= 1, got {args.ny}")
    scene.require(args.mode == "rate" or len(rates) == 1, "--rates needs --mode rate")

    # geometry: a periodic strip of L x H, the plates y0 (bottom) and y1 (top)
    nx = max(1, round(args.length / (args.height / args.ny)))
    dom = box(MPI.COMM_WORLD, [args.length, args.height], [nx, args.ny], name="shear_cell")
    dom.boundaries = {"bottom": dom.boundaries["y0"], "top": dom.boundaries["y1"], **dom.boundaries}

    # solve: one run per shear rate; observe each run's end state
    sweep, status = [], "ok"
    for k, rate in enumerate(rates):
        pb, history, res = shear_once(dom, mat, args, petsc, out, rate, "" if len(rates) == 1 else f"_{k}")
        end = {key: history.rows[-1][key] for key in ("tau", "mu", "T_g", "rho")}
        sweep.append({"shear_rate": rate, **end, "steps": res.steps, "seconds": res.seconds})
        sweep[-1] |= against_uniform(pb, mat, args, rate, end["rho"])
        sweep[-1] |= {"status": res.status, "message": res.message, "band": band_across(pb, args, mat)}
        status = "diverged" if res.status == "diverged" else status
        s = sweep[-1]
        scene.say(
            args, f"shear rate {rate:g}/s: tau {s['tau']:.5g} Pa, mu {s['mu']:.4f}, T_g {s['T_g']:.4g}/s"
        )

    # the last run's velocity and T_g across the layer
    y = np.linspace(0, args.height, 41)
    across = exports.Profile(dom.mesh, y, 1, [args.length / 2])
    T = across(pb.z.sub(3).collapse()) if pb.n_fields == 4 else np.full(len(y), np.nan)
    prof = {"y": y, "v_x": across(pb.velocity())[:, 0], "T_g": T}
    results = {"runs": sweep, "profile": {k: v.tolist() for k, v in prof.items()}}
    if args.mode == "stress":
        results["runaway"] = runaway = res.status == "stopped"
        results["final_shear_rate"] = history.rows[-1]["shear_rate"]
        if runaway:
            status = "runaway"
            results["message"] = (
                f"T_g runaway: the shear rate passed {args.runaway_rate:g}/s at "
                f"t = {pb.t:.4g} s (stress {args.tau:g} Pa above the critical stress)"
            )
    if len(rates) >= 3:  # tau - tau_c ~ rate^2 at high rate
        results["bagnold"] = b = exports.power_excess_fit(rates, [s["tau"] for s in sweep])
        scene.say(args, f"Bagnold: tau - tau_c ~ rate^{b['exponent']:.3f} at high rate (2 expected)")
        if args.constant_volume:
            results["bagnold_fixed_density"] = bagnold_at_fixed_density(mat, sweep)
    history.write(out, "history.csv")
    exports.write_table(out, "profiles.csv", prof)
    title = f"GSH shear cell ({args.mode} control), normal stress {args.normal_stress / 1e3:g} kPa"
    out.png("shear_cell.png", lambda path: shear_cell_png(path, history.rows, prof, sweep, title))
    mesh = {**dom.describe(), "dofs": pb.num_dofs()}
    return status, {"parameters": mat.as_dict(), "mesh": mesh, "results": results}


if __name__ == "__main__":
    sys.exit(scene.run("shear_cell", main, arguments()))
