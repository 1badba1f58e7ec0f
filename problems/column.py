"""Granular column under gravity on a rigid base: the static demo scene.

Frictionless walls (the default) give uniaxial strain, which GSH solves in closed form: the
scene checks sigma_zz, K0 = sigma_xx/sigma_zz and the settlement of the top against it.
``--walls rough`` holds part of the weight by wall friction (the Janssen effect, see silo.py).
Physics and options: docs/static_scenes.md, "The column (column.py)".

    mpirun -n 2 python problems/column.py [--dim 3] [--h 0.02] [--walls rough] [-snes_monitor]
"""

from __future__ import annotations

import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.constants import G
from gsh_fem.fem.domain import read_msh
from gsh_fem.io import scene
from gsh_fem.io.exports import Profile
from gsh_fem.io.plots import lines_png
from gsh_fem.material import closed_forms
from gsh_fem.meshes.column import column
from gsh_fem.static.problem import StaticProblem, fixed, pressure, roller


def cli():
    p = scene.parser(__doc__.split("\n")[0])
    p.add_argument("--dim", type=int, default=2, choices=(2, 3))
    p.add_argument("--width", type=float, default=0.2, help="m")
    p.add_argument("--height", type=float, default=1.0, help="m")
    p.add_argument(
        "--h",
        type=scene.positive_float,
        default=None,
        help="mesh size, m (default height/40 in 2D, /12 in 3D)",
    )
    p.add_argument("--density", type=float, default=1500.0, help="kg/m^3")
    p.add_argument("--surcharge", type=float, default=0.0, help="pressure on the top, Pa")
    p.add_argument("--walls", default="frictionless", choices=("frictionless", "rough"))
    return p


def main(args, petsc, out):
    comm = MPI.COMM_WORLD
    d, W, H = args.dim, args.width, args.height
    up = d - 1

    # geometry: a rectangle (2D) or a square prism (3D), or the user's mesh
    h = args.h or (H / 40 if d == 2 else H / 12)
    if args.msh:
        domain = read_msh(args.msh, comm, d, required=("base", "walls_x", "top"))
    else:
        domain = column(comm, W, H, h, dim=d)

    # material
    mat = scene.material_from_args(args)

    # conditions: the base and the walls, gravity, an optional surcharge on the top
    if args.walls == "frictionless":
        supports = [roller("base", up), roller("walls_x", 0)] + ([roller("walls_y", 1)] if d == 3 else [])
    else:
        supports = [fixed("base"), fixed("walls_x")] + ([fixed("walls_y")] if d == 3 else [])
    gravity = [0.0] * d
    gravity[up] = -G
    tractions = [pressure("top", args.surcharge)] if args.surcharge else []

    # solve
    opts = scene.options_from_args(args, petsc)
    problem = StaticProblem(
        domain, mat, args.density, gravity=gravity, supports=supports, tractions=tractions, options=opts
    )
    if comm.rank == 0 and not args.quiet:
        print(
            f"column {d}D, {domain.num_cells()} cells, {problem.num_dofs()} dofs, walls {args.walls}",
            flush=True,
        )
    result = problem.solve()

    # observe: the fields, the stresses on the axis and the settlement of the top
    fields = problem.fields()
    scene.write_fields(out, "column", fields)
    out.field_png("P.png", fields["P"], "P (Pa)")
    out.field_png("Y.png", fields["Y"], "Y = (u_s/Delta)/sqrt(2 xi)")
    axis = [W / 2] + ([W / 2] if d == 3 else [])
    z = np.linspace(0.0, H, 41)[:-1] + H / 80
    s = Profile(domain.mesh, z, up, axis)(fields["stress"])
    s_v, s_h = s[:, up, up], s[:, 0, 0]
    w_top = -Profile(domain.mesh, [H], up, axis)(fields["displacement"])[0, up]
    exact, settlement = closed_forms.uniaxial_column(mat, args.density, H, args.surcharge, z)
    inner = z < 0.9 * H  # away from the free surface, where Delta -> 0
    K = s_h[inner] / s_v[inner]
    results = {
        "walls": args.walls,
        "K_axis_mean": float(np.mean(K)),
        "K_axis_range": [float(np.min(K)), float(np.max(K))],
        "K0_closed_form": closed_forms.K0(mat),
        "sigma_zz_axis_rel_error_max": float(np.max(np.abs(s_v[inner] - exact[inner]) / exact[inner])),
        "base_sigma_zz_axis": float(s_v[0]),
        "top_settlement": float(w_top),
        "top_settlement_closed_form": settlement,
        "yield": result.diagnostics,
        "profile": {"z": z, "sigma_zz": s_v, "sigma_xx": s_h, "sigma_zz_closed_form": exact},
    }
    stresses = {
        "lines": [
            (s_v / 1e3, H - z, "o", {"ms": 3, "label": "FEM sigma_zz (axis)"}),
            (exact / 1e3, H - z, "-", {"label": "uniaxial closed form"}),
            (s_h / 1e3, H - z, "s", {"ms": 3, "label": "FEM sigma_xx (axis)"}),
        ],
        "invert_y": True,
        "xlabel": "stress (kPa)",
        "ylabel": "depth (m)",
        "legend": None,
    }
    ratio = {
        "lines": [(s_h / s_v, H - z, "o-", {"ms": 3, "label": "FEM"})],
        "vlines": [(results["K0_closed_form"], {"color": "k", "ls": "--", "label": "K0 = 0.4"})],
        "invert_y": True,
        "xlabel": "K = sigma_xx / sigma_zz",
        "legend": None,
    }
    if args.walls == "frictionless":
        ratio["xlim"] = (0.3, 0.5)
    title = f"GSH column {d}D, walls {args.walls}, status {result.status}"
    out.png("profiles.png", lambda path: lines_png(path, [stresses, ratio], title, (9, 4.5)))
    return result.status, scene.summary(problem, result, domain, mat, results)


if __name__ == "__main__":
    sys.exit(scene.run("column", main, cli()))
