"""Uniform element tests (no mesh): the soil-lab programs of gsh_fem/homogeneous/soil_tests.py as curves (CSV)
and pictures (PNG) in results/element_tests/.

    python problems/element_tests.py [--test triaxial|extension|undrained|isotropic|simple-shear|
                                             creep|tapping|all] [--densities 1420,1570] [--p0 1e5]

triaxial/extension/undrained: --rate (axial, 1/s), --strain; isotropic: --p1, --duration (one
ramp, then unloading); simple-shear: --rate (gamma_dot), --strain (gamma), --constant-volume;
creep: --fraction (held elastic shear strain over the critical one, T_g of shearing at --rate),
--duration; tapping: --v-T, --duration.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

from gsh_fem.errors import InputError
from gsh_fem.homogeneous import soil_tests
from gsh_fem.homogeneous.element_test import ControlLostError
from gsh_fem.io.cli_types import float_list
from gsh_fem.io.plots import panels_png, triaxial_png
from gsh_fem.material import law, load_material, pointwise
from gsh_fem.material.friction import friction_angle_coulomb, friction_angle_drucker_prager

TESTS = ("triaxial", "extension", "undrained", "isotropic", "simple-shear", "creep", "tapping")
COLUMNS = (
    "t",
    "p",
    "q",
    "tau",
    "axial_strain",
    "shear_strain",
    "volumetric_strain",
    "void_ratio",
    "rho",
    "T_g",
    "Y",
)
PANELS = {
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


def arguments(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--test", default="triaxial", choices=(*TESTS, "all"))
    p.add_argument("--material", default=None)
    p.add_argument("--densities", type=float_list, default="1440,1560", help="initial densities, kg/m^3")
    p.add_argument("--p0", type=float, default=1e5, help="confining / normal / initial pressure, Pa")
    p.add_argument("--rate", type=float, default=1e-3, help="axial strain rate or shear rate, 1/s")
    p.add_argument("--strain", type=float, default=0.4, help="final axial or shear strain")
    p.add_argument("--p1", type=float, default=1e6, help="isotropic: largest pressure, Pa")
    p.add_argument("--duration", type=float, default=None, help="isotropic / creep / tapping: s")
    p.add_argument("--constant-volume", action="store_true", help="simple shear at constant volume")
    p.add_argument("--fraction", type=float, default=0.5, help="creep: held u_s / u_c")
    p.add_argument("--v-T", type=float, default=0.1, help="tapping: ambient agitation, 1/s")
    p.add_argument("--results", default="results")
    return p.parse_args(argv)


def run_one(name: str, mat, rho: float, a) -> dict:
    if name in ("triaxial", "extension"):
        return soil_tests.drained_triaxial(mat, rho, a.p0, a.rate, a.strain, extension=name == "extension")
    if name == "undrained":
        return soil_tests.undrained_triaxial(mat, rho, a.p0, a.rate, a.strain)
    if name == "isotropic":
        return soil_tests.isotropic_compression(mat, rho, a.p0, a.p1, a.duration or 1.0)
    if name == "simple-shear":
        return soil_tests.simple_shear(mat, rho, a.p0, a.rate, a.strain, constant_volume=a.constant_volume)
    if name == "creep":
        T0 = law.critical_state(rho, a.rate / np.sqrt(2), mat)["T_g"]  # just stopped shearing at --rate
        return soil_tests.creep(mat, rho, a.p0, a.fraction, T0, a.duration or 100.0)
    return soil_tests.tapping(mat, rho, a.p0, a.v_T, a.duration or 2.0)


def describe(name: str, c: dict, mat) -> str:
    r = c["q"][-1] / c["p"][-1] if "q" in c else None
    text = f"end rho {c['rho'][-1]:.1f}, p {c['p'][-1]:.4g} Pa"
    if name in ("triaxial", "extension", "undrained"):
        text += (
            f", q/p {r:.3f} (peak {np.max(np.abs(c['q'] / c['p'])):.3f}), friction angle "
            f"{np.degrees(friction_angle_coulomb(c['sigma'][-1])):.1f} deg (Coulomb; "
            f"{np.degrees(friction_angle_drucker_prager(abs(r) * np.sqrt(2 / 3))):.1f} deg in the "
            f"paper's Drucker-Prager form)"
        )
    if "tau" in c:
        text += f", tau {c['tau'][-1]:.4g} Pa"
    if "shear_strain" in c:
        text += f", shear strain {c['shear_strain'][-1]:.4g}"
    Y = c["Y"]
    where = (
        f"crosses the static yield surface at t = {c['t'][np.argmax(Y > 1)]:.3g} s"
        if np.any(Y > 1)
        else "inside the static yield surface"
    )
    text += f", Y_max {Y.max():.2f} ({where})"
    return text


def main(argv=None) -> int:
    from mpi4py import MPI

    if MPI.COMM_WORLD.rank != 0:  # mesh-free and serial: under mpirun the other ranks idle
        return 0
    a = arguments(argv)
    mat = load_material(a.material)
    rhos = a.densities
    for r in rhos:
        if not mat.rho_lp < r < mat.rho_cp:
            raise InputError(f"density {r} outside (rho_lp, rho_cp) = ({mat.rho_lp}, {mat.rho_cp})")
    out = Path(a.results) / "element_tests"
    out.mkdir(parents=True, exist_ok=True)
    status = 0
    results: dict[str, dict] = {}
    for name in TESTS if a.test == "all" else (a.test,):
        curves = {}
        for r in rhos:
            t0 = time.perf_counter()
            try:
                c = run_one(name, mat, r, a)
            except ControlLostError as err:
                print(f"{name} rho0 = {r:.0f}: {err}")
                results.setdefault(name, {})[f"{r:.0f}"] = {"status": "control lost", "message": str(err)}
                status = 1
                continue
            c["Y"] = pointwise.yield_ratio(c["u"], c["rho"], mat)
            curves[f"rho0 = {r:.0f}"] = c
            results.setdefault(name, {})[f"{r:.0f}"] = {
                "status": "ok",
                "steps": int(c["steps"]),
                **{f"{k}_end": float(c[k][-1]) for k in ("t", "p", "q", "rho", "T_g") if k in c},
                "Y_max": float(np.max(c["Y"])),
            }
            with open(out / f"{name}_{r:.0f}.csv", "w", newline="") as fh:
                w = csv.writer(fh)
                keys = [k for k in COLUMNS if k in c]
                w.writerow(keys)
                w.writerows(zip(*(c[k] for k in keys), strict=True))
            print(
                f"{name} rho0 = {r:.0f}: {describe(name, c, mat)}; {int(c['steps'])} steps in "
                f"{time.perf_counter() - t0:.2f} s"
            )
        if not curves:
            continue
        title = f"GSH element test: {name}, p0 = {a.p0 / 1e3:g} kPa"
        if name in PANELS:
            panels_png(out / f"{name}.png", curves, PANELS[name], title)
        else:
            triaxial_png(out / f"{name}.png", curves, title)
    summary = {
        "scene": "element_tests",
        "status": "ok" if status == 0 else "control lost",
        "argv": sys.argv[1:] if argv is None else argv,
        "parameters": mat.as_dict(),
        "units": {"stress, pressure": "Pa", "density": "kg/m^3", "time": "s", "T_g": "1/s"},
        "results": results,
    }
    tmp = out / ".summary.json.partial"
    tmp.write_text(json.dumps(summary, indent=2))
    tmp.replace(out / "summary.json")  # whole or absent
    print(f"wrote {out}")
    return status


if __name__ == "__main__":
    sys.exit(main())
