"""What the scenes observe of a solution: profiles, section averages, boundary forces, fits, tables.

Each export is created once (points located, weights set) and called at each observation; it
returns its data (the same on every rank), and those given a result folder also write it. The
module is light at import (dolfinx is imported when a mesh is probed): the mesh-free element
tests write their tables with it too.

    base = Profile(mesh, r, axis=0, at=[0, 1e-6 * H])    # points (r, 1e-6 H)
    p_base = base(problem.fields()["stress"])[:, 1, 1]    # (n, 3, 3) -> sigma_zz along r
    lam, rms = janssen_fit(depth, sigma_mean, rho, q)
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gsh_fem.constants import G

if TYPE_CHECKING:
    from gsh_fem.io.output import SceneOutput


# --- points and lines: profiles, section averages ---


def _probe(mesh: Any, points: np.ndarray) -> Any:
    from gsh_fem.fem.probe import Probe

    return Probe(mesh, points)


class Profile:
    """Values of fields at points along a line: coordinate ``axis`` runs through ``s``, the others
    are those of ``at`` (the full coordinates, missing ones 0; its entry on ``axis`` must be 0 or
    absent: ``[0.0, z]`` for a line along x at height z, not ``[z]``). Calling it with a function
    gives (n, *shape) values."""

    def __init__(self, mesh: Any, s: Sequence[float] | np.ndarray, axis: int, at: Sequence[float] = ()):
        if len(at) > axis and at[axis] != 0:
            raise ValueError(
                f"Profile: 'at' holds the full coordinates; its entry {axis} (the line's own axis) "
                f"is {at[axis]}, not 0: give the others in their places (e.g. [0.0, z] along x)"
            )
        self.s = np.asarray(s, dtype=float)
        pts = np.zeros((len(self.s), 3))
        pts[:, : len(at)] = at
        pts[:, axis] = self.s
        self.points = pts
        self.probe = _probe(mesh, pts)

    def __call__(self, f: Any) -> np.ndarray:
        return self.probe(f).reshape(len(self.s), *f.ufl_shape)


class SectionAverage:
    """Weighted average of a tensor component over horizontal sections at heights ``z`` (axis
    ``up``): the sections are sampled at ``offsets`` (the other coordinates) with ``weights``."""

    def __init__(self, mesh: Any, z: np.ndarray, up: int, offsets: np.ndarray, weights: np.ndarray):
        m = len(offsets)
        pts = np.zeros((len(z) * m, 3))
        for k, o in enumerate(offsets):
            pts[k::m, :up] = o
            pts[k::m, up] = z
        self.shape, self.weights = (len(z), m), weights
        self.probe = _probe(mesh, pts)

    def __call__(self, f: Any, component: tuple[int, int]) -> np.ndarray:
        s = self.probe(f).reshape(*self.shape, *f.ufl_shape)
        return np.einsum("ij,j->i", s[:, :, component[0], component[1]], self.weights)


def section_points(
    dim: int, D: float, n: int = 9, axisymmetric: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Sample points of a horizontal section and their area weights: a slab of width D (2D,
    x in (0, D)), a disc of diameter D centred on the axis (3D), or the radius r = x in
    (0, D/2) of an axisymmetric section (weights 2 pi r dr), n points across."""
    if axisymmetric:
        r = (np.arange(n) + 0.5) / n * D / 2
        return r[:, None], r / r.sum()
    if dim == 2:
        x = (np.arange(n) + 0.5) / n * D
        return x[:, None], np.full(n, 1.0 / n)
    r = (np.arange(n) + 0.5) / n * D / 2
    th = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    R, TH = np.meshgrid(r, th)
    w = (R * (D / 2 / n) * (2 * np.pi / 12)).reshape(-1)
    return np.stack([(R * np.cos(TH)).reshape(-1), (R * np.sin(TH)).reshape(-1)], 1), w / w.sum()


class SiloProfiles:
    """Stresses against ``depth`` below the top (height ``top``) of a silo of width or diameter D
    (``dim`` 2: a slab, x in (0, D); 3: a cylinder about the vertical axis; ``axisymmetric``:
    the cylinder's (r, z) section, r = x in (0, D/2)): the section mean of sigma_zz, sigma_zz
    and sigma_xx on the axis, sigma_zz and the normal stress at the wall."""

    def __init__(
        self, mesh: Any, depth: np.ndarray, top: float, D: float, dim: int, axisymmetric: bool = False
    ):
        self.depth, self.up = depth, dim - 1
        z = top - depth
        self.mean = SectionAverage(mesh, z, self.up, *section_points(dim, D, axisymmetric=axisymmetric))
        if axisymmetric:
            self.axis = Profile(mesh, z, self.up, [0.0])
            self.wall = Profile(mesh, z, self.up, [D / 2 * (1 - 1e-6)])
            return
        self.axis = Profile(mesh, z, self.up, [D / 2] if dim == 2 else [0.0, 0.0])
        self.wall = Profile(mesh, z, self.up, [1e-6 * D] if dim == 2 else [D / 2 * (1 - 1e-6), 0.0])

    def __call__(self, stress: Any) -> dict[str, np.ndarray]:
        up = self.up
        s_axis, s_wall = self.axis(stress), self.wall(stress)
        return {
            "depth": self.depth,
            "sigma_zz_mean": self.mean(stress, (up, up)),
            "sigma_zz_axis": s_axis[:, up, up],
            "sigma_zz_wall": s_wall[:, up, up],
            "sigma_n_wall": s_wall[:, 0, 0],
            "sigma_xx_axis": s_axis[:, 0, 0],
        }


class BasePressure:
    """The pressure sigma_zz just above a base z = 0 along a radius r in [0, R) (n points at the
    centres of equal intervals; ``dim`` 2: plane strain, per unit length, 3: a quarter of an
    axisymmetric body; ``axisymmetric``: the (r, z) section of the whole body). Called with the
    stress: the integral over the base (the force it carries: int p dr in plane strain, int p r
    pi/2 dr on the quarter disc in 3D, int p 2 pi r dr axisymmetric), the dip ratio p(0)/max p,
    the radius of the maximum and p(0)/``p_scale`` (``summary``: the same of any profile);
    ``profile`` holds r and p, ``png`` draws p."""

    def __init__(
        self,
        mesh: Any,
        R: float,
        dim: int,
        above: float,
        p_scale: float,
        n: int = 120,
        axisymmetric: bool = False,
    ):
        self.R, self.dim, self.up, self.p_scale = R, dim, dim - 1, p_scale
        self.ring = 2 * math.pi if axisymmetric else (math.pi / 2 if dim == 3 else 0.0)
        self.r = np.linspace(0.0, R, n + 1)[:-1] + R / (2 * n)
        self.probe = Profile(mesh, self.r, 0, [0.0] * self.up + [above])
        self.profile: dict[str, np.ndarray] = {}

    def __call__(self, stress: Any) -> dict[str, Any]:
        r, p = self.r, self.probe(stress)[:, self.up, self.up]
        self.profile = {"r": r, "p_base": p}
        return self.summary(r, p)

    def summary(self, r: np.ndarray, p: np.ndarray) -> dict[str, Any]:
        """The integral over the base, the dip ratio, the radius of the maximum and p(0) of a
        profile p(r) (r increasing from the axis)."""
        i_max = int(np.nanargmax(p))
        integral = np.trapezoid(p * r * self.ring, r) if self.ring else np.trapezoid(p, r)
        return {
            "base_pressure_integral": float(integral),
            "dip_ratio": float(p[0] / p[i_max]),
            "r_max_over_R": float(r[i_max] / self.R),
            "p_apex_over_rho_g_H": float(p[0] / self.p_scale),
        }

    def png(
        self, out: SceneOutput, name: str, title: str, others: Mapping[str, Mapping[str, Any]] | None = None
    ) -> None:
        """The last profile, p/p_scale against r/R, into the result folder; ``others``: more
        profiles ({label: {"r": ..., "p_base": ...}}, the first the headline) drawn with it,
        the cells' profile then dashed and the headline on top."""
        from gsh_fem.io.plots import lines_png

        cells = (self.r / self.R, self.profile["p_base"] / self.p_scale)
        lines: list[tuple[np.ndarray, np.ndarray, str, dict[str, Any]]]
        if not others:
            lines = [(*cells, "o-", {"ms": 2})]
        else:
            lines = [(*cells, "--", {"label": "cells", "lw": 0.8})]
            for i, (k, q) in reversed(list(enumerate(others.items()))):
                style: dict[str, Any] = {"ms": 3, "lw": 1.8, "zorder": 3}
                if i:
                    style = {"ms": 1.5, "lw": 0.8, "alpha": 0.7}
                lines.append(
                    (
                        np.asarray(q["r"]) / self.R,
                        np.asarray(q["p_base"]) / self.p_scale,
                        "o-",
                        style | {"label": k},
                    )
                )
        panel = {"lines": lines, "xlabel": "r / R", "ylabel": "base pressure / (rho g H)", "grid": True}
        panel |= {"legend": 8} if len(lines) > 1 else {}
        panel |= {"title": title, "title_size": 9}
        out.png(name, lambda path: lines_png(path, [panel], figsize=(6.5, 4.5)))


def paired_nodes(x: np.ndarray, force: np.ndarray, share: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nodal reactions (``nodal_reactions``: forces, shares) along a line, x increasing, in
    disjoint pairs of neighbours from the first node on: each pair's force over its share, at
    its shares' centroid (a last node left over stands alone). The forces' sum is kept
    exactly, and the node-to-node alternation of constant-strain cells (P1 velocity, DG0
    strain: the cells on a boundary and those above them carry different stresses) averages
    out; the resolution is two cells."""
    x, f, s = (np.asarray(a, dtype=float) for a in (x, force, share))
    groups = np.arange(len(x)) // 2
    weight = np.bincount(groups, s)
    return np.bincount(groups, x * s) / weight, np.bincount(groups, f) / weight


def nodal_rings(
    r: np.ndarray, force: np.ndarray, share: np.ndarray, width: float
) -> tuple[np.ndarray, np.ndarray]:
    """Nodal reactions (``nodal_reactions``: forces, shares) on a base, gathered in rings
    [k w, (k + 1) w) about the axis (r: each node's distance from it, w = ``width``; the last
    ring runs to the largest r, 0.5-1.5 w wide, so that the rim's nodes join it): each
    non-empty ring's force over its share, at its shares' centroid in r. The 3D counterpart
    of ``paired_nodes``: the forces' sum is kept exactly, and a ring of two cells' width
    averages the constant-strain cells' node-to-node scatter out; with P2 (whose face
    vertices have no share) it is the only nodal read-off."""
    if not width > 0.0:
        raise ValueError(f"nodal_rings: the ring width must be > 0, got {width}")
    r, f, s = (np.asarray(a, dtype=float) for a in (r, force, share))
    last = max(1, round(r.max() / width)) - 1
    rings = np.clip(np.floor(r / width).astype(int), 0, last)  # (the axis node may sit at -1e-18)
    weight = np.bincount(rings, s)
    filled = weight > 0.0
    return (
        np.bincount(rings, r * s)[filled] / weight[filled],
        np.bincount(rings, f)[filled] / weight[filled],
    )


# --- yield, forces, run counts ---


class MaxYieldRatio:
    """Largest yield ratio Y of a static problem over its quadrature points (those without
    contact, Delta <= 0, count as 0), and over those below height ``below`` along axis ``up``:
    called, (max Y everywhere, max Y below), the same on every rank."""

    def __init__(self, problem: Any, mat: Any, up: int, below: float):
        self.problem, self.mat, self.up, self.below = problem, mat, up, below

    def __call__(self) -> tuple[float, float]:
        from gsh_fem.material import pointwise

        smp = self.problem.probe.sample()
        Y = pointwise.yield_ratio(smp.strain, smp.rho, self.mat)
        Y = np.where(np.isfinite(Y), Y, 0.0)
        inner = smp.x[..., self.up] < self.below
        comm = self.problem.comm
        from mpi4py import MPI

        Y_all = comm.allreduce(float(Y.max()) if Y.size else 0.0, op=MPI.MAX)
        Y_in = comm.allreduce(float(Y[inner].max()) if inner.any() else 0.0, op=MPI.MAX)
        return Y_all, Y_in


class Reaction:
    """Component ``component`` of the force a boundary exerts on the body (the problem's
    ``reaction``), a float on every rank; per unit area of the boundary with ``per_area``."""

    def __init__(self, problem: Any, boundary: str, component: int, per_area: bool = False):
        self.problem, self.boundary, self.component, self.per_area = problem, boundary, component, per_area

    def __call__(self) -> float:
        force = self.problem.reaction(self.boundary)[self.component]
        if self.per_area:
            return force / self.problem.boundary_measure(self.boundary)
        return float(force)


def where_max(f: Any) -> dict[str, Any]:
    """The largest value of a cell field (DG0) over all ranks and its cell's midpoint."""
    V = f.function_space
    n = V.dofmap.index_map.size_local
    x = V.tabulate_dof_coordinates()[:n]
    local = (float(f.x.array[:n].max()), x[int(np.argmax(f.x.array[:n]))].tolist()) if n else (-math.inf, [])
    value, at = max(V.mesh.comm.allgather(local), key=lambda t: t[0])
    return {"value": value, "at": at[: V.mesh.geometry.dim]}


def concentration(f: Any, share: float = 0.2) -> float:
    """Share of int f dA carried by the ``share`` of the area where the cell field f (DG0, >= 0)
    is largest: ``share`` for a uniform field, towards 1 for a localised one (a band)."""
    import ufl
    from dolfinx import fem

    V = f.function_space
    n = V.dofmap.index_map.size_local
    area = fem.Function(V)
    area.interpolate(fem.Expression(ufl.CellVolume(V.mesh), V.element.interpolation_points))
    parts = V.mesh.comm.allgather((f.x.array[:n].copy(), area.x.array[:n].copy()))
    v, a = np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    order = np.argsort(-v)
    cum = np.cumsum(a[order]) / a.sum()
    top = order[: int(np.searchsorted(cum, share)) + 1]
    return float((v[top] * a[top]).sum() / max((v * a).sum(), 1e-300))


def run_block(run: Any) -> dict[str, Any]:
    """The counts of a time-stepped run (``dynamic.stepping.RunResult``) for a summary: accepted
    and rejected steps, Newton and linear iterations, seconds."""
    return {
        "steps": run.steps,
        "rejected_steps": run.rejected,
        "newton_iterations": run.newton,
        "linear_iterations": run.linear,
        "seconds": run.seconds,
    }


# --- fits and summary blocks ---


def janssen_stress(depth: np.ndarray, rho: float, lam: float, q: float = 0.0) -> np.ndarray:
    """Janssen's mean vertical stress at depth z: rho g lam (1 - e^(-z/lam)) + q e^(-z/lam)."""
    e = np.exp(-depth / lam)
    return rho * G * lam * (1 - e) + q * e


def janssen_fit(depth: np.ndarray, sigma: np.ndarray, rho: float, q: float) -> tuple[float, float]:
    """Least-squares Janssen length lambda of sigma(depth) (``janssen_stress``, golden section on
    log lambda); (lambda, rms of the misfit / max |sigma|)."""

    def cost(loglam: float) -> float:
        return float(np.sum((janssen_stress(depth, rho, math.exp(loglam), q) - sigma) ** 2))

    lo, hi = math.log(1e-3 * depth.max()), math.log(1e3 * depth.max())
    for _ in range(200):
        a, b = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
        lo, hi = (lo, b) if cost(a) < cost(b) else (a, hi)
    lam = math.exp(0.5 * (lo + hi))
    return lam, math.sqrt(cost(math.log(lam)) / len(depth)) / float(np.max(np.abs(sigma)))


class JanssenFit:
    """Janssen's law fitted to the mean vertical stress of a silo (width or diameter D, ``dim``
    2: slab, 3: cylinder) over the depths ``depth[fit]``; called with the mean vertical stress,
    the wall normal stress (both against ``depth``) and the wall friction mu (None: unknown), it
    returns lambda, the fit's rms, K_janssen = D/(2 mu lambda) (slab) or D/(4 mu lambda), the
    wall stress ratio sigma_n,wall / mean sigma_zz (mean below z = lambda) and the saturation
    sigma_zz(bottom) / (rho g lambda)."""

    def __init__(
        self,
        depth: np.ndarray,
        fit: np.ndarray,
        rho: float,
        q: float,
        D: float,
        dim: int,
        axisymmetric: bool = False,
    ):
        self.depth, self.fit, self.rho, self.q, self.D = depth, fit, rho, q, D
        self.per_width = 2.0 if dim == 2 and not axisymmetric else 4.0

    def __call__(self, sigma_mean: np.ndarray, sigma_wall_n: np.ndarray, mu: float | None) -> dict[str, Any]:
        """The fit's summary block (lambda_fit, janssen_fit_rel_rms, K_janssen, K_wall_mean,
        saturation)."""
        fit = self.fit
        lam, rel_rms = janssen_fit(self.depth[fit], sigma_mean[fit], self.rho, self.q)
        K_wall = sigma_wall_n[fit] / sigma_mean[fit]
        deep = self.depth[fit] > lam
        return {
            "lambda_fit": lam,
            "janssen_fit_rel_rms": rel_rms,
            "K_janssen": self.D / (self.per_width * mu * lam) if mu else None,
            "K_wall_mean": float(np.mean(K_wall[deep] if np.any(deep) else K_wall)),
            "saturation": float(sigma_mean[-1] / (self.rho * G * lam)),
        }


def uniaxial_silo_check(profile: Mapping[str, np.ndarray], fit: np.ndarray, rho: float, q: float) -> dict:
    """Between frictionless walls the silo is in uniaxial strain: K = sigma_xx/sigma_zz on the
    axis and sigma_n/sigma_zz at the wall (means over ``fit``), and the largest relative error
    of the section mean of sigma_zz against q + rho g z (``profile``: ``SiloProfiles``)."""
    hydro = q + rho * G * profile["depth"][fit]
    return {
        "K_axis_mean": float(np.mean(profile["sigma_xx_axis"][fit] / profile["sigma_zz_axis"][fit])),
        "K_wall_mean": float(np.mean(profile["sigma_n_wall"][fit] / profile["sigma_zz_wall"][fit])),
        "sigma_avg_rel_error_max": float(np.max(np.abs(profile["sigma_zz_mean"][fit] - hydro) / hydro)),
    }


def mobilised_wall_mu(contact: Mapping[str, Any], top: float, up: int, depths: tuple[float, float]) -> float:
    """Mean friction coefficient the grains next to a grain-limited wall carry (a wall contact
    report's ``grain_limited_mu_at_nodes``) at the nodes between two depths below ``top``."""
    nodes = contact["grain_limited_mu_at_nodes"]
    z = top - np.array(nodes["x"])[:, up]
    inside = (z > depths[0]) & (z < depths[1])
    return float(np.mean(np.array(nodes["mu"])[inside]))


def response_widths(x: np.ndarray, r: np.ndarray) -> tuple[float, float]:
    """(half width at half maximum, standard deviation) of an even response r(x) given on x >= 0."""
    peak = float(r.max())
    above = np.nonzero(r >= 0.5 * peak)[0]
    hwhm = float(x[above[-1]]) if len(above) else float("nan")
    std = math.sqrt(float(np.trapezoid(x**2 * r, x) / np.trapezoid(r, x)))
    return hwhm, std


def response_summary(x: np.ndarray, r: np.ndarray, dim: int, h: float) -> dict[str, Any]:
    """The response function r(x) of a point load on a layer of thickness h (even in x, given on
    x >= 0): its integral (2 int r dx in 2D; 2 pi int r x dx in 3D, taken as axisymmetric), half
    width at half maximum and standard deviation (``response_widths``, also over h), and where
    its peak is (``double_peak``: off the axis by more than 0.05 h)."""
    if dim == 2:
        integral = 2 * float(np.trapezoid(r, x))
    else:
        integral = 2 * math.pi * float(np.trapezoid(r * x, x))
    hw, sd = response_widths(x, r)
    peak_x = float(x[int(np.argmax(r))])
    return {
        "response_integral": integral,
        "hwhm": hw,
        "std": sd,
        "hwhm_over_h": hw / h,
        "std_over_h": sd / h,
        "peak_at_x_over_h": peak_x / h,
        "double_peak": bool(peak_x > 0.05 * h),
    }


def log_slope(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Exponent of a power law y ~ x^k fitted in log-log (None with fewer than two points)."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0]) if len(x) > 1 else None


def power_excess_fit(rate: Sequence[float], stress: Sequence[float]) -> dict[str, Any]:
    """Exponent of stress - stress_c against rate over the fastest half of a sweep, stress_c the
    slowest run's stress (a rate-independent plateau, e.g. Bagnold's tau - tau_c ~ rate^2)."""
    r, tau = np.asarray(rate, dtype=float), np.asarray(stress, dtype=float)
    tau_c = tau[np.argmin(r)]
    fast = r >= np.median(r)
    excess = tau[fast] - tau_c
    ok = excess > 0
    slope = float("nan")
    if ok.sum() >= 2:
        slope = float(np.polyfit(np.log(r[fast][ok]), np.log(excess[ok]), 1)[0])
    # the coefficient e of stress - stress_c = e rate^2 (least squares over the fastest half)
    e2 = float(np.sum(excess * r[fast] ** 2) / np.sum(r[fast] ** 4))
    return {
        "tau_c": float(tau_c),
        "exponent": slope,
        "coefficient_2": e2,
        "rates": r.tolist(),
        "tau": tau.tolist(),
    }


def mean_stress(problem: Any) -> np.ndarray:
    """The body's mean total stress (3, 3) (compression positive, the dynamic problem's sigma)."""
    s = problem.sigma
    return np.array([[problem.mean(s[i, j]) for j in range(3)] for i in range(3)])


# --- readings over time, fields over time, tables ---


class History:
    """Rows of readings over time: ``read(problem) -> dict`` at each call, kept in order;
    ``columns()`` as arrays, ``write(out, name)`` as CSV (``keys``: the columns and their order)."""

    def __init__(self, read: Callable[[Any], dict[str, float]], keys: Sequence[str] | None = None):
        self.read, self.keys = read, list(keys) if keys is not None else None
        self.rows: list[dict[str, float]] = []

    def __call__(self, problem: Any) -> dict[str, float]:
        row = self.read(problem)
        self.rows.append(row)
        return row

    def columns(self) -> dict[str, np.ndarray]:
        keys = self.keys if self.keys is not None else list(self.rows[0])
        return {k: np.array([r[k] for r in self.rows]) for k in keys}

    def save(self, path: Path) -> None:
        """The rows so far as JSON (``load`` takes them back, e.g. at a restart)."""
        path.write_text(json.dumps(self.rows))

    def load(self, path: Path) -> None:
        self.rows = json.loads(path.read_text())

    def write(self, out: SceneOutput, name: str) -> None:
        """The rows as CSV (the values as read, not converted)."""
        keys = self.keys if self.keys is not None else list(self.rows[0])
        write_table(out, name, {k: [r[k] for r in self.rows] for k in keys})


class ShearReadings(History):
    """What a shear cell measures at each call (a ``History``): the shear stress tau on the top
    plate (its reaction per length L, or with ``tau`` given, stress control, that ramped up over
    ``ramp_time``), the shear rate (``rate``, or the plate's mean velocity / height H), the shear
    strain (integrated over the calls), mu = tau / normal stress (``normal_stress``, or with
    ``constant_volume`` the plate's normal reaction per L), and the mean T_g and rho."""

    def __init__(
        self,
        problem: Any,
        L: float,
        H: float,
        normal_stress: float,
        rate: float | None = None,
        tau: float | None = None,
        ramp_time: float = 0.0,
        constant_volume: bool = False,
    ):
        vx_top = problem.z.sub(0).sub(0)

        def read(p: Any) -> dict[str, float]:
            N = normal_stress
            if tau is None:
                force = p.reaction("top")
                stress, v = force[0] / L, rate
                N = -force[1] / L if constant_volume else N
            else:
                stress = tau * min(1.0, p.t / ramp_time)
                v = p.boundary_integral(vx_top, "top") / L / H
            last = self.rows[-1] if self.rows else None
            strain = last["shear_strain"] + v * (p.t - last["t"]) if last else 0.0
            row = {
                "t": p.t,
                "shear_strain": strain,
                "tau": stress,
                "shear_rate": v,
                "normal_stress": N,
                "mu": stress / N,
            }
            return row | {"T_g": p.mean(p.T_ufl), "rho": p.mean(p.rho_ufl)}

        super().__init__(read)


class LayerReadings(History):
    """What an inclined layer shows at each call (a ``History``): the slope ``angle(t)`` (deg),
    the surface and mean velocity along the slope, the thickness h, the Froude number
    u_mean / sqrt(g h cos theta), the mean T_g and density, the mass per unit area. The layer
    is periodic along x (and z in 3D) with period L; y is normal to the plane (the mesh's top
    is h)."""

    def __init__(self, problem: Any, L: float, angle: Callable[[float], float]):
        vx = problem.z.sub(0).sub(0)
        self.period = L
        area = L ** (problem.gdim - 1)  # of the plane under the periodic cell

        def read(p: Any) -> dict[str, float]:
            h = p.comm.allreduce(float(p.domain.mesh.geometry.x[:, 1].max()), op=_mpi_max())
            u_mean = p.integral(vx) / (area * h)
            row = {"t": p.t, "theta_deg": angle(p.t), "u_surface": p.boundary_integral(vx, "top") / area}
            row |= {"u_mean": u_mean, "h": h}
            row["Fr"] = u_mean / math.sqrt(G * h * math.cos(math.radians(angle(p.t))))
            return row | {"T_g": p.mean(p.T_ufl), "rho": p.mean(p.rho_ufl), "mass": p.mass() / area}

        super().__init__(read)


def _mpi_max() -> Any:
    from mpi4py import MPI

    return MPI.MAX


def layer_profiles(problem: Any, x: float) -> dict[str, np.ndarray]:
    """v_x, rho, T_g, sigma_xy and sigma_yy across a layer (along y, at x) as it is now, at the
    middle of each row of cells (off the facets, where DG fields jump: the same values on any
    number of ranks). The mesh is a layered box whose rows may have moved along y."""
    from dolfinx import fem

    from gsh_fem.fem.pointfields import interpolate_together

    pb = problem
    ys = np.sort(np.concatenate(pb.comm.allgather(pb.domain.mesh.geometry.x[:, 1])))
    levels = ys[np.r_[True, np.diff(ys) > 1e-3 * (ys[-1] - ys[0]) / len(ys)]]  # rows of nodes
    y = 0.5 * (levels[1:] + levels[:-1])
    across = Profile(pb.domain.mesh, y, 1, [x])
    out = {"y": y, "v_x": across(pb.velocity())[:, 0]}
    out |= {"rho": across(pb.z.sub(2).collapse()), "T_g": across(pb.z.sub(3).collapse())}
    Q = fem.functionspace(pb.domain.mesh, ("DG", max(pb.opts.degree - 1, 0)))
    stress = {"sigma_xy": fem.Function(Q), "sigma_yy": fem.Function(Q)}
    interpolate_together(stress, {"sigma_xy": pb.sigma[0, 1], "sigma_yy": pb.sigma[1, 1]})
    return out | {k: across(f) for k, f in stress.items()}


def shear_rate_scaling(
    prof: Mapping[str, np.ndarray], d: float, rho_g: float, trim: float = 0.15
) -> dict[str, Any]:
    """Of a layer's profiles (``layer_profiles``), inside it (a fraction ``trim`` of the
    thickness left out at the base and the surface): the exponent beta of gamma_dot ~ N^beta
    (Bagnold: 1/2, i.e. u ~ h^1.5 - (h - z)^1.5 in depth), the spread max/min of the shear rate
    (1 for a uniform rate), and at every depth mu = -sigma_xy/sigma_yy and the inertial number
    I = gamma_dot d / sqrt(N/rho_g) (GDR MiDi 2004)."""
    y, v, N = prof["y"], prof["v_x"], prof["sigma_yy"]
    rate = np.gradient(v, y)
    h = y[-1] + 0.5 * (y[-1] - y[-2])
    mid = (y > trim * h) & (y < (1 - trim) * h)
    fit = mid & (rate > 0) & (N > 0)
    beta = float(np.polyfit(np.log(N[fit]), np.log(rate[fit]), 1)[0]) if fit.sum() >= 3 else None
    r_in = rate[mid]
    spread = float(r_in.max() / max(r_in.min(), 1e-30)) if len(r_in) else None
    N_pos = np.where(N > 0, N, np.nan)
    mu, I = -prof["sigma_xy"] / N_pos, rate * d / np.sqrt(N_pos / rho_g)
    return {"beta": beta, "rate_spread": spread, "mu": mu, "I": I, "rate": rate, "interior": mid}


class TriaxialReadings(History):
    """What a triaxial lab measures at each call (a ``History``; ``columns`` gives ``KEYS``): the
    axial stress (top platen force / platen area) against the confining pressure p0, from the
    platen travel the axial strain ln(H0/H), from the sample volume the volumetric strain
    ln(V0/V), void ratio and density; p with the out-of-plane stress in plane strain (2D); the
    mean T_g, the largest yield ratio (``yield_ratio(problem)``) and the T_g spread."""

    KEYS = (
        "axial_strain",
        "q",
        "p",
        "volumetric_strain",
        "void_ratio",
        "T_g",
        "rho",
        "Y_max",
        "T_spread",
        "t",
    )

    def __init__(self, problem: Any, H0: float, p0: float, yield_ratio: Callable[[Any], float]):
        up, V0, M = problem.gdim - 1, problem.volume(), problem.mass()
        s_oop = problem.sigma[2, 2]  # plane strain: the out-of-plane stress (kept: a cached form)

        def read(pb: Any) -> dict[str, float]:
            lo, hi = pb.domain.bounding_box()
            H = float(hi[up] - lo[up])
            s_ax = -pb.reaction("top")[up] / pb.boundary_measure("top")
            third = p0 if pb.gdim == 3 else pb.mean(s_oop)
            V = pb.volume()
            return {
                "t": pb.t,
                "axial_strain": math.log(H0 / H),
                "q": s_ax - p0,
                "p": (s_ax + p0 + third) / 3,
                "volumetric_strain": math.log(V0 / V),
                "void_ratio": pb.mat.rho_g * V / M - 1,
                "T_g": pb.mean(pb.T_ufl),
                "rho": M / V,
                "Y_max": yield_ratio(pb),
                "T_spread": pb.spread(3) if pb.n_fields == 4 else 0.0,
            }

        super().__init__(read, self.KEYS)


class FieldsOverTime:
    """Fields over time into ``name``.xdmf of a scene's result folder: ``update()`` refreshes and
    returns the functions (e.g. ``DynamicFields(problem).update``). Written at creation (at time
    ``t0``, unless None or resumed), when called with a problem every ``every`` of its steps
    (never if 0), and by ``close`` (the end state; the file is then published). ``save(prefix)``
    next to a checkpoint and ``resume=prefix`` at the restart keep every step in the file, and
    only those an uninterrupted run writes (the restart's start is a checkpoint, not a step on
    the schedule); ``picture``: the field its ParaView script draws."""

    def __init__(
        self,
        out: SceneOutput,
        name: str,
        update: Callable[[], Mapping[str, Any]],
        every: int,
        t0: float | None = None,
        resume: Path | None = None,
        picture: str = "P",
    ):
        from gsh_fem.io.field_files import FieldSeries

        self.update, self.every = update, every
        self.series = FieldSeries(out, name, list(update().values()), resume=resume, picture=picture)
        if t0 is not None and resume is None:
            self.series.write(t0)

    def __call__(self, problem: Any) -> None:
        if self.every and problem.steps % self.every == 0:
            self.update()
            self.series.write(problem.t)

    def save(self, prefix: Path) -> Path:
        """A copy of the file so far next to a checkpoint (``FieldSeries.save``): its name."""
        return self.series.save(prefix)

    def close(self, t: float) -> None:
        self.update()
        self.series.write(t)
        self.series.close()


def write_table(out: SceneOutput | Path, name: str, columns: Mapping[str, Any]) -> Path:
    """CSV file ``name`` of equally long columns (header: their keys): into a scene's result
    folder (rank 0 writes, published whole) or, given a folder path, directly there."""
    if not isinstance(out, Path):
        if out.comm.rank == 0:
            _write_csv(out.tmp / name, columns)
        out.publish([name])
        return out.dir / name
    _write_csv(Path(out) / name, columns)
    return Path(out) / name


def _write_csv(path: Path, columns: Mapping[str, Any]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(list(columns))
        w.writerows(zip(*columns.values(), strict=True))
