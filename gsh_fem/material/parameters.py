"""Material parameters of GSH: a validated, immutable data class and its TOML loader.

Every number is in SI units. A material file has the sections ``[packing]``,
``[elasticity]``, ``[granular_temperature]`` and, for the dynamics, ``[transport]``;
unknown keys and out-of-range values are refused with one message naming the key,
its value and the allowed range, before any heavy work starts.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import MISSING, asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from gsh_fem.errors import InputError

DATA_DIR = Path(__file__).parent / "data"
DEFAULT_MATERIAL = DATA_DIR / "glass_beads.toml"


@dataclass(frozen=True)
class Transport:
    """Transport coefficients [2c-3, 2c-5, density-dependence] at the density ``rho_ref``.

    A density-dependent coefficient X is ``X_ref * ((rho_cp - rho)/(rho_cp - rho_ref))**n_X``;
    the glass-bead choice of the paper is n = +1 for lambda, lambda1, alpha_bar, alpha1_bar
    and n = -1 for gamma1 and eta1 (their inverses are proportional to rho_cp - rho).
    Units (T_g measured in 1/s): lambda, lambda1, alpha_bar, alpha1_bar dimensionless;
    eta1, zeta1, gamma1 in Pa s^2; gamma0 in Pa; kappa1 in Pa s^2 m^2; T_alpha in 1/s.
    ``rho_loose`` (kg/m^3, 0: off), ``loose_width`` (kg/m^3) and ``loose_cap`` shape the loose
    bound of lambda, lambda1 and alpha1_bar (``law.loose_factor``; docs/theory.md, "The loose
    bound").
    """

    rho_ref: float
    lambda_: float
    lambda1: float
    alpha_bar: float
    alpha1_bar: float
    T_alpha: float
    eta1: float
    zeta1: float
    kappa1: float
    gamma0: float
    gamma1: float
    n_lambda: float = 1.0
    n_lambda1: float = 1.0
    n_alpha_bar: float = 1.0
    n_alpha1_bar: float = 1.0
    n_eta1: float = -1.0
    n_gamma1: float = -1.0
    n_zeta1: float = 0.0
    n_kappa1: float = 0.0
    rho_loose: float = 0.0
    loose_width: float = 5.0
    loose_cap: float = 1e4


@dataclass(frozen=True)
class Material:
    """The GSH material: packing densities, elastic energy [2b-2..2b-6], granular heat [2b-5].

    ``xi = B/A`` [2b-3a]; ``C_over_B`` is the third-invariant ratio C/B of [2b-6] (C scales with
    B(rho) like A does); ``D1, D2, D3`` are the dimensionless cap coefficients of [2b-5a]
    (multiplying B0). ``b0, a`` give ``b = b0 (1 - rho/rho_cp)^a`` [2b-5] (b0 in m^2 with T_g
    in 1/s); they and ``transport`` are needed only where T_g is (dynamics, seismic pressure).
    ``d`` is the grain diameter (m): GSH itself has no grain size; it enters where results
    are compared in grain units (the inertial number I = gamma_dot d / sqrt(P/rho_g)) and
    through ``gradient_length``, the length (in grain diameters) of the strain-gradient energy
    [GSE3] (``law.gradient_stiffness``; 0: none; used only where a problem asks for it).
    """

    name: str
    rho_g: float
    rho_cp: float
    rho_lp: float
    B0: float
    xi: float = 5.0 / 3.0
    C_over_B: float = 0.0
    D1: float = 0.0
    D2: float = 0.0
    D3: float = 0.0
    b0: float | None = None
    a: float | None = None
    d: float | None = None
    gradient_length: float = 0.0
    density_gradient: float = 0.0
    transport: Transport | None = None
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        validate(self)

    @property
    def rho_bar(self) -> float:
        """rho_bar = (20 rho_lp - 11 rho_cp)/9 [2b-4]: B(rho) vanishes there."""
        return (20.0 * self.rho_lp - 11.0 * self.rho_cp) / 9.0

    def required(self, name: str) -> float:
        """The value of an optional parameter (b0, a, d); InputError naming the file if unset."""
        self.require(name)
        return float(getattr(self, name))

    def require_transport(self) -> Transport:
        """The [transport] table (the dynamics need it); InputError naming the file if absent."""
        if self.transport is None:
            self.require("transport")
        assert self.transport is not None
        return self.transport

    def require(self, *names: str) -> None:
        """Raise InputError unless the named optional parameters are set."""
        missing = [n for n in names if getattr(self, n) is None]
        if missing:
            raise InputError(
                f"material '{self.name}' ({self.source or 'in memory'}) lacks {', '.join(missing)}: "
                "add them to its file ([granular_temperature] b0, a; [transport] table)"
            )

    @property
    def gradient_length_m(self) -> float:
        """The strain-gradient length l_g = gradient_length * d in metres (0 without one)."""
        return self.gradient_length * self.d if self.gradient_length > 0 and self.d else 0.0

    @property
    def yield_strain_ratio(self) -> float:
        """Static yield (convexity) bound on u_s/Delta: sqrt(2 xi) [2b-3]."""
        return math.sqrt(2.0 * self.xi)

    def with_(self, **changes: Any) -> Material:
        """A copy with some parameters changed (validated again); keys of the [transport] table
        (``rho_loose``, ``lambda_``, ...) change the Transport."""
        moved = {k: changes.pop(k) for k in list(changes) if k in _TRANSPORT_KEYS}
        if moved:
            t = changes.get("transport", self.transport)
            if t is None:
                self.require("transport")
            assert t is not None
            changes["transport"] = replace(t, **moved)
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Plain dictionary (for summary.json)."""
        d = asdict(self)
        d.pop("source")
        return d


_POSITIVE = ("rho_g", "B0", "xi", "b0", "a", "d")
_OPTIONAL = ("b0", "a", "d")
_NONNEGATIVE = ("C_over_B", "D1", "D2", "D3", "gradient_length", "density_gradient")


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"material parameter '{name}' must be a number, got {value!r}")
    if not math.isfinite(value):
        raise InputError(f"material parameter '{name}' must be finite, got {value!r}")
    return float(value)


def validate(m: Material) -> None:
    """Check every parameter against its allowed range; raise InputError naming the culprit."""
    for f in fields(m):
        if f.name in ("name", "source", "transport"):
            continue
        if f.name in _OPTIONAL and getattr(m, f.name) is None:
            continue
        _finite(f.name, getattr(m, f.name))
    for k in _POSITIVE:
        if getattr(m, k) is not None and getattr(m, k) <= 0:
            raise InputError(f"material parameter '{k}' = {getattr(m, k)!r} must be > 0")
    for k in _NONNEGATIVE:
        if getattr(m, k) < 0:
            raise InputError(f"material parameter '{k}' = {getattr(m, k)!r} must be >= 0")
    if not 0 < m.rho_lp < m.rho_cp:
        raise InputError(
            f"material densities need 0 < rho_lp < rho_cp: got rho_lp = {m.rho_lp!r}, "
            f"rho_cp = {m.rho_cp!r} kg/m^3"
        )
    if not m.rho_cp < m.rho_g:
        raise InputError(
            f"material parameter 'rho_cp' = {m.rho_cp!r} must be below the grain density "
            f"rho_g = {m.rho_g!r} kg/m^3 (packing fraction < 1)"
        )
    if m.gradient_length > 0 and m.d is None:
        raise InputError(
            f"material parameter 'gradient_length' = {m.gradient_length!r} (grain diameters) needs "
            "the grain diameter 'd' in [packing]"
        )
    if m.gradient_length > 100:
        raise InputError(
            f"material parameter 'gradient_length' = {m.gradient_length!r} must lie in [0, 100] "
            "grain diameters"
        )
    if m.transport is not None:
        _validate_transport(m.transport, m)


def _validate_transport(t: Transport, m: Material) -> None:
    for f in fields(t):
        _finite(f"transport.{f.name}", getattr(t, f.name))
    for k in ("lambda_", "lambda1", "eta1", "gamma1", "T_alpha"):
        if getattr(t, k) <= 0:
            raise InputError(f"transport parameter '{k}' = {getattr(t, k)!r} must be > 0")
    for k in ("zeta1", "kappa1", "gamma0", "alpha1_bar"):
        if getattr(t, k) < 0:
            raise InputError(f"transport parameter '{k}' = {getattr(t, k)!r} must be >= 0")
    if t.rho_loose != 0 and not m.rho_bar < t.rho_loose < m.rho_cp:
        raise InputError(
            f"transport parameter 'rho_loose' = {t.rho_loose!r} must be 0 (off) or in (rho_bar, rho_cp) = "
            f"({m.rho_bar:.6g}, {m.rho_cp}) kg/m^3"
        )
    if not 0 < t.loose_width <= m.rho_cp - m.rho_bar:
        raise InputError(
            f"transport parameter 'loose_width' = {t.loose_width!r} must be in (0, rho_cp - rho_bar] = "
            f"(0, {m.rho_cp - m.rho_bar:.6g}] kg/m^3"
        )
    if not t.loose_cap >= 1:
        raise InputError(f"transport parameter 'loose_cap' = {t.loose_cap!r} must be >= 1")
    if not 0 <= t.alpha_bar < 1:
        raise InputError(f"transport parameter 'alpha_bar' = {t.alpha_bar!r} must be in [0, 1)")
    a_lp = t.alpha_bar * ((m.rho_cp - m.rho_lp) / (m.rho_cp - t.rho_ref)) ** t.n_alpha_bar
    if a_lp >= 1:
        raise InputError(
            f"transport: alpha_bar = {t.alpha_bar} at rho_ref with n_alpha_bar = {t.n_alpha_bar} "
            f"reaches {a_lp:.3g} >= 1 at rho_lp; alpha must stay in [0, 1) over (rho_lp, rho_cp)"
        )
    if not m.rho_lp <= t.rho_ref < m.rho_cp:
        raise InputError(
            f"transport parameter 'rho_ref' = {t.rho_ref!r} must be in [rho_lp, rho_cp) = "
            f"[{m.rho_lp}, {m.rho_cp}) kg/m^3"
        )


# TOML layout: section -> keys of Material (transport keys go to Transport)
SECTIONS: dict[str, tuple[str, ...]] = {
    "packing": ("rho_g", "rho_cp", "rho_lp", "d"),
    "elasticity": ("B0", "xi", "C_over_B", "D1", "D2", "D3", "gradient_length", "density_gradient"),
    "granular_temperature": ("b0", "a"),
}
_TRANSPORT_KEYS = tuple(f.name for f in fields(Transport))


def _check_keys(where: str, got: dict[str, Any], allowed: tuple[str, ...], path: str) -> None:
    for key in got:
        if key not in allowed:
            hint = difflib.get_close_matches(key, allowed, n=1)
            extra = f" (did you mean '{hint[0]}'?)" if hint else ""
            raise InputError(
                f"{path}: unknown key '{key}' in [{where}]{extra}; allowed: {', '.join(allowed)}"
            )


def material_from_dict(data: dict[str, Any], path: str = "<dict>") -> Material:
    """Build a Material from the nested TOML layout, refusing unknown sections and keys."""
    allowed_top = ("name", *SECTIONS, "transport")
    _check_keys("top level", data, allowed_top, path)
    kwargs: dict[str, Any] = {"name": str(data.get("name", Path(path).stem)), "source": path}
    for section, keys in SECTIONS.items():
        sec = data.get(section, {})
        if not isinstance(sec, dict):
            raise InputError(f"{path}: [{section}] must be a table")
        _check_keys(section, sec, keys, path)
        kwargs.update(sec)
    for req in ("rho_g", "rho_cp", "rho_lp", "B0"):
        if req not in kwargs:
            raise InputError(f"{path}: required parameter '{req}' is missing")
    if "transport" in data:
        tr = data["transport"]
        _check_keys("transport", tr, _TRANSPORT_KEYS, path)
        missing = [f.name for f in fields(Transport) if f.default is MISSING and f.name not in tr]
        if missing:
            raise InputError(f"{path}: [transport] misses {', '.join(missing)}")
        kwargs["transport"] = Transport(**tr)
    return Material(**kwargs)


def bundled_materials() -> list[str]:
    """Names of the material files shipped with gsh-fem (``load_material(name)``)."""
    return sorted(p.stem for p in DATA_DIR.glob("*.toml"))


def load_material(path: str | Path | None = None, **overrides: Any) -> Material:
    """Read a material TOML file (default: the glass-bead set; a bare name such as
    ``glass_beads_seed`` is one of ``bundled_materials()``) and apply keyword overrides."""
    p = Path(path) if path is not None else DEFAULT_MATERIAL
    if not p.is_file() and path is not None and (DATA_DIR / f"{path}.toml").is_file():
        p = DATA_DIR / f"{path}.toml"
    if not p.is_file():
        raise InputError(f"material file '{p}' does not exist (bundled: {', '.join(bundled_materials())})")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"material file '{p}' is not valid TOML: {exc}") from None
    mat = material_from_dict(data, str(p))
    if overrides:
        top = {f.name for f in fields(Material)} - {"transport", "source"}
        known = top | set(_TRANSPORT_KEYS)
        for k in overrides:
            if k not in known:
                hint = difflib.get_close_matches(k, sorted(known), n=1)
                extra = f" (did you mean '{hint[0]}'?)" if hint else ""
                raise InputError(
                    f"unknown material parameter '{k}'{extra}; --set takes: {', '.join(sorted(known))}"
                )
        mat = mat.with_(**overrides)
    return mat
