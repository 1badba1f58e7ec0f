"""Uniform element tests (no mesh): the soil-lab programs of gsh_fem/homogeneous/soil_tests.py as curves (CSV)
and pictures (PNG) in results/element_tests/.

    python problems/element_tests.py [--test triaxial|extension|undrained|isotropic|simple-shear|
                                             creep|tapping|all] [--densities 1420,1570] [--p0 1e5]

Each program's own options and the curves: docs/dynamics.md, "Uniform element tests".
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from gsh_fem.errors import InputError
from gsh_fem.homogeneous import soil_tests
from gsh_fem.homogeneous.element_test import ControlLostError
from gsh_fem.io.cli_types import SceneParser, float_list
from gsh_fem.io.exports import write_table
from gsh_fem.io.plots import SOIL_TEST_PANELS, panels_png, triaxial_png
from gsh_fem.material import law, load_material, pointwise

TESTS = ("triaxial", "extension", "undrained", "isotropic", "simple-shear", "creep", "tapping")
AXIAL = TESTS[:3]  # the triaxial programs: q/p and friction angles
COLUMNS = ("t", "p", "q", "tau", "axial_strain", "shear_strain", "volumetric_strain", "void_ratio")
COLUMNS += ("rho", "T_g", "Y")  # of the CSV files, those a program gives


def arguments(argv):
    p = SceneParser(description=__doc__.split("\n")[0])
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
            write_table(out, f"{name}_{r:.0f}.csv", {k: c[k] for k in COLUMNS if k in c})
            print(
                f"{name} rho0 = {r:.0f}: {soil_tests.describe(c, name in AXIAL)}; {int(c['steps'])} steps in "
                f"{time.perf_counter() - t0:.2f} s"
            )
        if not curves:
            continue
        title = f"GSH element test: {name}, p0 = {a.p0 / 1e3:g} kPa"
        if name in SOIL_TEST_PANELS:
            panels_png(out / f"{name}.png", curves, SOIL_TEST_PANELS[name], title)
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
