"""Point load on a granular sheet: the response function of the base stress.

A layer of thickness h on a rigid rough base between distant frictionless side walls, pre-
compressed by gravity and an optional surcharge, plus a small extra pressure on a patch of the
top. The response function is the extra vertical base stress against horizontal distance
(loaded minus unloaded GSH solutions); it integrates to the extra force. It is compared with
isotropic linear elasticity at the tangent moduli of the pre-stressed state (bulk 1.5 B
sqrt(Delta_0), shear A sqrt(Delta_0), varying in space), which lacks the stress-induced
anisotropy of the GSH tangent. Several thicknesses (``--thicknesses``) give the width against h.

    mpirun -n 2 python problems/sheet.py [--thicknesses 0.05,0.1,0.2] [--surcharge 1000]
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem.petsc import LinearProblem
from mpi4py import MPI

from gsh_fem.constants import G
from gsh_fem.fem import solvers
from gsh_fem.fem.probe import Probe
from gsh_fem.io import scene
from gsh_fem.material import ufl_law as forms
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
    p.add_argument(
        "--load-ratio", type=float, default=0.05, help="patch pressure / vertical pre-stress at the base"
    )
    p.add_argument(
        "--yield-treatment",
        default="plastic",
        choices=("plastic", "none"),
        help="the patch edges are singular: plastic holds the small region beyond yield",
    )
    return p


def widths(x: np.ndarray, r: np.ndarray) -> tuple[float, float]:
    """(half width at half maximum, standard deviation) of a response r(x) on x >= 0 (even)."""
    peak = float(r.max())
    above = np.nonzero(r >= 0.5 * peak)[0]
    hwhm = float(x[above[-1]]) if len(above) else float("nan")
    std = math.sqrt(float(np.trapezoid(x**2 * r, x) / np.trapezoid(r, x)))
    return hwhm, std


def tangent_linear_response(problem: StaticProblem, patch_p: float, mat) -> fem.Function:
    """Isotropic linear elasticity at the tangent moduli of the pre-stressed state, under the
    patch load alone (same mesh, space, supports)."""
    V = problem.V
    D0 = ufl.max_value(-ufl.tr(problem.strain), 0.0)
    B = problem.B
    K, Gm = 1.5 * B * ufl.sqrt(D0), B / mat.xi * ufl.sqrt(D0)
    du, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    e_du, e_v = forms.strain_tensor(du), forms.strain_tensor(v)
    q = problem.opts.qdeg
    a = (K * ufl.tr(e_du) * ufl.tr(e_v) + 2 * Gm * ufl.inner(ufl.dev(e_du), ufl.dev(e_v))) * ufl.dx(
        metadata={"quadrature_degree": q}
    ) + problem.opts.stiffness_floor * (problem.K_ref * ufl.tr(e_du) * ufl.tr(e_v)) * ufl.dx
    ds = ufl.Measure("ds", domain=V.mesh, subdomain_data=problem.domain.facet_tags)
    n = ufl.FacetNormal(V.mesh)
    L = -patch_p * ufl.dot(n, v) * ds(problem.domain.tag("patch"))
    u = fem.Function(V, name="linear_response")
    prefix = solvers.unique_prefix("sheet_le")
    opts = {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps"}
    gdim, fdim = V.mesh.geometry.dim, V.mesh.topology.dim - 1
    zero = [
        fem.dirichletbc(
            np.zeros(gdim), fem.locate_dofs_topological(V, fdim, problem.domain.facets("base")), V
        )
    ]
    for k, name in enumerate(("walls_x", "walls_y")[: gdim - 1]):  # frictionless side walls
        dofs = fem.locate_dofs_topological(V.sub(k), fdim, problem.domain.facets(name))
        zero.append(fem.dirichletbc(0.0, dofs, V.sub(k)))
    LinearProblem(a, L, bcs=zero, u=u, petsc_options_prefix=prefix, petsc_options=opts).solve()
    solvers.clear_options(prefix, opts)
    return u


def one_sheet(args, petsc, mat, h, comm):
    d = args.dim
    L = (args.width_ratio or (5.0 if d == 2 else 2.5)) * h
    a = (args.patch_ratio or (0.1 if d == 2 else 0.3)) * h
    cells = args.cells or (12 if d == 2 else 3)
    domain = sheet(comm, h, L, a, h / cells, d, refinement=0.2 if d == 2 else 0.5)
    up = d - 1

    gravity = [0.0] * d
    gravity[up] = -G
    base_p = args.surcharge + args.density * G * h
    patch_p = args.load_ratio * base_p
    opts = scene.options_from_args(args, petsc)
    opts.yield_treatment = args.yield_treatment
    walls = [roller("walls_x", 0)] + ([roller("walls_y", 1)] if d == 3 else [])
    common = dict(gravity=gravity, supports=[fixed("base"), *walls], options=opts)
    surcharge = [pressure("top", args.surcharge), pressure("patch", args.surcharge)] if args.surcharge else []
    A = StaticProblem(domain, mat, args.density, tractions=surcharge, **common)
    ra = A.solve()
    B = StaticProblem(domain, mat, args.density, tractions=[*surcharge, pressure("patch", patch_p)], **common)
    rb = B.solve()
    xc = min(3 * h, L)
    x = np.unique(np.r_[np.linspace(0.0, xc, 601), np.linspace(xc, L, 101)])
    pts = np.zeros((len(x), 3))
    pts[:, 0] = x
    pts[:, up] = 1e-6 * h
    probe = Probe(domain.mesh, pts)
    sA = probe(A.fields()["stress"]).reshape(-1, 3, 3)[:, up, up]
    sB = probe(B.fields()["stress"]).reshape(-1, 3, 3)[:, up, up]
    ule = tangent_linear_response(A, patch_p, mat)
    W = fem.functionspace(domain.mesh, ("DG", max(A.opts.degree - 1, 0), (3, 3)))
    sle = fem.Function(W)
    e = forms.strain_tensor(ule)
    D0 = ufl.max_value(-ufl.tr(A.strain), 0.0)
    K, Gm = 1.5 * A.B * ufl.sqrt(D0), A.B / mat.xi * ufl.sqrt(D0)
    sig = -(K * ufl.tr(e) * ufl.Identity(3) + 2 * Gm * ufl.dev(e))  # compression positive
    sle.interpolate(fem.Expression(sig, W.element.interpolation_points))
    r_gsh, r_le = sB - sA, probe(sle).reshape(-1, 3, 3)[:, up, up]
    F = patch_p * (a if d == 2 else a * a)
    dR = B.reaction("base")[up] - A.reaction("base")[up]
    if d == 2:
        integral = 2 * float(np.trapezoid(r_gsh, x))
    else:  # from the profile along x, taking the response as axisymmetric
        integral = 2 * math.pi * float(np.trapezoid(r_gsh * x, x))
    hw, sd = widths(x, r_gsh)
    hw_le, sd_le = widths(x, r_le)
    peak_x = float(x[int(np.argmax(r_gsh))])
    row = {
        "thickness": h,
        "status": [ra.status, rb.status],
        "force": F,
        "base_reaction_change": dR,
        "response_integral": integral,
        "hwhm": hw,
        "std": sd,
        "hwhm_over_h": hw / h,
        "std_over_h": sd / h,
        "hwhm_linear": hw_le,
        "std_linear": sd_le,
        "peak_at_x_over_h": peak_x / h,
        "double_peak": bool(peak_x > 0.05 * h),
        "dofs": A.num_dofs(),
        "cells": domain.num_cells(),
        "seconds": ra.timings["total_solve"] + rb.timings["total_solve"],
    }
    return row, (x, r_gsh, r_le), (A, B, domain), ra, rb


def main(args, petsc, out):
    comm = MPI.COMM_WORLD
    mat = scene.material_from_args(args)
    hs = args.thicknesses
    if any(not (v > 0) for v in hs):
        from gsh_fem.errors import InputError

        raise InputError(f"--thicknesses must be positive numbers, got {args.thicknesses}")
    rows, curves, status, last = [], [], "ok", None
    for h in hs:
        row, curve, objs, ra, rb = one_sheet(args, petsc, mat, h, comm)
        rows.append(row)
        curves.append(curve)
        last = (objs, ra, rb)
        if ra.status != "ok" or rb.status != "ok":
            status = rb.status if rb.status != "ok" else ra.status
        if comm.rank == 0 and not args.quiet:
            print(
                f"  h = {h}: HWHM/h = {row['hwhm_over_h']:.3f} (linear {row['hwhm_linear'] / h:.3f}), "
                f"integral/F = {row['response_integral'] / row['force']:.4f}",
                flush=True,
            )
    (A, B, domain), ra, rb = last
    fields = B.fields()
    scene.write_fields(out, "sheet", fields)
    out.field_png("P.png", fields["P"], "P (Pa)")

    def draw(path):
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(10, 4.2))
        for h, (x, rg, rl), row in zip(hs, curves, rows, strict=True):
            F = row["force"]
            line = ax[0].plot(np.r_[-x[::-1], x] / h, np.r_[rg[::-1], rg] * h / F, label=f"GSH h = {h}")
            ax[0].plot(
                np.r_[-x[::-1], x] / h,
                np.r_[rl[::-1], rl] * h / F,
                "--",
                color=line[0].get_color(),
                label=f"isotropic tangent LE h = {h}",
            )
        ax[0].set_xlim(-3, 3)
        ax[0].set_xlabel("x / h")
        ax[0].set_ylabel("extra base stress x h / F")
        ax[0].legend(fontsize=7)
        ax[1].plot(hs, [r["hwhm"] for r in rows], "o-", label="GSH HWHM")
        ax[1].plot(hs, [r["hwhm_linear"] for r in rows], "s--", label="isotropic tangent LE HWHM")
        ax[1].set_xlabel("thickness h (m)")
        ax[1].set_ylabel("response half width (m)")
        ax[1].legend()
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    out.png("response.png", draw)
    slope = float(np.polyfit(np.log(hs), np.log([r["hwhm"] for r in rows]), 1)[0]) if len(hs) > 1 else None
    results = {
        "sheets": rows,
        "width_exponent": slope,
        "surcharge": args.surcharge,
        "profiles": [{"x": c[0], "gsh": c[1], "linear": c[2]} for c in curves],
    }
    summary = scene.summary(B, rb, domain, mat, results)
    return status, summary


if __name__ == "__main__":
    sys.exit(scene.run("sheet", main, cli()))
