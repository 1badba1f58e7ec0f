"""Annular (Couette) shear cell: grains between a turning inner cylinder and a fixed outer one.

The (r, z) section of the gap, axisymmetric with swirl (a hoop velocity v_theta; GSH dynamics).
The inner cylinder (radius ``--inner-radius``) turns at ``--rotation-rate``, the outer one
(``--gap`` further out) is fixed; both are rough for the hoop velocity (the grains turn with
them; ``--mu-wall``: they slip along the walls, in theta and z, with that Coulomb friction, the
inner wall's speed reached over ``--speed-ramp``) and smooth along the axis; a frictionless
lid carries ``--normal-stress`` on a smooth base, so nothing varies with z. The torque balance
makes the shear stress fall as 1/r^2 across the gap (sigma_rt r^2 = torque / (2 pi H)): the
grains shear in a band at the inner wall and creep beyond it, the creep rate and T_g decaying as
exp(-x/B) ("Creep Motion"). ``--rates`` sweeps rotation rates (torque against rate: rate
independence, then Bagnold). Defaults: Henann & Kamrin's (2013) radii (60 mm, gap 20 mm).
``--gravity``: the grains weigh (g along -z, under the lid), starting at rest in the uniaxial
state of the lid and their weight; the band is then also read at 0.2, 0.5 and 0.8 H
(profiles_z<k>.csv). Quasi-static by default; ``--inertia``: the grains' acceleration with
its centripetal and Coriolis terms (the summary's radial balance says how much of the
centripetal force the walls carry). Results: history.csv, profiles.csv, annular_shear.png,
fields.xdmf, summary.json. Docs: docs/dynamics.md, "The annular shear cell".

    mpirun -n 2 python problems/annular_shear.py [--rotation-rate 0.1] [--rates 0.01,0.1,1]
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from mpi4py import MPI

from gsh_fem.conditions.boundary import FrictionWall, Support, Traction
from gsh_fem.constants import G
from gsh_fem.dynamic.fields import DynamicFields
from gsh_fem.dynamic.problem import DynamicProblem, isotropic_state
from gsh_fem.dynamic.stepping import run
from gsh_fem.io import exports, scene
from gsh_fem.io.plots import annular_png
from gsh_fem.material import closed_forms, law
from gsh_fem.meshes.annulus import annulus


def arguments():
    p = scene.dynamic_parser(__doc__.split("\n")[0])
    p.add_argument("--inner-radius", type=scene.positive_float, default=0.06, help="R_i, m")
    p.add_argument("--gap", type=scene.positive_float, default=0.02, help="R_o - R_i, m")
    p.add_argument("--height", type=scene.positive_float, default=0.002, help="H of the section, m")
    p.add_argument("--rotation-rate", type=float, default=0.1, help="omega of the inner cylinder, rad/s")
    p.add_argument("--rates", type=scene.float_list, default=None, help="a sweep of rotation rates, rad/s")
    p.add_argument("--normal-stress", type=scene.positive_float, default=1e5, help="on the lid, Pa")
    p.add_argument("--gravity", action="store_true", help="the grains weigh (g along -z) under the lid")
    p.add_argument(
        "--gravity-ramp",
        type=float,
        default=0.0,
        help="gravity: weight ramped in over this time, s (0: at rest)",
    )
    p.add_argument("--mu-wall", type=float, default=0.0, help="both walls' Coulomb friction (0: no slip)")
    p.add_argument("--slip-speed", type=float, default=1e-3, help="friction walls: s0 / the wall's speed")
    p.add_argument(
        "--speed-ramp",
        "--friction-ramp",
        dest="speed_ramp",
        type=scene.positive_float,
        default=0.2,
        help="friction walls and --inertia: time to the wall's speed, s",
    )
    p.add_argument(
        "--inertia",
        action="store_true",
        help="the grains' acceleration, with the centripetal one (v_theta^2/r); the wall speeds up",
    )
    p.add_argument("--rho0", type=float, default=1500.0, help="initial density, kg/m^3")
    p.add_argument("--turns", type=scene.positive_float, default=0.05, help="rotation of each run, turns")
    p.add_argument("--nr", type=int, default=40, help="cells across the gap")
    p.add_argument(
        "--start-band", type=scene.positive_float, default=10.0, help="T_g's start, see cell_problem"
    )
    return p


def section(args):
    """The gap's (r, z) section (meshes/annulus.py)."""
    return annulus(MPI.COMM_WORLD, args.inner_radius, args.gap, args.height, args.nr)


def cell_problem(dom, mat, args, petsc, omega: float) -> DynamicProblem:
    """The grains at rest under p, T_g at its stationary value for the shear rate of a band
    ``--start-band`` grain diameters wide at the inner wall; the wall turning at omega from the
    start (with friction walls or inertia: reaching it over ``--speed-ramp``)."""
    Ri, p = args.inner_radius, args.normal_stress
    rate = abs(omega) * Ri / (args.start_band * mat.required("d"))
    T0 = float(law.stationary_T_g(args.rho0, rate / math.sqrt(2), 0.0, mat))
    friction, v_wall, speed_ramp = [], omega * Ri, args.speed_ramp

    def moving(t: float) -> float:  # from rest: a friction wall cannot start at speed, nor
        return v_wall * math.sin(0.5 * math.pi * min(t / speed_ramp, 1.0)) ** 2  # grains with mass

    if args.mu_wall > 0:  # the walls hold v_r; along them the grains slip with Coulomb friction
        walls = [Support("inner", (0,)), Support("outer", (0,))]
        s0 = args.slip_speed * abs(v_wall)
        friction = [
            FrictionWall("inner", args.mu_wall, s0, (0.0, 0.0, moving)),
            FrictionWall("outer", args.mu_wall, s0),
        ]
    else:
        inner = (0.0, moving if args.inertia else v_wall)
        walls = [Support("inner", (0, 2), inner), Support("outer", (0, 2))]
    supports = [*walls, Support("bottom", (1,))]  # a smooth base: v_z = 0
    opts = scene.dynamic_options_from_args(args, petsc, lagrangian=False, swirl=True, inertia=args.inertia)
    lid = [Traction("top", pressure=p)]
    if not args.gravity:
        state = isotropic_state(mat, args.rho0, p, T0)
        return DynamicProblem(dom, mat, state, supports, lid, options=opts, friction=friction)
    # under gravity: at rest in the uniaxial state of the lid and the grains' weight at T0,
    # sigma_zz = p + rho0 g (H - z), sigma_rr = sigma_tt (the walls are smooth along z); with
    # --gravity-ramp isotropic at the lid's pressure, the weight ramped in (the gradient
    # energies' stress of the layered state is not at rest)
    H, ramp = args.height, args.gravity_ramp
    if ramp > 0:
        state = isotropic_state(mat, args.rho0, p, T0)
        weight = (0.0, lambda t: -G * math.sin(0.5 * math.pi * min(t / ramp, 1.0)) ** 2)
        return DynamicProblem(dom, mat, state, supports, lid, gravity=weight, options=opts, friction=friction)
    state = isotropic_state(mat, args.rho0, vertical_stress(args), T0)  # sets the equation scales
    pb = DynamicProblem(dom, mat, state, supports, lid, gravity=(0.0, -G), options=opts, friction=friction)
    z = np.linspace(0.0, H, 8 * dom.info["nz"] + 1)
    N = p + args.rho0 * G * (H - z)
    pb.set_profiles(
        1, z, strain=np.array([closed_forms.uniaxial_strain_at_rest(mat, args.rho0, T0, n) for n in N])
    )
    return pb


def vertical_stress(args) -> float:
    """The lid's pressure, plus under gravity the grains' weight down to mid-height: what the
    wall's shear stress is compared with (``mu_wall``)."""
    return args.normal_stress + (args.rho0 * G * args.height / 2 if args.gravity else 0.0)


LEVELS = (0.2, 0.5, 0.8)  # under gravity: the heights (fractions of H) where the band is read


def readings(pb: DynamicProblem, args, omega: float) -> exports.History:
    """Torque on the inner cylinder, its wall shear stress, the mean T_g and rho, at each call."""
    Ri, H = args.inner_radius, args.height

    def read(p: DynamicProblem) -> dict[str, float]:
        force = p.friction_force("inner") if args.mu_wall > 0 else p.reaction("inner")
        torque = force[2] * Ri  # what turns the inner cylinder (on the grains), N m
        tau_w = torque / (2 * math.pi * Ri**2 * H)
        return {"t": p.t, "turns": omega * p.t / (2 * math.pi), "torque": torque, "tau_wall": tau_w}

    return exports.History(read)


def across_the_gap(pb: DynamicProblem, args, mat, height: float = 0.5) -> dict[str, np.ndarray]:
    """Fields against r at ``height`` (a fraction of H; in the middle of the row of cells
    there, off the facets): v_theta, T_g, rho, sigma_rt, P, the local decay length -1/(d ln
    T_g/dr) and the creep closed form's B_flux at each r's state."""
    Ri, gap = args.inner_radius, args.gap
    r = Ri + gap * (np.arange(8 * args.nr) + 0.5) / (8 * args.nr)
    nz = pb.domain.info["nz"]
    row = min(int(height * nz), nz - 1)
    line = exports.Profile(pb.domain.mesh, r, 0, [0.0, (row + 0.5) * args.height / nz])
    v = line(pb.velocity())[:, 2]
    T = line(pb.z.sub(3).collapse()) if pb.n_fields == 4 else np.full(len(r), np.nan)
    rho = line(pb.z.sub(2).collapse())
    sig = line(stress_tensor(pb))
    u = line(strain_tensor(pb))
    B = [
        closed_forms.creep_decay_lengths(mat, u[k], rho[k], max(T[k], 1e-12))["B_flux"] for k in range(len(r))
    ]
    with np.errstate(divide="ignore", invalid="ignore"):
        decay = -1.0 / np.gradient(np.log(np.maximum(T, 1e-300)), r)
    return {
        "r": r,
        "v_theta": v,
        "T_g": T,
        "rho": rho,
        "sigma_rt": sig[:, 0, 2],
        "P": np.trace(sig, axis1=1, axis2=2) / 3,
        "decay_length_T": decay,
        "B_flux_closed_form": np.array(B),
    }


def stress_tensor(pb: DynamicProblem):
    """The total stress (3x3, DG0) as a Function, for point reads."""
    from dolfinx import fem

    W = fem.functionspace(pb.domain.mesh, ("DG", 0, (3, 3)))
    f = fem.Function(W)
    f.interpolate(fem.Expression(pb.sigma, W.element.interpolation_points))
    return f


def strain_tensor(pb: DynamicProblem):
    """The elastic strain (3x3, DG0) as a Function, for point reads."""
    from dolfinx import fem

    W = fem.functionspace(pb.domain.mesh, ("DG", 0, (3, 3)))
    f = fem.Function(W)
    f.interpolate(fem.Expression(pb.u_ufl, W.element.interpolation_points))
    return f


def band(prof: dict[str, np.ndarray], v_wall: float, d: float) -> dict[str, float]:
    """The shear band at the inner wall: where v_theta has fallen to half and to a tenth of the
    wall's speed, and the decay lengths of v_theta and T_g fitted to their logarithms where
    v_theta has fallen from e^-1 to e^-4 of the wall's speed (the creep tail)."""
    r, v, T = prof["r"], prof["v_theta"] / v_wall, prof["T_g"]
    x = r - r[0] + (r[1] - r[0]) / 2  # from the wall

    def reached(level: float) -> float:
        below = np.nonzero(v < level)[0]
        return float(x[below[0]]) if len(below) else math.nan

    half, tenth = reached(0.5), reached(0.1)
    tail = (v < math.exp(-1)) & (v > math.exp(-4))
    out = {"half_speed_width_m": half, "half_speed_width_d": half / d, "tail_points": int(tail.sum())}
    out |= {"tenth_speed_width_m": tenth, "tenth_speed_width_d": tenth / d}
    if tail.sum() >= 4:
        out["v_decay_length_m"] = float(-1 / np.polyfit(x[tail], np.log(v[tail]), 1)[0])
        out["T_decay_length_m"] = float(-1 / np.polyfit(x[tail], np.log(T[tail]), 1)[0])
        mid = np.nonzero(tail)[0][tail.sum() // 2]
        out["B_flux_closed_form_m"] = float(prof["B_flux_closed_form"][mid])
        out["stress_ratio_in_tail"] = float(prof["sigma_rt"][mid] / prof["P"][mid])
    return out


def lid_and_weight(pb: DynamicProblem, args) -> float:
    """What the base must carry: the lid's force and, under gravity, the grains' weight."""
    Ri, Ro = args.inner_radius, args.inner_radius + args.gap
    lid = args.normal_stress * math.pi * (Ro**2 - Ri**2)
    return lid + (G * pb.mass() if args.gravity else 0.0)


def radial_balance(pb: DynamicProblem, args) -> dict[str, float]:
    """The section's radial balance, the weak form's with w = e_r (radial, uniform): the walls'
    radial forces on the grains are -int sigma_tt / r dV (the hoop stress, compression
    positive: the walls push a compressed ring inward) less the centripetal force int rho
    v_theta^2 / r dV, which only the grains' acceleration carries (``--inertia``); what is left
    is int rho d_t v_r dV. The imbalance, over the centripetal force, is 0 when the cell turns
    steadily with inertia and 1 without it (NaN with the gradient energies, whose work in e_r
    it leaves out)."""
    r = ufl.SpatialCoordinate(pb.domain.mesh)[0]
    v = pb.velocity()
    walls = float(pb.reaction("inner")[0] + pb.reaction("outer")[0])
    hoop = pb.integral(pb.sigma[2, 2] / r)
    centripetal = pb.integral(pb.rho_ufl * v[2] * v[2] / r)
    residue = walls + hoop + centripetal
    imbalance = residue / centripetal if centripetal > 0 and not args.strain_gradient else math.nan
    return {
        "radial_wall_force": walls,
        "hoop_force": hoop,
        "centripetal_force": centripetal,
        "radial_residue": residue,
        "radial_imbalance_over_centripetal": imbalance,
    }


def wall_torque_and_slip(pb: DynamicProblem, args, omega: float) -> dict[str, float]:
    """The torque on the grains at the outer cylinder (it balances the inner one's without
    inertia) and the grains' slip at the inner wall, 1 - <v_theta>/(omega R_i) over the wall."""
    Ro = args.inner_radius + args.gap
    force = pb.friction_force("outer") if args.mu_wall > 0 else pb.reaction("outer")
    v_grains = pb.boundary_integral(pb.velocity()[2], "inner") / pb.boundary_measure("inner")
    return {"torque_outer": force[2] * Ro, "slip_inner": 1 - v_grains / (omega * args.inner_radius)}


def torque_balance(pb: DynamicProblem, args, torque: float) -> float:
    """Largest deviation of sigma_rt r^2 from torque / (2 pi H), relative, over ``nr`` strips
    of the gap (each the mean over its cells: the cell values themselves oscillate from
    triangle to triangle, by up to 15% along a line through the band)."""
    from dolfinx import fem

    msh, Ri, gap = pb.domain.mesh, args.inner_radius, args.gap
    Q = fem.functionspace(msh, ("DG", 0))
    centre, strip = fem.Function(Q), fem.Function(Q)
    centre.interpolate(lambda x: x[0])
    r = ufl.SpatialCoordinate(msh)[0]
    c = pb.sigma[0, 2] * r**2 * strip
    num, den = fem.form(c * pb.domain.dx()), fem.form(strip * pb.domain.dx())
    edges = Ri + gap * np.arange(args.nr + 1) / args.nr
    worst = 0.0
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        strip.x.array[:] = ((centre.x.array >= lo) & (centre.x.array < hi)).astype(float)
        mean = pb.comm.allreduce(fem.assemble_scalar(num)) / pb.comm.allreduce(fem.assemble_scalar(den))
        worst = max(worst, abs(mean * 2 * math.pi * args.height / torque - 1))
    return worst


def main(args, petsc, out):
    mat = scene.dynamic_material(args, args.rho0)
    rates = args.rates or [args.rotation_rate]
    scene.require(all(w != 0 for w in rates), "--rotation-rate / --rates: a rate of zero shears nothing")
    scene.require(0 <= args.mu_wall < 10, f"--mu-wall {args.mu_wall}: must be in [0, 10)")
    scene.require(
        args.slip_speed > 0, f"--slip-speed {args.slip_speed}: must be > 0 (a share of the wall's speed)"
    )
    if args.inertia or args.mu_wall > 0:  # the wall speeds up: it must get there within the run
        shortest = args.turns * 2 * math.pi / max(abs(w) for w in rates)
        scene.require(
            args.speed_ramp < shortest,
            f"--speed-ramp {args.speed_ramp:g} s: must be shorter than the shortest run ({shortest:.3g} s)",
        )

    # geometry: the gap's (r, z) section
    dom = section(args)
    d, H = mat.required("d"), args.height

    # solve: one run per rotation rate; observe each run's end state across the gap
    sweep, status = [], "ok"
    for k, omega in enumerate(rates):
        pb = cell_problem(dom, mat, args, petsc, omega)
        history = readings(pb, args, omega)
        history(pb)
        label = "" if len(rates) == 1 else f"_{k}"
        fields = exports.FieldsOverTime(out, f"fields{label}", DynamicFields(pb).update, args.write_every)
        t_end = args.turns * 2 * math.pi / abs(omega)

        def on_step(p: DynamicProblem, history=history, fields=fields) -> None:
            history(p)
            fields(p)

        res = run(pb, t_end, 1e-5 * t_end, on_step=on_step)
        fields.close(pb.t)
        prof = across_the_gap(pb, args, mat)
        end = history.rows[-1]
        v_wall = omega * args.inner_radius
        heights = []
        for j, zf in enumerate(LEVELS if args.gravity else ()):  # near the base, mid-height, the top
            at = across_the_gap(pb, args, mat, zf)
            exports.write_table(out, f"profiles{label}_z{j}.csv", at)
            P_wall = float(at["P"][0])
            heights.append({"z_over_H": zf, "P_wall": P_wall, "mu_wall": float(at["sigma_rt"][0]) / P_wall})
            heights[-1] |= band(at, v_wall, d)
        sweep.append(
            {
                "rotation_rate": omega,
                "wall_speed": v_wall,
                "torque": end["torque"],
                "tau_wall": end["tau_wall"],
                "mu_wall": end["tau_wall"] / vertical_stress(args),
                "torque_balance_deviation": torque_balance(pb, args, end["torque"]),
                **wall_torque_and_slip(pb, args, omega),
                **radial_balance(pb, args),
                "band": band(prof, v_wall, d),
                **({"bands_by_height": heights} if heights else {}),
                "base_force": pb.reaction("bottom")[1],
                "lid_and_weight": lid_and_weight(pb, args),
                "centripetal_over_g": v_wall**2 / args.inner_radius / 9.81,
                **exports.run_block(res),
                "message": res.message,
            }
        )
        status = "diverged" if res.status != "ok" else status
        b = sweep[-1]["band"]
        scene.say(
            args,
            f"omega {omega:g} rad/s: torque {end['torque']:.5g} N m, "
            f"mu at the wall {sweep[-1]['mu_wall']:.4f}, "
            f"half-speed width {b['half_speed_width_d']:.2f} d, tenth-speed {b['tenth_speed_width_d']:.2f} d",
        )
        history.write(out, f"history{label}.csv")
        exports.write_table(out, f"profiles{label}.csv", prof)
    results = {"runs": sweep, "profile": {k: v.tolist() for k, v in prof.items()}}
    title = f"GSH annular shear, R_i = {args.inner_radius * 1e3:g} mm, gap {args.gap * 1e3:g} mm, "
    title += f"lid {args.normal_stress / 1e3:g} kPa" + (
        f", under gravity, H {H * 1e3:g} mm" if args.gravity else ""
    )
    out.png("annular_shear.png", lambda path: annular_png(path, prof, sweep, H, title))
    mesh = {**dom.describe(), "dofs": pb.num_dofs()}
    return status, {"parameters": mat.as_dict(), "mesh": mesh, "results": results}


if __name__ == "__main__":
    sys.exit(scene.run("annular_shear", main, arguments()))
