"""Biaxial (plane-strain) compression of a dense sample with a dented side: a shear band, by the GSH dynamics.

A W x H specimen between ``--platens`` (smooth: the base holds its middle cell sideways), its
sides under the confining pressure ``--p0``, shortened at the true axial strain ``--rate`` to
``--strain``. A smooth dent (depth ``--dent``, half-width W/8) in the left side at mid-height
seeds the band (the isotropic start at p0 is in equilibrium on any shape). The sample is
slender, H = 3 W (24 x 72 mm, 48 x 144 grain diameters): a band leaving the dent at about 45 deg
then runs out through the opposite side; in a 1:2 sample it would end in a platen's corner,
and a wedge of two conjugate bands under the top platen forms instead (docs/dynamics.md);
``--strain-gradient`` switches the material's gradient energy on (its length:
``gradient_length`` grain diameters; ``--h-band`` meshes a strip along the band finer). The
band is read off the shear rate v_s at the end (gsh_fem.io.bands), and along the run at
``--band-strains``: angle from the vertical against Coulomb (45 - phi/2) and Roscoe
(45 - psi/2), width in grain diameters. Results: curves.csv, band.csv, localisation.csv (the
share of the shearing in the 20% of the area that shears most, along the run), biaxial.png,
v_s.png (the band drawn over it), fields.xdmf, summary.json (``band``, ``bands_along``). Docs:
docs/dynamics.md, "Shear bands (biaxial.py)".

    mpirun -n 2 python problems/biaxial.py --strain-gradient --yield-treatment plastic \
        --jacobian-reuse 0.1 [--h 0.00133] [--h-band 0.0005]
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.conditions.boundary import Support, Traction
from gsh_fem.dynamic import checkpoint
from gsh_fem.dynamic.fields import DynamicFields, yield_ratio
from gsh_fem.dynamic.problem import DynamicProblem, isotropic_state
from gsh_fem.dynamic.stepping import run
from gsh_fem.fem.domain import read_msh
from gsh_fem.homogeneous import soil_tests
from gsh_fem.io import bands, exports, scene
from gsh_fem.io.plots import triaxial_png
from gsh_fem.meshes.biaxial import BOUNDARIES, BandStrip, biaxial_sample


def arguments():
    p = scene.dynamic_parser(__doc__.split("\n")[0], restartable=True)
    p.set_defaults(degree=2)
    p.add_argument("--width", type=scene.positive_float, default=0.024, help="sample width W, m")
    p.add_argument("--height", type=scene.positive_float, default=0.072, help="sample height H, m")
    p.add_argument("--h", type=scene.positive_float, default=0.002, help="mesh size, m (l_g = 4 d = 2 mm)")
    p.add_argument("--platens", default="smooth", choices=("smooth", "rough"))
    p.add_argument("--p0", type=scene.positive_float, default=1e5, help="confining pressure, Pa")
    p.add_argument("--rate", type=scene.positive_float, default=1e-3, help="axial strain rate, 1/s")
    p.add_argument("--strain", type=scene.positive_float, default=0.15, help="final axial strain")
    p.add_argument("--rho0", type=float, default=1570.0, help="initial density, kg/m^3")
    p.add_argument(
        "--quasi-static", action="store_true", help="no inertia (the band's onset then has no time scale)"
    )
    p.add_argument("--dent", type=float, default=4e-4, help="depth of the dent, m (0: none)")
    p.add_argument(
        "--h-band",
        type=scene.positive_float,
        help="mesh size in a strip along the expected band (below --h; default: none, a uniform mesh)",
    )
    p.add_argument(
        "--band-angle",
        type=float,
        default=-39.0,
        help="the strip's angle from the vertical through the dent in the sample as built, deg "
        "(negative: down to the right; -39: the band of the h = 2 mm run)",
    )
    p.add_argument(
        "--band-strains",
        type=scene.float_list,
        default=[0.08, 0.12, 0.14],
        help="axial strains at which the band is also read along the run (summary: bands_along; "
        "those past --strain are not read)",
    )
    p.add_argument(
        "--band-half-width", type=scene.positive_float, default=0.007, help="the strip's half width, m"
    )
    return p


def read_band(pb, fields, args, d):
    """The band in the shear rate v_s on 60 rows of the middle 70% of the current sample (NaN
    outside the body)."""
    lo, hi = pb.domain.bounding_box()
    x = np.linspace(lo[0], hi[0], 241)[1:-1]
    y = np.linspace(lo[1] + 0.15 * (hi[1] - lo[1]), hi[1] - 0.15 * (hi[1] - lo[1]), 60)
    f = fields.update()["v_s"]
    rows = np.array([exports.Profile(pb.domain.mesh, x, 0, [0.0, yi])(f) for yi in y])
    band = bands.straight_band(x, y, rows)
    table = {"y": y, "v_s_max": np.nanmax(rows, axis=1), "v_s_median": np.nanmedian(rows, axis=1)}
    if band is None:
        return None, table
    return {**band.as_dict(), "width_d": band.width / d}, table


def band_lines(band: dict | None) -> list:
    """The band read (its centre line and the two edges at half maximum) over the rows that saw
    it, for the v_s picture."""
    if band is None:
        return []
    y = np.array([band["y_low"], band["y_high"]])
    half = 0.5 * band["width"] / math.cos(math.radians(band["angle_deg"]))  # along a row
    centre = band["x0"] + band["slope"] * y
    return [
        (centre, y, f"band: {band['angle_deg']:.1f} deg, {band['width_d']:.1f} d"),
        (centre - half, y, "half maximum"),
        (centre + half, y, ""),
    ]


def _first_crossing(track: dict[str, list[float]], level: float) -> float | None:
    """The axial strain at which the v_s share first reaches ``level`` (linear between writes)."""
    e, s = track["axial_strain"], track["v_s_share"]
    for k in range(1, len(s)):
        if s[k] >= level > s[k - 1]:
            return e[k - 1] + (e[k] - e[k - 1]) * (level - s[k - 1]) / (s[k] - s[k - 1])
    return None


def main(args, petsc, out):
    mat = scene.material_from_args(args)
    mat.require("transport", "d")
    scene.require_density(mat, args.rho0, "--rho0")
    scene.require(0 <= args.dent < args.width / 10, f"--dent must lie in [0, W/10), got {args.dent}")
    if args.h_band is not None:
        scene.require(not args.msh, "--h-band meshes the scene's own sample: not with --msh")
        scene.require(args.h_band < args.h, f"--h-band = {args.h_band} must lie below --h = {args.h} m")
        scene.require(
            abs(args.band_angle) < 80, f"--band-angle = {args.band_angle} must lie in (-80, 80) deg"
        )
    scene.require(
        all(0 < e < 0.5 for e in args.band_strains),
        f"--band-strains must lie in (0, 0.5), got {args.band_strains}",
    )
    scene.require(args.strain < 0.5, f"--strain must be < 0.5 (a log strain), got {args.strain}")
    ck = out.dir / "checkpoint.npz"
    scene.require_checkpoint(args, out.dir, ck.name)
    # inertia gives the band's onset its time scale; the velocity's step error is measured
    # against 10 x the platen speed, so that elastic waves need not be followed
    v_floor = 10 * args.rate * args.height
    opts = scene.dynamic_options_from_args(
        args,
        petsc,
        lagrangian=True,
        inertia=not args.quasi_static,
        v_floor=v_floor,
    )

    # geometry: the whole specimen, unstructured
    W, H = args.width, args.height
    if args.msh:
        dom = read_msh(args.msh, MPI.COMM_WORLD, 2, required=BOUNDARIES, shared_facets=True)
    else:
        strip = BandStrip(args.h_band, args.band_angle, args.band_half_width) if args.h_band else None
        dom = biaxial_sample(MPI.COMM_WORLD, W, H, args.h, dent=args.dent, strip=strip)

    # material state: isotropic at p0, with the drained plane-strain T_g of the coming rate
    T0 = soil_tests.triaxial_T_g(mat, args.rho0, args.p0, args.rate, plane_strain=True)

    # conditions: platens (the top one at constant true strain rate, reached smoothly over the
    # first 0.2% of strain: with inertia a sudden speed is a jump), membrane pressure
    ramp = 2e-3 / args.rate

    def v_top(t: float) -> float:
        start = math.sin(0.5 * math.pi * min(t / ramp, 1.0)) ** 2
        return -args.rate * H * math.exp(-args.rate * t) * start

    if args.platens == "smooth":
        platens = [Support("bottom", (1,)), Support("pin"), Support("top", (1,), (v_top,))]
    else:
        platens = [Support("bottom"), Support("pin"), Support("top", None, (0.0, v_top))]
    membrane = [Traction("left", pressure=args.p0), Traction("right", pressure=args.p0)]
    pb = DynamicProblem(
        dom, mat, isotropic_state(mat, args.rho0, args.p0, T0), platens, membrane, options=opts
    )

    # solve, read as a lab would; from the start or from the checkpoint (--restart)
    lab = exports.TriaxialReadings(pb, H, args.p0, yield_ratio)
    fields = DynamicFields(pb)
    # the localisation as it grows: the share of int v_s dA in the 20% of the area that shears
    # most (0.2 uniform, -> 1 in a band), with every field write
    track: dict[str, list[float]] = {"axial_strain": [], "v_s_share": []}
    context = scene.run_context(args, material=mat.as_dict(), petsc=petsc)
    # the band read along the run too, at the first step past each of --band-strains
    along: dict[str, dict] = {}
    counts, resume = None, None
    if args.restart:
        counts, saved = checkpoint.load(pb, ck, context)
        lab.rows, track, resume = saved["readings"], saved["track"], out.dir / saved["fields"]
        along = saved["bands_along"]
        scene.say(args, f"  restarted from {ck} at t = {pb.t:.6g} s")
    else:
        lab(pb)
    every = args.write_every
    series = exports.FieldsOverTime(out, "fields", fields.update, every, pb.t, picture="v_s", resume=resume)
    scene.say(
        args, f"biaxial sample rho0 = {args.rho0:g} ({pb.num_dofs()} dofs, gradient {opts.strain_gradient})"
    )

    pending = sorted(e for e in args.band_strains if e < args.strain and f"{e:g}" not in along)

    def on_step(p: DynamicProblem) -> None:
        lab(p)
        strain = lab.rows[-1]["axial_strain"]
        while pending and strain >= pending[0]:
            along[f"{pending.pop(0):g}"] = {
                "axial_strain": strain,
                "band": read_band(p, fields, args, mat.d)[0],
            }
        series(p)
        if args.write_every and p.steps % args.write_every == 0:
            lo, hi = p.domain.bounding_box()
            track["axial_strain"].append(math.log(H / (hi[1] - lo[1])))
            track["v_s_share"].append(exports.concentration(fields.functions["v_s"]))

    def on_checkpoint(p: DynamicProblem) -> dict:  # saved with the state: the readings, the fields
        return {
            "readings": lab.rows,
            "track": track,
            "bands_along": along,
            "fields": series.save(out.dir / "checkpoint_fields").name,
        }

    restart = {"checkpoint": ck if args.checkpoint_every else None, "checkpoint_every": args.checkpoint_every}
    restart |= {"checkpoint_context": context, "on_checkpoint": on_checkpoint, "counts": counts}
    res = run(pb, args.strain / args.rate, 1e-4 * args.strain / args.rate, on_step=on_step, **restart)
    series.close(pb.t)

    # observe: curves against the element test, the band against Coulomb and Roscoe
    c = lab.columns()
    ref = soil_tests.drained_triaxial(mat, args.rho0, args.p0, args.rate, args.strain, plane_strain=True)
    band, table = read_band(pb, fields, args, mat.d)
    angles = soil_tests.band_angles(c, args.p0)
    exports.write_table(out, "curves.csv", c)
    exports.write_table(out, "band.csv", table)
    exports.write_table(out, "localisation.csv", track)
    out.png("biaxial.png", lambda path: triaxial_png(path, {"FEM": c, "element test": ref}, "GSH biaxial"))
    out.field_png("v_s.png", fields.functions["v_s"], "v_s (1/s)", lines=band_lines(band))
    k = int(np.argmax(c["q"]))
    results = {
        "peak": {"q_over_p": float(c["q"][k] / c["p"][k]), "axial_strain": float(c["axial_strain"][k])},
        "band": band,
        "bands_along": along,
        "Y_max_end": exports.where_max(fields.functions["Y"]),
        "v_s_share_of_top_20pc_area": exports.concentration(fields.functions["v_s"]),
        "strain_at_v_s_share_0.5": _first_crossing(track, 0.5),
        "angles_deg": angles,
        **exports.run_block(res),
    }
    if band is not None:
        scene.say(args, f"band: {band['angle_deg']:.1f} deg from vertical, width {band['width_d']:.1f} d")
    status = "ok" if res.status == "ok" else "diverged"
    mesh = {**dom.describe(), "dofs": pb.num_dofs()}
    return status, {"message": res.message, "parameters": mat.as_dict(), "mesh": mesh, "results": results}


if __name__ == "__main__":
    sys.exit(scene.run("biaxial", main, arguments()))
