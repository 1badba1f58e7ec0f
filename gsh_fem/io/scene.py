"""What every scene script shares: its command line, the run wrapper and summary.json.

A scene is ``run(name, main)`` where ``main(args, out) -> (status, results)``; the wrapper
times it, writes summary.json (also on failure, with status ``error`` and the reason), and
exits non-zero unless the status is ``ok``. PETSc options on the command line (``-snes_monitor``,
``-ksp_type cg``) reach the solver.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

from mpi4py import MPI

from gsh_fem import interrupt
from gsh_fem.errors import InputError
from gsh_fem.fem import solvers
from gsh_fem.io.cli_types import SceneParser, dimension, float_list, mesh_dim, positive_float  # noqa: F401  (the scenes' types)
from gsh_fem.io.output import SceneOutput
from gsh_fem.material.parameters import Material, load_material
from gsh_fem.static.options import METHODS
from gsh_fem.static.problem import StaticOptions


def _material_arguments(p: argparse.ArgumentParser) -> None:
    """--material and --set, common to every scene."""
    p.add_argument("--material", default=None, help="material TOML file (default: glass beads)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a material parameter, e.g. --set B0=3e9 (repeatable)",
    )


def _output_arguments(p: argparse.ArgumentParser) -> None:
    """--results, --msh and --quiet, common to every scene."""
    p.add_argument("--results", default=None, help="results root folder (default ./results)")
    p.add_argument("--msh", default=None, help="use this gmsh .msh file instead of building one")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument(
        "--no-pictures",
        action="store_true",
        help="no PNG pictures, as GSH_PICTURES=0 (numbers, field files and summary.json unchanged)",
    )


def parser(description: str) -> argparse.ArgumentParser:
    """Common options of static scenes; scenes add their own."""
    p = SceneParser(
        description=description, epilog="PETSc options (e.g. -snes_monitor -ksp_type cg) pass through."
    )
    _material_arguments(p)
    p.add_argument("--degree", type=int, default=2, help="Lagrange degree of the displacement (1-3)")
    p.add_argument(
        "--quadrature-degree",
        type=int,
        default=None,
        help="quadrature degree of the GSH energy (default 2(k-1), at least 1)",
    )
    p.add_argument(
        "--linear-solver",
        default="auto",
        choices=solvers.STATIC_LINEAR_SOLVERS,
        help="MUMPS (direct), CG+GAMG (iterative) or by size (auto: iterative for symmetric 3D "
        f"problems from {solvers.AUTO_ITERATIVE_DOFS_LBFGS} unknowns, {solvers.AUTO_ITERATIVE_DOFS} "
        "when solved by Newton; a dynamic filling: direct)",
    )
    p.add_argument(
        "--nonlinear-solver",
        default=StaticOptions.method,
        choices=METHODS,
        help="the static solve: Newton, L-BFGS on one factorisation (falls back to Newton), or auto "
        "(L-BFGS with a direct solver and no Coulomb walls), default %(default)s",
    )
    _jacobian_reuse_argument(
        p, "static Newton (so --nonlinear-solver auto takes Newton) and dynamic filling: "
    )
    _gradient_arguments(p, StaticOptions.gradient_penalty, " (the static solve; a dynamic filling: without)")
    p.add_argument(
        "--stiffness-floor",
        type=float,
        default=StaticOptions.stiffness_floor,
        help="regularisation eps (relative linear stiffness), default %(default)g",
    )
    _output_arguments(p)
    return p


def dynamic_parser(description: str, restartable: bool = False) -> argparse.ArgumentParser:
    """Common options of time-stepped scenes; scenes add their own. ``restartable``: the scene
    writes checkpoints and restarts from them (--checkpoint-every, --restart); the others
    do not offer these options."""
    from gsh_fem.dynamic.options import LINEAR_SOLVERS as DYNAMIC_LINEAR_SOLVERS
    from gsh_fem.dynamic.options import SCHEMES, TEMPERATURE_MODES, DynamicOptions

    d = DynamicOptions()
    p = SceneParser(
        description=description, epilog="PETSc options (e.g. -snes_monitor -ksp_type gmres) pass through."
    )
    _material_arguments(p)
    p.add_argument("--degree", type=int, default=d.degree, help="velocity degree k (strain DG k-1)")
    p.add_argument("--scheme", default=d.scheme, choices=SCHEMES, help="time scheme")
    p.add_argument("--rtol", type=float, default=d.rtol, help="local error per step, default %(default)g")
    p.add_argument(
        "--temperature",
        default=d.temperature,
        choices=TEMPERATURE_MODES,
        help="T_g field: diffusive (continuous, with kappa), local (DG) or prescribed",
    )
    p.add_argument(
        "--linear-solver",
        default="direct",
        choices=DYNAMIC_LINEAR_SOLVERS,
        help="direct (MUMPS), iterative (GMRES + ILU) or schur (velocity Schur complement, AMG)",
    )
    _jacobian_reuse_argument(p)
    _gradient_arguments(p, d.gradient_penalty)
    p.add_argument(
        "--yield-treatment",
        default=d.yield_treatment,
        choices=("none", "plastic"),
        help="beyond the static yield ray: the law as it is, or its convex (plastic) continuation",
    )
    if restartable:
        p.add_argument(
            "--checkpoint-every",
            type=int,
            default=0,
            metavar="N",
            help="write a checkpoint every N steps (0: never; Ctrl-C or SIGTERM writes one at the step)",
        )
        p.add_argument("--restart", action="store_true", help="continue from the checkpoint in the results")
    p.add_argument("--write-every", type=int, default=10, metavar="N", help="fields to XDMF every N steps")
    _output_arguments(p)
    return p


def dynamic_options_from_args(args: argparse.Namespace, petsc: dict, **extra: Any):
    from gsh_fem.dynamic.options import DynamicOptions

    opts = DynamicOptions(
        degree=args.degree,
        scheme=args.scheme,
        rtol=args.rtol,
        temperature=args.temperature,
        linear_solver=args.linear_solver,
        jacobian_reuse=args.jacobian_reuse,
        strain_gradient=args.strain_gradient,
        gradient_penalty=args.gradient_penalty,
        yield_treatment=args.yield_treatment,
        petsc_options=petsc,
        verbose=not args.quiet,
        **extra,
    )
    opts.validate()
    return opts


def parse(p: argparse.ArgumentParser, argv: list[str] | None = None) -> tuple[argparse.Namespace, dict]:
    """(scene args, PETSc options). Unknown '--' options are refused; '-x' ones go to PETSc.
    Every rank parses the same command line (so all stop together on a mistake, exit code 2),
    only rank 0 prints (help, errors)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    quiet = MPI.COMM_WORLD.rank != 0
    with open(os.devnull, "w") as null:
        with contextlib.redirect_stdout(null if quiet else sys.stdout):
            with contextlib.redirect_stderr(null if quiet else sys.stderr):
                args, rest = p.parse_known_args(argv)
                bad = [t for t in rest if t.startswith("--")]
                if bad:
                    p.error(f"unknown option(s): {' '.join(bad)}")
    return args, solvers.command_line_petsc_options(rest)


def material_from_args(args: argparse.Namespace) -> Material:
    overrides: dict[str, Any] = {}
    for item in args.set:
        if "=" not in item:
            raise InputError(f"--set expects KEY=VALUE, got '{item}'")
        k, v = item.split("=", 1)
        try:
            overrides[k.strip()] = float(v)
        except ValueError:
            raise InputError(f"--set {k}: '{v}' is not a number") from None
    return load_material(args.material, **overrides)


def options_from_args(args: argparse.Namespace, petsc: dict) -> StaticOptions:
    opts = StaticOptions(
        degree=args.degree,
        quadrature_degree=args.quadrature_degree,
        linear_solver=args.linear_solver,
        method=args.nonlinear_solver,
        stiffness_floor=args.stiffness_floor,
        jacobian_reuse=args.jacobian_reuse,
        strain_gradient=args.strain_gradient,
        gradient_penalty=args.gradient_penalty,
        petsc_options=petsc,
        verbose=not args.quiet,
    )
    opts.validate()
    return opts


def _gradient_arguments(p: argparse.ArgumentParser, penalty: float, where: str = "") -> None:
    """--strain-gradient and --gradient-penalty, of static and time-stepped scenes."""
    p.add_argument(
        "--strain-gradient",
        action="store_true",
        help=f"the material's strain-gradient energy [GSE3]{where} (needs gradient_length, --degree >= 2)",
    )
    p.add_argument("--gradient-penalty", type=float, default=penalty, help="its interior-penalty beta")


def _jacobian_reuse_argument(p: argparse.ArgumentParser, what: str = "") -> None:
    from gsh_fem.dynamic.options import DynamicOptions

    p.add_argument(
        "--jacobian-reuse",
        type=float,
        default=DynamicOptions().jacobian_reuse,
        metavar="R",
        help=f"{what}keep the factorised Jacobian while Newton contracts the residual by R or better "
        "(0.1: the same results 1.4-2.5x faster, docs/performance.md; restarts then equal to the "
        "Newton tolerance; 0: rebuilt at every "
        "iteration), default %(default)g",
    )


def filling_arguments(
    p: argparse.ArgumentParser, fill_help: str = "dynamic: gravity ramp, s", staged: bool = False
) -> None:
    """--fill-time, --hold-time, --T0 and --filling-degree of the static scenes a ``--method
    dynamic`` builds by the GSH dynamics (``filling_from_args``); ``staged``: also
    --void-viscosity and --void-capacity, for bodies poured layer by layer."""
    p.add_argument("--fill-time", type=float, default=1.0, help=fill_help)
    p.add_argument(
        "--hold-time",
        type=float,
        default=1e7,
        help="dynamic: latest end, s (the run ends once T_g < 0.1 T_alpha everywhere)",
    )
    p.add_argument("--T0", type=float, default=1e-3, help="dynamic: initial T_g of the poured grains, 1/s")
    p.add_argument(
        "--filling-degree",
        type=int,
        default=1,
        choices=(1, 2),
        help="dynamic: velocity degree (1: P1 / DG0 strain, constant-strain cells; 2: P2 / DG1, "
        "smooth base tractions at ~25x the cost)",
    )
    if staged:
        p.add_argument(
            "--void-viscosity",
            type=float,
            default=1e-6,
            help="dynamic, staged: viscosity of the cells not yet poured (x p_scale x 1 s)",
        )
        p.add_argument(
            "--void-capacity",
            type=float,
            default=1e-6,
            help="dynamic, staged: heat capacity share of the cells not yet poured",
        )


def filling_from_args(args: argparse.Namespace, petsc: dict, p_surface: float):
    """The ``dynamic.filling.Filling`` of the options of ``filling_arguments`` (and the linear
    solver, PETSc options, --quiet), with the pressure ``p_surface`` on the free surface."""
    from gsh_fem.dynamic.filling import Filling

    voids = {k: getattr(args, k) for k in ("void_viscosity", "void_capacity") if hasattr(args, k)}
    return Filling(
        fill_time=args.fill_time,
        hold_time=args.hold_time,
        T0=args.T0,
        p_surface=p_surface,
        jacobian_reuse=args.jacobian_reuse,
        degree=args.filling_degree,
        linear_solver="direct" if args.linear_solver == "auto" else args.linear_solver,
        petsc_options=petsc,
        verbose=not args.quiet,
        **voids,
    )


def require_checkpoint(args: argparse.Namespace, folder: Path, pattern: str) -> None:
    """--restart needs a checkpoint (``pattern`` in ``folder``): refused before the mesh is
    built otherwise."""
    found = any(folder.glob(pattern))
    require(
        not args.restart or found,
        f"--restart: no checkpoint in '{folder}' (write them with --checkpoint-every N)",
    )


def run_context(args: argparse.Namespace, **facts: Any) -> dict[str, Any]:
    """What decides a checkpointed run besides its state: ``facts`` (e.g. the material, the
    sample) and the options, but those of output, restart and checkpointing (a restart with any
    of it changed is refused)."""
    skip = ("restart", "results", "quiet", "checkpoint_every", "write_every")
    return {**facts, **{k: v for k, v in vars(args).items() if k not in skip}}


def base_arguments(p: argparse.ArgumentParser) -> None:
    """--base, --base-sag, --sag-radius, --base-stiffness and --base-mu: the horizontal base a
    static body stands on (``conditions.boundary.base``; ``check_base`` checks them)."""
    p.add_argument("--base", default="rough", choices=("rough", "frictionless"))
    p.add_argument(
        "--base-sag",
        type=float,
        default=0.0,
        help="static, rough base: the base sinks by this much (m) under the axis, growing with the load "
        "(a yielding support)",
    )
    p.add_argument(
        "--base-stiffness",
        type=float,
        default=0.0,
        help="static, rough base: an elastic (Winkler) base of this stiffness, Pa/m, instead of a "
        "rigid one (0: rigid)",
    )
    p.add_argument(
        "--base-mu",
        type=float,
        default=0.0,
        help="static, 2D: a Coulomb base with this friction coefficient (0: rough, no slip)",
    )
    p.add_argument(
        "--sag-radius",
        type=float,
        default=0.3,
        help="radius of the sinking part of the base, as a fraction of the body's radius (0-1]",
    )


def check_base(args: argparse.Namespace) -> None:
    """The options of ``base_arguments`` (with --dim and --method): InputError naming the first
    bad one."""
    sag, k, mu, rough = args.base_sag, args.base_stiffness, args.base_mu, args.base == "rough"
    static_2d = args.dim == 2 and args.method == "static" and rough and not (sag or k)
    require_all(
        (sag >= 0.0, f"--base-sag must be >= 0 (a base that sinks under the body), got {sag}"),
        (not sag or rough, "--base-sag needs --base rough (a frictionless base cannot hold a pile)"),
        (
            not k or (k > 0 and not sag and rough),
            f"--base-stiffness = {k} must be > 0 Pa/m, with --base rough and no --base-sag",
        ),
        (
            not mu or (0 < mu < 10 and static_2d),
            f"--base-mu = {mu}: a Coulomb base takes 0 < mu < 10, in 2D (one friction direction), "
            "static, instead of the rough base (no --base-sag or --base-stiffness)",
        ),
        (
            0.0 < args.sag_radius <= 1.0,
            f"--sag-radius is a fraction of the base radius, in (0, 1]; got {args.sag_radius}",
        ),
    )


def base_from_args(args: argparse.Namespace, radius: float, gdim: int) -> dict[str, list]:
    """The static conditions (supports, springs, walls) of the base of ``base_arguments`` under a
    body of radius ``radius`` (the sinking part: --sag-radius of it)."""
    from gsh_fem.conditions.boundary import base

    rough = args.base == "rough"
    return base(
        "base", gdim, rough, args.base_mu, args.base_stiffness, args.base_sag, args.sag_radius * radius
    )


def say(args: argparse.Namespace, message: str) -> None:
    """Progress output of a scene: printed by rank 0 unless --quiet."""
    if MPI.COMM_WORLD.rank == 0 and not args.quiet:
        print(message, flush=True)


def require(ok: bool, message: str) -> None:
    """A check of the scene's input: ``InputError(message)`` unless ``ok``."""
    if not ok:
        raise InputError(message)


def require_positive(args: argparse.Namespace, *names: str) -> None:
    """Each option ``names`` (argparse destinations) is > 0, else InputError naming the first."""
    for name in names:
        value = getattr(args, name)
        require(value > 0, f"--{name.replace('_', '-')} must be > 0, got {value}")


def require_density(mat: Material, rho: float, what: str) -> None:
    """A density inside the material's range (rho_lp, rho_cp), else InputError naming ``what``."""
    require(
        mat.rho_lp < rho < mat.rho_cp, f"{what} {rho} outside (rho_lp, rho_cp) = ({mat.rho_lp}, {mat.rho_cp})"
    )


def dynamic_material(args: argparse.Namespace, rho0: float, what: str = "--rho0") -> Material:
    """The scene's material (``material_from_args``) with the [transport] table the dynamics
    need, and the start density ``rho0`` checked against its packing range."""
    mat = material_from_args(args)
    mat.require("transport")
    require_density(mat, rho0, what)
    return mat


def require_all(*checks: tuple[bool, str]) -> None:
    """Checks of the scene's input, (ok, message) each: the first that fails raises its message."""
    for ok, message in checks:
        require(ok, message)


FIELDS = ("displacement", "stress", "P", "pi_s", "Delta", "Y")


def summary(problem, result, domain, mat: Material, results: dict) -> dict[str, Any]:
    """The common part of a static scene's summary.json."""
    return {
        "message": result.message,
        "parameters": mat.as_dict(),
        "mesh": {**domain.describe(), "dofs": problem.num_dofs()},
        "problem": problem.describe(),
        "snes": result.snes_summary(),
        "timings": {"mesh": domain.build_seconds, **result.timings},
        "results": results,
    }


def write_fields(out: SceneOutput, name: str, fields: dict, pictures: bool = False) -> None:
    """The standard field file of a scene (displacement, stress, P, pi_s, Delta, Y); with
    ``pictures`` also P.png and Y.png."""
    out.write_fields(name, [fields[k] for k in FIELDS])
    if pictures:
        out.field_png("P.png", fields["P"], "P (Pa)")
        out.field_png("Y.png", fields["Y"], "Y (yield ratio)")


UNITS = {
    "length": "m",
    "stress, pressure": "Pa",
    "density": "kg/m^3",
    "time": "s",
    "T_g, rates": "1/s",
    "angles": "deg",
    "forces": "N (N/m in 2D plane strain)",
}


def provenance(comm: MPI.Comm) -> dict[str, Any]:
    """Versions, the git commit of the package's checkout (if it is one) and the start time."""
    import datetime
    import platform
    import subprocess

    import dolfinx
    import petsc4py

    import gsh_fem

    info: dict[str, Any] | None = None
    if comm.rank == 0:
        try:
            here = Path(gsh_fem.__file__).resolve().parent
            commit = subprocess.run(
                ["git", "-C", str(here), "describe", "--always", "--dirty", "--abbrev=40"],
                capture_output=True,
                text=True,
                timeout=10,
            ).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            commit = ""
        info = {
            "gsh_fem": gsh_fem.__version__,
            "git_commit": commit or None,
            "dolfinx": dolfinx.__version__,
            "petsc4py": petsc4py.__version__,
            "python": platform.python_version(),
            "started_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        }
    return comm.bcast(info, root=0)


# exit codes of a scene: ok; the physics did not reach status ok (diverged, yield, ...); bad
# input (argparse's own errors exit with 2 as well); an unexpected error (a crash, traceback)
EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_CRASH, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


def run(
    name: str,
    main: Callable[[argparse.Namespace, dict, SceneOutput], tuple[str, dict]],
    p: argparse.ArgumentParser,
    argv: list[str] | None = None,
) -> int:
    """Parse, run ``main(args, petsc_options, out)``, write summary.json, return the exit code."""
    comm = MPI.COMM_WORLD
    args, petsc = parse(p, argv)
    t0 = time.perf_counter()
    try:
        pictures = not getattr(args, "no_pictures", False) and os.environ.get("GSH_PICTURES", "1") != "0"
        out = SceneOutput(name, comm, args.results, pictures=pictures)
    except InputError as exc:  # every rank raises it (the result folder cannot be written)
        if comm.rank == 0:
            print(f"error: {exc}", file=sys.stderr, flush=True)
        return EXIT_INPUT
    summary: dict[str, Any] = {
        "scene": name,
        "ranks": comm.size,
        "argv": sys.argv[1:] if argv is None else argv,
        "provenance": provenance(comm),
        "units": UNITS,
    }
    interrupt.install()  # SIGINT/SIGTERM: KeyboardInterrupt (after the step in a time-stepped run)
    try:
        status, body = main(args, petsc, out)
        summary.update(body)
        summary["status"] = status
    except InputError as exc:
        summary.update(status="error", message=f"bad input: {exc}")
        if comm.rank == 0:
            print(f"error: {exc}", file=sys.stderr, flush=True)
        exit_code = EXIT_INPUT
    except KeyboardInterrupt:  # SIGINT or SIGTERM: stop every rank, leave a summary saying so
        summary.update(status="interrupted", message="interrupted by a signal (SIGINT or SIGTERM)")
        if comm.rank == 0:
            print(f"{name}: interrupted", file=sys.stderr, flush=True)
        summary.setdefault("timings", {})["total"] = time.perf_counter() - t0
        _write_or_abort(out, summary, comm, code=EXIT_INTERRUPTED)
        return EXIT_INTERRUPTED
    except Exception as exc:  # a crash still leaves a complete summary saying why
        where = f" (on rank {comm.rank} of {comm.size})" if comm.size > 1 else ""
        summary.update(status="error", message=f"{type(exc).__name__}{where}: {exc}")
        print(f"error{where}:", file=sys.stderr, flush=True)
        traceback.print_exc()
        summary.setdefault("timings", {})["total"] = time.perf_counter() - t0
        _write_or_abort(out, summary, comm)  # other ranks may wait in a collective: stop them
        return EXIT_CRASH
    else:
        exit_code = EXIT_OK if summary["status"] == "ok" else EXIT_FAILED
    summary.setdefault("timings", {})["total"] = time.perf_counter() - t0
    out.write_summary(summary)
    out.close()
    if comm.rank == 0 and not args.quiet:
        print(f"{name}: status {summary['status']}; results in {out.dir}", flush=True)
    return exit_code


def _write_or_abort(out: SceneOutput, summary: dict, comm: MPI.Comm, code: int = 1) -> None:
    """After an unexpected exception or a signal: the rank writes the summary without
    collectives (the others may wait in a collective forever), removes the partial files, and
    the job is aborted (exit ``code``)."""
    import json
    import os
    import tempfile

    from gsh_fem.io.output import jsonable

    out.dir.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.dir, prefix=".summary-", suffix=".json")
    with os.fdopen(fd, "w") as fh:
        json.dump(jsonable(summary), fh, indent=2)
    os.replace(tmp, out.dir / "summary.json")
    import shutil

    shutil.rmtree(out.tmp, ignore_errors=True)  # no half-written files left behind
    if comm.size > 1:
        sys.stderr.flush()
        comm.Abort(code)
