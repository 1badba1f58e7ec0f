"""A user's own geometry solved statically: a 2D embankment on a rigid rough base.

1. Geometry: a trapezoid drawn with gmsh's Python API (rank 0), its base and slopes named as
   physical groups, written to a .msh file - any mesh with named facet groups works the same.
2. Material: the calibrated glass beads (``load_material()``).
3. Conditions: the base holds the grains (no displacement), gravity acts, a small pressure
   lies on the surface (a membrane, or the next layer: without it the grains at a free surface
   have no confinement and a body built in one go yields there, see docs/known_limits.md).
4. Solve: one static GSH solve.
5. Observe: the base reaction carries the weight; the largest yield ratio Y says how far the
   slopes are from the static yield surface (Y < 1: a stable elastic state).

    mpirun -n 2 python examples/embankment_static.py [--slope 15] [--out embankment.msh]

(Import ``gsh_fem.dolfinx_env`` before dolfinx or petsc4py: with the PyPI wheel it puts the
right MPI library in place.)
"""

import argparse
import math

import gsh_fem.dolfinx_env  # noqa: F401  (first: loads dolfinx the right way)

from mpi4py import MPI

from gsh_fem.constants import G
from gsh_fem.fem.domain import read_msh
from gsh_fem.material import load_material
from gsh_fem.static.problem import StaticProblem, fixed, pressure

p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
p.add_argument("--slope", type=float, default=15.0, help="slope angle, degrees")
p.add_argument("--height", type=float, default=0.5, help="m")
p.add_argument("--crest", type=float, default=0.5, help="crest width, m")
p.add_argument("--h", type=float, default=0.05, help="mesh size, m")
p.add_argument("--surcharge", type=float, default=1000.0, help="pressure on the surface, Pa")
p.add_argument("--out", default="embankment.msh", help="the gmsh file written and read")
args = p.parse_args()
comm = MPI.COMM_WORLD

# --- 1. geometry (gmsh on rank 0, written as a .msh file) ------------------------------------
H, run = args.height, args.height / math.tan(math.radians(args.slope))
half = args.crest / 2 + run
if comm.rank == 0:
    import gmsh

    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    pts = [
        gmsh.model.occ.addPoint(x, y, 0, args.h)
        for x, y in ((-half, 0), (half, 0), (args.crest / 2, H), (-args.crest / 2, H))
    ]
    lines = [gmsh.model.occ.addLine(pts[i], pts[(i + 1) % 4]) for i in range(4)]
    surface = gmsh.model.occ.addPlaneSurface([gmsh.model.occ.addCurveLoop(lines)])
    gmsh.model.occ.synchronize()
    gmsh.model.addPhysicalGroup(2, [surface], name="body")
    gmsh.model.addPhysicalGroup(1, [lines[0]], name="base")
    gmsh.model.addPhysicalGroup(1, [lines[1], lines[2], lines[3]], name="surface")
    gmsh.model.mesh.generate(2)
    gmsh.write(args.out)
    gmsh.finalize()
comm.Barrier()
domain = read_msh(args.out, comm, 2, required=("base", "surface"))

# --- 2.-4. material, conditions, solve -----------------------------------------------------
mat = load_material()
rho = 1500.0
problem = StaticProblem(
    domain,
    mat,
    rho,
    gravity=[0.0, -G],
    supports=[fixed("base")],
    tractions=[pressure("surface", args.surcharge)],
)
result = problem.solve()

# --- 5. observe ------------------------------------------------------------------------------
weight = rho * G * domain.volume() + args.surcharge * 2 * half  # the surcharge's vertical share
report = problem.diagnose()  # collective, like every solver call: on every rank
base = problem.reaction("base")
if comm.rank == 0:
    print(f"status {result.status}: {result.message}")
    print(f"base reaction / weight = {base[1] / weight:.6f}")
    print(f"largest yield ratio Y = {report['max_Y']:.3f} at {report['max_Y_at']}")
