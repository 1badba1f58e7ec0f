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
from collections.abc import Callable

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.calibration.targets import left_layer_stability_deg, repose_angle_deg
from gsh_fem.constants import G
from gsh_fem.dynamic import inclined_layer as il
from gsh_fem.dynamic.fields import DynamicFields, contact_extremes, yield_ratio
from gsh_fem.dynamic.stepping import run
from gsh_fem.homogeneous.waves import shear_layer_growth
from gsh_fem.io import exports, scene
from gsh_fem.io.plots import incline_flow_png
from gsh_fem.material import closed_forms as cf

LOCALIZED = 3.0  # largest / smallest shear rate inside a localized layer (the local state: 1.1-1.3)
LOCAL_DEPTHS = 21  # depths of the local rheology's steady layer (linear in between)
SETTLE_TIME = 1e-2  # s: the one-go layer settles over this (its T_g: 5e-12 / 4e-10 /s held / natural, 5 mm)
# a run ends where the density falls below RHO_BAR_MARGIN rho_bar somewhere: the end of GSH's
# dense branch (no elastic or seismic stress below rho_bar), where the solver is lost
RHO_BAR_MARGIN = 1.005


def at_rho_bar(pb, mat) -> bool:
    """Has the layer dilated to (RHO_BAR_MARGIN x) rho_bar anywhere?"""
    return pb.field_range(2)[0] < RHO_BAR_MARGIN * mat.rho_bar


def arguments():
    p = scene.dynamic_parser(__doc__.split("\n")[0])
    p.add_argument(
        "--mode",
        default="steady",
        choices=("steady", "tilt", "stop"),
        help="steady layers; tilt: start (tilted up from rest) and stop (tilted back); stop: only the latter",
    )
    p.add_argument("--dim", type=int, default=2, choices=(2, 3))
    p.add_argument("--angles", type=scene.float_list, default=[22.9], help="steady: slopes, deg")
    p.add_argument("--thicknesses", type=scene.float_list, default=[0.01], help="layer thicknesses h, m")
    p.add_argument(
        "--ny",
        type=int,
        default=None,
        help="cells across the layer (default 16; tilt mode 8: on 16 the flow tilted back reaches rho_bar)",
    )
    p.add_argument("--surface-load", type=float, default=2.0, help="weight on the surface, grain diameters")
    p.add_argument("--start", default="local", choices=("local", "rest"), help="steady: initial state")
    p.add_argument("--rho0", type=float, default=1400.0, help="density of a layer at rest, kg/m^3")
    p.add_argument("--kick", type=float, default=30.0, help="a start from rest: its T_g, 1/s")
    p.add_argument("--time", type=float, default=1.0, help="steady: duration of each run, s")
    p.add_argument("--base-T", default="adiabatic", choices=il.WALLS, help="T_g condition at the base")
    p.add_argument("--surface-T", default="adiabatic", choices=il.WALLS, help="T_g at the surface")
    p.add_argument(
        "--wall-length",
        type=float,
        default=1.0,
        help="absorbing walls: T_g + l dT_g/dn = 0, l in grain diameters",
    )
    p.add_argument("--tilt-from", type=float, default=22.5, help="tilt: the resting layer's angle, deg")
    p.add_argument("--top", type=float, default=23.1, help="tilt: the flowing layer's angle, deg")
    p.add_argument("--tilt-rate", type=float, default=0.5, help="tilt: deg/s")
    p.add_argument("--hold", type=float, default=60.0, help="tilt: longest time held at --tilt-from, s")
    p.add_argument(
        "--rest", type=float, default=5.0, help="tilt: time a stopped layer rests before it is tilted up, s"
    )
    p.add_argument("--flowing", type=float, default=1e-3, help="surface speed that counts as flow, m/s")
    p.add_argument(
        "--gradient-walls",
        default="held",
        choices=("held", "natural"),
        help="with --strain-gradient: base and surface hold the normal gradients of u and rho of the "
        "starting layer (steady mode), of the layer at rest at the slope's angle (tilt mode, built "
        "in one go) or of the local steady layer at the slope's angle (a flow tilted back and up "
        "again), or none (natural: they flatten u and rho over l_g; the layer built by the dynamics "
        "always, as it was filled)",
    )
    return p


def gradient_walls(args, profile: Callable[[], il.Profile]) -> tuple:
    """The base's and surface's double tractions of the gradient energies (``il.held_gradients``
    of ``profile()``, built only if held), or none (the natural condition, or no gradient
    energies)."""
    if args.strain_gradient and args.gradient_walls == "held":
        return il.held_gradients(profile())
    return ()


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


def layer_of(args, h: float) -> il.Layer:
    return il.Layer(
        h, args.ny, args.dim, args.rho0, args.surface_load, args.base_T, args.surface_T, args.wall_length
    )


def options(args, petsc, inertia: bool = True):
    return scene.dynamic_options_from_args(args, petsc, inertia=inertia, lagrangian=True, frame_axes=(1,))


def run_steady(mat, args, petsc, out, theta: float, h: float, label: str) -> dict:
    """One angle and thickness: from the local rheology's steady state (or from rest) on."""
    layer = layer_of(args, h)
    dom, L = layer.domain(), layer.period
    N_s = layer.surface_load(mat, theta)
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
    rest = min(theta, cf.incline_stability_deg(mat, strict=False) - 0.01)
    walls = gradient_walls(
        args,
        lambda: il.flowing_profile(local) if local is not None else il.rest_profile(mat, layer, rest, N_s),
    )
    pb = layer.problem(dom, mat, lambda t: theta, options(args, petsc), N_s, gradient_walls=walls)
    if local is not None:
        il.start_flowing(pb, local)
    else:
        il.start_at_rest(pb, mat, layer, rest, N_s, args.kick)
    history = exports.LayerReadings(pb, L, lambda t: theta)
    history(pb)
    fields = exports.FieldsOverTime(out, f"fields{label}", DynamicFields(pb).update, args.write_every)

    def on_step(p):
        history(p)
        fields(p)
        return at_rho_bar(p, mat)

    res = run(pb, args.time, 1e-6, on_step=on_step)
    fields.close(pb.t)
    prof = exports.layer_profiles(pb, 0.1237 * L)
    fit = exports.shear_rate_scaling(prof, mat.required("d"), mat.rho_g)
    last, first = history.rows[-1], history.rows[0]
    row = {"theta_deg": theta, "h": h, "outcome": outcome(history, fit, args.flowing), "status": res.status}
    if res.status == "diverged":  # the state the solver stopped in is kept apart
        row |= {"outcome": "diverged", "state_when_stopped": row["outcome"]}
        row["lost_contact_at_y"] = contact_extremes(pb)["at_Delta"][1]
    elif res.status == "stopped":  # dilated to rho_bar: the end of the dense branch
        k = int(np.argmin(prof["rho"]))
        row |= {
            "outcome": "rho_bar",
            "state_when_stopped": row["outcome"],
            "rho_bar_at_y": float(prof["y"][k]),
        }
    row |= {k: last[k] for k in ("t", "u_surface", "u_mean", "Fr", "T_g", "rho")}
    row |= {"thickness_end": last["h"], "mass_change": last["mass"] / first["mass"] - 1}
    row |= {"bagnold_beta": fit["beta"], "rate_spread": fit["rate_spread"]}
    row["density_range"] = float(np.ptp(prof["rho"][fit["interior"]]))
    row |= {"steps": res.steps, "seconds": res.seconds, "surface_load_Pa": N_s, "note": note}
    row["gradient_walls"] = wall_condition(args, walls)
    row["message"] = res.message
    if res.status == "diverged" and row["lost_contact_at_y"] > last["h"] * (1 - 1.5 / args.ny):
        row["message"] += (
            f"; the top row lost contact under {args.surface_load:g} d of surface load: "
            "a larger --surface-load holds it (docs/dynamics.md)"
        )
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


def tilt_up(pb, history, slope: il.Slope, args, top: float, inertial) -> dict:
    """Tilt the layer up from now at --tilt-rate to ``top``, without inertia (no elastic waves)
    while the quasi-static equations have a solution: it starts where its surface passes
    --flowing. Where they lose it (past the static yield surface, or a creep running away:
    without inertia the layer cannot accelerate) the tilt goes on with inertia from the last
    state (``inertial()``: the problem with inertia on the same domain); should that fail, a
    quasi-static loss past the yield surface (Y >= 1 somewhere) is the start (no static state
    left), one below it a failure."""
    t_end = slope.ramp(top, args.tilt_rate, start=pb.t)
    flowing = lambda p, h: h(p)["u_surface"] > args.flowing  # noqa: E731
    res = run(pb, t_end, 1e-3, on_step=lambda p: flowing(p, history))
    row = {"quasi_static_status": res.status, "quasi_static_message": res.message, "Y_max": yield_ratio(pb)}
    row |= {"steps": res.steps, "seconds": res.seconds, "how": "flowing" if res.status == "stopped" else None}
    angle = history.rows[-1]["theta_deg"]
    if res.status == "diverged":  # on with inertia
        row["lost_static_state_deg"] = angle
        fast = inertial()
        fast.continue_from(pb)
        more = exports.LayerReadings(fast, history.period, slope)
        res = run(fast, t_end, 1e-6, on_step=lambda p: flowing(p, more))
        history.rows.extend(more.rows[1:])
        row |= {"steps": row["steps"] + res.steps, "seconds": row["seconds"] + res.seconds}
        if res.status == "stopped":
            row["how"], angle = "flowing, with inertia", history.rows[-1]["theta_deg"]
        elif row["Y_max"] >= 1:
            row["how"] = "no static state"
        pb = fast
    message, last = res.message, history.rows[-1]
    if res.status == "diverged" and at_rho_bar(pb, pb.mat):  # the end of the dense branch
        message = (
            f"the solver stopped at {last['theta_deg']:.4f} deg, the layer creeping at "
            f"{last['u_surface']:.3g} m/s with its basal band at rho_bar ({res.message})"
        )
    row |= {"status": res.status, "message": message, "started": row["how"] is not None, "t": pb.t}
    row |= {"start_angle_deg": angle if row["how"] else None}
    return row | {"u_surface": history.rows[-1]["u_surface"]}


def run_start(mat, args, petsc, how: str) -> dict:
    """A layer at rest at --tilt-from, built in one go (T_g = 0; the static solver's state,
    settled into the discrete equilibrium: ``settle``) or by the dynamics (``il.fill``), tilted
    up without inertia (it is static while a static state exists): the angle where its surface
    passes --flowing, against closed_forms.layer_start_deg (one go)."""
    layer = layer_of(args, args.thicknesses[0])
    slope = il.Slope(args.tilt_from)
    opts = options(args, petsc, inertia=False)
    N_s = layer.surface_load(mat, args.tilt_from)
    built: dict = {}  # how the layer at rest was made
    walls: tuple = ()
    if how == "one-go":
        walls = resting_walls(mat, args, layer, slope, N_s)
        pb = layer.problem(layer.domain(), mat, slope, opts, N_s, gradient_walls=walls)
        il.start_at_rest(pb, mat, layer, args.tilt_from, N_s, 0.0)
        built = settle(pb)
    else:
        pb, res, static = il.fill(layer.domain(), mat, layer, args.tilt_from, opts, slope=slope)
        built = {"filled_static": static, "filled_at_s": pb.t, "filling_steps": res.steps}
        built |= {"filling_seconds": res.seconds, "filled_rho": pb.mean(pb.rho_ufl)}
    history = exports.LayerReadings(pb, layer.period, slope)
    history(pb)
    if not built.get("settled", True):
        return {"row": built | {"status": "diverged", "started": False}, "history": history}
    inertial = lambda: layer.problem(pb.domain, mat, slope, options(args, petsc), N_s, gradient_walls=walls)  # noqa: E731
    built["gradient_walls"] = wall_condition(args, walls)
    row = built | tilt_up(pb, history, slope, args, cf.layer_start_deg(mat, args.rho0) + 8.0, inertial)
    return {"row": row, "history": history}


def settle(pb) -> dict:
    """Let the layer built in one go settle into the discrete equilibrium before the tilt
    (``DynamicProblem.settle`` over SETTLE_TIME): how far it moved, and the T_g it made."""
    u0 = pb.field_array(1).copy()
    rep = pb.settle(SETTLE_TIME)
    row = {"settled": rep.converged, "settle_time_s": SETTLE_TIME, "settle_newton": rep.newton}
    if not rep.converged:
        return row | {"message": f"the layer built in one go did not settle: {rep.reason}"}
    change = pb.comm.allreduce(float(np.abs(pb.field_array(1) - u0).max(initial=0.0)), op=MPI.MAX)
    size = pb.comm.allreduce(float(np.abs(u0).max(initial=0.0)), op=MPI.MAX)
    return row | {"settle_strain_change": change / size, "settle_T_g_max": pb.field_range(3)[1]}


def stop_only(mat, args, petsc, out, results: dict) -> tuple[str, dict]:
    """``--mode stop``: the tilted-back flow of ``run_stop`` alone, without the start tests."""
    down = run_stop(mat, args, petsc, out)
    b = report_stop(args, out, down)
    results["stop"] = b
    mesh = {**down["problem"].domain.describe(), "dofs": down["problem"].num_dofs()}
    ok = b["status"] != "diverged" and (b["restart"] is None or b["restart"]["started"])
    return ("ok" if ok else "diverged"), {"parameters": mat.as_dict(), "mesh": mesh, "results": results}


def report_stop(args, out, down: dict) -> dict:
    """Say how the tilted-back flow ended and write its history, profile and restart; its row."""
    b = down["row"]
    scene.say(args, f"tilted back: {'stops at' if b['stopped'] else 'still flowing at'} {b['t']:.4g} s")
    if b["stopped"]:
        scene.say(args, f"stopped at {b['stop_angle_deg']:.4f} deg")
    elif b["status"] == "diverged" or b["rho_bar_reached"]:
        scene.say(args, b["message"])
    down["history"].write(out, "history_down.csv")
    exports.write_table(out, "profiles.csv", down["profile"])
    if down["restart_history"] is not None:
        down["restart_history"].write(out, "history_restart.csv")
    return b


def wall_condition(args, walls: tuple) -> str | None:
    """What the gradient energies had at base and surface: 'held', 'natural', or None (none)."""
    return ("held" if walls else "natural") if args.strain_gradient else None


def following_walls(mat, args, layer: il.Layer, slope: il.Slope, N_s: float) -> tuple:
    """``gradient_walls`` for a layer whose angle changes: the local steady layers' gradients
    every degree from the jamming angle to the steepest local flow, interpolated at the slope's
    angle (held at the ends: below the jamming angle those of the slowest flow)."""
    if not (args.strain_gradient and args.gradient_walls == "held"):
        return ()
    c_top = math.cos(math.radians(args.top))
    N_at = lambda th: N_s * math.cos(math.radians(th)) / c_top  # noqa: E731  the load follows the slope
    lo = repose_angle_deg(mat) + 0.02
    N_b = N_s + layer.rho0 * G * c_top * layer.h
    hi = steepest(mat, N_s, N_b) - 0.15
    table = []
    for th in list(np.arange(lo, hi, 1.0)) + [hi]:
        try:
            local = cf.local_layer_flow(mat, th, layer.h, N_at(th), n=LOCAL_DEPTHS)
        except ValueError:  # past the steepest flow under the lighter load of a steeper slope
            break
        table.append((th, il.flowing_profile(local)))
    return il.held_gradients_along(slope, table)


def resting_walls(mat, args, layer: il.Layer, slope: il.Slope, N_s: float) -> tuple:
    """``gradient_walls`` for a layer at rest tilted up: the gradients of the layer at rest
    (``il.rest_profile``) every degree from --tilt-from to the yield angle, interpolated at the
    slope's angle (held at the ends)."""
    if not (args.strain_gradient and args.gradient_walls == "held"):
        return ()
    c0 = math.cos(math.radians(args.tilt_from))
    N_at = lambda th: N_s * math.cos(math.radians(th)) / c0  # noqa: E731  the load follows the slope
    hi = cf.incline_stability_deg(mat, strict=False) - 0.01
    if hi <= args.tilt_from:  # at the yield angle already: hold that layer's gradients
        return il.held_gradients(il.rest_profile(mat, layer, args.tilt_from, N_s))
    table = [
        (th, il.rest_profile(mat, layer, th, N_at(th))) for th in [*np.arange(args.tilt_from, hi, 1.0), hi]
    ]
    return il.held_gradients_along(slope, table)


def run_stop(mat, args, petsc, out) -> dict:
    """The local rheology's steady flow at --top tilted back at --tilt-rate (with inertia) to
    --tilt-from and held (at most --hold): where and when its surface slows below --flowing;
    once stopped, left for --rest, then tilted up again: where it restarts, against the
    mesh-free stability of a layer that crept to rest (calibration.targets.left_layer_stability_deg)."""
    layer = layer_of(args, args.thicknesses[0])
    slope = il.Slope(args.top)
    t_back = slope.ramp(args.tilt_from, args.tilt_rate)
    N_s = layer.surface_load(mat, args.top)
    walls = following_walls(mat, args, layer, slope, N_s)
    pb = layer.problem(layer.domain(), mat, slope, options(args, petsc), N_s, gradient_walls=walls)
    il.start_flowing(pb, cf.local_layer_flow(mat, args.top, layer.h, N_s, n=LOCAL_DEPTHS))
    history = exports.LayerReadings(pb, layer.period, slope)
    history(pb)
    fields = exports.FieldsOverTime(out, "fields_stop", DynamicFields(pb).update, args.write_every)

    def on_step(p):
        fields(p)
        return history(p)["u_surface"] < args.flowing or at_rho_bar(p, mat)

    res = run(pb, t_back + args.hold, 1e-6, on_step=on_step)
    rows = history.rows
    dilated = res.status == "stopped" and at_rho_bar(pb, mat)
    stopped = res.status == "stopped" and not dilated
    row = {"status": res.status, "message": res.message, "stopped": stopped, "t": pb.t}
    row["gradient_walls"] = wall_condition(args, walls)
    if dilated:
        row["message"] = (
            f"the layer dilated to rho_bar (the end of the dense branch) at t = {pb.t:.4g} s: the run ends"
        )
    row["rho_bar_reached"] = dilated
    row |= {"stop_angle_deg": rows[-1]["theta_deg"] if stopped else None}
    row |= {"stop_time_after_tilt_s": pb.t - t_back if stopped and pb.t > t_back else None}
    row |= {"u_surface_end": rows[-1]["u_surface"], "mass_change": rows[-1]["mass"] / rows[0]["mass"] - 1}
    half = [r["t"] for r in rows if r["u_surface"] < 0.5 * rows[0]["u_surface"]]
    row |= {"half_speed_time": half[0] if half else None, "steps": res.steps, "seconds": res.seconds}
    profile = exports.layer_profiles(pb, 0.1237 * layer.period)
    fields.close(pb.t)
    out_row = {"row": row, "history": history, "profile": profile, "problem": pb, "restart_history": None}
    row["restart"] = None
    if not stopped:
        return out_row
    # rests, then is tilted up again, now without inertia (a kink in theta(t) would ring the
    # undamped elastic layer: steps of 1e-4 s for the whole tilt)
    qs = layer.problem(pb.domain, mat, slope, options(args, petsc, inertia=False), N_s, gradient_walls=walls)
    qs.continue_from(pb)
    again = exports.LayerReadings(qs, layer.period, slope)
    again(qs)
    res = run(qs, qs.t + args.rest, 1e-3, on_step=lambda p: again(p) is None)  # read, go on
    N_mid = N_s + layer.rho0 * G * math.cos(math.radians(args.tilt_from)) * layer.h / 2
    crept, jammed = (left_layer_stability_deg(mat, N_mid, crept=c) for c in (True, False))
    if res.status == "ok":  # against the mesh-free angles at the mid-depth normal stress
        row["restart"] = tilt_up(
            qs,
            again,
            slope,
            args,
            jammed + 3.0,
            lambda: layer.problem(pb.domain, mat, slope, options(args, petsc), N_s, gradient_walls=walls),
        )
    else:
        row["restart"] = {"status": res.status, "message": res.message, "started": False}
    row["restart"] |= {"rest_s": args.rest, "mesh_free_crept_deg": crept, "mesh_free_jammed_deg": jammed}
    return out_row | {"restart_history": again}


def main(args, petsc, out):
    mat = scene.material_from_args(args)
    mat.require("transport", "d")
    scene.require_density(mat, args.rho0, "--rho0")
    scene.require_positive(
        args, "time", "tilt_rate", "flowing", "surface_load", "hold", "rest", "wall_length"
    )
    if args.ny is None:
        args.ny = 8 if args.mode in ("tilt", "stop") else 16
    scene.require(args.ny >= 2, f"--ny must be >= 2, got {args.ny}")
    scene.require(args.temperature == "diffusive", "incline_flow needs --temperature diffusive")
    for a in args.angles + [args.tilt_from, args.top]:
        scene.require(0 < a < 60, f"slope angles must lie in (0, 60) deg, got {a}")
    d = mat.required("d")
    for h in args.thicknesses:  # a continuum layer of at least one grain
        scene.require(
            math.isfinite(h) and h >= d, f"--thicknesses must be >= one grain diameter d = {d:g} m, got {h}"
        )
    phi_S = cf.incline_stability_deg(mat, strict=False)
    results = {"jamming_angle_deg": repose_angle_deg(mat), "yield_angle_deg": phi_S}
    results["start_angle_closed_form_deg"] = cf.layer_start_deg(mat, args.rho0)

    if args.mode in ("tilt", "stop"):
        scene.require(
            args.tilt_from < phi_S, f"--tilt-from ({args.tilt_from}) must lie below {phi_S:.3f} deg"
        )
    if args.mode == "stop":
        return stop_only(mat, args, petsc, out, results)
    if args.mode == "tilt":
        ups = {how: run_start(mat, args, petsc, how) for how in ("one-go", "filled")}
        down = run_stop(mat, args, petsc, out)
        a, f, b = ups["one-go"]["row"], ups["filled"]["row"], down["row"]
        a["closed_form_deg"] = cf.layer_start_deg(mat, args.rho0)
        for what, r in (
            ("built in one go", a),
            ("built by the dynamics", f),
            ("stopped by a flow", b["restart"]),
        ):
            if r is not None:
                at = f"{r['start_angle_deg']:.4f} deg" if r["started"] else f"not ({r['message']})"
                if r.get("lost_static_state_deg") is not None:
                    lost = r["lost_static_state_deg"]
                    at += f" ({r['how'] or 'failed'}: the quasi-static state lost at {lost:.4f} deg)"
                scene.say(args, f"tilted up, {what}: starts at {at}")
        report_stop(args, out, down)
        for k, up in ups.items():
            up["history"].write(out, f"history_up_{k}.csv")
        curves = {f"from rest ({k})": up["history"] for k, up in ups.items()}
        if down["restart_history"] is not None:
            curves[f"stopped by a flow, rested {args.rest:g} s"] = down["restart_history"]
        out.png("incline_flow.png", lambda path: incline_flow_png(path, [], curves, down["history"]))
        results |= {"start": a, "start_filled": f, "stop": b}
        mesh = {**down["problem"].domain.describe(), "dofs": down["problem"].num_dofs()}
        ok = a["started"] and f["started"] and b["status"] != "diverged"
        ok = ok and (b["restart"] is None or b["restart"]["started"])
        return ("ok" if ok else "diverged"), {"parameters": mat.as_dict(), "mesh": mesh, "results": results}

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
            if s["status"] == "diverged":
                scene.say(args, s["message"])
            status = "diverged" if s["status"] == "diverged" else status
    # what the local rheology allows: flow above the jamming angle, below atan(mu_max(N)) at the surface
    N_s = layer_of(args, max(args.thicknesses)).surface_load(mat, max(args.angles))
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
    mesh = {**runs[-1]["problem"].domain.describe(), "dofs": runs[-1]["problem"].num_dofs()}
    return status, {"parameters": mat.as_dict(), "mesh": mesh, "results": results}


if __name__ == "__main__":
    sys.exit(scene.run("incline_flow", main, arguments()))
