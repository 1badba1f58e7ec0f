"""The ``gsh-fem`` command (also ``python -m gsh_fem``): list the scenes and run one.

gsh-fem list                          the scenes and what each one solves
mpirun -n 2 gsh-fem run silo --walls rough      a scene with its own options (--help)
gsh-fem convert model.inp model.msh --dim 2     a user's mesh (Abaqus, MED, VTK) for --msh
"""

from __future__ import annotations

import ast
import runpy
import sys
from pathlib import Path

SCENES = Path(__file__).resolve().parent / "scenes"  # the top-level problems/ folder


def scenes() -> dict[str, str]:
    """{name: first line of its docstring} of every scene."""
    out = {}
    for path in sorted(SCENES.glob("*.py")):
        if path.stem.startswith("_"):
            continue
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        out[path.stem] = doc.split("\n")[0]
    return out


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    known = scenes()
    usage = (
        "usage: gsh-fem list | gsh-fem run SCENE [options] (gsh-fem run SCENE --help) | "
        "gsh-fem convert MESH OUT.msh --dim {2,3} [--names base=1,top=3] [--tags ARRAY]"
    )
    if not argv or argv[0] in ("-h", "--help"):
        print(usage)
        return 0 if argv else 2
    if argv[0] == "list":
        width = max(map(len, known))
        for name, what in known.items():
            print(f"{name:<{width}}  {what}")
        return 0
    if argv[0] == "run" and len(argv) >= 2:
        name = argv[1]
        if name not in known:
            print(f"gsh-fem: no scene '{name}'; the scenes: {', '.join(known)}", file=sys.stderr)
            return 2
        path = SCENES / f"{name}.py"
        sys.argv = [str(path), *argv[2:]]
        try:
            runpy.run_path(str(path), run_name="__main__")
        except SystemExit as done:  # the scene's exit code (0 ok, 1 physics, 2 input, 3 crash)
            code = done.code
            return code if isinstance(code, int) else (0 if code is None else 1)
        return 0
    if argv[0] == "convert":
        return _convert(argv[1:])
    print(usage, file=sys.stderr)
    return 2


def _convert(argv: list[str]) -> int:
    """gsh-fem convert: a user's mesh with named sets -> the gmsh file the scenes read."""
    import argparse

    from gsh_fem.errors import InputError
    from gsh_fem.fem.user_mesh import FORMATS, convert

    p = argparse.ArgumentParser(prog="gsh-fem convert", description=convert.__doc__)
    p.add_argument("mesh", help=f"the user's mesh ({', '.join(FORMATS)})")
    p.add_argument("out", help="the gmsh file to write (.msh), for a scene's --msh")
    p.add_argument("--dim", type=int, choices=(2, 3), required=True, help="the mesh's dimension")
    p.add_argument("--names", default="", help="VTK files: the tags' names, e.g. base=1,walls_x=2,top=3")
    p.add_argument("--tags", default=None, help="VTK files: the integer cell array of tags")
    a = p.parse_args(argv)
    try:
        names = {k: int(v) for k, v in (pair.split("=") for pair in a.names.split(",") if pair)} or None
    except ValueError:
        print(f"gsh-fem convert: --names must be name=integer pairs, got '{a.names}'", file=sys.stderr)
        return 2
    try:
        mesh = convert(a.mesh, a.out, a.dim, names, a.tags)
    except InputError as exc:
        print(f"gsh-fem convert: {exc}", file=sys.stderr)
        return 2
    sets = ", ".join(f"{k} ({len(v)} facets)" for k, v in mesh.boundaries.items())
    regions = ", ".join(f"{k} ({len(v)} cells)" for k, v in mesh.regions.items()) or "none named"
    print(f"{a.out}: {len(mesh.cells)} {mesh.cell_type} cells; boundaries {sets}; regions {regions}")
    return 0
