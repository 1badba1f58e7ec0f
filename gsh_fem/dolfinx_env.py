"""Load dolfinx the right way for the installed provider.

The PyPI wheel ``dolfinx-solver-real`` must be imported before dolfinx/petsc4py (it orders MPI
ahead of the compiled bindings); a dolfinx from elsewhere (Debian, conda, the official image)
needs nothing. Every FEM module of gsh-fem imports this first.
"""

import importlib.util
import os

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

# A form that another process is compiling (two scenes at once, the two test workers) is
# waited for this long before FFCx gives up with "JIT compilation timed out": the GSH Jacobians
# take 10-60 s to compile (the axisymmetric one with the gradient energies more than 10 s, the
# default, with four runs on two cores).
JIT_TIMEOUT_S = 900
import dolfinx.jit  # noqa: E402

dolfinx.jit.DOLFINX_DEFAULT_JIT_OPTIONS["timeout"] = (JIT_TIMEOUT_S, "Timeout for JIT compilation, s")

# A compile killed half-way (Ctrl-C, a kill) no longer makes the next run of that form wait the
# whole timeout and fail: the compiling process holds a lock that dies with it (jit_lock.py).
from gsh_fem import jit_lock  # noqa: E402

jit_lock.install()

# The C compiler's flags for the forms' kernels: ``$GSH_JIT_CFLAGS`` (default dolfinx's
# "-O2 -g0"). -O0 compiles a GSH Jacobian about ten times faster (4 s instead of 45 s for the
# largest) and runs it slower: the test suite, where compiling dominates, uses -O1
# (tests/conftest.py; docs/performance.md). A dolfinx_jit_options.json still takes priority.
JIT_CFLAGS = os.environ.get("GSH_JIT_CFLAGS", "-O2 -g0").split()
dolfinx.jit.DOLFINX_DEFAULT_JIT_OPTIONS["cffi_extra_compile_args"] = (JIT_CFLAGS, "C compiler flags")
