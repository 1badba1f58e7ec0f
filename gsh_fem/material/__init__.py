"""The GSH material law: parameters, the energy written once, NumPy evaluation at points."""

from gsh_fem.material import friction, law, pointwise
from gsh_fem.material.parameters import DEFAULT_MATERIAL, Material, Transport, load_material

__all__ = ["DEFAULT_MATERIAL", "Material", "Transport", "friction", "law", "load_material", "pointwise"]
