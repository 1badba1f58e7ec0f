"""The loose bound of the critical line (docs/theory.md, "The loose bound"), mesh-free.

Three materials: the default glass beads (one power law, P_c ~ (rho_cp - rho)^-4.2), the same
with the loose bound at the seed's rho_lp = 1360 kg/m^3 (w = 10), and the bundled
``glass_beads_loose_bound`` (rho_l = 1440, w = 10). For each:
- the critical packing at 10 Pa - 100 kPa (simple shear at 1e-2 /s), against the 0.57-0.60 of
  slow glass-bead flows (GDR MiDi 2004; Forterre & Pouliquen 2008) and the calibration's 0.59
  at 1 kPa and 0.60 at 100 kPa;
- the critical friction there (the loose bound must leave it density independent);
- the steepest steady uniform shear at 10 and 100 Pa (``largest_steady_friction``) as an
  angle, against Pouliquen's (1999) theta2 = 32.8 deg;
- mu(I) at 100 Pa against Jop et al. (2006);
- the growth rate of steady shear at 100 Pa, 10 /s, 5 mm waves (the dilatancy instability);
- every calibration target with its status (``calibration.targets.GLASS_BEADS``).
Writes results/benchmarks/loose_bound.{csv,png} and loose_bound_targets.csv.

    python -m benchmarks.loose_bound      (about 3 s)
"""

from __future__ import annotations

import math

import numpy as np

from benchmarks.common import RESULTS, finish_png, markdown, write_csv
from gsh_fem.calibration import targets as tg
from gsh_fem.calibration.fit import evaluate
from gsh_fem.homogeneous import waves
from gsh_fem.material import closed_forms as cf
from gsh_fem.material import load_material
from gsh_fem.material.parameters import Material

PRESSURES = (10.0, 30.0, 100.0, 300.0, 1e3, 1e4, 1e5)
SLOW = cf.rate_tensor("simple_shear", 1e-2)


def materials() -> dict[str, Material]:
    base = load_material()
    seed_lp = base.with_(rho_loose=base.rho_lp, loose_width=10.0)
    return {
        "default": base,
        "bound at rho_lp": seed_lp,
        "glass_beads_loose_bound": load_material("glass_beads_loose_bound"),
    }


def critical_line(mat: Material) -> list[dict]:
    rows = []
    for p in PRESSURES:
        s = cf.steady_state_at_pressure(mat, p, SLOW)
        rows.append({"p": p, "phi_c": s.rho / mat.rho_g, "mu_c": abs(s.sigma[0, 1]) / s.sigma[1, 1]})
    return rows


def summary(name: str, mat: Material) -> dict:
    line = critical_line(mat)
    row: dict = {"material": name}
    for r in line:
        row[f"phi_c {r['p']:g} Pa"] = r["phi_c"]
    row["mu_c spread"] = max(r["mu_c"] for r in line) - min(r["mu_c"] for r in line)
    for N in (10.0, 100.0):
        row[f"theta_max {N:g} Pa"] = math.degrees(math.atan(cf.largest_steady_friction(mat, N)[0]))
    for I in (0.05, 0.1, 0.2):
        row[f"mu(I={I:g}) 100 Pa"] = tg.mu_of_I(mat, I, 100.0)
    s = cf.simple_shear_at_normal_stress(mat, 100.0, 10.0)
    row["growth 100 Pa 10/s"] = waves.shear_layer_growth(mat, s.u, s.rho, s.T_g, 10.0, 0.005)
    return row


def main() -> int:
    mats = materials()
    rows = [summary(k, m) for k, m in mats.items()]
    RESULTS.mkdir(parents=True, exist_ok=True)
    write_csv(RESULTS / "loose_bound.csv", rows)
    keys = list(rows[0])
    print(markdown(rows, keys, {k: ".4g" for k in keys}))
    jop = " / ".join(f"{tg.jop_mu(i):.4f}" for i in (0.05, 0.1, 0.2))
    print(f"Jop et al. mu(I) at 0.05 / 0.1 / 0.2: {jop}")

    values = {k: evaluate(m, tg.GLASS_BEADS) for k, m in mats.items()}
    trows = []
    for i, t in enumerate(tg.GLASS_BEADS):
        r = {"target": t.name, "measured": t.wanted()}
        for k in mats:
            r[k] = f"{values[k][i]:.4g} {'met' if t.met(values[k][i]) else 'NOT met'}"
        trows.append(r)
    write_csv(RESULTS / "loose_bound_targets.csv", trows)
    changed = [r for r in trows if len({r[k].split()[1] for k in mats}) > 1]
    print("targets whose status differs:")
    print(markdown(changed, list(trows[0])) if changed else "none")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.axhspan(0.57, 0.60, color="0.85", label="slow glass-bead flows (GDR MiDi 2004)")
    P = np.geomspace(10.0, 1e5, 40)
    for k, m in mats.items():
        ax.semilogx(P, [cf.critical_density(m, p, SLOW) / m.rho_g for p in P], label=k)
    finish_png(fig, ax, RESULTS / "loose_bound.png", "pressure (Pa)", "critical packing", "the critical line")
    print(f"wrote {RESULTS / 'loose_bound.csv'}, loose_bound_targets.csv, loose_bound.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
