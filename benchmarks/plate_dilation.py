"""Why a band sheared at given volume goes to the plates (problems/shear_cell.py --constant-volume).

The shear cell's dense layer (default material, rho0 1570, 20 mm, periodic, rough plates, P2 /
DG1 with the gradient energies and the plastic continuation, T_g doubled in a layer at
mid-height) sheared at 1 /s between plates at a fixed gap. Uniform simple shear at constant
volume is unstable to density waves normal to the layer (a dilatancy instability: the grains
in one place dilate, those next to them compact; the layer's volume stays), with the growth
rate s(q) of ``waves`` along the uniform path (``soil_tests.simple_shear(constant_volume=True)``:
P climbs from 100 to 800 kPa). Between rough plates (v_x held, v_y = 0) with no flux of T_g and
no double traction, the modes are cos(n pi y/H) in rho, T_g and u (v ~ sin): every one has its
density extremes at the plates. The longest, n = 1 (wavelength 2H, one plate dilating, the
other compacting), grows fastest, but the mid-height seed is symmetric and excites the even
ones, of which n = 2 (wavelength H) grows fastest (shorter waves grow more slowly even without
the gradient energies, which slow them further). So both plates dilate and the middle
compacts, and the band forms at a plate, not at the seed, whose own T_g excess has diffused
away by t = 0.1 s; n = 1, seeded only by the mesh's asymmetry (2.6e-5 of n = 2 at 0.45 s),
later picks the plate. The FEM run is quasi-static and the plane waves' rate is taken with
inertia: here the two agree to 1e-5.

Measured: the amplitude a(t) = (2/H) int rho cos(2 pi y/H) dy of the FEM layer, its growth
rate d ln|a|/dt against s at wavelength H at the uniform state of the same time, and the
amplification ln(a(t1)/a(t0)) against int s dt.

    python -m benchmarks.plate_dilation [--ny 16] -> results/benchmarks/plate_dilation.csv
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from mpi4py import MPI

from benchmarks.common import RESULTS, write_csv
from gsh_fem.conditions.boundary import Support
from gsh_fem.conditions.constraints import Periodic
from gsh_fem.dynamic.problem import DynamicOptions, DynamicProblem, isotropic_state
from gsh_fem.dynamic.stepping import run
from gsh_fem.fem.domain import box
from gsh_fem.homogeneous import soil_tests, waves
from gsh_fem.io.exports import Profile
from gsh_fem.material import law, load_material
from gsh_fem.material.parameters import Material

N, H, L, RHO0, RATE = 1e5, 0.02, 0.00125, 1570.0, 1.0  # the shear cell's band layer


def plane_wave_growth(mat: Material, times: np.ndarray, wavelength: float) -> np.ndarray:
    """s (1/s) at ``wavelength`` normal to the layer, with the gradient energies and inertia,
    at the uniform constant-volume simple shear's state at each time."""
    path = soil_tests.simple_shear(
        mat, RHO0, N, RATE, RATE * float(times.max()), constant_volume=True, rtol=1e-7
    )
    v = np.zeros((3, 3))
    v[0, 1] = v[1, 0] = RATE / 2
    q = np.array([0.0, 2 * math.pi / wavelength, 0.0])
    out = []
    for t in times:
        k = int(np.argmin(np.abs(path["t"] - t)))
        lin = waves.linearise(mat, path["u"][k], path["rho"][k], path["T_g"][k], v, gradient=True)
        out.append(float(lin.growth_rates(q, True)[0].real))
    return np.array(out)


def plate_modes(mat: Material, ny: int = 16, t_end: float = 0.45, every: float = 0.025) -> dict:
    """The FEM layer's density amplitudes of cos(2 pi y/H) (n = 2) and cos(pi y/H) (n = 1) at
    ``every`` seconds up to ``t_end``: {"t", "a_H", "a_2H", "status"}."""
    nx = max(1, round(L / (H / ny)))
    dom = box(MPI.COMM_WORLD, [L, H], [nx, ny], name="plate_dilation")
    periodic = Periodic(lambda x: np.isclose(x[0], L), lambda x: np.vstack([x[0] - L, x[1], x[2]]))
    T0 = float(law.stationary_T_g(RHO0, RATE / math.sqrt(2), 0.0, mat))
    opts = DynamicOptions(degree=2, strain_gradient=True, yield_treatment="plastic", lagrangian=False)
    supports = [Support("y0"), Support("y1", None, (RATE * H, 0.0))]
    pb = DynamicProblem(
        dom, mat, isotropic_state(mat, RHO0, N, T0), supports, [], constraints=[periodic], options=opts
    )
    s = np.linspace(0.0, H, 8 * ny + 1)
    pb.set_profiles(1, s, T_g=T0 * (1 + np.exp(-(((s - H / 2) / (0.05 * H)) ** 2))))
    y = np.linspace(0.0, H, 16 * ny + 1)
    across = Profile(dom.mesh, y, 1, [L / 2])
    marks = list(np.arange(every, t_end + 1e-9, every))
    rows: list[tuple[float, float, float]] = []

    def on_step(p: DynamicProblem) -> bool:
        if marks and p.t >= marks[0] - 1e-12:
            while marks and p.t >= marks[0] - 1e-12:
                marks.pop(0)
            rho = across(p.z.sub(2).collapse())
            a_H = 2 / H * np.trapezoid(rho * np.cos(2 * np.pi * y / H), y)
            a_2H = 2 / H * np.trapezoid(rho * np.cos(np.pi * y / H), y)
            rows.append((p.t, float(a_H), float(a_2H)))
        return False

    res = run(pb, t_end, 1e-4, on_step=on_step)
    t, a_H, a_2H = (np.array(c) for c in zip(*rows, strict=True))
    return {"t": t, "a_H": a_H, "a_2H": a_2H, "status": res.status}


def compare(mat: Material, ny: int = 16, t0: float = 0.1, t1: float = 0.4) -> dict:
    """The FEM mode's growth against the plane waves': local rates and the amplification
    from t0 to t1 (the linear range: later the dilated plates relieve the pressure)."""
    fem = plate_modes(mat, ny, t_end=t1 + 0.05)
    t, a = fem["t"], np.abs(fem["a_H"])
    mids = 0.5 * (t[1:] + t[:-1])
    rates = np.diff(np.log(a)) / np.diff(t)
    waves_at = plane_wave_growth(mat, mids, H)
    i0, i1 = int(np.argmin(np.abs(t - t0))), int(np.argmin(np.abs(t - t1)))
    ts = np.linspace(t[i0], t[i1], 31)
    predicted = float(np.trapezoid(plane_wave_growth(mat, ts, H), ts))
    return {
        "status": fem["status"],
        "rows": [
            {"t": float(m), "fem_rate": float(r), "plane_wave_rate_H": float(w)}
            for m, r, w in zip(mids, rates, waves_at, strict=True)
        ],
        "t0": float(t[i0]),
        "t1": float(t[i1]),
        "fem_amplification": float(math.log(a[i1] / a[i0])),
        "predicted_amplification": predicted,
        "antisymmetric_over_symmetric": float(np.max(np.abs(fem["a_2H"])) / np.max(a)),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--ny", type=int, default=16)
    args = p.parse_args()
    r = compare(load_material(), args.ny)
    for row in r["rows"]:
        print(
            f"t {row['t']:.3f} s: FEM {row['fem_rate']:.2f} /s, "
            f"plane wave at H {row['plane_wave_rate_H']:.2f} /s"
        )
    print(
        f"ln a({r['t1']:.3f}) / a({r['t0']:.3f}): FEM {r['fem_amplification']:.3f}, plane waves "
        f"{r['predicted_amplification']:.3f} ({r['status']}); "
        f"n = 1 / n = 2 {r['antisymmetric_over_symmetric']:.1e}"
    )
    write_csv(RESULTS / "plate_dilation.csv", [{"ny": args.ny, **row} for row in r["rows"]])


if __name__ == "__main__":
    main()
