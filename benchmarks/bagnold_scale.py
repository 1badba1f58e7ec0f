"""The granular temperature's stresses scaled by 1/F (``glass_beads_flow``: F = 4), mesh-free.

Dividing b0, eta1, gamma1, gamma0, zeta1 and kappa1 by F divides every term of the T_g balance
[2c-4] by F: T_g(t), its relaxation time and the quasi-static states do not change, while the
stresses T_g carries (the T_g pressure P_T ~ b T_g^2 and the viscous eta_g v*, zeta_g v_ll) fall
by F. Steady shear at a given friction then runs at sqrt(F) times the inertial number. For F
in FACTORS, starting from the loose bound: the inertial number of steady shear at 100 Pa whose
friction is tan(theta) (an incline's slope), against Jop, Forterre & Pouliquen's (2006) mu(I)
inverted; the steepest steady shear and the slope from which it is linearly stable; and the
calibration targets that change status (``calibration.targets.GLASS_BEADS``).

    python -m benchmarks.bagnold_scale      (about 20 s)
"""

from __future__ import annotations

import math

from benchmarks.common import markdown
from benchmarks.incline_loose_bound import stability_window
from gsh_fem.calibration import targets as tg
from gsh_fem.calibration.fit import evaluate
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import load_material
from gsh_fem.material.parameters import Material

FACTORS = (1.0, 2.0, 4.0, 8.0)
SLOPES = (25.0, 26.0, 27.0, 28.0, 30.0, 32.0)  # deg
N = 100.0  # Pa: the mid-depth normal stress of a 1 cm layer under 10 grains


def scaled(F: float) -> Material:
    """The loose bound with the T_g sector's coefficients over F."""
    m = load_material("glass_beads_loose_bound")
    t = m.transport
    assert t is not None and m.b0 is not None
    names = ("eta1", "gamma1", "gamma0", "zeta1", "kappa1")
    return m.with_(b0=m.b0 / F, **{k: getattr(t, k) / F for k in names})


def inertial_number(m: Material, theta: float) -> float:
    s = cf.local_rate_of_friction(m, N, math.tan(math.radians(theta)))
    return cf.inertial_number(m, 2 * s.v[0, 1], N)


def main() -> int:
    rows, status = [], {}
    for F in FACTORS:
        m = scaled(F)
        row: dict = {"F": F}
        row |= {f"I({a:g} deg)": inertial_number(m, a) for a in SLOPES}
        row["theta_max"] = math.degrees(math.atan(cf.largest_steady_friction(m, N)[0]))
        row["stable from"] = stability_window(N, material=m)[0]
        row["mu(I=0.1, 1 kPa)"] = tg.mu_of_I(m, 0.1)
        row["tau_T (ms)"] = 1e3 * tg.relaxation_time_dense_flow(m)
        row["Bagnold onset (1/s)"] = tg.bagnold_onset(m)
        rows.append(row)
        status[F] = {
            t.name: t.met(v) for t, v in zip(tg.GLASS_BEADS, evaluate(m, tg.GLASS_BEADS), strict=True)
        }
    jop = {f"I({a:g} deg)": tg.jop_inertial_number(math.tan(math.radians(a))) for a in SLOPES}
    rows.append({"F": "Jop et al."} | jop)
    keys = list(rows[0])
    print(markdown([{k: r.get(k, "") for k in keys} for r in rows], keys, {k: ".4g" for k in keys}))
    for F in FACTORS[1:]:
        moved = [f"{k}: {'met' if v else 'NOT met'}" for k, v in status[F].items() if v != status[1.0][k]]
        print(f"F = {F:g}, targets that change status against F = 1: {', '.join(moved) or 'none'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
