"""Granular flow down a rough incline (FEM, GSH dynamics with inertia): steady flows, starting, stopping.

A layer of thickness h on a rough plane tilted by theta, periodic along the slope, its mesh
following the layer's dilation normal to the plane; the free surface carries the weight of a thin
layer of grains (``--surface-load``: GSH has no steady shear at zero pressure). ``--mode steady``
runs each of ``--angles`` from the steady state of the local rheology (or, ``--start rest``,
from the elastic layer at rest agitated to ``--kick``) to its own steady state; ``--mode tilt``
tilts a layer at rest up by ``--tilt-rate`` to ``--top`` degrees, then back: where it starts to
flow and where it stops. Results: history.csv, profiles.csv, incline_flow.png, fields.xdmf,
summary.json. Physics and options: docs/dynamics.md, "Flow down an incline".

    mpirun -n 2 python problems/incline_flow.py [--mode steady|tilt] [--angles 22.9,23.1] [--h 0.01]
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from gsh_fem.calibration.targets import repose_angle_deg
from gsh_fem.conditions.boundary import HeldTemperature, Support, Traction
from gsh_fem.conditions.constraints import Periodic
from gsh_fem.constants import G
from gsh_fem.dynamic.fields import DynamicFields
from gsh_fem.dynamic.problem import DynamicProblem, UniformState
from gsh_fem.dynamic.stepping import run
from gsh_fem.fem.domain import box
from gsh_fem.io import exports, scene
from gsh_fem.io.plots import lines_png
from gsh_fem.material import closed_forms as cf
from gsh_fem.material.parameters import Material

LOCALIZED = 3.0  # largest/smallest shear rate inside the layer of a localized flow
WALLS = ("adiabatic", "cold")  # T_g at the base / the surface: no flux, or held at zero


def arguments():
    p = scene.dynamic_parser(__doc__.split("\n")[0])
    p.add_argument("--mode", default="steady", choices=("steady", "tilt"))
    p.add_argument("--angles", type=scene.float_list, default=[22.9, 23.1], help="steady: slopes, deg")
    p.add_argument("--h", type=float, default=0.01, help="layer thickness, m")
    p.add_argument("--ny", type=int, default=16, help="cells across the layer")
    p.add_argument("--surface-load", type=float, default=2.0, help="weight on the surface, grain diameters")
    p.add_argument("--start", default="local", choices=("local", "rest"), help="steady: initial state")
    p.add_argument("--rho0", type=float, default=1400.0, help="density of a layer at rest, kg/m^3")
    p.add_argument("--kick", type=float, default=30.0, help="start rest: initial T_g, 1/s")
    p.add_argument("--time", type=float, default=1.0, help="steady: longest run per angle, s")
    p.add_argument("--steady-tol", type=float, default=1e-4, help="steady: relative change per 0.1 t")
    p.add_argument("--base-T", default="adiabatic", choices=WALLS, help="T_g condition at the base")
    p.add_argument("--surface-T", default="adiabatic", choices=WALLS, help="T_g condition at the surface")
    p.add_argument("--tilt-from", type=float, default=22.0, help="tilt: first angle, deg")
    p.add_argument("--top", type=float, default=24.0, help="tilt: largest angle, deg")
    p.add_argument("--tilt-rate", type=float, default=0.5, help="tilt: deg/s")
    p.add_argument("--flowing", type=float, default=1e-3, help="surface speed that counts as flow, m/s")
    return p


def gravity(theta: float) -> tuple[float, float]:
    """(g_x, g_y): x downhill along the plane, y normal to it."""
    return G * math.sin(math.radians(theta)), -G * math.cos(math.radians(theta))


def layer_problem(dom, mat: Material, args, petsc, theta, surface_N: float) -> DynamicProblem:
    """The layer on the rough plane; ``theta`` a number or a function of time (deg)."""
    angle = theta if callable(theta) else (lambda t: theta)
    g = [lambda t: gravity(angle(t))[0], lambda t: gravity(angle(t))[1]]
    # the surface load is the weight of grains resting on it: it follows the slope with gravity
    load = surface_N / G / math.cos(math.radians(angle(0.0)))  # mass per area
    top = Traction("top", (lambda t: load * g[0](t), lambda t: load * g[1](t)))
    held = [
        HeldTemperature(b) for b, kind in (("bottom", args.base_T), ("top", args.surface_T)) if kind == "cold"
    ]
    opts = scene.dynamic_options_from_args(args, petsc, inertia=True, lagrangian=True, frame_axes=(1,))
    periodic = Periodic.along(0, dom.bounding_box()[1][0])
    mid = cf.layer_strain_at_rest(mat, args.rho0, 0.0, surface_N + args.rho0 * G * args.h / 2)
    state = UniformState(mid, args.rho0, 0.0)
    return DynamicProblem(
        dom, mat, state, [Support("bottom")], [top], [periodic], g, options=opts, temperatures=held
    )


def start_layered(pb: DynamicProblem, y: np.ndarray, u: np.ndarray, rho, T, v) -> None:
    """Initial fields from profiles against y (strain (n, 3, 3) in the problem's components)."""
    comps = [(0, 0), (1, 1), (2, 2), (0, 1)]
    pb.set_field(1, lambda x: np.array([np.interp(x[1], y, u[:, i, j]) for i, j in comps]))
    pb.set_field(2, lambda x: np.interp(x[1], y, rho))
    pb.set_field(3, lambda x: np.interp(x[1], y, T))
    pb.set_field(0, lambda x: np.vstack([np.interp(x[1], y, v), 0 * x[1]]))


class LayerReadings(exports.History):
    """Per step: the slope, the surface and mean velocity along the slope, the thickness, the
    mean T_g and density, the Froude number u_mean / sqrt(g h cos theta), the mass per area."""

    def __init__(self, pb: DynamicProblem, L: float, angle):
        vx = pb.z.sub(0).sub(0)

        def read(p: DynamicProblem) -> dict[str, float]:
            h = p.comm.allreduce(float(p.domain.mesh.geometry.x[:, 1].max()), op=MPI.MAX)
            u_mean = p.integral(vx) / (L * h)
            fr = u_mean / math.sqrt(G * h * math.cos(math.radians(angle(p.t))))
            row = {"t": p.t, "theta_deg": angle(p.t), "u_surface": p.boundary_integral(vx, "top") / L}
            return row | {
                "u_mean": u_mean,
                "h": h,
                "Fr": fr,
                "T_g": p.mean(p.T_ufl),
                "rho": p.mean(p.rho_ufl),
                "mass": p.mass() / L,
            }

        super().__init__(read)


def steady(history: LayerReadings, tol: float, t_min: float) -> bool:
    """After t_min, the mean velocity changed by less than tol (relative) over the last fifth of
    the run."""
    rows = history.rows
    t = rows[-1]["t"]
    if t < t_min:
        return False
    then = min(rows, key=lambda r: abs(r["t"] - 0.8 * t))
    u = rows[-1]["u_mean"]
    return abs(u - then["u_mean"]) <= tol * max(abs(u), 1e-9)


def local_stability(mat: Material, local: cf.LayerFlow, h: float) -> dict:
    """Growth rates of plane waves normal to the plane (wavelength 2 h, and quasi-static) about
    the local steady state at mid-depth (homogeneous/waves.py): > 0 means the steady layer
    cannot persist."""
    from gsh_fem.homogeneous import waves

    k = len(local.depth) // 2
    v = cf.rate_tensor("simple_shear", float(local.shear_rate[k]))
    q = np.array([0.0, math.pi / h, 0.0])
    args = (mat, local.u[k], float(local.rho[k]), float(local.T_g[k]), q)
    s = float(waves.modes(*args, rate=v)[0].real)
    s_qs = float(waves.modes(*args, rate=v, inertia=False)[0].real)
    return {"growth_rate_2h": s, "growth_rate_quasi_static": s_qs, "shear_rate": float(local.shear_rate[k])}


def profiles(pb: DynamicProblem, L: float) -> dict[str, np.ndarray]:
    """v_x, rho, T_g, sigma_xy, sigma_yy against y across the layer as it is now, at the middle
    of each row of cells (off the facets, where DG fields jump: the same values on any number
    of ranks)."""
    ys = np.sort(np.concatenate(pb.comm.allgather(pb.domain.mesh.geometry.x[:, 1])))
    levels = ys[np.r_[True, np.diff(ys) > 1e-3 * (ys[-1] - ys[0]) / len(ys)]]  # rows of nodes
    y = 0.5 * (levels[1:] + levels[:-1])
    across = exports.Profile(pb.domain.mesh, y, 1, [L / 8])
    out = {"y": y, "v_x": across(pb.z.sub(0).collapse())[:, 0]}
    out |= {"rho": across(pb.z.sub(2).collapse()), "T_g": across(pb.z.sub(3).collapse())}
    Q = fem.functionspace(pb.domain.mesh, ("DG", max(pb.opts.degree - 1, 0)))
    for name, (i, j) in (("sigma_xy", (0, 1)), ("sigma_yy", (1, 1))):
        f = fem.Function(Q)
        f.interpolate(fem.Expression(pb.sigma[i, j], Q.element.interpolation_points))
        out[name] = across(f)
    return out


def bagnold_fit(prof: dict[str, np.ndarray], d: float, rho_g: float, trim: float = 0.15) -> dict:
    """The local shear rate against the normal stress N inside the layer (a fraction ``trim`` of
    the thickness left out at the base and the surface): gamma_dot ~ N^beta (Bagnold: beta =
    1/2, i.e. u ~ h^1.5 - (h - z)^1.5 in depth), the friction mu = -sigma_xy/sigma_yy and the
    inertial number I = gamma_dot d / sqrt(N / rho_g) at each depth."""
    y, v, N = prof["y"], prof["v_x"], prof["sigma_yy"]
    rate = np.gradient(v, y)
    h = y[-1]
    inside = (y > trim * h) & (y < (1 - trim) * h) & (rate > 0) & (N > 0)
    r_in = rate[(y > trim * h) & (y < (1 - trim) * h)]
    spread = float(r_in.max() / max(r_in.min(), 1e-30)) if len(r_in) else None
    mu = -prof["sigma_xy"] / np.where(N > 0, N, np.nan)
    I = rate * d / np.sqrt(np.where(N > 0, N, np.nan) / rho_g)
    beta = float(np.polyfit(np.log(N[inside]), np.log(rate[inside]), 1)[0]) if inside.sum() >= 3 else None
    fit = {"beta": beta, "depth_exponent": None if beta is None else 1 + beta, "rate_spread": spread}
    return fit | {"mu": mu, "I": I, "rate": rate}


def run_steady(dom, mat, args, petsc, out, theta: float, label: str) -> dict:
    """One angle: from the local rheology's steady state (or from rest) to the FEM's own."""
    h, L, d = args.h, dom.bounding_box()[1][0], mat.required("d")
    c = math.cos(math.radians(theta))
    N_s = args.surface_load * d * args.rho0 * G * c
    y = np.linspace(0.0, h, 81)
    note, local = "", None
    if args.start == "local":
        try:
            local = cf.local_layer_flow(mat, theta, h, N_s, n=41)
        except ValueError as e:
            note = f"no steady state of the local rheology ({e}): started from rest"
    pb = layer_problem(dom, mat, args, petsc, theta, N_s)
    if local is not None:  # profiles against depth -> against y (increasing)
        yl = (h - local.depth)[::-1]
        start_layered(pb, yl, local.u[::-1], local.rho[::-1], local.T_g[::-1], local.velocity[::-1])
    else:
        rest = min(theta, cf.incline_stability_deg(mat, strict=False) - 0.01)
        N = N_s + args.rho0 * G * c * (h - y)
        u = np.array([cf.layer_strain_at_rest(mat, args.rho0, rest, n) for n in N])
        start_layered(pb, y, u, np.full_like(y, args.rho0), np.full_like(y, args.kick), 0 * y)
    # a steady state needs a few momentum diffusion times rho h^2 / eta (eta = tau / rate)
    t_min = 0.2 * args.time
    if local is not None:
        eta = float(local.N[-1]) * math.tan(math.radians(theta)) / float(np.mean(local.shear_rate))
        t_min = min(5 * float(np.mean(local.rho)) * h**2 / eta, args.time)
    history = LayerReadings(pb, L, lambda t: theta)
    history(pb)
    fields = exports.FieldsOverTime(out, f"fields{label}", DynamicFields(pb).update, args.write_every)

    def on_step(p):
        history(p)
        fields(p)
        return steady(history, args.steady_tol, t_min)

    res = run(pb, args.time, 1e-6, on_step=on_step)
    fields.close(pb.t)
    prof = profiles(pb, L)
    fit = bagnold_fit(prof, d, mat.rho_g)
    interior = (prof["y"] > 0.15 * prof["y"][-1]) & (prof["y"] < 0.85 * prof["y"][-1])
    last = history.rows[-1]
    is_steady = res.status == "stopped"
    row = {"theta_deg": theta, "steady": is_steady, "status": res.status, "t": pb.t, "steps": res.steps}
    row |= {k: last[k] for k in ("u_surface", "u_mean", "h", "Fr", "T_g", "rho")}
    row |= {"bagnold_beta": fit["beta"], "bagnold_depth_exponent": fit["depth_exponent"]}
    row |= {"rate_spread": fit["rate_spread"], "density_range": float(np.ptp(prof["rho"][interior]))}
    row["mass_change"] = history.rows[-1]["mass"] / history.rows[0]["mass"] - 1
    row |= {"seconds": res.seconds, "note": note, "surface_load_Pa": N_s, "message": res.message}
    # a layer is localized when the shear rate inside it (15-85% of the thickness) varies by more
    # than LOCALIZED (the local steady state's spread is 1.1-1.3)
    row["localized"] = bool(fit["rate_spread"] is not None and fit["rate_spread"] > LOCALIZED)
    if local is not None:
        row["local_u_surface"] = float(local.velocity[0])
        row["u_surface_over_local"] = last["u_surface"] / float(local.velocity[0])
        row["local_bagnold_beta"] = float(np.polyfit(np.log(local.N[1:]), np.log(local.shear_rate[1:]), 1)[0])
        row |= local_stability(mat, local, h)
    return {"row": row, "profile": prof, "fit": fit, "history": history, "local": local, "problem": pb}


def picture(runs: list[dict]) -> list[dict]:
    """Panels: velocity, density and T_g across the layer at the end of each run (the local
    rheology's steady state dashed), and the mean velocity against time."""
    pv, pr, pT, pu = ([] for _ in range(4))
    for r in runs:
        prof, lab = r["profile"], f"{r['row']['theta_deg']:g} deg"
        pv.append((prof["v_x"], prof["y"], "-", {"label": lab}))
        pr.append((prof["rho"], prof["y"], "-", {"label": lab}))
        pT.append((prof["T_g"], prof["y"], "-", {"label": lab}))
        if r["local"] is not None:
            loc = r["local"]
            y = r["profile"]["y"][-1] - loc.depth * r["profile"]["y"][-1] / loc.depth[-1]
            pv.append((loc.velocity, y, "k--", {"label": f"local rheology {lab}"}))
            pr.append((loc.rho, y, "k--", {}))
            pT.append((loc.T_g, y, "k--", {}))
        h = r["history"].columns()
        pu.append((h["t"], h["u_mean"], "-", {"label": lab}))
    y = "height above the plane (m)"
    return [
        {"lines": pv, "xlabel": "v_x (m/s)", "ylabel": y, "legend": 7},
        {"lines": pr, "xlabel": "density (kg/m^3)", "ylabel": y},
        {"lines": pT, "xlabel": "T_g (1/s)", "ylabel": y},
        {"lines": pu, "xlabel": "t (s)", "ylabel": "mean velocity (m/s)", "legend": 7},
    ]


def main(args, petsc, out):
    mat = scene.material_from_args(args)
    mat.require("transport", "d")
    scene.require_density(mat, args.rho0, "--rho0")
    scene.require_positive(args, "h", "time", "tilt_rate", "flowing", "steady_tol")
    scene.require(args.ny >= 2, f"--ny must be >= 2, got {args.ny}")
    scene.require(
        args.surface_load > 0, f"--surface-load must be > 0 grain diameters, got {args.surface_load}"
    )
    scene.require(args.temperature == "diffusive", "incline_flow needs --temperature diffusive")
    for a in args.angles if args.mode == "steady" else (args.tilt_from, args.top):
        scene.require(0 < a < 60, f"slope angles must lie in (0, 60) deg, got {a}")

    # geometry: two cells along the slope (the layer is periodic), ny across
    L = 2 * args.h / args.ny
    dom = box(MPI.COMM_WORLD, [L, args.h], [2, args.ny], name="incline_flow")
    dom.boundaries = {"bottom": dom.boundaries["y0"], "top": dom.boundaries["y1"], **dom.boundaries}

    runs, status = [], "ok"
    for k, theta in enumerate(args.angles):
        r = run_steady(dom, mat, args, petsc, out, theta, "" if len(args.angles) == 1 else f"_{k}")
        runs.append(r)
        s = r["row"]
        scene.say(
            args,
            f"theta {theta:g} deg: {'steady' if s['steady'] else s['status']} at t = {s['t']:.4g} s"
            f"{' (localized)' if s['localized'] else ''}: u_surface {s['u_surface']:.4g} m/s, "
            f"Fr {s['Fr']:.4g}, shear-rate spread {s['rate_spread']:.3g}",
        )
        status = "diverged" if s["status"] == "diverged" else status
    # what the local rheology allows: flow above the jamming angle phi_R, below atan(mu_max(N))
    c = math.cos(math.radians(max(args.angles)))
    N_s = args.surface_load * mat.required("d") * args.rho0 * G * c
    N_b = N_s + args.rho0 * G * c * args.h
    bound = {
        f"{k}_deg": math.degrees(math.atan(cf.largest_steady_friction(mat, n)[0]))
        for k, n in (("surface", N_s), ("base", N_b))
    }
    phi_R = repose_angle_deg(mat)
    results = {"runs": [r["row"] for r in runs], "jamming_angle_deg": phi_R, "steepest_local_flow": bound}
    results["stability_angle_deg"] = cf.incline_stability_deg(mat, strict=False)
    pb = runs[-1]["problem"]
    exports.write_table(out, "profiles.csv", runs[-1]["profile"])
    runs[-1]["history"].write(out, "history.csv")
    out.png("incline_flow.png", lambda path: lines_png(path, picture(runs), figsize=(13, 4)))
    mesh = {**dom.describe(), "dofs": pb.num_dofs()}
    return status, {"parameters": mat.as_dict(), "mesh": mesh, "results": results}


if __name__ == "__main__":
    sys.exit(scene.run("incline_flow", main, arguments()))
