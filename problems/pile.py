"""Sand pile on a rigid base: base pressure profile and the stress dip under the apex.

Half a 2D wedge, a quarter cone (3D) or the cone's (r, z) section (``--dim axi``) of slope
``--slope`` on a ``--base`` (static: also Coulomb, sinking or elastic), built in one go or in
``--layers`` (``--construction``), by the GSH dynamics (``--method dynamic``, the default) or
elastic solves. Results: the base pressure and its ``dip_ratio`` (under the apex / maximum).
Docs: docs/static_scenes.md, "The sand pile".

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

from gsh_fem.constants import G
from gsh_fem.dynamic.filling import fill
from gsh_fem.fem.domain import axisymmetric, read_msh
from gsh_fem.fem.search import build_in_stages
from gsh_fem.io import exports, scene
from gsh_fem.io.exports import BasePressure, Profile
from gsh_fem.io.field_files import write_end_state
from gsh_fem.material import closed_forms
from gsh_fem.meshes.pile import layer_cells, pile
from gsh_fem.static.problem import StaticProblem, Support, roller


def cli():
    p = scene.parser(__doc__.split("\n")[0])
    p.add_argument(
        "--dim", type=scene.dimension, default=2, choices=(2, 3, "axi"), help="axi: a cone's (r, z) section"
    )
    p.add_argument("--radius", type=float, default=1.0, help="base radius R, m")
    p.add_argument("--slope", type=float, default=20.0, help="slope angle theta, degrees")
    p.add_argument(
        "--h", type=scene.positive_float, help="mesh size, m (default R/30 in 2D and axi, R/8 in 3D)"
    )
    p.add_argument("--density", type=float, default=1500.0, help="kg/m^3")
    scene.base_arguments(p)
    p.add_argument("--construction", default="one-go", choices=("one-go", "horizontal", "surface"))
    p.add_argument("--layers", type=int, default=8, help="layers of a staged construction")
    p.add_argument("--core", type=float, default=0.4, help="surface construction: core radius / R, [0, 1)")
    p.add_argument("--yield-treatment", default="plastic", choices=("plastic", "none"))
    p.add_argument("--method", default="dynamic", choices=("static", "dynamic"), help="see the docs")
    p.add_argument("--surface-pressure", type=float, default=500.0, help="dynamic: on the slope, Pa")
    scene.filling_arguments(p, "dynamic: gravity ramp, s (staged: the pouring time of each layer)", True)
    return p


def solve_static(domain, mat, args, petsc, out):
    """Elastic solve(s), layers added stress-free: (problem, stress, status, yield, common, extra, mass)."""
    d, up, R = domain.gdim, domain.gdim - 1, args.radius
    opts = scene.options_from_args(args, {"snes_type": "newtontr", **petsc})  # trust region: see the docs
    opts.yield_treatment = args.yield_treatment
    conditions = scene.base_from_args(args, R, d)
    conditions["supports"] += [roller("axis", 0)] + ([roller("axis_y", 1)] if d == 3 else [])
    stages = layer_cells(domain, R, args.slope, args.construction, args.layers, args.core)
    conditions["gravity"] = [0.0] * up + [-G]
    problem = StaticProblem(domain, mat, args.density, options=opts, staged=stages is not None, **conditions)
    scene.say(args, f"pile {domain.kind}: {problem.num_dofs()} dofs, {args.construction}")
    result, statuses = build_in_stages(problem, stages, lambda message: scene.say(args, message))
    fields = problem.fields()
    scene.write_fields(out, "pile", fields, pictures=True)
    extra = {"stage_status": statuses, "base_sag": args.base_sag, "sag_radius_over_R": args.sag_radius}
    extra |= {"base_stiffness": args.base_stiffness, "base_mu": args.base_mu}
    if conditions["walls"]:
        extra["base_contact"] = problem.contact_report()
    # the pile's own compression on the axis: apex settlement relative to the base below it
    H = R * math.tan(math.radians(args.slope))
    w = Profile(domain.mesh, [0.0, 0.999 * H], up)(fields["displacement"])[:, up]
    extra["axis_compression"] = float(w[0] - w[1])
    common, mass = scene.summary(problem, result, domain, mat, {}), args.density * domain.volume()
    return problem, fields["stress"], result.status, result.diagnostics, common, extra, mass


def build_dynamically(domain, mat, args, petsc, out):
    """Built by the GSH dynamics, in one go or poured layer after layer; the outputs of solve_static."""
    up = domain.gdim - 1
    floor = Support("base") if args.base == "rough" else Support("base", (up,))
    supports = [floor, Support("axis", (0,))] + ([Support("axis_y", (1,))] if up == 2 else [])
    scene.say(args, f"pile {domain.kind}, GSH building: {domain.num_cells()} cells, base {args.base}")
    stages = layer_cells(domain, args.radius, args.slope, args.construction, args.layers, args.core)
    how = scene.filling_from_args(args, petsc, args.surface_pressure)
    f = fill(domain, mat, args.density, supports, "surface", up, how, stages)
    write_end_state(out, "pile", f.fields, f.problem.t)
    status, block, common = f.report(mat, domain)
    return f.problem, f.stress, status, block, common, {}, f.problem.mass()


def nodal_base_pressure(problem, base_pressure: BasePressure, dim: int, h: float) -> dict:
    """The base pressure read off the base's nodal reactions (``nodal_reactions``: the force
    on each node and its share of the base; the forces sum to the base force exactly), in
    pairs of neighbouring nodes in 2D (``exports.paired_nodes``; "p(0)" the first pair's, at
    its centroid, 2h/3 from the axis in plane strain) and in rings about 2h wide about the
    axis in 3D (``exports.nodal_rings``): the numbers of ``BasePressure`` (the integral the
    exact sum) and the profile, with the single nodes' tractions (force over share; none at
    the vertices of P2 faces, which have no share) beside it. The time-stepped pile's stress
    is a cell value (DG0 strain of a P1 velocity: constant-strain cells), and it alternates
    between the cells with a face on the base and those above them: read off the cells
    along the base, the default wedge's base pressure integrates to 1.27 times its base
    force, and node by node the tractions alternate by about 10% (docs/static_scenes.md, "The
    read-off")."""
    up = dim - 1
    x, force, share = problem.nodal_reactions("base", up)
    r = np.hypot(x[:, 0], x[:, 1]) if dim == 3 else x[:, 0]
    if dim == 3:
        order = np.argsort(r, kind="stable")
        r, force, share = r[order], force[order], share[order]
        width = r.max() / max(1, round(r.max() / (2.0 * h)))  # about 2h, R a whole number of them
        rr, pp = exports.nodal_rings(r, force, share, width)
        how = f"nodal reactions, rings {width:.4g} m wide"
    else:
        (rr, pp), how = exports.paired_nodes(r, force, share), "nodal reactions, pairs of nodes"
    p = np.divide(force, share, out=np.full_like(force, np.nan), where=share > 0.0)
    out = base_pressure.summary(rr, pp) | {"base_pressure_integral": float(np.sum(force))}
    nodes = {"r": r.tolist(), "p_base": p.tolist(), "share": share.tolist(), "force": force.tolist()}
    return out | {"r": rr.tolist(), "p_base": pp.tolist(), "read_off": how, "nodes": nodes}


def main(args, petsc, out):
    mat = scene.material_from_args(args)
    check(args, petsc)
    axi, d, R = args.dim == "axi", scene.mesh_dim(args.dim), args.radius
    up, H = d - 1, R * math.tan(math.radians(args.slope))

    # geometry: half wedge, quarter cone or cone section, conforming to a staged construction's layers
    h = args.h or (R / 8 if d == 3 else R / 30)
    staged = (args.construction, args.layers, args.core) if args.construction != "one-go" else None
    if args.msh:
        domain = read_msh(args.msh, MPI.COMM_WORLD, d, ("base", "axis", "surface"))
    else:
        domain = pile(MPI.COMM_WORLD, R, args.slope, h, d, layers=staged)
    domain = axisymmetric(domain) if axi else domain

    # conditions and solve: by the dynamics, or elastic solve(s)
    solve = build_dynamically if args.method == "dynamic" else solve_static
    problem, stress, status, diagnostics, common, extra, mass = solve(domain, mat, args, petsc, out)

    # observe: the pressure on the base against the radius
    base_pressure = BasePressure(domain.mesh, R, d, 1e-6 * H, args.density * G * H, axisymmetric=axi)
    # the slope's horizontal projection and the exact shape's volume: of the half wedge (per unit
    # length), of the quarter cone (3D) or of the whole cone (axisymmetric)
    projected = {"plane strain": R, "3D": math.pi * R**2 / 4, "axisymmetric": math.pi * R**2}[domain.kind]
    shape = {"plane strain": R * H / 2, "3D": math.pi * R**2 * H / 12, "axisymmetric": math.pi * R**2 * H / 3}
    results = {
        "method": args.method,
        "base": args.base,
        "construction": args.construction,
        "layers": args.layers if staged else 1,
        "slope_deg": args.slope,
        "height": H,
        "weight": G * mass,
        "weight_exact_shape": args.density * G * shape[domain.kind],
        "surface_load": args.surface_pressure * projected if args.method == "dynamic" else 0.0,
        "base_force": float(problem.reaction("base")[up]),
        **base_pressure(stress),
        "stability_angle_deg_infinite_layer": closed_forms.incline_stability_deg(mat, strict=False),
        **extra,
        "yield": diagnostics,
        "profile": base_pressure.profile,
    }
    others = None
    if args.method == "dynamic":
        # the headline from the nodal reactions; the cells' read-off (DG0 stress of the P1
        # fillings, alternating between the cells on the base and those above them) kept
        # beside it: docs/static_scenes.md, "The read-off"
        cells = {
            k: results[k]
            for k in ("base_pressure_integral", "dip_ratio", "r_max_over_R", "p_apex_over_rho_g_H")
        }
        results["base_pressure_cells"] = cells | {"profile": base_pressure.profile}
        nodal = nodal_base_pressure(problem, base_pressure, d, h)
        results |= {k: nodal[k] for k in cells} | {"profile": {"r": nodal["r"], "p_base": nodal["p_base"]}}
        results |= {"read_off": nodal["read_off"], "base_pressure_nodes": nodal["nodes"]}
        others = {nodal["read_off"]: results["profile"], "single nodes": nodal["nodes"]}
    label = f"Coulomb mu = {args.base_mu}" if args.base_mu else args.base
    title = (
        f"GSH pile ({domain.kind}), slope {args.slope} deg, base {label}, {args.method}, {args.construction}"
    )
    base_pressure.png(out, "base_pressure.png", f"{title}: dip ratio {results['dip_ratio']:.3f}", others)
    return status, {**common, "results": results}


def check(args, petsc):
    """The options' checks, before the mesh is built."""
    scene.check_base(args)
    layers_ok = args.construction == "one-go" or 2 <= args.layers <= 100
    scene.require(layers_ok, f"--layers = {args.layers}: a staged construction needs 2 to 100 layers")
    core_ok = 0.0 <= args.core < 1.0
    scene.require(core_ok, f"--core is a fraction of the base radius, in [0, 1); got {args.core}")
    if args.method == "dynamic":
        scene.filling_from_args(args, petsc, args.surface_pressure).validate()
        rigid = not (args.base_sag or args.base_stiffness)
        scene.require(rigid, "--method dynamic builds on a rigid base: no --base-sag, --base-stiffness")


if __name__ == "__main__":
    sys.exit(scene.run("pile", main, cli()))
