"""Linear stability of the uniform states of drained triaxial compression (waves.modes).

For each initial density: the element-test state at 0.1% axial strain (p0 = 100 kPa, 1e-3 /s),
the largest growth rate Re s of plane-wave perturbations over directions, quasi-static and
inertial, at |q| = 1 /m (sample scale) and 1e4 /m (a bead-scale wavelength of 0.6 mm): a
uniform sample is unstable where Re s > 0 grows beyond the strain rate, ill-posed where it grows
with |q| (like q^2: anti-diffusion). Also the default set with density-independent gamma1.

    python -m benchmarks.stability_map      -> results/benchmarks/stability_map.{csv,png}
"""

from __future__ import annotations

import csv
import time

import numpy as np

from benchmarks.common import RESULTS
from gsh_fem.homogeneous import waves
from gsh_fem.homogeneous.element_test import ElementState
from gsh_fem.homogeneous.soil_tests import drained_triaxial
from gsh_fem.material import load_material
from gsh_fem.material.parameters import Transport

P0, RATE, STRAIN = 1e5, 1e-3, 1e-3


def triaxial_state(mat, rho0: float):
    """(u, rho, T_g, strain rate) of drained compression at STRAIN, from the element test."""
    c = drained_triaxial(mat, rho0, P0, RATE, STRAIN)
    return ElementState(c["u"][-1], c["rho"][-1], c["T_g"][-1]), c["rate"][-1]


def main() -> None:
    mats = {"default": load_material()}
    mats["gamma1 density-independent"] = mats["default"].with_(
        transport=Transport(**{**mats["default"].transport.__dict__, "n_gamma1": 0.0})
    )
    cases = [
        ("quasi-static", False, 1.0),
        ("quasi-static", False, 1e4),
        ("inertial", True, 1e3),
        ("inertial", True, 1e4),
    ]
    rows = []
    t0 = time.perf_counter()
    for name, mat in mats.items():
        for rho0 in np.arange(1420.0, 1591.0, 10.0):
            s, v = triaxial_state(mat, rho0)
            for kind, inertia, q in cases:
                g, th = waves.max_growth(mat, s.u, s.rho, s.T_g, v, q, inertia=inertia)
                rows.append(
                    {"material": name, "rho0": rho0, "regime": kind, "q": q, "growth": g, "angle_deg": th}
                )
                print(
                    f"{name:28s} rho0 {rho0:.0f} {kind:12s} |q| = {q:g}: Re s = {g:+.3g} /s at {th:.0f} deg"
                )
    print(f"{len(rows)} cases in {time.perf_counter() - t0:.1f} s")
    RESULTS.mkdir(parents=True, exist_ok=True)
    with open(RESULTS / "stability_map.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for name, ls in zip(mats, ("-", "--"), strict=True):
        for (kind, _, q), c in zip(cases, ("C0", "C1", "C2", "C3"), strict=True):
            sel = [r for r in rows if r["material"] == name and r["regime"] == kind and r["q"] == q]
            g = np.array([r["growth"] for r in sel])
            ax.semilogy(
                [r["rho0"] for r in sel],
                np.where(g > 0, g, np.nan),
                ls,
                color=c,
                label=f"{kind}, |q| = {q:g}/m" + ("" if name == "default" else f" ({name})"),
            )
    ax.axhline(RATE, color="k", lw=0.8, ls=":", label="strain rate")
    ax.set_xlabel("initial density (kg/m^3)")
    ax.set_ylabel("largest growth rate Re s (1/s), > 0 only")
    ax.set_title("uniform drained triaxial state at 0.1% strain")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(RESULTS / "stability_map.png", dpi=120)
    print(f"wrote {RESULTS / 'stability_map.csv'} and .png")


if __name__ == "__main__":
    main()
