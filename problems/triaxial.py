"""Drained triaxial compression of loose and dense glass-bead samples, by the GSH dynamics (FEM).

A cylinder (3D, one quarter by symmetry) or a plane-strain specimen (2D, one half) stands between
rigid platens; a membrane holds the confining pressure p0 on its side; the top platen moves
down at a constant true axial strain rate. The curves are read off as a lab would: axial
stress = platen force / platen area, axial strain = ln(H0/H), volume change from the sample's
volume. Loose samples contract, dense ones contract, dilate and show a peak of q; both should
end on one critical state (paper Fig. 3).

    mpirun -n 2 python problems/triaxial.py [--dim 3] [--platens smooth|rough] [--densities 1420,1570]

Results in results/triaxial/: curves_<rho>.csv, triaxial.png, fields_<rho>.xdmf (fields over
time; Warp By Vector with ``displacement`` shows the deformed sample), summary.json.
"""

from __future__ import annotations

import csv
import json
import math
import sys

import gsh_fem.dolfinx_env  # noqa: F401

import numpy as np
from mpi4py import MPI

from gsh_fem.dynamic import checkpoint
from gsh_fem.dynamic.fields import DynamicFields, yield_ratio
from gsh_fem.dynamic.problem import DynamicProblem, Load, Velocity, isotropic_state
from gsh_fem.dynamic.stepping import run
from gsh_fem.errors import InputError
from gsh_fem.homogeneous import waves
from gsh_fem.homogeneous.soil_tests import drained_triaxial, triaxial_T_g
from gsh_fem.io import scene
from gsh_fem.io.output import FieldSeries
from gsh_fem.io.plots import triaxial_png
from gsh_fem.material import pointwise
from gsh_fem.material.friction import friction_angle_coulomb
from gsh_fem.meshes.triaxial import triaxial_sample

KEYS = ("axial_strain", "q", "p", "volumetric_strain", "void_ratio", "T_g", "rho", "Y_max", "T_spread", "t")


def arguments():
    p = scene.dynamic_parser(__doc__.split("\n")[0])
    p.add_argument("--dim", type=int, default=3, choices=(2, 3), help="3: cylinder, 2: plane strain")
    p.add_argument("--diameter", type=float, default=0.05, help="sample diameter / width, m")
    p.add_argument("--height", type=float, default=0.1, help="sample height, m")
    p.add_argument("--h", type=scene.positive_float, default=0.0125, help="mesh size, m")
    p.add_argument(
        "--mesh",
        default="layered",
        choices=("layered", "free"),
        help="3D: layered (vertical membrane facets: exact for a uniform sample) or free",
    )
    p.add_argument(
        "--platens",
        default="smooth",
        choices=("smooth", "rough"),
        help="smooth: lubricated (free radial slip); rough: no slip",
    )
    p.add_argument("--p0", type=float, default=1e5, help="confining pressure, Pa")
    p.add_argument("--rate", type=float, default=1e-3, help="axial strain rate, 1/s")
    p.add_argument("--strain", type=float, default=0.3, help="final axial strain")
    p.add_argument(
        "--densities", type=scene.float_list, default="1440,1560", help="initial densities, kg/m^3"
    )
    return p


def sample_problem(dom, mat, rho0, args, petsc) -> DynamicProblem:
    """One sample: platens, symmetry planes, membrane pressure, isotropic start."""
    gdim, up = dom.gdim, dom.gdim - 1
    H0 = args.height

    def v_top(t: float) -> float:  # constant true strain rate: the platen follows H0 exp(-rate t)
        return -args.rate * H0 * math.exp(-args.rate * t)

    if args.platens == "smooth":
        platens = [Velocity("bottom", (up,)), Velocity("top", (up,), (v_top,))]
    else:
        platens = [Velocity("bottom"), Velocity("top", None, (0.0,) * up + (v_top,))]
    symmetry = [Velocity("sym_x", (0,))] + ([Velocity("sym_y", (1,))] if gdim == 3 else [])
    T0 = triaxial_T_g(mat, rho0, args.p0, args.rate, plane_strain=gdim == 2)
    opts = scene.dynamic_options_from_args(args, petsc, lagrangian=True)
    return DynamicProblem(
        dom,
        mat,
        isotropic_state(mat, rho0, args.p0, T0),
        platens + symmetry,
        [Load("side", args.p0)],
        options=opts,
    )


class LabReadings:
    """What the lab measures, each step: platen force and travel, sample volume."""

    def __init__(self, pb: DynamicProblem, args):
        self.pb, self.args, self.up = pb, args, pb.gdim - 1
        self.V0, self.M = pb.volume(), pb.mass()
        self.H0 = args.height
        self.s_oop = pb.sigma[2, 2]  # plane strain: the out-of-plane stress (kept: cached form)
        self.rows: list[dict] = []

    def __call__(self, pb: DynamicProblem) -> None:
        lo, hi = pb.domain.bounding_box()
        H = float(hi[self.up] - lo[self.up])
        s_ax = -pb.reaction("top")[self.up] / pb.boundary_measure("top")
        p0 = self.args.p0
        third = p0 if pb.gdim == 3 else pb.mean(self.s_oop)
        V = pb.volume()
        self.rows.append(
            {
                "t": pb.t,
                "axial_strain": math.log(self.H0 / H),
                "q": s_ax - p0,
                "p": (s_ax + p0 + third) / 3,
                "volumetric_strain": math.log(self.V0 / V),
                "void_ratio": pb.mat.rho_g * V / self.M - 1,
                "T_g": pb.mean(pb.T_ufl),
                "rho": self.M / V,
                "Y_max": yield_ratio(pb),
                "T_spread": pb.spread(3) if pb.n_fields == 4 else 0.0,
            }
        )

    def curves(self) -> dict[str, np.ndarray]:
        return {k: np.array([r[k] for r in self.rows]) for k in KEYS}


def test_one(dom, mat, rho0, args, petsc, out) -> tuple[str, dict, dict]:
    label = f"{rho0:.0f}"
    comm = dom.comm
    pb = sample_problem(dom, mat, rho0, args, petsc)
    lab = LabReadings(pb, args)
    ck = out.dir / f"checkpoint_{label}.npz"
    # what decides the run besides the state: a restart with any of it changed is refused
    context = {"material": mat.as_dict(), "rho0": rho0, "petsc": petsc, **vars(args)}
    for k in ("restart", "results", "quiet", "checkpoint_every", "write_every"):
        context.pop(k)
    if args.restart and ck.is_file():  # (a sample not begun before the stop has none)
        checkpoint.load(pb, ck, context)
        lab.rows = json.loads(ck.with_suffix(".json").read_text())
        if comm.rank == 0 and not args.quiet:
            print(f"  restarted from {ck} at t = {pb.t:.6g} s", flush=True)
    else:
        lab(pb)
    fields = DynamicFields(pb)
    series = FieldSeries(out, f"fields_{label}", list(fields.update().values()))
    series.write(pb.t)

    def on_step(p: DynamicProblem) -> None:
        lab(p)
        if args.write_every and p.steps % args.write_every == 0:
            fields.update()
            series.write(p.t)
        if args.checkpoint_every and p.steps % args.checkpoint_every == 0 and comm.rank == 0:
            ck.with_suffix(".json").write_text(json.dumps(lab.rows))

    if comm.rank == 0 and not args.quiet:
        print(f"sample rho0 = {label} kg/m^3 ({pb.num_dofs()} dofs, {args.platens} platens)", flush=True)
    res = run(
        pb,
        args.strain / args.rate,
        1e-4 * args.strain / args.rate,
        on_step=on_step,
        checkpoint=ck if args.checkpoint_every else None,
        checkpoint_every=args.checkpoint_every,
        checkpoint_context=context,
    )
    fields.update()
    series.write(pb.t)
    series.close()
    c = lab.curves()
    return res.status, c, {"run": res, "problem": pb}


def uniform_stability(mat, ref: dict, q: float, rate: float) -> dict:
    """Plane-wave stability (waves.max_growth, quasi-static) of the uniform states of the
    element-test path at |q| = q: where Re s > 100 rate (an e-fold per 1% of strain), the
    equations do not keep the sample uniform and the FEM curve holds only while nothing seeds
    the growing mode."""
    idx = np.unique(np.linspace(0, len(ref["axial_strain"]) - 1, 12).astype(int))
    g = [
        (
            waves.max_growth(mat, ref["u"][i], ref["rho"][i], ref["T_g"][i], ref["rate"][i], q, angles=10)[0],
            float(ref["axial_strain"][i]),
        )
        for i in idx
    ]
    unstable = [e for gi, e in g if gi > 100 * rate]  # an e-fold per 1% of strain or faster
    gmax, at = max(g)
    return {
        "q_per_m": q,
        "max_growth_rate_per_s": gmax,
        "at_axial_strain": at,
        "unstable_until_axial_strain": max(unstable) if unstable else None,
    }


def summarise(mat, rho0, c, info, args, ref) -> dict:
    res = info["run"]
    ratio = c["q"] / c["p"]
    ipk = int(np.argmax(ratio))
    s1, s3 = c["p"][-1] + 2 * c["q"][-1] / 3, c["p"][-1] - c["q"][-1] / 3
    crossing = np.nonzero(c["Y_max"] > 1)[0]
    e_ref = np.interp(c["axial_strain"], ref["axial_strain"], ref["q"])
    Y_ref = pointwise.yield_ratio(ref["u"], ref["rho"], mat)
    stab = uniform_stability(mat, ref, math.pi / args.h, args.rate)
    message = res.message
    if res.status != "ok" and stab["unstable_until_axial_strain"] is not None:
        message += (
            f" - the uniform state is unstable here (growth {stab['max_growth_rate_per_s']:.3g} /s, "
            f"waves.modes): a non-uniform mode took over (localisation, which needs a length scale "
            f"this model does not have)"
        )
    return {
        "rho0": rho0,
        "rho_end": float(c["rho"][-1]),
        "q_over_p_end": float(ratio[-1]),
        "q_over_p_peak": float(ratio[ipk]),
        "peak_axial_strain": float(c["axial_strain"][ipk]),
        "critical_friction_angle_deg": float(np.degrees(friction_angle_coulomb(np.diag([s3, s3, s1])))),
        "max_compaction": float(c["volumetric_strain"].max()),
        "volumetric_strain_end": float(c["volumetric_strain"][-1]),
        "dilates_after_compaction": bool(c["volumetric_strain"][-1] < c["volumetric_strain"].max() - 1e-4),
        "Y_max": float(c["Y_max"].max()),
        "static_yield_crossed_at_axial_strain": float(c["axial_strain"][crossing[0]])
        if len(crossing)
        else None,
        "element_test_q_deviation_over_p0": float(np.max(np.abs(c["q"] - e_ref)) / args.p0),
        "T_spread_max": float(c["T_spread"].max()),
        "uniform_state_stability": stab,
        "element_test_Y_max": float(Y_ref.max()),
        "element_test_static_yield_crossed_at_axial_strain": float(ref["axial_strain"][np.argmax(Y_ref > 1)])
        if np.any(Y_ref > 1)
        else None,
        "steps": res.steps,
        "rejected_steps": res.rejected,
        "newton_iterations": res.newton,
        "linear_iterations": res.linear,
        "seconds": res.seconds,
        "message": message,
    }


def main(args, petsc, out):
    mat = scene.material_from_args(args)
    mat.require("transport")
    rhos = args.densities
    for r in rhos:
        if not mat.rho_lp < r < mat.rho_cp:
            raise InputError(f"density {r} outside (rho_lp, rho_cp) = ({mat.rho_lp}, {mat.rho_cp})")
    if args.restart and not list(out.dir.glob("checkpoint_*.npz")):
        raise InputError(f"--restart: no checkpoint in '{out.dir}' (write them with --checkpoint-every N)")
    for name in ("rate", "strain", "p0"):
        if not getattr(args, name) > 0:
            raise InputError(f"--{name} must be > 0, got {getattr(args, name)}")
    if args.strain >= 1:
        raise InputError(f"--strain must be < 1 (a log strain), got {args.strain}")
    if args.msh:
        from gsh_fem.fem.domain import read_msh

        dom = read_msh(args.msh, MPI.COMM_WORLD, args.dim, required=("bottom", "top", "side", "sym_x"))
    else:
        dom = triaxial_sample(
            MPI.COMM_WORLD, args.diameter, args.height, args.h, args.dim, layered=args.mesh == "layered"
        )
    curves, results, status = {}, {}, "ok"
    messages = []
    x0 = dom.mesh.geometry.x.copy()  # every sample starts on the undeformed mesh
    for r in rhos:
        dom.mesh.geometry.x[:] = x0
        st, c, info = test_one(dom, mat, r, args, petsc, out)
        ref = drained_triaxial(mat, r, args.p0, args.rate, args.strain, rtol=1e-6, plane_strain=args.dim == 2)
        label = f"rho0 = {r:.0f}"
        curves[label] = c
        curves[f"{label} (element test)"] = ref
        results[f"{r:.0f}"] = summarise(mat, r, c, info, args, ref)
        messages.append(f"{r:.0f}: {results[f'{r:.0f}']['message']}")
        if st != "ok":
            status = "diverged"
        if out.comm.rank == 0:
            with open(out.tmp / f"curves_{r:.0f}.csv", "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(KEYS)
                w.writerows(zip(*(c[k] for k in KEYS), strict=True))
        out.publish([f"curves_{r:.0f}.csv"])
        pb = info["problem"]
        mesh_info = {**dom.describe(), "dofs": pb.num_dofs()}
    title = (
        f"GSH drained triaxial compression (FEM, {'3D' if args.dim == 3 else 'plane strain'}, "
        f"{args.platens} platens), p0 = {args.p0 / 1e3:g} kPa, rate {args.rate:g}/s"
    )
    out.png("triaxial.png", lambda path: triaxial_png(path, curves, title))
    if out.comm.rank == 0 and not args.quiet:
        for k, v in results.items():
            print(
                f"rho0 = {k}: end rho {v['rho_end']:.1f}, q/p end {v['q_over_p_end']:.3f}, peak "
                f"{v['q_over_p_peak']:.3f} at {v['peak_axial_strain']:.3f}; Y_max {v['Y_max']:.2f}; "
                f"vs element test {v['element_test_q_deviation_over_p0']:.2e} p0; {v['steps']} steps, "
                f"{v['seconds']:.1f} s",
                flush=True,
            )
            st = v["uniform_state_stability"]
            if st["unstable_until_axial_strain"] is not None:
                print(
                    f"  the uniform state is unstable up to {st['unstable_until_axial_strain']:.3f} strain "
                    f"(growth {st['max_growth_rate_per_s']:.3g} /s at |q| = {st['q_per_m']:.3g} /m, "
                    f"waves.modes): the curve holds while the sample stays uniform (T_g spread "
                    f"reached {v['T_spread_max']:.1e})",
                    flush=True,
                )
    return status, {
        "message": "; ".join(messages),
        "parameters": mat.as_dict(),
        "mesh": mesh_info,
        "options": {
            k: getattr(args, k)
            for k in ("dim", "platens", "p0", "rate", "strain", "degree", "scheme", "rtol", "temperature")
        },
        "results": results,
    }


if __name__ == "__main__":
    sys.exit(scene.run("triaxial", main, arguments()))
