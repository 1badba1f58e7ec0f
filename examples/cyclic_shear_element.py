"""A user-driven element test: cyclic simple shear of a glass-bead sample at constant normal
stress, with a strain-rate history of one's own (no mesh: the homogeneous GSH equations).

The controls are six entries in Voigt order (11, 22, 33, 23, 13, 12): each ("rate", v) or
("stress", sigma), a number or a function of time. Here sigma_22 = p0 is held, the lateral
strains are zero and the shear rate v_12 reverses every quarter period; the run records
tau/sigma_n, which climbs towards the critical friction in each half cycle and the layer
compacts (the density grows cycle after cycle).

    python examples/cyclic_shear_element.py [--cycles 3] [--amplitude 0.02]
"""

import argparse
import math

import numpy as np

from gsh_fem.calibration.targets import mu_critical
from gsh_fem.homogeneous.element_test import ElementState, ElementTest
from gsh_fem.material import law, load_material

p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
p.add_argument("--p0", type=float, default=1e5, help="normal stress, Pa")
p.add_argument("--rho0", type=float, default=1480.0, help="initial density, kg/m^3")
p.add_argument("--rate", type=float, default=1e-2, help="shear rate gamma_dot, 1/s")
p.add_argument("--amplitude", type=float, default=0.02, help="shear strain amplitude")
p.add_argument("--cycles", type=int, default=3)
args = p.parse_args()

mat = load_material()
quarter = args.amplitude / args.rate  # time of a quarter cycle


def v12(t: float) -> float:
    """Shear rate v_12 = gamma_dot/2: +, -, -, +, ... in quarter cycles (a triangle wave)."""
    k = int(t / quarter)
    return 0.5 * args.rate * (1 if k % 4 in (0, 3) else -1)


controls = [("rate", 0.0), ("stress", args.p0), ("rate", 0.0), ("rate", 0.0), ("rate", 0.0), ("rate", v12)]
Delta0 = law.isotropic_compression(args.rho0, args.p0, args.rate, mat)  # isotropic start at p0
start = ElementState(-Delta0 / 3 * np.eye(3), args.rho0, args.rate / math.sqrt(2))
rows = []
test = ElementTest(mat, controls, rtol=1e-5)
end = test.run(
    start,
    4 * quarter * args.cycles,
    1e-3 * quarter,
    record=lambda t, s, v, sig: rows.append((t, sig[0, 1] / sig[1, 1], s.rho)),
)
t, mu, rho = (np.array(c) for c in zip(*rows, strict=True))
print(f"cycles {args.cycles}, amplitude {args.amplitude}, {len(t)} steps")
print(f"max |tau/sigma_n| = {np.max(np.abs(mu)):.4f} (critical friction {mu_critical(mat):.4f})")
print(f"density {rho[0]:.2f} -> {end.rho:.2f} kg/m^3")
