"""Uniform element tests (no mesh): drained triaxial compression of loose and dense samples and
the approach to the critical state, as curves (CSV) and pictures (PNG) in results/element_tests/.

    python problems/element_tests.py [--p0 1e5] [--rate 1e-3] [--strain 0.4] [--densities 1420,1570]
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

from gsh_fem.element import drained_triaxial
from gsh_fem.errors import InputError
from gsh_fem.material import load_material, pointwise
from gsh_fem.material.friction import friction_angle_coulomb, friction_angle_drucker_prager
from gsh_fem.plots import triaxial_png


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--material", default=None)
    p.add_argument("--p0", type=float, default=1e5, help="confining (lateral) stress, Pa")
    p.add_argument("--rate", type=float, default=1e-3, help="axial strain rate, 1/s")
    p.add_argument("--strain", type=float, default=0.4, help="final axial strain")
    p.add_argument("--densities", default="1420,1570", help="initial densities, kg/m^3")
    p.add_argument("--extension", action="store_true", help="triaxial extension instead")
    p.add_argument("--results", default="results")
    args = p.parse_args(argv)
    mat = load_material(args.material)
    rhos = [float(r) for r in args.densities.split(",")]
    for r in rhos:
        if not mat.rho_lp < r < mat.rho_cp:
            raise InputError(f"density {r} outside (rho_lp, rho_cp) = ({mat.rho_lp}, {mat.rho_cp})")
    out = Path(args.results) / "element_tests"
    out.mkdir(parents=True, exist_ok=True)
    curves = {}
    for r in rhos:
        t0 = time.perf_counter()
        c = drained_triaxial(mat, r, args.p0, args.rate, args.strain, args.extension)
        c["seconds"] = time.perf_counter() - t0
        curves[r] = c
        with open(out / f"triaxial_{r:.0f}.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            keys = ["axial_strain", "q", "p", "volumetric_strain", "void_ratio", "T_g", "rho"]
            w.writerow(keys)
            w.writerows(zip(*(c[k] for k in keys), strict=True))
        ratio = c["q"][-1] / c["p"][-1]
        s1, s3 = c["p"][-1] + 2 * c["q"][-1] / 3, c["p"][-1] - c["q"][-1] / 3
        phi_c = float(np.degrees(friction_angle_coulomb(np.diag([s3, s3, s1]))))
        phi_dp = float(np.degrees(friction_angle_drucker_prager(ratio * np.sqrt(2 / 3))))
        Y = pointwise.yield_ratio(c["u"], c["rho"], mat)
        cross = (f"crosses the static yield surface at {c['axial_strain'][np.argmax(Y > 1)]:.3f} strain"
                 if np.any(Y > 1) else "inside the static yield surface")
        print(f"rho0 = {r:.0f}: end rho = {c['rho'][-1]:.1f}, q/p = {ratio:.3f} (peak "
              f"{np.max(c['q'] / c['p']):.3f}), critical friction angle {phi_c:.1f} deg (Coulomb; "
              f"{phi_dp:.1f} deg in the paper's Drucker-Prager form), "
              f"Y_max {Y.max():.2f} ({cross}), {int(c['steps'])} steps in {c['seconds']:.2f} s")
    title = (f"GSH drained triaxial {'extension' if args.extension else 'compression'}, "
             f"sigma_lateral = {args.p0 / 1e3:g} kPa, rate {args.rate:g}/s")
    triaxial_png(out / "triaxial.png", {f"rho0 = {r:.0f}": c for r, c in curves.items()}, title)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
