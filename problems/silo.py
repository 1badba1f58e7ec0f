"""Silo: grains filled under gravity between vertical walls on a rigid rough base (Janssen).

A slab (2D), a cylinder (3D), or the cylinder's (r, z) section (``--dim axi``) of width D; walls
``--walls`` frictionless, coulomb (friction ``--mu-w``), rough (the grains slip once those next
to the wall reach ``--grain-yield``) or no-slip. Janssen's law is fitted to the section mean of
sigma_zz. ``--method dynamic`` fills the silo by the GSH dynamics instead. Physics and options:
docs/static_scenes.md, "The silo".

    mpirun -n 2 python problems/silo.py [--walls coulomb] [--mu-w 0.4] [--dim 3|axi] [--overload 2000]
    mpirun -n 2 python problems/silo.py --method dynamic --walls rough --overload 3000
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.conditions.boundary import Support
from gsh_fem.conditions.constraints import Slip
from gsh_fem.conditions.contact import CoulombWall
from gsh_fem.constants import G
from gsh_fem.dynamic.filling import fill
from gsh_fem.fem.domain import axisymmetric, read_msh
from gsh_fem.io import exports, scene
from gsh_fem.io.field_files import write_end_state
from gsh_fem.io.plots import silo_png
from gsh_fem.meshes.silo import silo, wall_normal
from gsh_fem.static.problem import StaticProblem, fixed, pressure, roller


def cli():
    p = scene.parser(__doc__.split("\n")[0])
    p.add_argument(
        "--dim", type=scene.dimension, default=2, choices=(2, 3, "axi"), help="axi: (r, z) section"
    )
    p.add_argument("--diameter", type=float, default=0.2, help="D, m")
    p.add_argument("--height", type=float, default=None, help="H, m (default 10 D in 2D, 5 D in 3D and axi)")
    p.add_argument(
        "--h", type=scene.positive_float, help="mesh size, m (default D/10 in 2D and axi, D/5 in 3D)"
    )
    p.add_argument("--density", type=float, default=1500.0, help="kg/m^3")
    p.add_argument("--walls", default="coulomb", choices=("frictionless", "coulomb", "rough", "no-slip"))
    p.add_argument("--mu-w", type=float, default=0.4, help="wall friction coefficient")
    p.add_argument("--grain-yield", type=float, default=0.8, help="rough walls: Y where the wall lets go")
    p.add_argument("--overload", type=float, default=0.0, help="pressure on the top surface, Pa")
    p.add_argument("--yield-treatment", default="plastic", choices=("plastic", "none"))
    p.add_argument("--method", default="static", choices=("static", "dynamic"), help="see the docs")
    scene.filling_arguments(p)
    return p


def solve_static(domain, mat, args, petsc, out):
    """One elastic solve: (problem, stress, status, yield block, summary common part, extra)."""
    d, up = domain.gdim, domain.gdim - 1
    normal = wall_normal(d, args.diameter, domain.axisymmetric)
    conditions = {"gravity": [0.0] * up + [-G], "supports": [fixed("base"), fixed("wall")]}
    conditions |= {"constraints": [], "walls": []}
    conditions["tractions"] = [pressure("top", args.overload)] if args.overload else []
    if args.walls != "no-slip":  # the wall holds the normal displacement: rollers (2D), slip (3D)
        conditions["supports"] = [fixed("base")] + ([roller("wall", 0)] if d == 2 else [])
        conditions["constraints"] = [Slip("wall", normal)] if d == 3 else []
    if args.walls in ("coulomb", "rough"):  # rough: the grains next to the wall limit its friction
        grains = {"limited_by_grains": True, "grain_yield": args.grain_yield} if args.walls == "rough" else {}
        conditions["walls"] = [CoulombWall("wall", math.inf if grains else args.mu_w, up, normal, **grains)]
    opts = scene.options_from_args(args, petsc)
    opts.yield_treatment = args.yield_treatment
    problem = StaticProblem(domain, mat, args.density, options=opts, **conditions)
    scene.say(
        args, f"silo {domain.kind}: {domain.num_cells()} cells, {problem.num_dofs()} dofs, walls {args.walls}"
    )
    result = problem.solve()
    fields = problem.fields()
    scene.write_fields(out, "silo", fields, pictures=True)
    report = problem.contact_report()
    extra = {"wall_contact": report} if report is not None else {}
    common = scene.summary(problem, result, domain, mat, {})
    return problem, fields["stress"], result.status, result.diagnostics, common, extra


def fill_dynamically(domain, mat, args, petsc, out):
    """GSH filling (gsh_fem/dynamic/filling.py): the same outputs as solve_static."""
    walls_ok = args.walls in ("rough", "no-slip") or (args.walls, domain.gdim) == ("frictionless", 2)
    scene.require(
        walls_ok, "--method dynamic takes --walls rough (= no-slip), no-slip, or frictionless in 2D"
    )
    scene.require(args.overload > 0, "--method dynamic needs --overload > 0 Pa (e.g. 3000) to keep Delta > 0")
    wall = Support("wall") if args.walls in ("rough", "no-slip") else Support("wall", (0,))
    how = scene.filling_from_args(args, petsc, args.overload)
    scene.say(args, f"silo {domain.kind}, GSH filling: {domain.num_cells()} cells, walls {args.walls}")
    f = fill(domain, mat, args.density, [Support("base"), wall], "top", domain.gdim - 1, how)
    write_end_state(out, "silo", f.fields, f.problem.t)
    status, block, common = f.report(mat, domain)
    extra = {"mass": f.problem.mass(), "section": f.problem.boundary_measure("top")}
    return f.problem, f.stress, status, block, common, extra


def main(args, petsc, out):
    axi, d, D = args.dim == "axi", scene.mesh_dim(args.dim), args.diameter
    up, rho, q = d - 1, args.density, args.overload
    scene.require(
        0.0 < args.grain_yield <= 1.0, f"--grain-yield is a yield ratio in (0, 1]; got {args.grain_yield}"
    )

    # geometry: the slab or the cylinder, or the user's mesh
    H = args.height or (10 * D if args.dim == 2 else 5 * D)
    h = args.h or (D / 5 if args.dim == 3 else D / 10)
    comm = MPI.COMM_WORLD
    if args.msh:
        domain = read_msh(args.msh, comm, d, ("base", "wall", "top"))
        domain = axisymmetric(domain) if axi else domain
    else:
        domain = silo(comm, D, H, h, d, axisymmetric=axi)

    # material; conditions and solve: one elastic solve, or filled by the dynamics
    mat = scene.material_from_args(args)
    solve = fill_dynamically if args.method == "dynamic" else solve_static
    problem, stress, status, diagnostics, common, extra = solve(domain, mat, args, petsc, out)

    # observe: the forces, the stresses against depth (section mean, axis, wall), Janssen's fit
    volume = domain.volume()  # of the mesh (a polygonal cylinder is slightly smaller)
    weight = G * extra.pop("mass", rho * volume)  # the dynamic filling compacts: its own mass
    section = extra.pop("section", volume / H)  # area of the top surface
    results = {
        "method": args.method,
        "walls": args.walls,
        "mu_w": args.mu_w if args.walls == "coulomb" else None,
        "overload": q,
        "weight": weight + q * section,
        "base_force": exports.Reaction(problem, "base", up)(),
        "wall_force": exports.Reaction(problem, "wall", up)(),
        "yield": diagnostics,
        **extra,
    }
    results["base_fraction_of_weight"] = results["base_force"] / results["weight"]
    depth = np.linspace(0.0, H, 61)[1:-1]
    prof = exports.SiloProfiles(domain.mesh, depth, H, D, d, axisymmetric=axi)(stress)
    fit = (depth > 0.05 * H) & (depth < 0.9 * H)
    if args.walls != "frictionless":
        mu = args.mu_w if args.walls == "coulomb" else None
        if args.walls == "rough" and "wall_contact" in extra:  # the friction the grains mobilise
            mu = exports.mobilised_wall_mu(extra["wall_contact"], H, up, (depth[fit][0], depth[fit][-1]))
            results["mobilised_mu_fit_range"] = mu
        janssen = exports.JanssenFit(depth, fit, rho, q, D, d, axisymmetric=axi)
        results.update(janssen(prof["sigma_zz_mean"], prof["sigma_n_wall"], mu))
    else:
        results.update(exports.uniaxial_silo_check(prof, fit, rho, q))
    results["profile"] = {k: v for k, v in prof.items() if k != "sigma_xx_axis"}
    title = f"GSH silo ({domain.kind}), walls {args.walls}, {args.method}, status {status}"
    out.png("profiles.png", lambda path: silo_png(path, prof, rho, q, title, results.get("lambda_fit")))
    return status, {**common, "results": results}


if __name__ == "__main__":
    sys.exit(scene.run("silo", main, cli()))
