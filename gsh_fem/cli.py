"""The ``gsh-fem`` command (also ``python -m gsh_fem``): list the scenes and run one.

gsh-fem list                          the scenes and what each one solves
mpirun -n 2 gsh-fem run silo --walls rough      a scene with its own options (--help)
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
    usage = "usage: gsh-fem list | gsh-fem run SCENE [options]   (gsh-fem run SCENE --help)"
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
    print(usage, file=sys.stderr)
    return 2
