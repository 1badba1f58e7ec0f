"""``mpirun -n 2 python tests/solver_lifetime_mpi.py``: solvers that a scene has dropped (the
previous sample's, a rate sweep's) must not be freed by a garbage collection on one rank alone.
Freeing a MUMPS factorisation is collective; rank 0 collects (as it may while it draws a
picture) while rank 1 waits in a barrier. Prints "ok" on rank 0, or hangs (the caller's
timeout) if a dropped solver is freed there."""

import gc

import gsh_fem.dolfinx_env  # noqa: F401

from mpi4py import MPI

from gsh_fem.fem.domain import box
from gsh_fem.material.parameters import load_material
from gsh_fem.static.problem import StaticOptions, StaticProblem, fixed, roller

comm = MPI.COMM_WORLD
mat = load_material()
for _ in range(2):  # two solvers, each factorised by MUMPS, the first one dropped
    pb = StaticProblem(
        box(comm, [1.0, 1.0], [4, 4]),
        mat,
        1500.0,
        supports=[fixed("y0"), roller("x0", 0), roller("x1", 0)],
        options=StaticOptions(verbose=False),
    )
    assert pb.solve().ok
del pb
if comm.rank == 0:
    gc.collect()  # rank 0 alone, as in a picture; rank 1 is in the barrier below
comm.Barrier()
if comm.rank == 0:
    print("ok", flush=True)
