"""Pictures of soil-test curves, shared by the element tests and the FEM scenes (rank 0 only)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np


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
