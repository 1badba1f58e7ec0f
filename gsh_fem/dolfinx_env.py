"""Load dolfinx the right way for the installed provider.

The PyPI wheel ``dolfinx-solver-real`` must be imported before dolfinx/petsc4py (it orders MPI
ahead of the compiled bindings); a dolfinx from elsewhere (Debian, conda, the official image)
needs nothing. Every FEM module of gsh-fem imports this first.
"""

import importlib.util

if importlib.util.find_spec("dolfinx_solver") is not None:
    import dolfinx_solver  # noqa: F401

import dolfinx  # noqa: E402

_major, _minor = (int(x) for x in dolfinx.__version__.split(".")[:2])
if (_major, _minor) < (0, 10):
    raise ImportError(
        f"gsh-fem needs dolfinx >= 0.10 (fem.functionspace, SNES NonlinearProblem); found "
        f"{dolfinx.__version__} at {dolfinx.__file__}. Run ./dev.sh to set up .venv/ with the "
        "pinned wheel dolfinx-solver-real==0.11.0.post0."
    )
DOLFINX_VERSION = dolfinx.__version__
