"""Silo: grains filled under gravity between vertical walls on a rigid rough base (Janssen).

Walls (``--walls``): ``frictionless`` (no normal displacement, free tangential: the stress is
uniaxial and K = sigma_xx/sigma_zz = 0.4 away from the top), ``coulomb`` (wall friction mu_w,
node-wise Coulomb law with an active set: slipping nodes feel mu_w N opposing the slip, stuck
nodes hold; no penalty), ``rough`` (the wall holds the grains until those next to it come close
to the static yield surface, yield ratio ``--grain-yield``, then they slip along it: a Coulomb
wall whose coefficient at each node is what the grains there carry,
``material.friction.grain_limited_mu``) or ``no-slip`` (the wall never lets go: the layer next
to it goes beyond the yield surface and is treated as perfectly plastic at it, see the README).
2D is a slab of width D between two walls; 3D a cylinder of diameter D (the wall's normal
condition is then an exact slip constraint). Janssen's law sigma_zz = rho g lambda (1 -
exp(-z/lambda)) (+ q exp(-z/lambda) with an overload q on the top) is fitted to the cross-section
average of sigma_zz; the apparent K follows from lambda = D/(2 mu_w K) (slab) or D/(4
mu_w K) (cylinder) and is compared with the ratio of wall normal stress to mean vertical stress.

``--method dynamic`` fills the silo by the GSH dynamics instead (rough = no-slip walls, or
frictionless ones): the grains start isotropically at the overload pressure with T_g = --T0,
gravity is ramped up over --fill-time, T_g is produced by the shear the walls impose and relaxes
the elastic strain there (hypoplastic: rate independent), and the run holds gravity until
--hold-time, when T_g has decayed: the state left is static and inside the yield surface where
the no-slip one-step solution is not (the relaxation GSH prescribes for yielded regions). It
needs an overload (the grains at the free surface must stay in contact, Delta > 0).

    mpirun -n 2 python problems/silo.py [--walls coulomb] [--mu-w 0.4] [--dim 3] [--overload 2000]
    mpirun -n 2 python problems/silo.py --method dynamic --walls rough --overload 3000
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.conditions.constraints import Slip
from gsh_fem.conditions.contact import CoulombWall
from gsh_fem.constants import G
from gsh_fem.dynamic.filling import Filling, fill
from gsh_fem.dynamic.problem import Velocity
from gsh_fem.errors import InputError
from gsh_fem.fem.domain import read_msh
from gsh_fem.fem.probe import Probe
from gsh_fem.io import scene
from gsh_fem.io.output import write_end_state
from gsh_fem.meshes.silo import silo, wall_normal
from gsh_fem.static.problem import StaticProblem, fixed, pressure, roller


def cli():
    p = scene.parser(__doc__.split("\n")[0])
    p.add_argument("--dim", type=int, default=2, choices=(2, 3))
    p.add_argument("--diameter", type=float, default=0.2, help="D, m")
    p.add_argument("--height", type=float, default=None, help="H, m (default 10 D in 2D, 5 D in 3D)")
    p.add_argument(
        "--h", type=scene.positive_float, default=None, help="mesh size, m (default D/10 in 2D, D/5 in 3D)"
    )
    p.add_argument("--density", type=float, default=1500.0, help="kg/m^3")
    p.add_argument("--walls", default="coulomb", choices=("frictionless", "coulomb", "rough", "no-slip"))
    p.add_argument("--mu-w", type=float, default=0.4, help="wall friction coefficient")
    p.add_argument(
        "--grain-yield",
        type=float,
        default=0.8,
        help="rough walls: yield ratio Y of the grains next to the wall when it lets go, (0, 1]",
    )
    p.add_argument("--overload", type=float, default=0.0, help="pressure on the top surface, Pa")
    p.add_argument("--yield-treatment", default="plastic", choices=("plastic", "none"))
    p.add_argument(
        "--method",
        default="static",
        choices=("static", "dynamic"),
        help="static: one elastic solve; dynamic: filling by the GSH dynamics (see above)",
    )
    p.add_argument("--fill-time", type=float, default=1.0, help="dynamic: gravity ramp, s")
    p.add_argument(
        "--hold-time",
        type=float,
        default=1e7,
        help="dynamic: latest end, s (the run ends once T_g < 0.1 T_alpha everywhere)",
    )
    p.add_argument("--T0", type=float, default=1e-3, help="dynamic: initial T_g of the poured grains, 1/s")
    return p


def janssen_fit(depth: np.ndarray, sigma: np.ndarray, rho: float, q: float) -> tuple[float, float]:
    """Least-squares lambda of sigma = rho g lam (1 - e^(-z/lam)) + q e^(-z/lam); (lam, rms/max)."""

    def model(lam):
        e = np.exp(-depth / lam)
        return rho * G * lam * (1 - e) + q * e

    def cost(loglam):
        return float(np.sum((model(math.exp(loglam)) - sigma) ** 2))

    lo, hi = math.log(1e-3 * depth.max()), math.log(1e3 * depth.max())
    for _ in range(200):  # golden section on log(lambda)
        a, b = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
        lo, hi = (lo, b) if cost(a) < cost(b) else (a, hi)
    lam = math.exp(0.5 * (lo + hi))
    return lam, math.sqrt(cost(math.log(lam)) / len(depth)) / float(np.max(np.abs(sigma)))


def cross_section_points(dim: int, D: float, n: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """Sample points across a horizontal section (x, y offsets) and their area weights."""
    if dim == 2:
        x = (np.arange(n) + 0.5) / n * D
        return x[:, None], np.full(n, 1.0 / n)
    r = (np.arange(n) + 0.5) / n * D / 2
    th = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    R, TH = np.meshgrid(r, th)
    w = (R * (D / 2 / n) * (2 * np.pi / 12)).reshape(-1)
    return np.stack([(R * np.cos(TH)).reshape(-1), (R * np.sin(TH)).reshape(-1)], 1), w / w.sum()


def solve_static(domain, mat, args, petsc, d, D, H, out):
    """One elastic solve (walls rough, Coulomb or frictionless); (stress, reactions, status,
    message, yield block, summary common part, wall report)."""
    opts = scene.options_from_args(args, petsc)
    opts.yield_treatment = args.yield_treatment
    up = d - 1
    normal = wall_normal(d, D)
    constraints, walls = [], []
    if args.walls == "no-slip":
        supports = [fixed("base"), fixed("wall")]
    else:
        supports = [fixed("base")]
        if d == 2:
            supports.append(roller("wall", 0))
        else:
            constraints.append(Slip("wall", normal))
        if args.walls == "coulomb":
            walls.append(CoulombWall("wall", args.mu_w, up, normal))
        elif args.walls == "rough":
            walls.append(
                CoulombWall(
                    "wall", math.inf, up, normal, limited_by_grains=True, grain_yield=args.grain_yield
                )
            )
    gravity = [0.0] * d
    gravity[up] = -G
    tractions = [pressure("top", args.overload)] if args.overload else []
    problem = StaticProblem(
        domain,
        mat,
        args.density,
        gravity=gravity,
        supports=supports,
        tractions=tractions,
        options=opts,
        constraints=constraints,
        walls=walls,
    )
    if MPI.COMM_WORLD.rank == 0 and not args.quiet:
        print(
            f"silo {d}D D={D} H={H}: {domain.num_cells()} cells, {problem.num_dofs()} dofs, "
            f"walls {args.walls}",
            flush=True,
        )
    result = problem.solve()
    fields = problem.fields()
    scene.write_fields(out, "silo", fields)
    out.field_png("P.png", fields["P"], "P (Pa)")
    out.field_png("Y.png", fields["Y"], "Y (yield ratio)")
    extra = {}
    report = problem.contact_report()
    if report is not None:
        extra["wall_contact"] = report
    forces = (float(problem.reaction("base")[up]), float(problem.reaction("wall")[up]))
    common = scene.summary(problem, result, domain, mat, {})
    return fields["stress"], forces, result.status, result.diagnostics, common, extra


def fill_dynamically(domain, mat, args, petsc, d, D, H, out):
    """GSH filling (gsh_fem/dynamic/filling.py): the same outputs as solve_static."""
    if args.walls == "coulomb" or (args.walls == "frictionless" and d == 3):
        raise InputError(
            "--method dynamic takes --walls rough (= no-slip: the dynamics relax the grains "
            "next to the wall), no-slip, or frictionless in 2D"
        )
    if not args.overload > 0:
        raise InputError(
            "--method dynamic needs --overload > 0 Pa: the grains at the free surface must "
            "stay in contact (Delta > 0); 3000 Pa works for the default 2D silo"
        )
    up = d - 1
    wall = Velocity("wall") if args.walls in ("rough", "no-slip") else Velocity("wall", (0,))
    how = Filling(
        fill_time=args.fill_time,
        hold_time=args.hold_time,
        T0=args.T0,
        p_surface=args.overload,
        linear_solver=args.linear_solver,
        petsc_options=petsc,
        verbose=not args.quiet,
    )
    if MPI.COMM_WORLD.rank == 0 and not args.quiet:
        print(
            f"silo {d}D D={D} H={H}, GSH filling: {domain.num_cells()} cells, walls {args.walls}", flush=True
        )
    f = fill(domain, mat, args.density, [Velocity("base"), wall], "top", up, how)
    write_end_state(out, "silo", f.fields, f.problem.t)
    status, block, common = f.report(mat, domain)
    pb = f.problem
    extra = {"mass": pb.mass(), "section": pb.boundary_measure("top")}
    forces = (float(pb.reaction("base")[up]), float(pb.reaction("wall")[up]))
    return f.stress, forces, status, block, common, extra


def main(args, petsc, out):
    comm = MPI.COMM_WORLD
    mat = scene.material_from_args(args)
    d, D = args.dim, args.diameter
    H = args.height or (10 * D if d == 2 else 5 * D)
    h = args.h or (D / 10 if d == 2 else D / 5)
    if not 0.0 < args.grain_yield <= 1.0:
        raise InputError(f"--grain-yield is a yield ratio in (0, 1]; got {args.grain_yield}")
    domain = read_msh(args.msh, comm, d, ("base", "wall", "top")) if args.msh else silo(comm, D, H, h, d)
    up = d - 1
    solve = fill_dynamically if args.method == "dynamic" else solve_static
    stress, (base_force, wall_force), status, diagnostics, common, extra = solve(
        domain, mat, args, petsc, d, D, H, out
    )

    # profiles against depth z = H - height
    depth = np.linspace(0.0, H, 61)[1:-1]
    xs, wts = cross_section_points(d, D)
    centre = [D / 2] if d == 2 else [0.0, 0.0]
    wall_pt = [1e-6 * D] if d == 2 else [D / 2 * (1 - 1e-6), 0.0]

    def at(offsets):
        pts = np.zeros((len(depth) * len(offsets), 3))
        for k, o in enumerate(offsets):
            pts[k :: len(offsets), : d - 1] = o
            pts[k :: len(offsets), up] = H - depth
        return Probe(domain.mesh, pts)(stress).reshape(len(depth), len(offsets), 3, 3)

    s_sec = at(xs)
    s_axis = at([centre])[:, 0]
    s_wall = at([wall_pt])[:, 0]
    sigma_avg = np.einsum("ij,j->i", s_sec[:, :, up, up], wts)
    sigma_axis, sigma_wall_zz, sigma_wall_n = s_axis[:, up, up], s_wall[:, up, up], s_wall[:, 0, 0]
    rho, q = args.density, args.overload
    volume = domain.volume()  # of the mesh (a polygonal cylinder is slightly smaller)
    weight = G * extra.pop("mass", rho * volume)  # the dynamic filling compacts: its own mass
    section = extra.pop("section", volume / H)  # area of the top surface
    results = {
        "method": args.method,
        "walls": args.walls,
        "mu_w": args.mu_w if args.walls == "coulomb" else None,
        "overload": q,
        "weight": weight + q * section,
        "base_force": base_force,
        "wall_force": wall_force,
        "yield": diagnostics,
        **extra,
    }
    results["base_fraction_of_weight"] = results["base_force"] / results["weight"]
    fit = (depth > 0.05 * H) & (depth < 0.9 * H)
    if args.walls != "frictionless":
        lam, rel_rms = janssen_fit(depth[fit], sigma_avg[fit], rho, q)
        K_wall = sigma_wall_n[fit] / sigma_avg[fit]
        per_width = 2.0 if d == 2 else 4.0  # lambda = D/(2 mu K) slab, D/(4 mu K) cylinder
        deep = depth[fit] > lam
        mu = args.mu_w if args.walls == "coulomb" else None
        if args.walls == "rough" and "wall_contact" in extra:  # the friction the grains mobilise
            nodes = extra["wall_contact"]["grain_limited_mu_at_nodes"]
            z = H - np.array(nodes["x"])[:, up]
            inside = (z > depth[fit][0]) & (z < depth[fit][-1])
            mu = float(np.mean(np.array(nodes["mu"])[inside]))
            results["mobilised_mu_fit_range"] = mu
        results.update(
            lambda_fit=lam,
            janssen_fit_rel_rms=rel_rms,
            K_janssen=D / (per_width * mu * lam) if mu else None,
            K_wall_mean=float(np.mean(K_wall[deep] if np.any(deep) else K_wall)),
            saturation=float(sigma_avg[-1] / (rho * G * lam)),
        )
    else:
        hydro = q + rho * G * depth[fit]
        results.update(
            K_axis_mean=float(np.mean(s_axis[fit, 0, 0] / sigma_axis[fit])),
            K_wall_mean=float(np.mean(sigma_wall_n[fit] / sigma_wall_zz[fit])),
            sigma_avg_rel_error_max=float(np.max(np.abs(sigma_avg[fit] - hydro) / hydro)),
        )
    results["profile"] = {
        "depth": depth,
        "sigma_zz_mean": sigma_avg,
        "sigma_zz_axis": sigma_axis,
        "sigma_zz_wall": sigma_wall_zz,
        "sigma_n_wall": sigma_wall_n,
    }

    def draw(path):
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(10, 5))
        ax[0].plot(sigma_avg / 1e3, depth, "k-", lw=2, label="sigma_zz, section mean")
        ax[0].plot(sigma_axis / 1e3, depth, "b--", label="sigma_zz, axis")
        ax[0].plot(sigma_wall_zz / 1e3, depth, "g:", label="sigma_zz, wall")
        ax[0].plot(sigma_wall_n / 1e3, depth, "r-.", label="sigma_n, wall")
        ax[0].plot((q + rho * G * depth) / 1e3, depth, color="0.6", label="hydrostatic rho g z")
        if "lambda_fit" in results:
            lam = results["lambda_fit"]
            e = np.exp(-depth / lam)
            ax[0].plot(
                (rho * G * lam * (1 - e) + q * e) / 1e3,
                depth,
                "m",
                alpha=0.6,
                label=f"Janssen fit, lambda = {lam:.3f} m",
            )
        ax[0].invert_yaxis()
        ax[0].set_xlabel("stress (kPa)")
        ax[0].set_ylabel("depth z (m)")
        ax[0].legend(fontsize=8)
        ax[1].plot(sigma_wall_n / sigma_avg, depth, "r-", label="sigma_n,wall / mean sigma_zz")
        ax[1].plot(s_axis[:, 0, 0] / sigma_axis, depth, "b--", label="sigma_xx/sigma_zz, axis")
        ax[1].axvline(0.4, color="k", ls=":", label="K0 = 0.4")
        ax[1].set_xlim(0, 1)
        ax[1].invert_yaxis()
        ax[1].set_xlabel("K")
        ax[1].legend(fontsize=8)
        fig.suptitle(f"GSH silo {d}D, walls {args.walls}, {args.method}, status {status}")
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    out.png("profiles.png", draw)
    return status, {**common, "results": results}


if __name__ == "__main__":
    sys.exit(scene.run("silo", main, cli()))
