"""Least-squares calibration of a GSH material against a list of targets.

``fit(start, targets, free)`` varies the ``free`` parameters of the material ``start`` within
their bounds (``Free``: log-scaled where a parameter spans decades) to minimise the sum of the
squared target residuals (``targets.Target``; SciPy's trust-region reflective least squares),
and returns a ``Calibration``: the fitted material, each target's GSH value and residual,
which parameters each target fixes (the share of each parameter in the target's normalised
sensitivity), and, from ``conflicts``, which targets cannot be met together (each can be met
alone, the pair cannot) and which cannot be met at all with admissible parameters.

Parameter names are those of the material file: ``B0``, ``xi``, ``b0``, ``a`` and the
transport keys (``lambda_``, ``alpha1_bar``, ...), plus two that keep the seed's structure:
``n_relax`` sets the one density exponent of lambda, lambda1 and alpha1_bar (so that the
critical stress ratio stays density independent, as the seed assumes below [3b-5]), and
``viscosity`` sets eta1 = gamma1 (T_g is measured in 1/s: T_g = |v_s| sqrt(eta1/gamma1) with
the ratio 1 is a choice of unit, not physics).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from gsh_fem.calibration.targets import Target
from gsh_fem.errors import InputError
from gsh_fem.material.parameters import Material, Transport

_TRANSPORT = {f.name for f in fields(Transport)}
_COMPOSITE = {
    "n_relax": (("n_lambda", 1.0), ("n_lambda1", 1.0), ("n_alpha1_bar", 1.0)),
    "viscosity": (("eta1", 1.0), ("gamma1", 1.0)),
}


# The critical state in design variables: P_c_ref (Pa, the critical pressure at rho_ref in the
# hypoplastic limit h = 1, alpha = alpha_bar), r_c = u_c/Delta_c = Lambda1/alpha1_bar and
# k_relax = Lambda/Lambda1 [3b-3a, 3b-4]; they decouple the critical line (P_c_ref), the
# critical stress ratio (r_c, k_relax with xi) and the stiffness (B0), which lambda,
# lambda1, alpha1_bar mix.
_DESIGN = ("P_c_ref", "r_c", "k_relax")


def critical_design(mat: Material) -> dict[str, float]:
    """(P_c_ref, r_c, k_relax) of a material (see _DESIGN)."""
    from gsh_fem.material import law

    t = mat.require_transport()
    lam, lam1 = law.relaxation_rates(t.rho_ref, mat)
    eta1, gamma1 = law.eta1_gamma1(t.rho_ref, mat)
    c = math.sqrt(eta1 / gamma1)
    Lam, Lam1 = lam * c, lam1 * c
    r = Lam1 / t.alpha1_bar
    one_a = 1 - t.alpha_bar  # alpha_bar at rho_ref (n_alpha_bar applies away from it)
    Delta = one_a / (Lam * r)
    P = one_a * float(law.B_of_rho(t.rho_ref, mat)) * Delta**1.5 * (1 + r * r / (2 * mat.xi))
    return {"P_c_ref": P, "r_c": r, "k_relax": Lam / Lam1}


def _apply_design(mat: Material, design: dict[str, float]) -> Material:
    from gsh_fem.material import law

    d = {**critical_design(mat), **design}
    t = mat.require_transport()
    one_a = 1 - t.alpha_bar
    r, k = d["r_c"], d["k_relax"]
    B = float(law.B_of_rho(t.rho_ref, mat))
    Delta = (d["P_c_ref"] / (one_a * B * (1 + r * r / (2 * mat.xi)))) ** (2 / 3)
    eta1, gamma1 = law.eta1_gamma1(t.rho_ref, mat)
    Lam = one_a / (r * Delta)
    lam = Lam / math.sqrt(eta1 / gamma1)
    return replace(mat, transport=replace(t, lambda_=lam, lambda1=lam / k, alpha1_bar=Lam / k / r))


@dataclass(frozen=True)
class Free:
    """A parameter the fit may vary, within [lo, hi]; ``log``: varied as ln(value)."""

    name: str
    lo: float
    hi: float
    log: bool = True

    def to_x(self, v: float) -> float:
        return math.log(v) if self.log else v

    def from_x(self, x: float) -> float:
        return math.exp(x) if self.log else x

    def bounds(self) -> tuple[float, float]:
        return self.to_x(self.lo), self.to_x(self.hi)


def get_parameter(mat: Material, name: str) -> float:
    if name in _DESIGN:
        return critical_design(mat)[name]
    if name in _COMPOSITE:
        first, factor = _COMPOSITE[name][0]
        return get_parameter(mat, first) / factor
    if name in _TRANSPORT:
        mat.require("transport")
        return float(getattr(mat.require_transport(), name))
    return float(getattr(mat, name))


def with_parameters(mat: Material, values: dict[str, float]) -> Material:
    """A copy of ``mat`` with the named parameters set (validated). Design variables of the
    critical state (P_c_ref, r_c, k_relax) are applied last, so they hold for the new
    stiffness and viscosities; those not named keep their values."""
    design = {k: float(v) for k, v in values.items() if k in _DESIGN}
    keep = {k: v for k, v in critical_design(mat).items() if k not in design} if design else {}
    top: dict[str, Any] = {}
    tr: dict[str, float] = {}
    for name, v in values.items():
        if name in _DESIGN:
            continue
        for n, factor in _COMPOSITE.get(name, ((name, 1.0),)):
            if n in _TRANSPORT:
                tr[n] = factor * float(v)
            elif n in {f.name for f in fields(Material)}:
                top[n] = factor * float(v)
            else:
                raise InputError(f"calibration: unknown parameter '{name}'")
    if tr:
        top["transport"] = replace(mat.require_transport(), **tr)
    mat = replace(mat, **top)
    return _apply_design(mat, {**keep, **design}) if design else mat


def evaluate(mat: Material, targets: Sequence[Target]) -> list[float]:
    """Each target's GSH value (nan where the material has no such state)."""
    out = []
    for t in targets:
        try:
            out.append(float(t.evaluate(mat)))
        except (ValueError, ZeroDivisionError, OverflowError, FloatingPointError, RuntimeError):
            out.append(math.nan)
    return out


@dataclass
class Calibration:
    """The outcome of a fit: material, values, residuals, sensitivities."""

    material: Material
    targets: list[Target]
    values: list[float]
    residuals: list[float]
    free: list[Free]
    sensitivity: np.ndarray  # d residual_i / d x_j (x: ln p or p)
    cost: float
    success: bool
    message: str
    conflicts: dict = field(default_factory=dict)

    def fixes(self, i: int, share: float = 0.2) -> list[tuple[str, float]]:
        """The parameters target i fixes: those carrying at least ``share`` of its normalised
        sensitivity (|d r_i/d x_j| over the sum of the row), largest first."""
        row = np.abs(self.sensitivity[i])
        total = row.sum()
        if total == 0:
            return []
        out = [(self.free[j].name, row[j] / total) for j in np.argsort(-row) if row[j] / total >= share]
        return out

    def unmet(self) -> list[str]:
        return [t.name for t, r in zip(self.targets, self.residuals, strict=True) if abs(r) > 1 + 1e-9]

    def table(self) -> str:
        """Plain-text report: target, wanted, GSH, residual, the parameters it fixes."""
        lines = [f"{'target':<22} {'wanted':>22} {'GSH':>12} {'resid':>7}  fixes"]
        for i, (t, x, r) in enumerate(zip(self.targets, self.values, self.residuals, strict=True)):
            fx = ", ".join(f"{n} {s:.0%}" for n, s in self.fixes(i)) if t.fit else "(not fitted)"
            flag = "" if abs(r) <= 1 + 1e-9 else " !"
            lines.append(f"{t.name:<22} {t.wanted():>22} {x:>12.4g} {r:>7.2f}{flag} {fx}")
        return "\n".join(lines)


def _residuals(mat: Material, targets: Sequence[Target]) -> np.ndarray:
    return np.array([t.residual(x) for t, x in zip(targets, evaluate(mat, targets), strict=True)])


def fit(
    start: Material,
    targets: Sequence[Target],
    free: Sequence[Free],
    max_nfev: int = 400,
    verbose: bool = False,
) -> Calibration:
    """Least squares over the ``fit=True`` targets (see the module docstring)."""
    from scipy.optimize import least_squares

    fitted = [t for t in targets if t.fit]
    x0 = np.array([f.to_x(min(max(get_parameter(start, f.name), f.lo), f.hi)) for f in free])
    lo, hi = (np.array(b) for b in zip(*(f.bounds() for f in free), strict=True))

    names = {f.name for f in free}
    # hold the critical state's design (critical line, strain ratio, relaxation ratio) while the
    # stiffness or viscosities move, unless the raw relaxation coefficients are fitted
    held = (
        {}
        if names & {"lambda_", "lambda1", "alpha1_bar"}
        else {k: v for k, v in critical_design(start).items() if k not in names}
    )

    def material(x: np.ndarray) -> Material:
        values = {f.name: f.from_x(xi) for f, xi in zip(free, x, strict=True)}
        return with_parameters(start, {**held, **values})

    def fun(x: np.ndarray) -> np.ndarray:
        try:
            return _residuals(material(x), fitted)
        except InputError:  # outside the material's admissible set
            return np.full(len(fitted), 1e3)

    res = least_squares(
        fun,
        x0,
        bounds=(lo, hi),
        method="trf",
        x_scale=1.0,
        diff_step=1e-4,
        max_nfev=max_nfev,
        verbose=2 if verbose else 0,
    )
    mat = material(res.x)
    values = evaluate(mat, targets)
    residuals = [t.residual(x) for t, x in zip(targets, values, strict=True)]
    sens = _sensitivity(
        lambda x: np.array(
            [
                t.residual(v) if t.fit else 0.0
                for t, v in zip(targets, evaluate(material(x), targets), strict=True)
            ]
        ),
        res.x,
        free,
    )
    return Calibration(
        mat,
        list(targets),
        values,
        residuals,
        list(free),
        sens,
        float(2 * res.cost),
        bool(res.success),
        str(res.message),
    )


def _sensitivity(fun, x: np.ndarray, free: Sequence[Free]) -> np.ndarray:
    """Elasticities d residual_i / d ln p_j by central differences (for a linear parameter
    p d r/d p), so that the shares in ``Calibration.fixes`` compare like with like."""
    f0 = fun(x)
    J = np.zeros((len(f0), len(x)))
    for j, f in enumerate(free):
        h = 1e-3 if f.log else 1e-3 * max(abs(x[j]), 1e-3)
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (fun(xp) - fun(xm)) / (2 * h) * (1.0 if f.log else x[j])
    return J


def conflicts(
    start: Material, targets: Sequence[Target], free: Sequence[Free], names: Sequence[str] | None = None
) -> dict:
    """Which fitted targets cannot be met: ``alone`` lists those no admissible parameters meet
    even by themselves; ``pairs`` lists (a, b) where each is met alone but not both together.
    ``names`` restricts the pairs to those involving one of them (e.g. the unmet ones)."""
    fitted = [t for t in targets if t.fit]
    alone, ok_alone = [], {}
    for t in fitted:
        c = fit(start, [t], free, max_nfev=200)
        ok_alone[t.name] = abs(c.residuals[0]) <= 1 + 1e-6
        if not ok_alone[t.name]:
            alone.append(t.name)
    pairs = []
    for a, b in itertools.combinations(fitted, 2):
        if not (ok_alone[a.name] and ok_alone[b.name]):
            continue
        if names is not None and a.name not in names and b.name not in names:
            continue
        c = fit(start, [a, b], free, max_nfev=200)
        if max(abs(r) for r in c.residuals) > 1 + 1e-6:
            pairs.append((a.name, b.name, c.residuals))
    return {"alone": alone, "pairs": pairs}


def reanchor(mat: Material, rho_ref: float) -> Material:
    """The same material with its density-dependent transport values given at ``rho_ref``
    (X(rho_ref) from X_ref ((rho_cp - rho)/(rho_cp - rho_ref_old))^n_X): nothing changes."""
    t = mat.require_transport()
    f = (mat.rho_cp - rho_ref) / (mat.rho_cp - t.rho_ref)
    scaled = {
        k: getattr(t, k) * f ** getattr(t, "n_" + k.rstrip("_"))
        for k in ("lambda_", "lambda1", "alpha_bar", "alpha1_bar", "eta1", "zeta1", "kappa1", "gamma1")
    }
    return replace(mat, transport=replace(t, rho_ref=rho_ref, **scaled))


def material_toml(mat: Material, header: str = "") -> str:
    """The material as a TOML file in the layout ``load_material`` reads (values only; the
    reasoning behind each belongs in comments the author adds)."""
    from gsh_fem.material.parameters import SECTIONS

    lines = [f"# {h}" for h in header.splitlines()] + [f'name = "{mat.name}"', ""]
    for section, keys in SECTIONS.items():
        vals = [(k, getattr(mat, k)) for k in keys if getattr(mat, k) is not None]
        if vals:
            lines += [f"[{section}]"] + [f"{k} = {v!r}" for k, v in vals] + [""]
    if mat.transport is not None:
        lines += (
            ["[transport]"]
            + [f"{f.name} = {getattr(mat.transport, f.name)!r}" for f in fields(Transport)]
            + [""]
        )
    return "\n".join(lines)
