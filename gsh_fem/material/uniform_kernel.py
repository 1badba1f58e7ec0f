"""The GSH law of one uniform state, compiled to C with its exact Jacobian (element tests).

A uniform sample is the elastic strain u (six Voigt components 11, 22, 33, 23, 13, 12, tensor
components), the density rho, the granular temperature T_g and the strain rate v (six Voigt
components, tension positive): x = (u, rho, T_g, v), 14 numbers. The kernel returns, at x,

    f     = (d_t u, d_t rho, d_t s_g)         the balance equations [2c-7xx, 2c-8, 2c-1, 2c-6]
    sigma = total stress, Voigt order          [2c-2] (compression positive)
    s_g   = b rho T_g                          the balanced entropy [2b-5]
    J     = d(f, sigma, s_g)/dx                (15 x 14, exact)

written once in sympy from the functions of ``law.py`` (the same expressions as the element
test's NumPy path, ``element_test.ElementTest.derivatives``), reduced to common subexpressions,
differentiated along them (forward mode: ``_forward_jacobian``) and compiled with the C
compiler (``$CC``, else ``cc``) into a shared library. One call costs about a microsecond: the
element test's Newton iterations use the exact Jacobian instead of 14 extra evaluations for a
finite-difference one. The material is passed as numbers (``parameters``), so one library
serves every material. The library is kept in the law's cache folder (``compiled.cache_dir``),
keyed by the source of the law and of this file, the sympy version and the compiler; without a
compiler ``load()`` returns None and the element test keeps its NumPy path. Outside the
energy's domain (rho outside (rho_bar, rho_cp)) the values are NaN; in tension (Delta <= 0) the
elastic stress is zero, as in ``pointwise``.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import importlib.metadata
import os
import shutil
import subprocess
import sysconfig
import tempfile
import warnings
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from gsh_fem.material.compiled import building, cache_dir
from gsh_fem.material.parameters import Material

VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
N_IN, N_OUT = 14, 15  # x = (u6, rho, T_g, v6); (f8, sigma6, s_g)
_MATERIAL = ("B0", "xi", "C_over_B", "D1", "D2", "D3", "rho_bar", "rho_cp", "b0", "a")
_TRANSPORT = (
    *("rho_ref", "lambda_", "lambda1", "alpha_bar", "alpha1_bar", "T_alpha"),
    *("eta1", "zeta1", "kappa1", "gamma0", "gamma1"),
    *("n_lambda", "n_lambda1", "n_alpha_bar", "n_alpha1_bar", "n_eta1", "n_gamma1", "n_zeta1", "n_kappa1"),
    *("rho_loose", "loose_width", "loose_cap"),
)
PARAMETERS = (*_MATERIAL, *_TRANSPORT, "v_T")
_HERE = Path(__file__).resolve().parent


def parameters(mat: Material, v_T: float = 0.0) -> np.ndarray:
    """The numbers the kernel reads, in the order of ``PARAMETERS`` (v_T: ambient agitation as
    an equivalent shear rate, 1/s)."""
    t = mat.require_transport()
    mat.require("b0", "a")
    values = [float(getattr(mat, k)) for k in _MATERIAL] + [float(getattr(t, k)) for k in _TRANSPORT]
    return np.array([*values, float(v_T)])


class _Symbolic(SimpleNamespace):
    """Material-shaped namespace of sympy symbols, for the functions of ``law``."""

    def require(self, *names: str) -> None:
        pass

    def require_transport(self) -> SimpleNamespace:
        return self.transport


def _expressions() -> tuple[list, list, list]:
    """(inputs x, parameter symbols, outputs (f, sigma, s_g)) in sympy."""
    import sympy as sp

    from gsh_fem.material import law

    sym = dict(zip(PARAMETERS, sp.symbols(" ".join(PARAMETERS), real=True), strict=True))
    mat: Any = _Symbolic(  # Material-shaped: law.py reads only attributes
        **{k: sym[k] for k in _MATERIAL}, transport=SimpleNamespace(**{k: sym[k] for k in _TRANSPORT})
    )
    uc, vc = sp.symbols("u0:6", real=True), sp.symbols("v0:6", real=True)
    rho, T = sp.symbols("rho T_g", real=True)

    def tensor(c: Any) -> Any:
        t = sp.zeros(3, 3)
        for ck, (i, j) in zip(c, VOIGT, strict=True):
            t[i, j] = t[j, i] = ck
        return t

    def dot(a: Any, b: Any) -> Any:
        return sum(a[i, j] * b[i, j] for i in range(3) for j in range(3))

    u, v, eye = tensor(uc), tensor(vc), sp.eye(3)
    Delta = -u.trace()
    ustar = u + Delta / 3 * eye
    w = law.elastic_energy(
        Delta, dot(ustar, ustar), (ustar * ustar * ustar).trace(), law.B_of_rho(rho, mat), mat, sp
    )
    pi = sp.zeros(3, 3)
    for c, (i, j) in zip(uc, VOIGT, strict=True):  # pi = -dw/du [2b-2a], zero in tension
        pi[i, j] = pi[j, i] = sp.Piecewise(
            (-sp.diff(w, c) * (1 if i == j else sp.Rational(1, 2)), Delta > 0), (0, True)
        )
    a, a1 = law.softening(rho, T, mat)
    eta, zeta = law.viscosities(rho, T, mat)
    lam, lam1 = law.relaxation_rates(rho, mat)
    eta1, _ = law.eta1_gamma1(rho, mat)
    zeta1 = law.viscosities(rho, 1, mat)[1]  # zeta1(rho): zeta_g at T_g = 1
    b = law.b_of_rho(rho, mat)
    vll = v.trace()
    vstar = v - vll / 3 * eye
    sigma = (1 - a) * pi + (law.seismic_pressure(rho, T, mat) - zeta * vll) * eye
    sigma += -a1 * pi.trace() / 3 * ustar - eta * vstar  # [2c-2]
    dDelta = -(1 - a) * vll + a1 * dot(ustar, vstar) - lam1 * T * Delta  # [2c-7xx]
    du = (1 - a) * vstar - lam * T * ustar - dDelta / 3 * eye  # [2c-8]
    ds = eta1 * (dot(vstar, vstar) + sym["v_T"] ** 2) + zeta1 * vll**2  # [2c-6], s_g = b rho T_g
    ds += -law.temperature_relaxation(rho, T, mat) * T - b * rho * T * vll
    outputs = (
        [du[i, j] for i, j in VOIGT] + [-rho * vll, ds] + [sigma[i, j] for i, j in VOIGT] + [b * rho * T]
    )
    return [*uc, rho, T, *vc], [sym[k] for k in PARAMETERS], outputs


def _forward_jacobian(outputs: list, x: list) -> tuple[list, list]:
    """The outputs and their Jacobian d(outputs)/dx as a chain of assignments: the outputs reduced
    to common subexpressions c_k (each a small expression of x, the parameters and earlier c's),
    then d/dx carried forward along the chain, d c_k = sum_s (d c_k/d s) d s over the symbols s
    of c_k, each nonzero entry a new symbol d_k (forward-mode differentiation). Linear in the
    chain's length, where differentiating the whole expressions grows faster: the source in 7 s,
    not 18 (docs/performance.md).
    Returns (assignments [(symbol, expression)], outputs then Jacobian rows)."""
    import sympy as sp

    reps, reduced = sp.cse(outputs, symbols=sp.numbered_symbols("c_"), optimizations=None)
    index = {s: k for k, s in enumerate(x)}
    grad: dict[Any, list[tuple[int, Any]]] = {s: [(k, sp.S.One)] for s, k in index.items()}
    names = sp.numbered_symbols("d_")

    def gradient(e: Any) -> list:
        g = [sp.S.Zero] * len(x)
        for s in e.free_symbols & grad.keys():
            partial = sp.diff(e, s)
            for k, ds in grad[s]:
                g[k] += partial * ds
        return g

    chain: list[tuple[Any, Any]] = []
    for s, e in reps:
        chain.append((s, e))
        if isinstance(e, sp.logic.boolalg.Boolean):  # a Piecewise condition: no derivative
            continue
        entries = []
        for k, gk in enumerate(gradient(e)):
            if gk.is_Atom:  # a number or a symbol: no assignment needed
                if gk != 0:
                    entries.append((k, gk))
                continue
            d = next(names)
            chain.append((d, gk))
            entries.append((k, d))
        grad[s] = entries
    return chain, reduced + [gk for e in reduced for gk in gradient(e)]


def c_source() -> str:
    """The kernel's C source: ``void gsh_uniform(const double *x, const double *p, double *out)``."""
    from sympy.printing.c import C99CodePrinter

    x, params, outputs = _expressions()
    chain, results = _forward_jacobian(outputs, x)
    pr = C99CodePrinter()
    lines = [f"  const double {pr.doprint(s)} = x[{k}];" for k, s in enumerate(x)]
    lines += [f"  const double {pr.doprint(s)} = p[{k}];" for k, s in enumerate(params)]
    lines += [f"  const double {pr.doprint(s)} = {pr.doprint(e)};" for s, e in chain]
    lines += [f"  out[{k}] = {pr.doprint(e)};" for k, e in enumerate(results)]
    head = "/* generated by gsh_fem.material.uniform_kernel; safe to delete */\n#include <math.h>\n"
    return (
        head
        + "void gsh_uniform(const double *x, const double *p, double *out) {\n"
        + "\n".join(lines)
        + "\n}\n"
    )


def _compiler() -> list[str] | None:
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    cmd = cc.split()
    return cmd if shutil.which(cmd[0]) else (["cc"] if shutil.which("cc") else None)


def _key(compiler: list[str], extra: tuple[Path, ...]) -> str:
    h = hashlib.sha256()
    for path in (_HERE / "law.py", _HERE / "uniform_kernel.py", *extra):
        h.update(path.read_bytes())
    h.update(" ".join(compiler).encode())
    try:
        h.update(importlib.metadata.version("sympy").encode())
    except importlib.metadata.PackageNotFoundError:
        pass
    return h.hexdigest()[:16]


def _build(target: Path, compiler: list[str], extra: tuple[Path, ...]) -> None:
    """Write the source and compile it with ``extra`` C files to ``target`` (written under a
    temporary name, then renamed: ranks or test workers building at once never load half a file)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        src = Path(tmp) / "gsh_uniform.c"
        src.write_text(c_source())
        lib = Path(tmp) / target.name
        subprocess.run(
            [*compiler, "-O2", "-shared", "-fPIC", "-o", str(lib), str(src), *map(str, extra), "-lm"],
            check=True,
            capture_output=True,
        )
        os.replace(lib, target)


@functools.lru_cache(maxsize=4)
def library(extra: tuple[Path, ...] = ()) -> ctypes.CDLL | None:
    """The compiled law (``gsh_uniform``) linked with the C files ``extra`` that call it, from the
    cache or built (about 8 s, by one process at a time); None without a C compiler or with
    ``GSH_UNIFORM_KERNEL=off``."""
    compiler = _compiler()
    if compiler is None or os.environ.get("GSH_UNIFORM_KERNEL") == "off":
        return None
    folder = cache_dir()
    if folder is None:  # no cache: a private folder for this process
        folder = Path(tempfile.mkdtemp(prefix="gsh_fem-"))
    suffix = sysconfig.get_config_var("SHLIB_SUFFIX") or ".so"
    target = folder / f"uniform-{_key(compiler, extra)}{suffix}"
    try:
        if not target.is_file():
            with building(target):
                if not target.is_file():  # else built by another process while this one waited
                    _build(target, compiler, extra)
        lib = ctypes.CDLL(str(target))
    except subprocess.CalledProcessError as failed:
        warnings.warn(
            f"the compiled law did not build ({failed.stderr.decode()[-2000:]}); NumPy is used", stacklevel=2
        )
        return None
    except OSError:
        return None
    lib.gsh_uniform.argtypes = (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
    lib.gsh_uniform.restype = None
    return lib


class UniformLaw:
    """The compiled law at one material: ``evaluate(x)`` fills and returns ``out`` (reused
    between calls: copy what must be kept). ``out[:8]`` = f, ``out[8:14]`` = sigma (Voigt),
    ``out[14]`` = s_g, ``jacobian`` = the view of d(out[:15])/dx as a (15, 14) array;
    ``library`` is the shared library it comes from, ``parameters`` the numbers it reads."""

    def __init__(self, lib: ctypes.CDLL, mat: Material, v_T: float) -> None:
        self.library = lib
        self.parameters = parameters(mat, v_T)
        self.x = np.zeros(N_IN)
        self.out = np.zeros(N_OUT * (1 + N_IN))
        self.jacobian = self.out[N_OUT:].reshape(N_OUT, N_IN)
        self._fn = lib.gsh_uniform
        self._ptr = (self.x.ctypes.data, self.parameters.ctypes.data, self.out.ctypes.data)

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        self.x[:] = x
        self._fn(*self._ptr)
        return self.out


def load(mat: Material, v_T: float = 0.0, extra: tuple[Path, ...] = ()) -> UniformLaw | None:
    """The compiled law for ``mat`` (built and cached on first use), linked with ``extra`` C
    files, or None where no C compiler is found or ``GSH_UNIFORM_KERNEL=off``."""
    lib = library(extra)
    return None if lib is None else UniformLaw(lib, mat, v_T)
