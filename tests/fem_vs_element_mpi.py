"""Run tests/test_dynamic.fem_vs_element under mpirun (a 4x4 box split over the ranks) and print
its deviations as JSON on rank 0: ``mpirun -n 2 python tests/fem_vs_element_mpi.py 1570``."""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mpi4py import MPI  # noqa: E402

from tests.test_dynamic import fem_vs_element  # noqa: E402

dev = fem_vs_element(float(sys.argv[1]), cells=4)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps(dev))
