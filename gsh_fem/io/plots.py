"""Pictures of soil-test curves, shared by the element tests and the FEM scenes (rank 0 only)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

# the panels of the soil-test programs drawn by panels_png (the triaxial ones: triaxial_png)
SOIL_TEST_PANELS: dict[str, list[tuple[str, str, str, str]]] = {
    "isotropic": [
        ("log:p", "void_ratio", "log10 p (Pa)", "void ratio e"),
        ("t", "p", "t (s)", "p (Pa)"),
        ("t", "T_g", "t (s)", "T_g (1/s)"),
    ],
    "simple-shear": [
        ("shear_strain", "tau", "shear strain gamma", "tau (Pa)"),
        ("shear_strain", "volumetric_strain", "gamma", "compaction ln(rho/rho0)"),
        ("shear_strain", "T_g", "gamma", "T_g (1/s)"),
    ],
    "creep": [
        ("log:t", "shear_strain", "log10 t (s)", "creep shear strain"),
        ("log:t", "log:T_g", "log10 t (s)", "log10 T_g (1/s)"),
        ("log:t", "volumetric_strain", "log10 t (s)", "compaction ln(rho/rho0)"),
    ],
    "tapping": [("t", "rho", "t (s)", "rho (kg/m^3)"), ("t", "T_g", "t (s)", "T_g (1/s)")],
}


def triaxial_png(path: str | Path, curves: Mapping[str, Mapping[str, np.ndarray]], title: str) -> None:
    """Six panels: q, p, volumetric strain and T_g against axial strain, e against ln p, and the
    stress path q(p). ``curves``: label -> arrays axial_strain, q, p, volumetric_strain
    (compression > 0), T_g, void_ratio. Labels containing "element" are drawn as dashed
    references."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 3, figsize=(13, 7))
    for label, c in curves.items():
        e = np.asarray(c["axial_strain"])
        st = {"ls": "--", "lw": 1.0, "color": "k"} if "element" in label else {"lw": 2.0}
        ax[0, 0].plot(e, np.asarray(c["q"]) / 1e3, label=label, **st)
        ax[0, 1].plot(e, np.asarray(c["p"]) / 1e3, **st)
        ax[0, 2].plot(e, -np.asarray(c["volumetric_strain"]), **st)
        ax[1, 0].plot(e, c["T_g"], **st)
        ax[1, 1].plot(np.log(c["p"]), c["void_ratio"], **st)
        ax[1, 2].plot(np.asarray(c["p"]) / 1e3, np.asarray(c["q"]) / 1e3, **st)
    labels = [
        ("axial strain", "q (kPa)"),
        ("axial strain", "p (kPa)"),
        ("axial strain", "volumetric strain (+ dilation)"),
        ("axial strain", "T_g (1/s)"),
        ("ln p", "void ratio e"),
        ("p (kPa)", "q (kPa)"),
    ]
    _finish(fig, ax, labels, title, path)


def _finish(fig, ax, labels, title: str, path) -> None:
    """Axis labels and grids, the legend in the first panel, title; save and close."""
    import matplotlib.pyplot as plt

    for a, (xl, yl) in zip(ax.flat, labels, strict=True):
        a.set_xlabel(xl)
        a.set_ylabel(yl)
        a.grid(alpha=0.3)
    ax.flat[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def panels_png(
    path: str | Path,
    curves: Mapping[str, Mapping[str, np.ndarray]],
    panels: list[tuple[str, str, str, str]],
    title: str,
) -> None:
    """One panel per (x key, y key, x label, y label); a key "log:k" plots log10 of k.
    ``curves``: label -> arrays."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def values(c, key):
        if key.startswith("log:"):
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.log10(np.asarray(c[key[4:]]))
        return np.asarray(c[key])

    n = len(panels)
    fig, ax = plt.subplots(1, n, figsize=(3.4 * n + 1, 3.6), squeeze=False)
    for label, c in curves.items():
        for a, (xk, yk, _, _) in zip(ax[0], panels, strict=True):
            a.plot(values(c, xk), values(c, yk), label=label, lw=1.6)
    _finish(fig, ax, [(xl, yl) for _, _, xl, yl in panels], title, path)


def lines_png(
    path: str | Path,
    panels: Sequence[Mapping[str, Any]],
    title: str = "",
    figsize: tuple[float, float] = (10, 4.5),
) -> None:
    """Line plots, one panel per mapping: ``lines`` = [(x, y, fmt, style)] (style: matplotlib
    keywords such as label, ms, color), and optionally ``xlabel``, ``ylabel``, ``xlim``,
    ``invert_y``, ``grid``, ``legend`` (font size), ``vlines`` / ``hlines`` = [(value, style)],
    ``scale`` ("loglog", "semilogy"), ``title``, ``twiny`` (a panel drawn on a second x axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=figsize, squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        _panel(ax, panel)
        if "twiny" in panel:
            _panel(ax.twiny(), panel["twiny"])
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _panel(ax: Any, panel: Mapping[str, Any]) -> None:
    """One panel of ``lines_png``."""
    for x, y, fmt, style in panel.get("lines", ()):
        getattr(ax, panel.get("scale", "plot"))(x, y, fmt, **style)
    for v, style in panel.get("vlines", ()):
        ax.axvline(v, **style)
    for v, style in panel.get("hlines", ()):
        ax.axhline(v, **style)
    if "xlim" in panel:
        ax.set_xlim(*panel["xlim"])
    if panel.get("invert_y"):
        ax.invert_yaxis()
    if "xlabel" in panel:
        ax.set_xlabel(panel["xlabel"])
    if "ylabel" in panel:
        ax.set_ylabel(panel["ylabel"])
    if "title" in panel:
        ax.set_title(panel["title"], fontsize=panel.get("title_size"))
    if panel.get("grid"):
        ax.grid(alpha=0.3)
    if "legend" in panel:
        ax.legend(fontsize=panel["legend"])


def silo_png(
    path: str | Path, profile: Mapping[str, np.ndarray], rho: float, q: float, title: str, lam: float | None
) -> None:
    """Stresses against depth in a silo (``profile``: ``exports.SiloProfiles``), the hydrostatic
    line q + rho g z and (Janssen length ``lam`` unless None) Janssen's law; the ratios of the
    horizontal to the vertical stresses."""
    from gsh_fem.constants import G
    from gsh_fem.io.exports import janssen_stress

    z = profile["depth"]
    stresses = [
        (profile["sigma_zz_mean"] / 1e3, z, "k-", {"lw": 2, "label": "sigma_zz, section mean"}),
        (profile["sigma_zz_axis"] / 1e3, z, "b--", {"label": "sigma_zz, axis"}),
        (profile["sigma_zz_wall"] / 1e3, z, "g:", {"label": "sigma_zz, wall"}),
        (profile["sigma_n_wall"] / 1e3, z, "r-.", {"label": "sigma_n, wall"}),
        ((q + rho * G * z) / 1e3, z, "-", {"color": "0.6", "label": "hydrostatic rho g z"}),
    ]
    if lam is not None:
        label = f"Janssen fit, lambda = {lam:.3f} m"
        stresses.append((janssen_stress(z, rho, lam, q) / 1e3, z, "m", {"alpha": 0.6, "label": label}))
    ratios = [
        (
            profile["sigma_n_wall"] / profile["sigma_zz_mean"],
            z,
            "r-",
            {"label": "sigma_n,wall / mean sigma_zz"},
        ),
        (profile["sigma_xx_axis"] / profile["sigma_zz_axis"], z, "b--", {"label": "sigma_xx/sigma_zz, axis"}),
    ]
    panels = [
        {"lines": stresses, "xlabel": "stress (kPa)", "ylabel": "depth z (m)", "invert_y": True, "legend": 8},
        {
            "lines": ratios,
            "vlines": [(0.4, {"color": "k", "ls": ":", "label": "K0 = 0.4"})],
            "xlim": (0, 1),
            "invert_y": True,
            "xlabel": "K",
            "legend": 8,
        },
    ]
    lines_png(path, panels, title, (10, 5))


def shear_cell_png(
    path: str | Path,
    history: Sequence[Mapping[str, float]],
    profile: Mapping[str, np.ndarray],
    sweep: Sequence[Mapping[str, Any]],
    title: str,
) -> None:
    """A shear cell: tau / normal stress against the shear strain, the velocity and T_g across the
    layer (``profile``: y, v_x, T_g), and the stress against the shear rate of a sweep (several
    runs) or the mean T_g against time (one run)."""
    strain = [r["shear_strain"] for r in history]
    stress = {"lines": [(strain, [r["mu"] for r in history], "-", {})], "grid": True}
    stress |= {"xlabel": "shear strain", "ylabel": "tau / normal stress"}
    across = {"lines": [(profile["v_x"], profile["y"], "-", {"label": "v_x (m/s)"})], "grid": True}
    across |= {"xlabel": "v_x (m/s)", "ylabel": "y (m)"}
    across["twiny"] = {"lines": [(profile["T_g"], profile["y"], "r--", {})], "xlabel": "T_g (1/s), dashed"}
    last: dict[str, Any]
    if len(sweep) > 1:
        rates, taus = [s["shear_rate"] for s in sweep], [s["tau"] for s in sweep]
        last = {"lines": [(rates, taus, "o-", {})], "scale": "loglog"}
        last |= {"xlabel": "shear rate (1/s)", "ylabel": "tau (Pa)"}
    else:
        T = [max(r["T_g"], 1e-30) for r in history]
        last = {"lines": [([r["t"] for r in history], T, "-", {})], "scale": "semilogy"}
        last |= {"xlabel": "t (s)", "ylabel": "mean T_g (1/s)"}
    lines_png(path, [stress, across, last | {"grid": True}], title, (13, 4))


# Jop, Forterre & Pouliquen, Nature 441, 727 (2006), 0.5 mm glass beads: mu(I) = mu_s +
# (mu_2 - mu_s)/(I0/I + 1), mu_s = tan 20.9 deg, mu_2 = tan 32.76 deg, I0 = 0.279
JOP_2006 = (math.tan(math.radians(20.9)), math.tan(math.radians(32.76)), 0.279)


def jop_mu(I: np.ndarray) -> np.ndarray:
    """The measured mu(I) of glass beads (``JOP_2006``)."""
    mu_s, mu_2, I0 = JOP_2006
    return mu_s + (mu_2 - mu_s) / (I0 / np.maximum(I, 1e-12) + 1)


def incline_flow_png(
    path: str | Path,
    runs: Sequence[Mapping[str, Any]],
    up: Any = None,
    down: Any = None,
    phase_lines: Sequence[tuple[float, str, str]] = (),
) -> None:
    """Flow down an incline. Steady mode (``runs``: profile, fit, history, local of each run):
    the velocity and density across the layer at the end of each run (the local rheology's
    steady state dashed), the mean velocity against time, and mu = tau/N against I at every
    depth of every run over Jop et al.'s mu(I); with several thicknesses, the outcome of each
    run in the (theta, h) plane with ``phase_lines`` (angle, colour, label). Tilt mode (``up``:
    label -> LayerReadings of a layer tilted up, ``down``: those of the flow tilted back): the
    surface speed against the slope angle and against time."""
    panels: list[dict[str, Any]] = []
    if up is not None:  # tilt mode: up maps a label to the readings of a layer tilted up
        rise = [
            (h.columns()["theta_deg"], np.maximum(h.columns()["u_surface"], 1e-12), "-", {"label": k})
            for k, h in up.items()
        ]
        c = down.columns()
        speed = np.maximum(c["u_surface"], 1e-12)
        for lines, xlabel, title in (
            (rise, "slope (deg)", "tilted up"),
            ([(c["theta_deg"], speed, "-", {})], "slope (deg)", "flowing, tilted back"),
            ([(c["t"], speed, "-", {})], "t (s)", "flowing, tilted back and held"),
        ):
            panels.append(
                {"lines": lines, "scale": "semilogy", "xlabel": xlabel, "ylabel": "surface speed (m/s)"}
                | {"title": title, "grid": True}
                | ({"legend": 8} if len(lines) > 1 else {})
            )
        lines_png(path, panels, "GSH layer on a tilting plane", (14, 4))
        return
    pv: list[Any] = []
    pr: list[Any] = []
    pu: list[Any] = []
    pm: list[Any] = []
    for r in runs:
        prof, row = r["profile"], r["row"]
        lab = f"{row['theta_deg']:g} deg, h {row['h'] * 1e3:g} mm"
        pv.append((prof["v_x"], prof["y"], "-", {"label": lab}))
        pr.append((prof["rho"], prof["y"], "-", {}))
        if r["local"] is not None:
            loc = r["local"]
            y = loc.depth[-1] - loc.depth
            pv.append((loc.velocity, y, "k--", {}))
            pr.append((loc.rho, y, "k--", {}))
            mu = np.tan(np.radians(row["theta_deg"])) + 0 * loc.I
            pm.append((loc.I, mu, "k.", {"ms": 3}))
        h = r["history"].columns()
        pu.append((h["t"], h["u_mean"], "-", {"label": lab}))
        pm.append((r["fit"]["I"], r["fit"]["mu"], "o", {"ms": 3, "label": lab}))
    I = np.logspace(-3, 0, 100)
    pm.append((I, jop_mu(I), "r-", {"label": "Jop et al. 2006 (glass beads)"}))
    y = "height above the plane (m)"
    panels = [
        {"lines": pv, "xlabel": "v_x (m/s); local rheology dashed", "ylabel": y}
        | ({"legend": 7} if len(runs) <= 6 else {}),
        {"lines": pr, "xlabel": "density (kg/m^3)", "ylabel": y},
        {"lines": pu, "xlabel": "t (s)", "ylabel": "mean velocity (m/s)"},
        {"lines": pm, "xlabel": "I", "ylabel": "mu = -sigma_xy / sigma_yy", "scale": "semilogx"}
        | ({"legend": 7} if len(runs) <= 6 else {}),
    ]
    if len({r["row"]["h"] for r in runs}) > 1:  # a sweep: the phase diagram
        marks = {
            "steady": "go",
            "localized": "m^",
            "accelerating": "r>",
            "decelerating": "b<",
            "stopped": "ks",
            "diverged": "kx",
        }
        phase: dict[str, Any] = {"lines": [], "xlabel": "slope (deg)", "ylabel": "h (mm)", "legend": 7}
        for name, fmt in marks.items():
            sel = [r["row"] for r in runs if r["row"]["outcome"] == name]
            if sel:
                phase["lines"].append(
                    ([q["theta_deg"] for q in sel], [q["h"] * 1e3 for q in sel], fmt, {"label": name})
                )
        phase["vlines"] = [(v, {"color": c, "ls": ":", "label": lab}) for v, c, lab in phase_lines]
        panels.append(phase)
    lines_png(path, panels, "GSH flow down a rough incline", (4 * len(panels), 4.2))


def annular_png(
    path: str | Path, prof: Mapping[str, Any], sweep: Sequence[Mapping[str, Any]], height: float, title: str
) -> None:
    """Annular shear cell: v_theta / wall speed and T_g / T_g at the wall against the distance
    from the inner wall (log scale: the creep tail is a straight line), the cell values of
    sigma_rt r^2 against torque / (2 pi ``height``) (the torque balance), and the torque
    against the rotation rate when there are several runs."""
    r = np.asarray(prof["r"])
    x = (r - r[0]) * 1e3
    v = np.asarray(prof["v_theta"]) / sweep[-1]["wall_speed"]
    T = np.asarray(prof["T_g"]) / np.asarray(prof["T_g"])[0]
    panels: list[dict[str, Any]] = [
        {
            "lines": [
                (x, np.abs(v), "-", {"label": "v_theta / wall speed"}),
                (x, T, "--", {"label": "T_g / T_g(wall)"}),
            ],
            "scale": "semilogy",
            "xlabel": "distance from the inner wall (mm)",
            "legend": 8,
            "grid": True,
        },
        {
            "lines": [(x, np.asarray(prof["sigma_rt"]) * r**2, "-", {"label": "cell values"})],
            "hlines": [(sweep[-1]["torque"] / (2 * np.pi * height), {"ls": "--", "color": "k"})],
            "xlabel": "distance from the inner wall (mm)",
            "ylabel": "sigma_rt r^2 (N); dashed: torque / (2 pi H)",
            "grid": True,
        },
    ]
    if len(sweep) > 1:
        w = [s["rotation_rate"] for s in sweep]
        panels.append(
            {
                "lines": [(w, [s["torque"] for s in sweep], "o-", {})],
                "scale": "semilogx",
                "xlabel": "rotation rate (rad/s)",
                "ylabel": "torque (N m)",
                "grid": True,
            }
        )
    lines_png(path, panels, title, figsize=(5 * len(panels), 4.5))
