"""Nonlocal fluidization: a heavy intruder in the annular cell sinks once a remote band agitates.

Held by the elastic stress at rest, it sinks once a remote shear band agitates the grains.

The annular cell of annular_shear.py (axisymmetric with swirl, a lid under ``--normal-stress``)
under gravity along the axis, with an intruder: a ring of grains whose weight is
``1 + --excess`` times that of the packing around it (heavier grains at the same packing), its
section a disc of radius ``--intruder-radius`` at (``--intruder-r``, ``--intruder-z``). Gravity
and the excess weight are ramped up over ``--ramp-time``; each run lasts ``--turns`` of the inner
cylinder (``--time-at-rest`` without rotation). Without rotation
(``--rotation-rate 0``) nothing agitates the grains (T_g starts at 0): the intruder is held by
the elastic stress. With the inner cylinder turning, its shear band heats the grains and T_g
diffuses outwards (the creep tail): the elastic stress that holds the intruder relaxes at the
rate lambda T_g and the intruder sinks ("Nonlocal Fluidization": a viscosity of order 1/T_g).
``--stratification S`` makes the packing heavier downwards, its weight 1 + S (H/2 - z)/H
times rho g, while the intruder keeps its own, ``1 + --excess``: it is heavier than the grains
around it above the level z_n = H/2 - excess H/S and lighter below, so it sinks above z_n, rises
below, and would stop there, where the buoyancy balances (the mesh is fixed: the intruder is
not carried along, its speed is read where it is put, ``--intruder-z``). ``--rigid``: the
intruder is a rigid ring (``conditions.inclusion``, the penalty ``--rigid-viscosity``), not
grains.
Read off: the intruder's sinking speed relative to the grains beside it at the same height,
T_g at the intruder, the torque. Results: history.csv, intruder.png, fields.xdmf,
summary.json. Docs: docs/dynamics.md, "Nonlocal fluidization (intruder.py)".

    mpirun -n 2 python problems/intruder.py [--rotation-rate 0.1] [--excess 1] [--rates 0,0.1,1]
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from gsh_fem.conditions.boundary import Support, Traction
from gsh_fem.conditions.inclusion import RigidInclusion
from gsh_fem.constants import G
from gsh_fem.dynamic.fields import DynamicFields
from gsh_fem.dynamic.problem import DynamicProblem, isotropic_state
from gsh_fem.dynamic.stepping import run
from gsh_fem.io import exports, scene
from gsh_fem.io.plots import lines_png
from gsh_fem.material import law
from gsh_fem.meshes.annulus import annulus


def arguments():
    p = scene.dynamic_parser(__doc__.split("\n")[0])
    p.add_argument("--inner-radius", type=scene.positive_float, default=0.06, help="R_i, m")
    p.add_argument("--gap", type=scene.positive_float, default=0.02, help="R_o - R_i, m")
    p.add_argument("--height", type=scene.positive_float, default=0.01, help="H of the section, m")
    p.add_argument("--normal-stress", type=scene.positive_float, default=1e4, help="on the lid, Pa")
    p.add_argument("--rho0", type=float, default=1500.0, help="initial density, kg/m^3")
    p.add_argument(
        "--rotation-rate", type=float, default=0.1, help="omega of the inner cylinder, rad/s (0: none)"
    )
    p.add_argument("--rates", type=scene.float_list, default=None, help="a sweep of rotation rates, rad/s")
    p.add_argument("--intruder-r", type=float, default=None, help="r of its centre, m (default mid-gap)")
    p.add_argument("--intruder-z", type=float, default=None, help="z of its centre, m (default H/2)")
    p.add_argument("--intruder-radius", type=scene.positive_float, default=0.0015, help="m")
    p.add_argument("--excess", type=float, default=1.0, help="its excess weight over the packing's, relative")
    p.add_argument(
        "--stratification",
        type=float,
        default=0.0,
        help="S: the packing's weight is 1 + S (H/2 - z)/H times rho g (heavier below for S > 0)",
    )
    p.add_argument(
        "--rigid", action="store_true", help="a rigid inclusion (a penalty on its strain rate), not grains"
    )
    p.add_argument(
        "--rigid-viscosity", type=scene.positive_float, default=1e10, help="the rigid penalty eta, Pa s"
    )
    p.add_argument("--turns", type=scene.positive_float, default=0.008, help="rotation of each run, turns")
    p.add_argument("--time-at-rest", type=scene.positive_float, default=0.5, help="duration at omega 0, s")
    p.add_argument("--ramp-time", type=scene.positive_float, default=0.01, help="gravity's ramp, s")
    p.add_argument("--nr", type=int, default=20, help="cells across the gap")
    p.add_argument("--start-T-g", type=float, default=1e-4, help="T_g at the start, 1/s")
    return p


def check(args) -> tuple[float, float]:
    """The intruder's centre, checked to lie with its whole disc inside the section."""
    Ri, Ro, H, a = args.inner_radius, args.inner_radius + args.gap, args.height, args.intruder_radius
    r0 = args.intruder_r if args.intruder_r is not None else Ri + args.gap / 2
    z0 = args.intruder_z if args.intruder_z is not None else H / 2
    inside = Ri < r0 - a and r0 + a < Ro and 0 < z0 - 2 * a and z0 + 2 * a < H
    scene.require(
        inside,
        f"the intruder (centre r = {r0:g}, z = {z0:g} m, radius {a:g} m) must lie inside the section "
        f"r in ({Ri:g}, {Ro:g}), z in (0, {H:g}) m, with two radii of grains above and below it",
    )
    scene.require(args.excess > -1, f"--excess must be > -1 (a weight >= 0), got {args.excess}")
    scene.require(
        abs(args.stratification) < 2,
        f"--stratification must lie in (-2, 2) (a packing weight > 0 everywhere), got {args.stratification}",
    )
    return r0, z0


def run_once(
    dom, mat, args, petsc, out, omega: float, excess: float | None, centre: tuple[float, float], label: str
):
    """One run at the rotation rate omega with an intruder ``excess`` heavier than the packing:
    (problem, history, run result)."""
    (r0, z0), a, p, Ri = centre, args.intruder_radius, args.normal_stress, args.inner_radius
    inside = lambda x: (x[0] - r0) ** 2 + (x[1] - z0) ** 2 < a**2  # noqa: E731
    ramp = lambda t: min(1.0, t / args.ramp_time)  # noqa: E731
    S, H = args.stratification, args.height
    packing = lambda x: 1.0 + S * (H / 2 - x[1]) / H  # noqa: E731  (times the ramped gravity)
    if excess is None:  # neutral: the intruder is the packing around it
        weight = packing
    else:
        weight = lambda x: np.where(inside(x), 1.0 + excess, packing(x))  # noqa: E731
    # T_g at the start: that of a band 10 d wide at the inner wall (as annular_shear.py), decaying
    # into the gap over the creep length of the default material at 10 kPa (~3 mm), not below
    # --start-T-g (a cold band under a suddenly turning wall runs away within milliseconds)
    d = mat.required("d")
    T_band = float(law.stationary_T_g(args.rho0, abs(omega) * Ri / (10 * d) / math.sqrt(2), 0.0, mat))
    r = np.linspace(Ri, Ri + args.gap, 8 * args.nr + 1)
    T_start = np.maximum(T_band * np.exp(-(r - Ri) / 0.003), args.start_T_g)
    T0 = float(T_start[0])
    walls = [Support("inner", (0, 2), (0.0, omega * Ri)), Support("outer", (0, 2))]
    opts = scene.dynamic_options_from_args(args, petsc, lagrangian=False, swirl=True)
    state = isotropic_state(mat, args.rho0, p, T0)
    gravity = (0.0, lambda t: -G * ramp(t))
    lid = [Traction("top", pressure=p)]
    rigid = RigidInclusion(inside, args.rigid_viscosity) if args.rigid else None
    supports = [*walls, Support("bottom", (1,))]
    pb = DynamicProblem(
        dom, mat, state, supports, lid, gravity=gravity, options=opts, weight=weight, rigid=rigid
    )
    pb.set_profiles(0, r, T_g=T_start)

    # what is read: the intruder's mean vertical speed against that of the grains above and
    # below it on its axis (2 radii from its centre: the background, which compacts or dilates)
    Q = fem.functionspace(dom.mesh, ("DG", 0))
    intr = fem.Function(Q)
    intr.interpolate(lambda x: inside(x).astype(float))
    v_z, T = pb.z.sub(0).sub(1), pb.T_ufl
    forms = {"v_z": v_z * intr, "T_g": (T + 0 * v_z) * intr, "one": intr + 0 * v_z}
    beside = exports.Profile(dom.mesh, [z0 - 2 * a, z0 + 2 * a], 1, [r0])

    def read(q: DynamicProblem) -> dict[str, float]:
        m = {k: q.observe.integral(f) for k, f in forms.items()}
        v_background = float(np.mean(beside(q.velocity())[:, 1]))
        return {
            "t": q.t,
            "intruder_v_z": m["v_z"] / m["one"],
            "sinking_speed": v_background - m["v_z"] / m["one"],  # > 0: it goes down relative to the grains
            "background_v_z": v_background,
            "T_g_intruder": m["T_g"] / m["one"],
            "torque": q.reaction("inner")[2] * Ri,
        }

    history = exports.History(read)
    history(pb)
    fields = exports.FieldsOverTime(
        out, f"fields{label}", DynamicFields(pb).update, args.write_every if excess is not None else 0
    )

    def on_step(q: DynamicProblem) -> None:
        history(q)
        fields(q)

    t_end = args.turns * 2 * math.pi / abs(omega) if omega else args.time_at_rest
    res = run(pb, t_end, 1e-5 * t_end, on_step=on_step)
    fields.close(pb.t)
    return pb, history, res


def mesh_excess(dom, heavy: DynamicProblem, neutral: DynamicProblem, centre, a: float) -> float:
    """The intruder's excess weight over the packing's as the mesh holds it (cell by cell, at
    the cells' midpoints), over the volume of the exact ring: the local excess of the runs."""
    form = fem.form((heavy.weight_factor - neutral.weight_factor) * dom.dx())
    total = dom.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)
    return float(total / (2 * math.pi * centre[0] * math.pi * a**2))


def main(args, petsc, out):
    mat = scene.dynamic_material(args, args.rho0)
    centre = check(args)
    rates = args.rates or [args.rotation_rate]
    S, H, z0 = args.stratification, args.height, centre[1]
    local_excess = args.excess - S * (H / 2 - z0) / H  # over the packing at its height
    neutral_level = H / 2 - args.excess * H / S if S else None  # where it would stop

    # geometry: the gap's (r, z) section
    dom = annulus(MPI.COMM_WORLD, args.inner_radius, args.gap, args.height, args.nr)

    # solve: per rotation rate, the heavy intruder and a neutral one (the same grains, excess 0);
    # the heavy one's speed against the neutral one's at the same times is what its excess
    # weight makes it do (the background flow, the same in both, drops out)
    runs, status, curves = [], "ok", []
    for k, omega in enumerate(rates):
        label = "" if len(rates) == 1 else f"_{k}"
        hp, heavy, res = run_once(dom, mat, args, petsc, out, omega, args.excess, centre, label)
        pb, neutral, res0 = run_once(dom, mat, args, petsc, out, omega, None, centre, f"{label}_neutral")
        excess_cells = mesh_excess(dom, hp, pb, centre, args.intruder_radius)
        h, n = heavy.columns(), neutral.columns()
        t = h["t"][h["t"] <= n["t"][-1]]
        excess_speed = np.interp(t, n["t"], n["intruder_v_z"]) - h["intruder_v_z"][: len(t)]  # > 0: sinks
        late = t > 0.5 * t[-1]
        runs.append(
            {
                "rotation_rate": omega,
                "excess_sinking_speed_late": float(np.mean(excess_speed[late])),
                "excess_sinking_speed_end": float(excess_speed[-1]),
                "neutral_relative_speed_late": float(np.mean(n["sinking_speed"][n["t"] > 0.5 * t[-1]])),
                "background_v_z_late": float(np.mean(n["background_v_z"][n["t"] > 0.5 * t[-1]])),
                "T_g_intruder_end": float(h["T_g_intruder"][-1]),
                "local_excess": local_excess,
                "local_excess_cells": excess_cells,
                "excess_weight_stress": local_excess * args.rho0 * G * args.intruder_radius,
                "t_compared": float(t[-1]),
                **exports.run_block(res),
                "message": res.message,
                "neutral_message": res0.message,
            }
        )
        status = "diverged" if "ok" not in (res.status, res0.status) or res.status != "ok" else status
        curves.append((omega, t, excess_speed))
        heavy.write(out, f"history{label}.csv")
        neutral.write(out, f"history{label}_neutral.csv")
        r = runs[-1]
        scene.say(
            args,
            f"omega {omega:g} rad/s: excess weight sinks it at {r['excess_sinking_speed_late']:.4g} m/s "
            f"(T_g there {r['T_g_intruder_end']:.3g} /s)",
        )

    def picture(path):
        lines = [(t, v, "-", {"label": f"omega {w:g} rad/s"}) for w, t, v in curves]
        panel = {"lines": lines, "xlabel": "t (s)", "ylabel": "sinking speed from the excess weight (m/s)"}
        lines_png(path, [panel | {"legend": 8, "grid": True}], "GSH intruder in the annular cell", (6.5, 4.5))

    out.png("intruder.png", picture)
    mesh = {**dom.describe(), "dofs": pb.num_dofs()}
    levels = {"intruder_z": z0, "local_excess": local_excess, "neutral_level_z": neutral_level}
    return status, {"parameters": mat.as_dict(), "mesh": mesh, "results": {"runs": runs, **levels}}


if __name__ == "__main__":
    sys.exit(scene.run("intruder", main, arguments()))
