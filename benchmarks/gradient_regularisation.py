"""What the gradient energies do to the growth of plane waves (waves.modes, no mesh).

States (each the uniform state of an element test or a closed form):
  seed 1578 / 1590 / 1598: the seed's set (+ d = 0.5 mm), drained triaxial at 0.1% strain, 100 kPa,
      1e-3 /s: ill-posed without a length (growth rising without bound with |q|);
  default shear 10 kPa and 1 kPa: the default set's steady simple shear at that normal stress
      (1 /s and 10 /s), q across the layer (the inclined layers' dilatancy instability);
  default biaxial 1570 at 3%: drained plane-strain compression past its peak (2.2%).
For each: the largest growth rate over directions (waves.max_growth, with inertia) at |q| = 10 ..
1e6 /m, without a length, with the seed's strain-gradient energy [GSE3] (l_g = 4 d = 2 mm) and
with it plus the density-gradient energy (c_rho = 10, law.density_gradient_stiffness).

    python -m benchmarks.gradient_regularisation   -> results/benchmarks/gradient_regularisation.{csv,png}
"""

from __future__ import annotations

import time

import numpy as np

from benchmarks.common import RESULTS, write_csv
from gsh_fem.homogeneous import waves
from gsh_fem.homogeneous.soil_tests import drained_triaxial
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import load_material
from gsh_fem.material.parameters import Material

Q = np.logspace(1, 6, 11)  # 1/m
L_G = 4.0  # grain diameters


def states() -> list[tuple[str, Material, tuple]]:
    seed = load_material("glass_beads_seed").with_(d=5e-4, gradient_length=L_G)
    default = load_material().with_(gradient_length=L_G)
    out = []
    for rho0 in (1578.0, 1590.0, 1598.0):
        c = drained_triaxial(seed, rho0, 1e5, 1e-3, 1e-3)
        out.append(
            (f"seed triaxial {rho0:.0f}", seed, (c["u"][-1], c["rho"][-1], c["T_g"][-1], c["rate"][-1]))
        )
    for N, rate in ((1e4, 1.0), (1e3, 10.0)):
        s = cf.simple_shear_at_normal_stress(default, N, rate)
        v = np.zeros((3, 3))
        v[0, 1] = v[1, 0] = rate / 2
        out.append((f"default shear {N / 1e3:g} kPa", default, (s.u, s.rho, s.T_g, v)))
    c = drained_triaxial(default, 1570.0, 1e5, 1e-3, 0.03, plane_strain=True)
    out.append(
        ("default biaxial 1570 at 3%", default, (c["u"][-1], c["rho"][-1], c["T_g"][-1], c["rate"][-1]))
    )
    return out


def main() -> None:
    t0 = time.perf_counter()
    rows = []
    for label, mat, (u, rho, T, rate) in states():
        for variant, m, grad in (
            ("no length", mat, False),
            ("strain gradient", mat, True),
            ("strain + density gradient", mat.with_(density_gradient=10.0), True),
        ):
            g = [
                waves.max_growth(m, u, rho, T, rate, q, inertia=True, angles=10, gradient=grad)[0] for q in Q
            ]
            rows += [
                {"state": label, "variant": variant, "q": q, "growth": gi} for q, gi in zip(Q, g, strict=True)
            ]
            print(f"{label:28s} {variant:26s} " + " ".join(f"{x:+.2g}" for x in g), flush=True)
    print(f"{len(rows)} growth rates in {time.perf_counter() - t0:.1f} s")
    write_csv(RESULTS / "gradient_regularisation.csv", rows)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys(r["state"] for r in rows))
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True)
    for ax, label in zip(axes.flat, labels, strict=True):
        for variant, style in zip(
            ("no length", "strain gradient", "strain + density gradient"), ("k-", "C0-", "C3--"), strict=True
        ):
            g = np.array([r["growth"] for r in rows if r["state"] == label and r["variant"] == variant])
            ax.loglog(Q, np.where(g > 0, g, np.nan), style, label=variant)
        ax.set_title(label, fontsize=10)
        ax.set_xlabel("|q| (1/m)")
        ax.set_ylabel("largest growth rate (1/s, > 0 only)")
        ax.grid(True, which="both", alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(f"Plane-wave growth with inertia; gradient length {L_G:g} d = 2 mm (missing: decays)")
    fig.tight_layout()
    fig.savefig(RESULTS / "gradient_regularisation.png", dpi=110)
    print(f"wrote {RESULTS / 'gradient_regularisation.png'}")


if __name__ == "__main__":
    main()
