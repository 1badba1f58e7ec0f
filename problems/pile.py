"""Sand pile on a rigid base: base pressure profile and the stress dip under the apex.

Half a 2D wedge (plane strain) or a quarter cone (3D) of slope theta, with symmetry planes.
Base ``rough`` (no slip) or ``frictionless``; ``--base-mu`` (2D) gives the base Coulomb friction
instead of no slip; ``--base-sag`` lets the rough base sink under the apex (a yielding support:
the condition under which this solver finds a dip). Construction
(``--construction``): ``one-go`` (gravity on the finished pile), ``horizontal`` (horizontal
layers rained on, each added stress-free on the deformed pile, then loaded) or ``surface`` (a
core pile, then surface-parallel shells, as when pouring from a point source: the pile grows by
avalanches on its slopes); the mesh follows the layers. Results: the
base pressure against radius, ``dip_ratio`` = pressure under the apex / maximum, the radius of
the maximum, and the yield ratio Y in the pile (slopes steeper than the GSH stability angle are
beyond the static yield surface near the surface; the plastic treatment holds them there).

``--method dynamic`` (the default) builds the pile by the GSH dynamics (gsh_fem/dynamic/filling.py):
gravity ramped up, T_g from the grains' motion relaxing the elastic strain, held until T_g has
decayed; the free slope carries a small pressure (``--surface-pressure``) so that its grains stay
in contact. With ``--construction horizontal|surface`` the layers are poured one after the other
(each over ``--fill-time``, arriving with T_g = T0 and joining unloaded), the pressure acting on
the surface built so far. ``--method static`` is one elastic solve (or one per layer): with the
default material (friction angle 20.5 deg) a pile built that way yields at its apex from about
10 deg (``yield``); the static studies of docs/static_scenes.md use the seed's set
(``--material glass_beads_seed``).

    mpirun -n 2 python problems/pile.py [--slope 20] [--construction surface]
    mpirun -n 2 python problems/pile.py --method static --slope 8
    mpirun -n 2 python problems/pile.py --method static --material glass_beads_seed --base-sag 1e-5
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.conditions.contact import CoulombWall
from gsh_fem.constants import G
from gsh_fem.dynamic.filling import Filling, fill
from gsh_fem.dynamic.problem import Velocity
from gsh_fem.errors import InputError
from gsh_fem.fem.domain import read_msh
from gsh_fem.fem.probe import Probe
from gsh_fem.io import scene
from gsh_fem.io.output import write_end_state
from gsh_fem.meshes.pile import layer_scales, pile
from gsh_fem.static.problem import Spring, StaticProblem, Support, fixed, roller


def cli():
    p = scene.parser(__doc__.split("\n")[0])
    p.add_argument("--dim", type=int, default=2, choices=(2, 3))
    p.add_argument("--radius", type=float, default=1.0, help="base radius R, m")
    p.add_argument("--slope", type=float, default=20.0, help="slope angle theta, degrees")
    p.add_argument(
        "--h", type=scene.positive_float, default=None, help="mesh size, m (default R/30 in 2D, R/8 in 3D)"
    )
    p.add_argument("--density", type=float, default=1500.0, help="kg/m^3")
    p.add_argument("--base", default="rough", choices=("rough", "frictionless"))
    p.add_argument("--construction", default="one-go", choices=("one-go", "horizontal", "surface"))
    p.add_argument("--layers", type=int, default=8, help="layers of a staged construction")
    p.add_argument(
        "--core",
        type=float,
        default=0.4,
        help="surface construction: base radius of the first (core) pile, fraction of R, [0, 1)",
    )
    p.add_argument(
        "--base-sag",
        type=float,
        default=0.0,
        help="static, rough base: the base sinks by this much (m) under the apex, growing with "
        "the load (a yielding support; see base_support)",
    )
    p.add_argument(
        "--base-stiffness",
        type=float,
        default=0.0,
        help="static, rough base: an elastic (Winkler) base of this stiffness, Pa/m, instead of a "
        "rigid one (0: rigid)",
    )
    p.add_argument(
        "--base-mu",
        type=float,
        default=0.0,
        help="static, 2D: a Coulomb base with this friction coefficient (0: rough, no slip)",
    )
    p.add_argument(
        "--sag-radius",
        type=float,
        default=0.3,
        help="radius of the sinking part of the base, as a fraction of R (0-1]",
    )
    p.add_argument("--yield-treatment", default="plastic", choices=("plastic", "none"))
    p.add_argument(
        "--method",
        default="dynamic",
        choices=("static", "dynamic"),
        help="static: elastic solve(s); dynamic: built by the GSH dynamics (see above)",
    )
    p.add_argument("--surface-pressure", type=float, default=500.0, help="dynamic: on the slope, Pa")
    p.add_argument(
        "--fill-time",
        type=float,
        default=1.0,
        help="dynamic: gravity ramp, s (staged: the pouring time of each layer)",
    )
    p.add_argument(
        "--hold-time",
        type=float,
        default=1e7,
        help="dynamic: latest end, s (the run ends once T_g < 0.1 T_alpha everywhere)",
    )
    p.add_argument(
        "--void-viscosity",
        type=float,
        default=1e-6,
        help="dynamic, staged: viscosity of the cells not yet poured (x p_scale x 1 s)",
    )
    p.add_argument(
        "--void-capacity",
        type=float,
        default=1e-6,
        help="dynamic, staged: heat capacity share of the cells not yet poured",
    )
    p.add_argument("--T0", type=float, default=1e-3, help="dynamic: initial T_g of the poured grains, 1/s")
    return p


def layer_of(x: np.ndarray, dim: int, R: float, theta: float, n: int, kind: str, core: float) -> np.ndarray:
    """Construction layer (0 first) of points x (columns), bounded by the interfaces of
    ``meshes.pile.layer_scales``: the height z/H (horizontal) or the scale of the similar pile
    through the point (surface) is counted against them."""
    H = R * math.tan(theta)
    z = x[dim - 1]
    r = x[0] if dim == 2 else np.hypot(x[0], x[1])
    s = z / H if kind == "horizontal" else (z + r * math.tan(theta)) / H
    return np.searchsorted(layer_scales(kind, n, core), s).astype(int)


def base_label(args) -> str:
    return f"Coulomb mu = {args.base_mu}" if args.base_mu else args.base


def stage_cells(domain, args, R: float, theta: float) -> list[np.ndarray]:
    """Local cells (owned then ghost) of each construction layer, by their midpoints."""
    msh, d = domain.mesh, domain.gdim
    imap = msh.topology.index_map(msh.topology.dim)
    n = imap.size_local + imap.num_ghosts
    mid = msh.geometry.x[:, :d][msh.geometry.dofmaps[0][:n]].mean(axis=1).T
    layer = layer_of(mid, d, R, theta, args.layers, args.construction, args.core)
    return [np.nonzero(layer == k)[0] for k in range(args.layers)]


def base_support(kind: str, sag: float, radius: float, d: int) -> Support:
    """The base: rigid, or (rough) sinking under the apex as w(r) = -sag (1 - r^2/a^2)^2 for
    r < a = ``radius`` (smooth at r = a), in proportion to the load: a yielding support, the
    explanation Savage proposed for the dip of elastic piles."""
    if sag == 0.0:
        return fixed("base") if kind == "rough" else roller("base", d - 1)
    if sag < 0.0:
        raise InputError(f"--base-sag must be >= 0 (a base that sinks under the pile), got {sag}")
    if kind != "rough":
        raise InputError("--base-sag needs --base rough (a frictionless base cannot hold a pile)")

    def value(x):
        r2 = x[0] ** 2 + (x[1] ** 2 if d == 3 else 0.0)
        out = np.zeros((d, x.shape[1]))
        out[d - 1] = -sag * np.clip(1.0 - r2 / radius**2, 0.0, None) ** 2
        return out

    return Support("base", None, value)


def solve_static(domain, mat, args, petsc, d, R, theta, out):
    """Elastic solve(s), in one go or staged; (stress, base force, status, yield block, extra
    results, summary common part, mass of grains)."""
    comm = MPI.COMM_WORLD
    # trust-region Newton: line search stalls on piles steeper than the stability angle (28 and
    # 30 deg) and on sinking bases at h = R/60; the trust region converges there and gives the
    # same numbers elsewhere (25 deg, staged 15 and 20 deg: to 1e-11)
    petsc = {"snes_type": "newtontr", **petsc}
    opts = scene.options_from_args(args, petsc)
    opts.yield_treatment = args.yield_treatment
    up = d - 1
    springs = []
    walls = []
    if args.base_stiffness:  # rough along the base, elastic across it
        supports = [roller("base", c) for c in range(d - 1)]
        springs = [Spring("base", up, args.base_stiffness)]
    elif args.base_mu:  # Coulomb friction along the base, started from no slip
        supports = [roller("base", up)]
        walls = [
            CoulombWall(
                "base",
                args.base_mu,
                0,
                lambda x: np.vstack([np.zeros(x.shape[1]), -np.ones(x.shape[1])]),
                start_stuck=True,
            )
        ]
    else:
        supports = [base_support(args.base, args.base_sag, args.sag_radius * R, d)]
    supports.append(roller("axis", 0))
    if d == 3:
        supports.append(roller("axis_y", 1))
    gravity = [0.0] * d
    gravity[up] = -G
    staged = args.construction != "one-go"
    problem = StaticProblem(
        domain,
        mat,
        args.density,
        gravity=gravity,
        supports=supports,
        options=opts,
        staged=staged,
        springs=springs,
        walls=walls,
    )
    if comm.rank == 0 and not args.quiet:
        print(
            f"pile {d}D R={R} slope {args.slope} deg: {domain.num_cells()} cells, "
            f"{problem.num_dofs()} dofs, base {base_label(args)}, {args.construction}",
            flush=True,
        )
    stages = []
    if not staged:
        result = problem.solve()
    else:
        layers = stage_cells(domain, args, R, theta)
        problem.deactivate_all_but(layers[0])
        result = problem.solve()
        stages.append(result.status)
        for k in range(1, args.layers):
            if result.status != "ok":
                break
            problem.activate(layers[k])
            if comm.rank == 0 and not args.quiet:
                print(f"  layer {k + 1}/{args.layers} added", flush=True)
            result = problem.resolve()
            stages.append(result.status)
    fields = problem.fields()
    scene.write_fields(out, "pile", fields)
    out.field_png("P.png", fields["P"], "P (Pa)")
    out.field_png("Y.png", fields["Y"], "Y (yield ratio)")
    common = scene.summary(problem, result, domain, mat, {})
    extra = {
        "stage_status": stages,
        "base_sag": args.base_sag,
        "sag_radius_over_R": args.sag_radius,
        "base_stiffness": args.base_stiffness,
        "base_mu": args.base_mu,
    }
    if walls:
        extra["base_contact"] = problem.contact_report()
    # the pile's own compression on the axis: apex settlement relative to the base below it
    H = R * math.tan(theta)
    axis = np.zeros((2, 3))
    axis[1, up] = 0.999 * H
    w = Probe(domain.mesh, axis)(fields["displacement"]).reshape(2, d)[:, up]
    extra["axis_compression"] = float(w[0] - w[1])
    return (
        fields["stress"],
        float(problem.reaction("base")[up]),
        result.status,
        result.diagnostics,
        extra,
        common,
        args.density * domain.volume(),
    )


def filling_from_args(args, petsc) -> Filling:
    return Filling(
        fill_time=args.fill_time,
        hold_time=args.hold_time,
        T0=args.T0,
        p_surface=args.surface_pressure,
        linear_solver=args.linear_solver,
        petsc_options=petsc,
        verbose=not args.quiet,
        void_viscosity=args.void_viscosity,
        void_capacity=args.void_capacity,
    )


def build_dynamically(domain, mat, args, petsc, d, R, theta, out):
    """The pile built by the GSH dynamics (gsh_fem/dynamic/filling.py); the outputs of solve_static."""
    if args.base_sag or args.base_stiffness:
        raise InputError(
            "--method dynamic builds the pile on a rigid base: leave --base-sag and --base-stiffness at 0"
        )
    up = d - 1
    supports = [Velocity("base") if args.base == "rough" else Velocity("base", (up,)), Velocity("axis", (0,))]
    if d == 3:
        supports.append(Velocity("axis_y", (1,)))
    how = filling_from_args(args, petsc)
    if MPI.COMM_WORLD.rank == 0 and not args.quiet:
        print(
            f"pile {d}D R={R} slope {args.slope} deg, GSH building: {domain.num_cells()} cells, "
            f"base {args.base}",
            flush=True,
        )
    # one go, or poured layer after layer (continuous feeding)
    stages = stage_cells(domain, args, R, theta) if args.construction != "one-go" else None
    f = fill(domain, mat, args.density, supports, "surface", up, how, stages)
    write_end_state(out, "pile", f.fields, f.problem.t)
    status, block, common = f.report(mat, domain)
    return f.stress, float(f.problem.reaction("base")[up]), status, block, {}, common, f.problem.mass()


def main(args, petsc, out):
    comm = MPI.COMM_WORLD
    mat = scene.material_from_args(args)
    d, R, theta = args.dim, args.radius, math.radians(args.slope)
    h = args.h or (R / 30 if d == 2 else R / 8)
    base_support(args.base, args.base_sag, args.sag_radius * R, d)  # its checks, before the mesh
    if args.base_stiffness and (args.base_stiffness < 0 or args.base_sag or args.base != "rough"):
        raise InputError(
            f"--base-stiffness = {args.base_stiffness} must be > 0 Pa/m, with --base rough and no --base-sag"
        )
    if args.base_mu and not (
        0 < args.base_mu < 10
        and d == 2
        and args.method == "static"
        and args.base == "rough"
        and not args.base_sag
        and not args.base_stiffness
    ):
        raise InputError(
            f"--base-mu = {args.base_mu}: a Coulomb base takes 0 < mu < 10, in 2D (one "
            "friction direction), static, instead of the rough base (no --base-sag or "
            "--base-stiffness)"
        )
    if args.construction != "one-go" and not 2 <= args.layers <= 100:
        raise InputError(f"--layers = {args.layers}: a staged construction needs 2 to 100 layers")
    if not 0.0 <= args.core < 1.0:
        raise InputError(f"--core is a fraction of the base radius, in [0, 1); got {args.core}")
    if not 0.0 < args.sag_radius <= 1.0:
        raise InputError(f"--sag-radius is a fraction of the base radius, in (0, 1]; got {args.sag_radius}")
    if args.method == "dynamic":
        filling_from_args(args, petsc).validate()
    if args.msh:
        domain = read_msh(args.msh, comm, d, ("base", "axis", "surface"))
    else:
        staged = args.construction != "one-go"
        domain = pile(
            comm, R, args.slope, h, d, layers=(args.construction, args.layers, args.core) if staged else None
        )
    up = d - 1
    solve = build_dynamically if args.method == "dynamic" else solve_static
    stress, base, status, diagnostics, extra, common, mass = solve(domain, mat, args, petsc, d, R, theta, out)
    staged = args.construction != "one-go"

    # base pressure: sigma_zz just above the base along a radius
    H = R * math.tan(theta)
    r = np.linspace(0.0, R, 121)[:-1] + R / 240
    pts = np.zeros((len(r), 3))
    pts[:, 0] = r
    pts[:, up] = 1e-6 * H
    s = Probe(domain.mesh, pts)(stress).reshape(-1, 3, 3)
    p_base = s[:, up, up]
    i_max = int(np.nanargmax(p_base))
    weight_exact = args.density * G * (R * H / 2 if d == 2 else math.pi * R**2 * H / 12)
    weight = G * mass
    projected = R if d == 2 else math.pi * R**2 / 4  # the slope's horizontal projection
    surface_load = args.surface_pressure * projected if args.method == "dynamic" else 0.0
    integral = float(np.trapezoid(p_base, r) if d == 2 else np.trapezoid(p_base * r * math.pi / 2, r))
    results = {
        "method": args.method,
        "base": args.base,
        "construction": args.construction,
        "layers": args.layers if staged else 1,
        "slope_deg": args.slope,
        "height": H,
        "weight": weight,
        "weight_exact_shape": weight_exact,
        "surface_load": surface_load,
        "base_force": base,
        "base_pressure_integral": integral,
        "dip_ratio": float(p_base[0] / p_base[i_max]),
        "r_max_over_R": float(r[i_max] / R),
        "p_apex_over_rho_g_H": float(p_base[0] / (args.density * G * H)),
        "stability_angle_deg_infinite_layer": math.degrees(
            math.atan(math.sqrt(4 * mat.xi - 4 / 3) / (2 * mat.xi + 4 / 3))
        ),
        **extra,
        "yield": diagnostics,
        "profile": {"r": r, "p_base": p_base},
    }

    def draw(path):
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        ax.plot(r / R, p_base / (args.density * G * H), "o-", ms=2)
        ax.set_xlabel("r / R")
        ax.set_ylabel("base pressure / (rho g H)")
        ax.set_title(
            f"GSH pile {d}D, slope {args.slope} deg, base {base_label(args)}, {args.method}, "
            f"{args.construction}: dip ratio {results['dip_ratio']:.3f}",
            fontsize=9,
        )
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    out.png("base_pressure.png", draw)
    return status, {**common, "results": results}


if __name__ == "__main__":
    sys.exit(scene.run("pile", main, cli()))
