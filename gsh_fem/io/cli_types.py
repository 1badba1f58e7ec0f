"""argparse types and parser of the scenes' command lines (light: no dolfinx)."""

from __future__ import annotations

import argparse
from typing import Any


def float_list(text: str) -> list[float]:
    """Comma-separated numbers, e.g. 1440,1560."""
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a comma-separated list of numbers") from None
    if not values:
        raise argparse.ArgumentTypeError("an empty list")
    return values


def positive_float(text: str) -> float:
    """A number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text} must be > 0")
    return value


def dimension(text: str) -> int | str:
    """A scene's ``--dim``: 2 (plane strain), 3, or axi (the (r, z) section of a body of
    revolution, a 2D mesh)."""
    if text.strip().lower() in ("axi", "axisymmetric"):
        return "axi"
    if text.strip() in ("2", "3"):
        return int(text)
    raise argparse.ArgumentTypeError(f"'{text}' is not a dimension: 2, 3 or axi")


def mesh_dim(dim: int | str) -> int:
    """The mesh's dimension of a ``--dim`` value (axi: 2)."""
    return 2 if dim == "axi" else int(dim)


class SceneParser(argparse.ArgumentParser):
    """ArgumentParser whose ``--help`` shows every option's default (options without one, or
    whose help already states it, are left as they are)."""

    def add_argument(self, *args: Any, **kwargs: Any) -> argparse.Action:
        action = super().add_argument(*args, **kwargs)
        shown = "default" in (action.help or "")
        if action.option_strings and action.nargs != 0 and action.default is not None and not shown:
            if action.default is not argparse.SUPPRESS and action.default != []:
                action.help = f"{action.help or ''} (default: %(default)s)".strip()
        return action
