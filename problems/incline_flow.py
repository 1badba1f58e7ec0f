"""Granular flow down a rough incline (FEM, GSH dynamics with inertia): steady flows, starting, stopping.

A layer of thickness h on a rough plane tilted by theta, periodic along the slope (2D, or a thin
3D slab periodic across it too), its mesh following the layer's dilation normal to the plane; the
free surface carries the weight of a thin layer of grains (``--surface-load``: GSH has no
steady shear at zero pressure). ``--mode steady`` runs every angle of ``--angles`` on every
thickness of ``--thicknesses`` from the local rheology's steady state (or, where it has none, or
with ``--start rest``, from the layer at rest agitated to ``--kick``) for ``--time``; ``--mode
tilt`` tilts a layer at rest up (where does it start?) and a flowing one back (where does it
stop?). Results: runs.csv, history.csv, profiles.csv, incline_flow.png, fields*.xdmf,
summary.json. Physics and options: docs/dynamics.md, "Flow down an incline".

    mpirun -n 2 python problems/incline_flow.py [--mode steady|tilt] [--angles 22.9] [--dim 3]
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.calibration.targets import repose_angle_deg
from gsh_fem.conditions.boundary import HeldTemperature, Support, Traction
from gsh_fem.conditions.constraints import Periodic
from gsh_fem.constants import G
from gsh_fem.dynamic.fields import DynamicFields
from gsh_fem.dynamic.problem import DynamicProblem, UniformState
from gsh_fem.dynamic.stepping import run
from gsh_fem.fem.domain import box
from gsh_fem.homogeneous.waves import shear_layer_growth
from gsh_fem.io import exports, scene
from gsh_fem.io.plots import incline_flow_png
from gsh_fem.material import closed_forms as cf

LOCALIZED = 3.0  # largest / smallest shear rate inside a localized layer (the local state: 1.1-1.3)
WALLS = ("adiabatic", "cold")  # T_g at the base / the surface: no flux, or held at zero
LOCAL_DEPTHS = 21  # depths of the local rheology's steady layer (linear in between)


def arguments():
    p = scene.dynamic_parser(__doc__.split("\n")[0])
    p.add_argument("--mode", default="steady", choices=("steady", "tilt"))
    p.add_argument("--dim", type=int, default=2, choices=(2, 3))
    p.add_argument("--angles", type=scene.float_list, default=[22.9], help="steady: slopes, deg")
    p.add_argument("--thicknesses", type=scene.float_list, default=[0.01], help="layer thicknesses h, m")
    p.add_argument("--ny", type=int, default=16, help="cells across the layer")
    p.add_argument("--surface-load", type=float, default=2.0, help="weight on the surface, grain diameters")
    p.add_argument("--start", default="local", choices=("local", "rest"), help="steady: initial state")
    p.add_argument("--rho0", type=float, default=1400.0, help="density of a layer at rest, kg/m^3")
    p.add_argument("--kick", type=float, default=30.0, help="a start from rest: its T_g, 1/s")
    p.add_argument("--time", type=float, default=1.0, help="steady: duration of each run, s")
    p.add_argument("--base-T", default="adiabatic", choices=WALLS, help="T_g condition at the base")
    p.add_argument("--surface-T", default="adiabatic", choices=WALLS, help="T_g at the surface")
    p.add_argument("--tilt-from", type=float, default=22.5, help="tilt: the resting layer's angle, deg")
    p.add_argument("--top", type=float, default=23.1, help="tilt: the flowing layer's angle, deg")
    p.add_argument("--tilt-rate", type=float, default=0.5, help="tilt: deg/s")
    p.add_argument("--hold", type=float, default=3.0, help="tilt: time held at --tilt-from, s")
    p.add_argument("--flowing", type=float, default=1e-3, help="surface speed that counts as flow, m/s")
    return p


def gravity(theta: float, dim: int) -> list[float]:
    """x downhill along the plane, y normal to it (z across the slope in 3D)."""
    t = math.radians(theta)
    return [G * math.sin(t), -G * math.cos(t)] + [0.0] * (dim - 2)


def surface_load(mat, args, theta: float) -> float:
    """Normal stress (Pa) of the weight of --surface-load grain diameters at --rho0."""
    return args.surface_load * mat.required("d") * args.rho0 * G * math.cos(math.radians(theta))


def layer_domain(h: float, args):
    """Two cells along the slope (and across it in 3D: the layer is periodic), ny across."""
    L = 2 * h / args.ny
    dim = args.dim
    dom = box(MPI.COMM_WORLD, [L, h, L][:dim], [2, args.ny, 2][:dim], name="incline_flow")
    dom.boundaries = {"bottom": dom.boundaries["y0"], "top": dom.boundaries["y1"], **dom.boundaries}
    return dom, L


def layer_problem(dom, L, mat, args, petsc, angle, N_s: float, inertia: bool = True) -> DynamicProblem:
    """The layer on the rough plane at the slope angle(t) (deg), the surface load N_s (Pa) the
    weight of grains resting on it (it follows the slope with gravity)."""
    dim = args.dim
    g = [lambda t, i=i: gravity(angle(t), dim)[i] for i in range(dim)]
    mass = N_s / G / math.cos(math.radians(angle(0.0)))  # of the load, per unit area
    top = Traction("top", tuple(lambda t, gi=gi: mass * gi(t) for gi in g))
    walls = (("bottom", args.base_T), ("top", args.surface_T))
    held = [HeldTemperature(b) for b, kind in walls if kind == "cold"]
    opts = scene.dynamic_options_from_args(args, petsc, inertia=inertia, lagrangian=True, frame_axes=(1,))
    periodic = [Periodic.along(0, L)] + ([Periodic.along(2, L)] if dim == 3 else [])
    h = dom.bounding_box()[1][1]
    mid = cf.layer_strain_at_rest(mat, args.rho0, 0.0, N_s + args.rho0 * G * h / 2)  # the scales
    state = UniformState(mid, args.rho0, 0.0)
    return DynamicProblem(
        dom, mat, state, [Support("bottom")], [top], periodic, g, options=opts, temperatures=held
    )


def start_at_rest(pb, mat, args, theta: float, N_s: float, T_g: float) -> None:
    """The layer built in one go at rest at theta (closed_forms.layer_strain_at_rest), at
    --rho0, with the uniform T_g."""
    h = pb.domain.bounding_box()[1][1]
    y = np.linspace(0.0, h, 81)
    c = math.cos(math.radians(theta))
    u = np.array(
        [cf.layer_strain_at_rest(mat, args.rho0, theta, N_s + args.rho0 * G * c * (h - s)) for s in y]
    )
    pb.set_profiles(1, y, strain=u, rho=np.full_like(y, args.rho0), T_g=np.full_like(y, T_g))


def start_flowing(pb, local: cf.LayerFlow) -> None:
    """The local rheology's steady layer (profiles against depth -> against y)."""
    y = (local.depth[-1] - local.depth)[::-1]
    v = np.zeros((len(y), pb.gdim))
    v[:, 0] = local.velocity[::-1]
    pb.set_profiles(1, y, velocity=v, strain=local.u[::-1], rho=local.rho[::-1], T_g=local.T_g[::-1])


def outcome(history, fit, flowing: float) -> str:
    """stopped (surface below ``flowing``), localized (shear-rate spread > LOCALIZED), else
    accelerating / decelerating (u_mean changed by more than 1% over the last fifth) or steady."""
    rows = history.rows
    then = min(rows, key=lambda r: abs(r["t"] - 0.8 * rows[-1]["t"]))["u_mean"]
    now = rows[-1]["u_mean"]
    if rows[-1]["u_surface"] < flowing:
        return "stopped"
    if fit["rate_spread"] is not None and fit["rate_spread"] > LOCALIZED:
        return "localized"
    return "accelerating" if now > 1.01 * then else ("decelerating" if now < 0.99 * then else "steady")


_STEEPEST: dict[tuple[float, float], float] = {}


def steepest(mat, N_top: float, N_base: float) -> float:
    """closed_forms.steepest_layer_flow_deg, once per pair of pressures in a run."""
    key = (round(N_top, 9), round(N_base, 9))
    if key not in _STEEPEST:
        _STEEPEST[key] = cf.steepest_layer_flow_deg(mat, N_top, N_base)
    return _STEEPEST[key]


def run_steady(mat, args, petsc, out, theta: float, h: float, label: str) -> dict:
    """One angle and thickness: from the local rheology's steady state (or from rest) on."""
    dom, L = layer_domain(h, args)
    N_s = surface_load(mat, args, theta)
    local, note = None, ""
    if args.start == "local":  # the steady layer of the local rheology at theta, or at the
        # nearest angle that has one (above the jamming angle, below the surface's mu_max)
        lo = repose_angle_deg(mat) + 0.02
        N_b = N_s + args.rho0 * G * math.cos(math.radians(theta)) * h
        hi = steepest(mat, N_s, N_b) - 0.15  # off the branch end (rho_bar)
        theta0 = min(max(theta, lo), hi)
        local = cf.local_layer_flow(mat, theta0, h, N_s, n=LOCAL_DEPTHS)
        if theta0 != theta:
            note = f"no local steady flow at {theta} deg: started from the one at {theta0:.3f} deg"
    pb = layer_problem(dom, L, mat, args, petsc, lambda t: theta, N_s)
    if local is not None:
        start_flowing(pb, local)
    else:
        rest = min(theta, cf.incline_stability_deg(mat, strict=False) - 0.01)
        start_at_rest(pb, mat, args, rest, N_s, args.kick)
    history = exports.LayerReadings(pb, L, lambda t: theta)
    history(pb)
    fields = exports.FieldsOverTime(out, f"fields{label}", DynamicFields(pb).update, args.write_every)

    def on_step(p):
        history(p)
        fields(p)

    res = run(pb, args.time, 1e-6, on_step=on_step)
    fields.close(pb.t)
    prof = exports.layer_profiles(pb, 0.1237 * L)
    fit = exports.shear_rate_scaling(prof, mat.required("d"), mat.rho_g)
    last, first = history.rows[-1], history.rows[0]
    row = {"theta_deg": theta, "h": h, "outcome": outcome(history, fit, args.flowing), "status": res.status}
    if res.status == "diverged":  # the state the solver stopped in is kept apart
        row |= {"outcome": "diverged", "state_when_stopped": row["outcome"]}
    row |= {k: last[k] for k in ("t", "u_surface", "u_mean", "Fr", "T_g", "rho")}
    row |= {"thickness_end": last["h"], "mass_change": last["mass"] / first["mass"] - 1}
    row |= {"bagnold_beta": fit["beta"], "rate_spread": fit["rate_spread"]}
    row["density_range"] = float(np.ptp(prof["rho"][fit["interior"]]))
    row |= {"steps": res.steps, "seconds": res.seconds, "surface_load_Pa": N_s, "note": note}
    row["message"] = res.message
    if local is not None:
        k = len(local.depth) // 2
        row |= {"local_u_surface": float(local.velocity[0]), "local_Fr": local_froude(local, theta)}
        row["local_bagnold_beta"] = float(np.polyfit(np.log(local.N[1:]), np.log(local.shear_rate[1:]), 1)[0])
        state = (local.u[k], local.rho[k], local.T_g[k], local.shear_rate[k])
        row["growth_rate_2h"] = shear_layer_growth(mat, *state, 2 * h)  # mid-depth, wavelength 2 h
    return {"row": row, "profile": prof, "fit": fit, "history": history, "local": local, "problem": pb}


def local_froude(local: cf.LayerFlow, theta: float) -> float:
    """u_mean / sqrt(g h cos theta) of the local rheology's steady layer."""
    h = float(local.depth[-1])
    u_mean = float(np.trapezoid(local.velocity, local.depth)) / h
    return u_mean / math.sqrt(G * h * math.cos(math.radians(theta)))


def ramp(theta0: float, theta1: float, rate: float):
    """theta(t) from theta0 to theta1 at rate deg/s, then held at theta1."""
    t1 = abs(theta1 - theta0) / rate
    return lambda t: theta0 + (theta1 - theta0) * min(t / t1, 1.0)


def run_start(mat, args, petsc) -> dict:
    """A layer at rest (built in one go at --tilt-from, T_g = 0) tilted up at --tilt-rate
    without inertia (no elastic waves: it is static while a static state exists): the angle
    where its surface passes --flowing, against closed_forms.layer_start_deg."""
    h = args.thicknesses[0]
    dom, L = layer_domain(h, args)
    top = cf.layer_start_deg(mat, args.rho0) + 0.5
    angle = ramp(args.tilt_from, top, args.tilt_rate)
    N_s = surface_load(mat, args, args.tilt_from)
    pb = layer_problem(dom, L, mat, args, petsc, angle, N_s, inertia=False)
    start_at_rest(pb, mat, args, args.tilt_from, N_s, 0.0)
    history = exports.LayerReadings(pb, L, angle)
    history(pb)
    res = run(
        pb,
        (top - args.tilt_from) / args.tilt_rate,
        1e-3,
        on_step=lambda p: history(p)["u_surface"] > args.flowing,
    )
    last = history.rows[-1]
    row = {"status": res.status, "message": res.message, "start_angle_deg": last["theta_deg"]}
    row["started"] = res.status == "stopped"
    row |= {
        "closed_form_deg": cf.layer_start_deg(mat, args.rho0),
        "yield_angle_deg": cf.incline_stability_deg(mat, strict=False),
    }
    row |= {"steps": res.steps, "seconds": res.seconds}
    return {"row": row, "history": history}


def run_stop(mat, args, petsc, out) -> dict:
    """The local rheology's steady flow at --top tilted back at --tilt-rate (with inertia) to
    --tilt-from and held there for --hold: where and when the surface slows below --flowing."""
    h = args.thicknesses[0]
    dom, L = layer_domain(h, args)
    angle = ramp(args.top, args.tilt_from, args.tilt_rate)
    N_s = surface_load(mat, args, args.top)
    pb = layer_problem(dom, L, mat, args, petsc, angle, N_s)
    start_flowing(pb, cf.local_layer_flow(mat, args.top, h, N_s, n=LOCAL_DEPTHS))
    history = exports.LayerReadings(pb, L, angle)
    history(pb)
    fields = exports.FieldsOverTime(out, "fields_stop", DynamicFields(pb).update, args.write_every)

    def on_step(p):
        fields(p)
        return history(p)["u_surface"] < args.flowing

    res = run(pb, (args.top - args.tilt_from) / args.tilt_rate + args.hold, 1e-6, on_step=on_step)
    fields.close(pb.t)
    rows = history.rows
    row = {"status": res.status, "message": res.message, "stopped": res.status == "stopped", "t": pb.t}
    row |= {"stop_angle_deg": rows[-1]["theta_deg"] if res.status == "stopped" else None}
    row |= {"u_surface_end": rows[-1]["u_surface"], "mass_change": rows[-1]["mass"] / rows[0]["mass"] - 1}
    half = [r["t"] for r in rows if r["u_surface"] < 0.5 * rows[0]["u_surface"]]
    row |= {"half_speed_time": half[0] if half else None, "steps": res.steps, "seconds": res.seconds}
    return {"row": row, "history": history, "profile": exports.layer_profiles(pb, 0.1237 * L), "problem": pb}


def main(args, petsc, out):
    mat = scene.material_from_args(args)
    mat.require("transport", "d")
    scene.require_density(mat, args.rho0, "--rho0")
    scene.require_positive(args, "time", "tilt_rate", "flowing", "surface_load", "hold")
    scene.require(args.ny >= 2, f"--ny must be >= 2, got {args.ny}")
    scene.require(args.temperature == "diffusive", "incline_flow needs --temperature diffusive")
    for a in args.angles + [args.tilt_from, args.top]:
        scene.require(0 < a < 60, f"slope angles must lie in (0, 60) deg, got {a}")
    for h in args.thicknesses:
        scene.require(h > 0 and math.isfinite(h), f"--thicknesses must be > 0 m, got {h}")
    phi_S = cf.incline_stability_deg(mat, strict=False)
    results = {"jamming_angle_deg": repose_angle_deg(mat), "yield_angle_deg": phi_S}
    results["start_angle_closed_form_deg"] = cf.layer_start_deg(mat, args.rho0)

    if args.mode == "tilt":
        scene.require(
            args.tilt_from < phi_S, f"--tilt-from ({args.tilt_from}) must lie below {phi_S:.3f} deg"
        )
        up, down = run_start(mat, args, petsc), run_stop(mat, args, petsc, out)
        a, b = up["row"], down["row"]
        scene.say(
            args,
            f"tilted up: starts at {a['start_angle_deg']:.4f} deg (closed form {a['closed_form_deg']:.4f})",
        )
        scene.say(args, f"tilted back: {'stops at' if b['stopped'] else 'still flowing at'} {b['t']:.4g} s")
        up["history"].write(out, "history_up.csv")
        down["history"].write(out, "history_down.csv")
        exports.write_table(out, "profiles.csv", down["profile"])
        out.png("incline_flow.png", lambda path: incline_flow_png(path, [], up["history"], down["history"]))
        results |= {"start": a, "stop": b}
        mesh = {**layer_domain(args.thicknesses[0], args)[0].describe(), "dofs": down["problem"].num_dofs()}
        status = "ok" if a["started"] and b["status"] != "diverged" else "diverged"
        return status, {"parameters": mat.as_dict(), "mesh": mesh, "results": results}

    runs, status = [], "ok"
    for h in args.thicknesses:
        for theta in args.angles:
            r = run_steady(
                mat,
                args,
                petsc,
                out,
                theta,
                h,
                f"_{len(runs)}" if len(args.angles) * len(args.thicknesses) > 1 else "",
            )
            runs.append(r)
            s = r["row"]
            scene.say(
                args,
                f"h {h:g} m, theta {theta:g} deg: {s['outcome']} at t = {s['t']:.4g} s ({s['status']}), "
                f"u_surface {s['u_surface']:.4g} m/s, Fr {s['Fr']:.4g}, "
                f"shear-rate spread {s['rate_spread']:.3g}",
            )
            status = "diverged" if s["status"] == "diverged" else status
    # what the local rheology allows: flow above the jamming angle, below atan(mu_max(N)) at the surface
    N_s = surface_load(mat, args, max(args.angles))
    N_b = N_s + args.rho0 * G * math.cos(math.radians(max(args.angles))) * max(args.thicknesses)
    results["steepest_local_flow_deg"] = steepest(mat, N_s, N_b)
    results["runs"] = [r["row"] for r in runs]
    exports.write_table(
        out,
        "runs.csv",
        {
            k: [r["row"][k] for r in runs]
            for k in ("theta_deg", "h", "outcome", "u_surface", "Fr", "rate_spread", "t")
        },
    )
    exports.write_table(out, "profiles.csv", runs[-1]["profile"])
    runs[-1]["history"].write(out, "history.csv")
    lines = [(results["jamming_angle_deg"], "k", "jamming angle (local)")]
    lines += [(results["start_angle_closed_form_deg"], "r", "a layer at rest starts")]
    lines += [(results["steepest_local_flow_deg"], "g", "steepest local steady flow")]
    out.png("incline_flow.png", lambda path: incline_flow_png(path, runs, phase_lines=lines))
    mesh = {**layer_domain(args.thicknesses[-1], args)[0].describe(), "dofs": runs[-1]["problem"].num_dofs()}
    return status, {"parameters": mat.as_dict(), "mesh": mesh, "results": results}


if __name__ == "__main__":
    sys.exit(scene.run("incline_flow", main, arguments()))
