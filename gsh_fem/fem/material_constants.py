"""A material whose numbers enter the forms as ``fem.Constant``s.

dolfinx compiles a form to C and keys the compiled module by its code, in which a Python float
is a literal: every other value of a material parameter (another gradient length, a calibrated
B0, the seed's set against the default) compiled the whole GSH Jacobian again, 10-60 s. The
forms read the material through ``constants(mat, mesh)`` instead: the same law, each number a
Constant on the mesh, so that materials that differ only in their values share the compiled
forms. Zeros stay literal (a third invariant C/B = 0, caps D1 = D2 = D3 = 0, an exponent
n = 0): the term then drops out of the code as before, and Python tests such as
``mat.D1 != 0`` (``law``) keep their meaning; a zero and a non-zero value give different forms.

Python decisions (the density range, ``density_gradient > 0``) are taken on the material
itself, never on this view.
"""

from __future__ import annotations

from typing import Any

import gsh_fem.dolfinx_env  # noqa: F401

from dolfinx import default_scalar_type, fem

from gsh_fem.material.parameters import Material, Transport


class _Constants:
    """Attribute access of ``source`` with its non-zero floats as Constants (one per name)."""

    def __init__(self, source: Material | Transport, mesh: Any) -> None:
        self._source, self._mesh = source, mesh
        self._made: dict[str, Any] = {}

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._source, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return value
        if value == 0:
            return 0.0
        if name not in self._made:
            self._made[name] = fem.Constant(self._mesh, default_scalar_type(value))
        return self._made[name]


class MaterialConstants(_Constants):
    """``mat`` for the forms: its numbers Constants on ``mesh`` (see the module docstring)."""

    def __init__(self, mat: Material, mesh: Any) -> None:
        super().__init__(mat, mesh)
        self._transport = None if mat.transport is None else _Constants(mat.transport, mesh)
        self.material = mat

    @property
    def transport(self) -> Any:
        return self._transport

    def require(self, *names: str) -> None:
        self.material.require(*names)

    def require_transport(self) -> Any:
        self.material.require_transport()
        return self._transport


def constants(mat: Material, mesh: Any) -> Any:
    """The material as the forms read it (``MaterialConstants``), typed as a Material for the
    law's functions, which read only attributes."""
    return MaterialConstants(mat, mesh)
