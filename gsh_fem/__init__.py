"""gsh-fem: finite elements for Granular Solid Hydrodynamics (Jiang & Liu) on FEniCSx.

``gsh_fem.material`` is mesh-free (NumPy/sympy only); importing the FEM parts
(``gsh_fem.fem``, ``gsh_fem.static.problem``, ...) loads dolfinx through ``gsh_fem.dolfinx_env``.
"""

from gsh_fem.errors import InputError
from gsh_fem.material import Material, load_material

__version__ = "0.1.0"
__all__ = ["InputError", "Material", "load_material"]
