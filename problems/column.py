"""Granular column under gravity on a rigid base: the static demo scene.

With frictionless walls the state is uniaxial strain, which GSH solves in closed form: the
vertical stress is the weight above, sigma_zz = q + rho g (H - z), and the lateral ratio
K0 = sigma_xx/sigma_zz = (1 - 1/(3 xi))/(1 + 5/(3 xi)) = 0.4 for every B and Delta. The scene
checks both against the FEM solution (and the settlement of the top). Rough walls (``--walls
rough``) hold part of the weight by friction (the Janssen effect, full scene in silo.py) and put
the top corners beyond the static yield surface, which the solver reports.

    mpirun -n 2 python problems/column.py [--dim 3] [--h 0.02] [--walls rough] [-snes_monitor]
"""

from __future__ import annotations

import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.constants import G
from gsh_fem.fem.domain import read_msh
from gsh_fem.fem.probe import Probe
from gsh_fem.io import scene
from gsh_fem.material import pointwise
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


def uniaxial_closed_form(mat, rho, g, H, q, z):
    """sigma_zz(z), Delta(z) and the top settlement of the uniaxial column."""
    up = np.zeros((3, 3))
    up[2, 2] = -1.0
    c0 = pointwise.stress(up, rho, mat)[2, 2]  # pi_zz = c0 Delta^1.5 on this strain path
    sigma = q + rho * g * (H - z)
    zz = np.linspace(0.0, H, 4001)
    Delta = ((q + rho * g * (H - zz)) / c0) ** (2.0 / 3.0)
    settlement = float(np.sum(0.5 * (Delta[1:] + Delta[:-1]) * np.diff(zz)))
    return sigma, settlement


def main(args, petsc, out):
    comm = MPI.COMM_WORLD
    mat = scene.material_from_args(args)
    opts = scene.options_from_args(args, petsc)
    d, W, H = args.dim, args.width, args.height
    h = args.h or (H / 40 if d == 2 else H / 12)
    if args.msh:
        domain = read_msh(args.msh, comm, d, required=("base", "walls_x", "top"))
    else:
        domain = column(comm, W, H, h, dim=d)
    up = d - 1
    if args.walls == "frictionless":
        supports = [roller("base", up), roller("walls_x", 0)] + ([roller("walls_y", 1)] if d == 3 else [])
    else:
        supports = [fixed("base"), fixed("walls_x")] + ([fixed("walls_y")] if d == 3 else [])
    gravity = [0.0] * d
    gravity[up] = -G
    tractions = [pressure("top", args.surcharge)] if args.surcharge else []
    problem = StaticProblem(
        domain, mat, args.density, gravity=gravity, supports=supports, tractions=tractions, options=opts
    )
    if comm.rank == 0 and not args.quiet:
        print(
            f"column {d}D, {domain.num_cells()} cells, {problem.num_dofs()} dofs, walls {args.walls}",
            flush=True,
        )
    result = problem.solve()

    fields = problem.fields()
    scene.write_fields(out, "column", fields)
    out.field_png("P.png", fields["P"], "P (Pa)")
    out.field_png("Y.png", fields["Y"], "Y = (u_s/Delta)/sqrt(2 xi)")

    # vertical profile on the axis
    z = np.linspace(0.0, H, 41)[:-1] + H / 80
    pts = np.zeros((len(z), 3))
    pts[:, 0] = W / 2
    if d == 3:
        pts[:, 1] = W / 2
    pts[:, up] = z
    probe = Probe(domain.mesh, pts)
    s = probe(fields["stress"]).reshape(-1, 3, 3)
    s_v, s_h = s[:, up, up], s[:, 0, 0]
    g = G
    exact, settlement = uniaxial_closed_form(mat, args.density, g, H, args.surcharge, z)
    top = np.zeros((1, 3))
    top[0, 0] = W / 2
    top[0, up] = H
    if d == 3:
        top[0, 1] = W / 2
    w_top = -Probe(domain.mesh, top)(fields["displacement"])[0, up]
    inner = z < 0.9 * H  # away from the free surface, where Delta -> 0
    results = {
        "walls": args.walls,
        "K_axis_mean": float(np.mean(s_h[inner] / s_v[inner])),
        "K_axis_range": [float(np.min(s_h[inner] / s_v[inner])), float(np.max(s_h[inner] / s_v[inner]))],
        "K0_closed_form": (1 - 1 / (3 * mat.xi)) / (1 + 5 / (3 * mat.xi)),
        "sigma_zz_axis_rel_error_max": float(np.max(np.abs(s_v[inner] - exact[inner]) / exact[inner])),
        "base_sigma_zz_axis": float(s_v[0]),
        "top_settlement": float(w_top),
        "top_settlement_closed_form": settlement,
        "yield": result.diagnostics,
        "profile": {"z": z, "sigma_zz": s_v, "sigma_xx": s_h, "sigma_zz_closed_form": exact},
    }

    def draw(path):
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(9, 4.5))
        ax[0].plot(s_v / 1e3, H - z, "o", ms=3, label="FEM sigma_zz (axis)")
        ax[0].plot(exact / 1e3, H - z, "-", label="uniaxial closed form")
        ax[0].plot(s_h / 1e3, H - z, "s", ms=3, label="FEM sigma_xx (axis)")
        ax[0].invert_yaxis()
        ax[0].set_xlabel("stress (kPa)")
        ax[0].set_ylabel("depth (m)")
        ax[0].legend()
        ax[1].plot(s_h / s_v, H - z, "o-", ms=3, label="FEM")
        ax[1].axvline(results["K0_closed_form"], color="k", ls="--", label="K0 = 0.4")
        ax[1].invert_yaxis()
        if args.walls == "frictionless":
            ax[1].set_xlim(0.3, 0.5)
        ax[1].set_xlabel("K = sigma_xx / sigma_zz")
        ax[1].legend()
        fig.suptitle(f"GSH column {d}D, walls {args.walls}, status {result.status}")
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    out.png("profiles.png", draw)
    summary = scene.summary(problem, result, domain, mat, results)
    return result.status, summary


if __name__ == "__main__":
    sys.exit(scene.run("column", main, cli()))
