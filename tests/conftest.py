"""Shared fixtures. FEM tests run on small meshes; MPI tests spawn mpirun -n 2."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
# the forms' kernels compiled at -O1 (scenes the tests run inherit it): compiling dominates a cold
# run, and -O1 compiles about 40% faster than -O2 and runs as fast (docs/performance.md)
os.environ.setdefault("GSH_JIT_CFLAGS", "-O1 -g0")
import gsh_fem.dolfinx_env  # noqa: E402, F401  (the MPI library dolfinx needs, before any test imports it)

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
# scenes run by the tests draw no PNGs (about 1 s each) unless a test asks (``pictures``)
os.environ["GSH_PICTURES"] = "0"


@pytest.fixture
def pictures(monkeypatch):
    """The scenes this test runs draw their PNG pictures."""
    monkeypatch.setenv("GSH_PICTURES", "1")


# Markers (pyproject.toml): fast (mesh-free or tiny, the whole set in well under a minute),
# slow (everything else), mpi (spawns mpirun -n 2). `./dev.sh test -m fast` runs the fast set.
_FAST_MODULES = {
    "test_material",
    "test_calibration",
    "test_element",
    "test_waves",
    "test_input",
    "test_exports",
    "test_dense_flow",
    "test_uniform_kernel",
}
_MPI_MODULES = {"test_mpi", "test_dynamic_scenes"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1]
        name = item.name
        heavy = any(w in name for w in ("fem", "scene", "petsc", "one_vs_two", "two_ranks", "poured"))
        heavy = heavy or item.get_closest_marker("slow") is not None  # marked by hand
        item.add_marker(pytest.mark.fast if module in _FAST_MODULES and not heavy else pytest.mark.slow)
        if module in _MPI_MODULES or "two_ranks" in name or "one_vs_two" in name:
            item.add_marker(pytest.mark.mpi)


@pytest.fixture(scope="session")
def mat():
    from gsh_fem.material import load_material

    return load_material()


@pytest.fixture(scope="session", params=["glass_beads", "glass_beads_seed"])
def both(request):
    """The default material and the seed's set: closed forms must hold for both."""
    from gsh_fem.material import load_material

    return load_material(request.param)


@pytest.fixture()
def results_dir(tmp_path):
    return tmp_path / "results"
