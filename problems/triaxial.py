"""Drained triaxial compression of loose and dense glass-bead samples, by the GSH dynamics (FEM).

A cylinder (``--dim 3``: a quarter; ``--dim axi``: its (r, z) section) or a plane-strain
specimen between rigid ``--platens``, confined by ``--p0``, compressed at the axial strain
``--rate`` to ``--strain``, one sample per ``--densities``, read off as a lab would and compared
with the element test. Results: curves_<rho>.csv, triaxial.png, fields_<rho>.xdmf, summary.json.
Docs: docs/dynamics.md, "The triaxial test (triaxial.py)".

    mpirun -n 2 python problems/triaxial.py [--dim 3|axi|2] [--platens smooth|rough] [--densities 1420,1570]
"""

from __future__ import annotations

import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

from mpi4py import MPI

from gsh_fem.conditions.boundary import Support, Traction
from gsh_fem.dynamic import checkpoint
from gsh_fem.dynamic.fields import DynamicFields, yield_ratio
from gsh_fem.dynamic.problem import DynamicProblem, isotropic_state
from gsh_fem.dynamic.stepping import run
from gsh_fem.fem.domain import axisymmetric, read_msh
from gsh_fem.homogeneous import soil_tests, waves
from gsh_fem.io import exports, scene
from gsh_fem.io.plots import triaxial_png
from gsh_fem.meshes.triaxial import triaxial_sample


def arguments():
    p = scene.dynamic_parser(__doc__.split("\n")[0], restartable=True)
    p.add_argument(
        "--dim",
        type=scene.dimension,
        default=3,
        choices=(2, 3, "axi"),
        help="3: cylinder, axi: its section, 2: plane strain",
    )
    p.add_argument("--diameter", type=float, default=0.05, help="sample diameter / width, m")
    p.add_argument("--height", type=float, default=0.1, help="sample height, m")
    p.add_argument("--h", type=scene.positive_float, default=0.0125, help="mesh size, m")
    p.add_argument("--mesh", default="layered", choices=("layered", "free"), help="3D: layered or free")
    p.add_argument(
        "--platens", default="smooth", choices=("smooth", "rough"), help="smooth: free radial slip"
    )
    p.add_argument("--p0", type=float, default=1e5, help="confining pressure, Pa")
    p.add_argument("--rate", type=float, default=1e-3, help="axial strain rate, 1/s")
    p.add_argument("--strain", type=float, default=0.3, help="final axial strain")
    p.add_argument(
        "--densities", type=scene.float_list, default="1440,1560", help="initial densities, kg/m^3"
    )
    return p


def test_one(dom, mat, rho0, args, petsc, out):
    """One sample, from its start or its checkpoint: (run result, curves, problem)."""
    # conditions: the platens, the symmetry planes, the membrane; an isotropic start
    gdim, up, H0 = dom.gdim, dom.gdim - 1, args.height

    def v_top(t: float) -> float:  # constant true strain rate: the platen follows H0 exp(-rate t)
        return -args.rate * H0 * math.exp(-args.rate * t)

    if args.platens == "smooth":
        platens = [Support("bottom", (up,)), Support("top", (up,), (v_top,))]
    else:
        platens = [Support("bottom"), Support("top", None, (0.0,) * up + (v_top,))]
    symmetry = [Support("sym_x", (0,))] + ([Support("sym_y", (1,))] if gdim == 3 else [])
    T0 = soil_tests.triaxial_T_g(mat, rho0, args.p0, args.rate, plane_strain=args.dim == 2)
    opts = scene.dynamic_options_from_args(args, petsc, lagrangian=True)
    state, membrane = isotropic_state(mat, rho0, args.p0, T0), [Traction("side", pressure=args.p0)]
    pb = DynamicProblem(dom, mat, state, platens + symmetry, membrane, options=opts)

    # solve, reading it off as a lab would at each step
    label = f"{rho0:.0f}"
    lab = exports.TriaxialReadings(pb, args.height, args.p0, yield_ratio)
    ck = out.dir / f"checkpoint_{label}.npz"
    context = scene.run_context(args, material=mat.as_dict(), rho0=rho0, petsc=petsc)
    counts, resume = None, None
    if args.restart and ck.is_file():  # (a sample not begun before the stop has none)
        counts, saved = checkpoint.load(pb, ck, context)
        lab.rows, resume = saved["readings"], out.dir / saved["fields"]
        scene.say(args, f"  restarted from {ck} at t = {pb.t:.6g} s")
    else:
        lab(pb)
    update, every = DynamicFields(pb).update, args.write_every
    fields = exports.FieldsOverTime(out, f"fields_{label}", update, every, pb.t, resume=resume)

    def on_step(p: DynamicProblem) -> None:
        lab(p)
        fields(p)

    def on_checkpoint(p: DynamicProblem) -> dict:  # saved with the state: the readings, the fields
        return {"readings": lab.rows, "fields": fields.save(out.dir / f"checkpoint_{label}_fields").name}

    scene.say(args, f"sample rho0 = {label} kg/m^3 ({pb.num_dofs()} dofs, {args.platens} platens)")
    t_end, every = args.strain / args.rate, args.checkpoint_every
    restart = {"checkpoint": ck if every else None, "checkpoint_every": every, "checkpoint_context": context}
    restart |= {"on_checkpoint": on_checkpoint, "counts": counts}
    res = run(pb, t_end, 1e-4 * args.strain / args.rate, on_step=on_step, **restart)
    fields.close(pb.t)
    return res, lab.columns(), pb


def main(args, petsc, out):
    mat = scene.material_from_args(args)
    mat.require("transport")
    for r in args.densities:
        scene.require_density(mat, r, "density")
    scene.require_checkpoint(args, out.dir, "checkpoint_*.npz")
    scene.require_positive(args, "rate", "strain", "p0")
    scene.require(args.strain < 1, f"--strain must be < 1 (a log strain), got {args.strain}")

    # geometry: the sample (a quarter cylinder, its (r, z) section, or half the plane-strain specimen)
    gdim = scene.mesh_dim(args.dim)
    if args.msh:
        dom = read_msh(args.msh, MPI.COMM_WORLD, gdim, required=("bottom", "top", "side", "sym_x"))
    else:
        layered = args.mesh == "layered"
        dom = triaxial_sample(MPI.COMM_WORLD, args.diameter, args.height, args.h, gdim, layered=layered)
    dom = axisymmetric(dom) if args.dim == "axi" else dom  # sym_x is then the axis

    # solve each sample, from the undeformed mesh; observe its curves against the element test's
    curves, results, status, messages, p0 = {}, {}, "ok", [], args.p0
    x0 = dom.mesh.geometry.x.copy()
    for r in args.densities:
        dom.mesh.geometry.x[:] = x0
        res, c, pb = test_one(dom, mat, r, args, petsc, out)
        element = {"rtol": 1e-6, "plane_strain": args.dim == 2}
        ref = soil_tests.drained_triaxial(mat, r, args.p0, args.rate, args.strain, **element)
        curves[f"rho0 = {r:.0f}"], curves[f"rho0 = {r:.0f} (element test)"] = c, ref
        stab = waves.path_stability(mat, ref, math.pi / args.h, args.rate)
        message = res.message + (waves.instability_note(stab) if res.status != "ok" else "")
        v = {"rho0": r, **soil_tests.triaxial_summary(c), **soil_tests.against_element_test(c, ref, mat, p0)}
        v |= {"uniform_state_stability": stab, **exports.run_block(res), "message": message}
        results[f"{r:.0f}"] = v
        messages.append(f"{r:.0f}: {message}")
        status = "diverged" if res.status != "ok" else status
        exports.write_table(out, f"curves_{r:.0f}.csv", c)
        peak = f"peak {v['q_over_p_peak']:.3f} at {v['peak_axial_strain']:.3f}, Y_max {v['Y_max']:.2f}"
        scene.say(args, f"rho0 = {r:.0f}: end rho {v['rho_end']:.1f}, q/p {v['q_over_p_end']:.3f}, {peak}")
    sample = f"FEM, {dom.kind}, {args.platens} platens"
    title = f"GSH drained triaxial compression ({sample}), p0 = {args.p0 / 1e3:g} kPa, rate {args.rate:g}/s"
    out.png("triaxial.png", lambda path: triaxial_png(path, curves, title))
    options = ("dim", "platens", "p0", "rate", "strain", "degree", "scheme", "rtol", "temperature")
    return status, {
        "message": "; ".join(messages),
        "parameters": mat.as_dict(),
        "mesh": {**dom.describe(), "dofs": pb.num_dofs()},
        "options": {k: getattr(args, k) for k in options},
        "results": results,
    }


if __name__ == "__main__":
    sys.exit(scene.run("triaxial", main, arguments()))
