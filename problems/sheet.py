"""Point load on a granular sheet: the response function of the base stress.

A layer of thickness h (``--thicknesses``: several) on a rigid rough base between distant
frictionless side walls, pre-compressed by gravity and an optional ``--surcharge``, plus a
small extra pressure on a patch of the top (``--load-ratio``). The response function is the
extra vertical base stress against horizontal distance, compared with isotropic linear
elasticity at the tangent moduli of the pre-stressed state. Physics and options:
docs/static_scenes.md, "The point-loaded sheet".

    mpirun -n 2 python problems/sheet.py [--thicknesses 0.05,0.1,0.2] [--surcharge 1000]
"""

from __future__ import annotations

import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.constants import G
from gsh_fem.io import scene
from gsh_fem.io.exports import Profile, log_slope, response_summary, response_widths
from gsh_fem.io.plots import lines_png
from gsh_fem.meshes.sheet import sheet
from gsh_fem.static.problem import StaticProblem, fixed, pressure, roller


def cli():
    p = scene.parser(__doc__.split("\n")[0])
    p.add_argument("--dim", type=int, default=2, choices=(2, 3))
    p.add_argument(
        "--thicknesses", type=scene.float_list, default="0.05,0.1,0.2", help="layer thicknesses h, m"
    )
    p.add_argument("--width-ratio", type=float, default=None, help="L / h (default 5 in 2D, 2.5 in 3D)")
    p.add_argument("--patch-ratio", type=float, default=None, help="a / h (default 0.1 in 2D, 0.3 in 3D)")
    p.add_argument("--cells", type=int, default=None, help="cells across h (default 12 in 2D, 3 in 3D)")
    p.add_argument("--density", type=float, default=1500.0, help="kg/m^3")
    p.add_argument("--surcharge", type=float, default=0.0, help="uniform pressure on the top, Pa")
    p.add_argument("--load-ratio", type=float, default=0.05, help="patch pressure / base pre-stress")
    p.add_argument("--yield-treatment", default="plastic", choices=("plastic", "none"), help="see the docs")
    return p


def one_sheet(args, petsc, mat, h):
    """The unloaded and the loaded sheet of thickness h: (summary row, (x, GSH and linear
    responses), the loaded problem, its result)."""
    d, up = args.dim, args.dim - 1

    # geometry: the layer of width L with the patch of width a, refined under it
    L = (args.width_ratio or (5.0 if d == 2 else 2.5)) * h
    a = (args.patch_ratio or (0.1 if d == 2 else 0.3)) * h
    cells = args.cells or (12 if d == 2 else 3)
    domain = sheet(MPI.COMM_WORLD, h, L, a, h / cells, d, refinement=0.2 if d == 2 else 0.5)

    # conditions: rough base, frictionless side walls, gravity, the surcharge and the patch load
    patch_p = args.load_ratio * (args.surcharge + args.density * G * h)
    opts = scene.options_from_args(args, petsc)
    opts.yield_treatment = args.yield_treatment
    walls = [roller("walls_x", 0)] + ([roller("walls_y", 1)] if d == 3 else [])
    common = dict(gravity=[0.0] * up + [-G], supports=[fixed("base"), *walls], options=opts)
    surcharge = [pressure("top", args.surcharge), pressure("patch", args.surcharge)] if args.surcharge else []

    # solve: without and with the patch load
    A = StaticProblem(domain, mat, args.density, tractions=surcharge, **common)
    ra = A.solve()
    B = StaticProblem(domain, mat, args.density, tractions=[*surcharge, pressure("patch", patch_p)], **common)
    rb = B.solve()

    # observe: the extra base stress (GSH, and the tangent linear elasticity) along x
    xc = min(3 * h, L)
    x = np.unique(np.r_[np.linspace(0.0, xc, 601), np.linspace(xc, L, 101)])
    base = Profile(domain.mesh, x, 0, [0.0] * up + [1e-6 * h])
    sA, sB = base(A.fields()["stress"])[:, up, up], base(B.fields()["stress"])[:, up, up]
    _, sle = A.tangent_linear_response([pressure("patch", patch_p)])
    r_gsh, r_le = sB - sA, base(sle)[:, up, up]
    F = patch_p * (a if d == 2 else a * a)
    dR = B.reaction("base")[up] - A.reaction("base")[up]
    hw_le, sd_le = response_widths(x, r_le)
    row = {"thickness": h, "status": [ra.status, rb.status], "force": F, "base_reaction_change": dR}
    row |= response_summary(x, r_gsh, d, h) | {"hwhm_linear": hw_le, "std_linear": sd_le}
    row |= {"dofs": A.num_dofs(), "cells": domain.num_cells()}
    row["seconds"] = ra.timings["total_solve"] + rb.timings["total_solve"]
    return row, (x, r_gsh, r_le), B, rb


def main(args, petsc, out):
    mat = scene.material_from_args(args)
    hs = args.thicknesses
    scene.require(all(v > 0 for v in hs), f"--thicknesses must be positive numbers, got {args.thicknesses}")
    rows, curves, status = [], [], "ok"
    for h in hs:
        row, curve, B, rb = one_sheet(args, petsc, mat, h)
        fields = B.fields()  # each thickness is its own mesh: its own field file
        row["fields"] = f"sheet_h{h:g}.xdmf"
        scene.write_fields(out, f"sheet_h{h:g}", fields)
        rows.append(row)
        curves.append(curve)
        if row["status"] != ["ok", "ok"]:
            status = next(s for s in row["status"][::-1] if s != "ok")
        scene.say(
            args,
            f"  h = {h}: HWHM/h = {row['hwhm_over_h']:.3f} (linear {row['hwhm_linear'] / h:.3f}), "
            f"integral/F = {row['response_integral'] / row['force']:.4f}",
        )
    out.field_png("P.png", fields["P"], f"P (Pa), thickness h = {hs[-1]:g} m, with the patch load")
    responses = {"xlim": (-3, 3), "xlabel": "x / h", "ylabel": "extra base stress x h / F", "legend": 7}
    responses["lines"] = []
    for k, (h, (x, rg, rl), row) in enumerate(zip(hs, curves, rows, strict=True)):
        xs, scale, color = np.r_[-x[::-1], x] / h, h / row["force"], f"C{k}"
        responses["lines"] += [
            (xs, np.r_[rg[::-1], rg] * scale, "-", {"color": color, "label": f"GSH h = {h}"}),
            (
                xs,
                np.r_[rl[::-1], rl] * scale,
                "--",
                {"color": color, "label": f"isotropic tangent LE h = {h}"},
            ),
        ]
    widths = {"xlabel": "thickness h (m)", "ylabel": "response half width (m)", "legend": None}
    widths["lines"] = [
        (hs, [r["hwhm"] for r in rows], "o-", {"label": "GSH HWHM"}),
        (hs, [r["hwhm_linear"] for r in rows], "s--", {"label": "isotropic tangent LE HWHM"}),
    ]
    out.png("response.png", lambda path: lines_png(path, [responses, widths], figsize=(10, 4.2)))
    results = {
        "sheets": rows,
        "width_exponent": log_slope(hs, [r["hwhm"] for r in rows]),
        "surcharge": args.surcharge,
        "profiles": [{"x": c[0], "gsh": c[1], "linear": c[2]} for c in curves],
    }
    return status, scene.summary(B, rb, B.domain, mat, results)


if __name__ == "__main__":
    sys.exit(scene.run("sheet", main, cli()))
