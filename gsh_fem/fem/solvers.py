"""PETSc settings shared by all problems: linear-solver presets, command-line pass-through,
the rigid-body near-nullspace that GAMG needs for elasticity, and the lifetime of the solvers
(``keep_until_exit``)."""

from __future__ import annotations

import atexit
import gc
import sys
import weakref
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

import dolfinx
from dolfinx.fem.petsc import NonlinearProblem
from petsc4py import PETSc

from gsh_fem.errors import InputError

LINEAR_SOLVERS = ("direct", "iterative")
STATIC_LINEAR_SOLVERS = ("auto", *LINEAR_SOLVERS)
# "auto": CG + GAMG from this many unknowns on for symmetric 3D problems, MUMPS below and in 2D
# (docs/performance.md, 3D P2 column). Solved by Newton (a factorisation per step; 2026-12-18),
# 1 rank: MUMPS 14.3 / 44.9 s, CG+GAMG 16.0 / 31.9 s at 62k / 111k dofs; 2 ranks at 111k 28.0 /
# 16.8 s. By L-BFGS (one factorisation per solve; 2026-12-25, a faster machine), 1 rank: MUMPS
# 14.9 / 41.8 s against CG+GAMG (Newton) 22.6 / 46.2 s at 111k / 208k; 2 ranks at 111k 8.8 /
# 10.2 s; at 374k 113.7 s (9.6 GB) against 84.8 s (1.4 GB). 2D: MUMPS 2.4x faster; Coulomb
# walls: GMRES+GAMG 2.6x slower at 16k dofs
AUTO_ITERATIVE_DOFS = 80_000
AUTO_ITERATIVE_DOFS_LBFGS = 240_000  # parity, log-interpolated between 208k and 374k


def choose_linear_solver(kind: str, gdim: int, dofs: int, symmetric: bool, lbfgs: bool = False) -> str:
    """The linear solver a static problem uses: ``kind`` itself, or for "auto" the faster of
    the measured two for its dimension, size, symmetry and nonlinear method (``lbfgs``: one
    factorisation per solve if direct)."""
    if kind != "auto":
        return kind
    threshold = AUTO_ITERATIVE_DOFS_LBFGS if lbfgs else AUTO_ITERATIVE_DOFS
    return "iterative" if gdim == 3 and symmetric and dofs >= threshold else "direct"


def linear_solver_options(
    kind: str, gdim: int = 2, symmetric: bool = True, rtol: float = 1e-10
) -> dict[str, object]:
    """KSP/PC options: 'direct' = MUMPS, Cholesky in 2D (the Hessian of an energy is symmetric)
    and LU in 3D, the faster of the two in benchmarks/ (3D P2, 47k dofs: LU 11 s, Cholesky 19 s;
    2D P2, 88k dofs: Cholesky 15% faster); 'iterative' = CG + GAMG with the rigid-body
    near-nullspace. A non-symmetric Jacobian (Coulomb walls) gets LU and GMRES. The options
    MUMPS reads at its first factorisation must stay in PETSc's database until then
    (``SetupOptions``)."""
    if kind == "direct":
        out: dict[str, object] = {
            "ksp_type": "preonly",
            "pc_type": "cholesky" if gdim == 2 and symmetric else "lu",
            "pc_factor_mat_solver_type": "mumps",
        }
        if gdim == 2 and symmetric:  # AMF ordering: 2D P2 column, 116k dofs, GSH solve -10..20%
            out["mat_mumps_icntl_7"] = 2  # (benchmarks/cost_vs_linear.py; METIS: +10%)
        return out
    if kind == "iterative":
        return {
            "ksp_type": "cg" if symmetric else "gmres",
            "ksp_rtol": rtol,
            "ksp_max_it": 2000,
            "pc_type": "gamg",
            "pc_gamg_type": "agg",
            "pc_gamg_threshold": 0.01,
            "mg_levels_ksp_type": "chebyshev",
            "mg_levels_pc_type": "jacobi",
            "mg_levels_ksp_max_it": 3,
        }
    raise InputError(f"linear solver '{kind}' is unknown; choose one of {LINEAR_SOLVERS}")


def command_line_petsc_options(argv: Sequence[str] | None = None) -> dict[str, str | None]:
    """PETSc options given on the command line (``-snes_monitor``, ``-ksp_type cg`` ...).

    A token ``-name`` takes the next token as its value unless that one is also an option
    (a negative number counts as a value).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    opts: dict[str, str | None] = {}
    i = 0
    while i < len(args):
        tok = args[i]
        if tok.startswith("-") and not tok.startswith("--") and len(tok) > 1 and not _is_number(tok):
            val = None
            if i + 1 < len(args) and (not args[i + 1].startswith("-") or _is_number(args[i + 1])):
                val = args[i + 1]
                i += 1
            opts[tok[1:]] = val
        i += 1
    return opts


def _is_number(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


_COUNTER = [0]


def unique_prefix(name: str) -> str:
    """A fresh options prefix (same on all ranks: objects are created collectively in order),
    so that one problem's options never leak into the next one's solver."""
    _COUNTER[0] += 1
    return f"{name}{_COUNTER[0]}_"


_KEPT: list[NonlinearProblem] = []  # the parallel solvers, in the order they were made
_SERIAL = [0]  # one-rank solvers made
COLLECT_EVERY = 8  # one-rank solvers between two full collections (a few communicators each)


def keep_until_exit(problem: NonlinearProblem) -> None:
    """Keep a parallel solver alive until the program ends, then free its factorisation at
    exit, every rank in the same order (an exit handler, before Python's own clean-up).

    Freeing a MUMPS factorisation is collective (MUMPS duplicates and frees communicators):
    all ranks must do it, for the same solver at the same point. Our solvers hold their own
    callbacks (a convergence test, the assembly closures), so each one is a reference cycle,
    and Python frees a cycle whenever its garbage collector happens to run, which is not at
    the same moment on every rank (rank 0 allocates more: it draws the pictures). Where
    petsc4py shows the SNES's callbacks to the collector (Debian's build does, the PyPI wheel's
    does not), rank 0 then waits in MUMPS inside a plot while rank 1 waits in a barrier,
    forever; at exit the leftover cycles are freed in an order that can differ between ranks.
    Kept here, a solver is never freed by the collector on one rank alone. On one rank nothing
    is collective: the solver is left to Python, and every COLLECT_EVERY-th new one runs the
    collector. A problem that is no longer used may sit in a cycle (its continuation refers
    back to it), freed only by a full collection, which Python runs rarely; until then its
    meshes, spaces and matrices hold their duplicated communicators. MPICH has 2048 of them per
    process, and a test worker that made some 200 problems (tests/test_static.py,
    test_dynamic.py, then test_axisymmetric.py, 2026-12-25) ran out of them and aborted ("Too
    many communicators")."""
    if problem.solver.getComm().getSize() == 1:
        _SERIAL[0] += 1
        if _SERIAL[0] % COLLECT_EVERY == 0:
            gc.collect()
        return
    if not _KEPT:
        atexit.register(_free_factorisations)
    _KEPT.append(problem)


def weak_callback(method: Callable[..., Any]) -> Callable[..., Any]:
    """A bound method that a PETSc object may hold as its callback without keeping the method's
    object alive: the PyPI wheel's petsc4py hides its callbacks from the garbage collector, so
    an object whose SNES calls back into it (a convergence test, a Jacobian) would never be
    freed, and its meshes would hold their communicators for good (``keep_until_exit``). Called
    after the object is gone (never, in a solve that it runs), it does nothing."""
    ref = weakref.WeakMethod(method)

    def call(*args: Any) -> Any:
        bound = ref()
        return None if bound is None else bound(*args)

    return call


def _free_factorisations() -> None:
    """At exit: reset each kept solver's KSP (frees its factorisation), in the order made."""
    for problem in _KEPT:
        snes = problem.solver
        if snes.handle:  # not destroyed already
            snes.getKSP().reset()


_WARNED: set[str] = set()  # user options already reported unused in this process


def stage_user_options(prefix: str, internal: dict, user: dict) -> tuple[dict, dict]:
    """(options to hand to dolfinx's solver, the user's other options). The user's values win
    where they name one of ours; their other options are put in PETSc's database under
    ``prefix`` (dolfinx removes the options it is given before one can see whether they were
    read), so that ``report_unused`` can tell afterwards which of them no solver read."""
    passed = {**internal, **{k: v for k, v in user.items() if k in internal}}
    extra = {k: v for k, v in user.items() if k not in internal}
    db = PETSc.Options()
    for k, v in extra.items():
        db.setValue(f"{prefix}{k}", "" if v is None else v)
    return passed, extra


def report_unused(prefix: str, given: Mapping[str, object], comm) -> list[str]:
    """The user's PETSc options (``given``) that the solver just set up never read - a typo
    (``-ksp_tpye``) or an option for another kind of solver - named on rank 0 as a warning."""
    db = PETSc.Options()
    unused = [k for k in given if not db.used(f"{prefix}{k}")]  # (hasName would mark it used)
    new = [k for k in unused if k not in _WARNED]
    _WARNED.update(new)
    if new and comm.rank == 0:  # once per run, whatever the number of solvers
        names = ", ".join(f"-{k}" for k in new)
        print(
            f"warning: PETSc option(s) {names} not used by the solver (misspelt?)",
            file=sys.stderr,
            flush=True,
        )
    return unused


class SetupOptions:
    """A solver's PETSc options kept in PETSc's database until its first solve has set it up.

    dolfinx removes the options it is given once SNES, KSP and PC have read them at
    construction, but some are read only when the preconditioner is first set up: a direct
    solver's (``-mat_mumps_icntl_7``: the ordering) and multigrid levels' (``-mg_levels_*``).
    So ours are put back under the solver's ``prefix`` and the user's others (already there,
    ``stage_user_options``) stay; ``settle()``, called after the first solve, names the user's
    options that nothing read (``report_unused``) and removes them all."""

    def __init__(self, prefix: str, internal: Mapping[str, object], user_extra: Mapping[str, object]):
        self.prefix, self.internal, self.extra = prefix, dict(internal), dict(user_extra)
        self.restore()

    def restore(self) -> None:
        """Put ours back until the next solve (so does a reset solver's next set-up)."""
        self.settled = False
        db = PETSc.Options()
        for k, v in self.internal.items():
            db.setValue(f"{self.prefix}{k}", "" if v is None else v)  # type: ignore[arg-type]

    def settle(self, comm) -> list[str]:
        """After the first solve: the user's unused options (warned once on rank 0); clears."""
        if self.settled:
            return []
        self.settled = True
        unused = report_unused(self.prefix, self.extra, comm)
        clear_options(self.prefix, {**self.internal, **self.extra})
        return unused


def clear_options(prefix: str, options: Mapping[str, object]) -> None:
    """Remove options from PETSc's database once the objects have read them."""
    db = PETSc.Options()
    for k in options:
        if db.hasName(f"{prefix}{k}"):
            db.delValue(f"{prefix}{k}")


def rigid_body_modes(V: dolfinx.fem.FunctionSpace) -> PETSc.NullSpace:
    """Orthonormal rigid-body modes (translations and rotations) of a vector space."""
    gdim = V.mesh.geometry.dim
    imap, bs = V.dofmap.index_map, V.dofmap.index_map_bs
    n_local = imap.size_local
    x = V.tabulate_dof_coordinates()[:n_local]
    nmodes = 3 if gdim == 2 else 6
    basis = [dolfinx.la.vector(imap, bs=bs, dtype=PETSc.ScalarType) for _ in range(nmodes)]
    arrays = [b.array[: n_local * bs].reshape(n_local, bs) for b in basis]
    for a in arrays:
        a[:] = 0.0
    for i in range(gdim):
        arrays[i][:, i] = 1.0
    if gdim == 2:
        arrays[2][:, 0], arrays[2][:, 1] = -x[:, 1], x[:, 0]
    else:
        arrays[3][:, 0], arrays[3][:, 1] = -x[:, 1], x[:, 0]
        arrays[4][:, 0], arrays[4][:, 2] = x[:, 2], -x[:, 0]
        arrays[5][:, 2], arrays[5][:, 1] = x[:, 1], -x[:, 2]
    dolfinx.la.orthonormalize(basis)
    vecs = [dolfinx.la.petsc.create_vector_wrap(b) for b in basis]
    return PETSc.NullSpace().create(vectors=vecs, comm=V.mesh.comm)


def solver_summary(snes: PETSc.SNES) -> dict[str, object]:
    """What solved it (for summary.json)."""
    ksp = snes.getKSP()
    pc = ksp.getPC()
    d: dict[str, object] = {
        "snes": snes.getType(),
        "linesearch": snes.getLineSearch().getType(),
        "ksp": ksp.getType(),
        "pc": pc.getType(),
    }
    if pc.getType() in ("lu", "cholesky"):
        d["factor"] = pc.getFactorSolverType()
    return d
