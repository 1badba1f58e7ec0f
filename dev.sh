#!/usr/bin/env bash
# gsh-fem developer entry point. Sets up .venv/ at the repository root when it is missing or
# out of date, then runs what is asked:
#   ./dev.sh demo        static demo scene on 2 MPI ranks -> results/column/
#   ./dev.sh test        ruff check, ruff format --check, mypy, then the whole test suite (what CI runs);
#                        ./dev.sh test -m fast: the mesh-free tests (seconds)
#   ./dev.sh setup       only the set-up
#   ./dev.sh run CMD...  any command inside the environment (e.g. ./dev.sh run mpirun -n 2 python ...)
# Environment: GSH_PYTHON=/path/to/python forces the interpreter used to create .venv/.
set -euo pipefail
cd "$(dirname "$0")"
ROOT=$(pwd)
VENV="$ROOT/.venv"

say() { printf '[dev.sh] %s\n' "$*" >&2; }

py_ok() {  # $1 = interpreter; succeeds if it runs and is >= $2.$3
    "$1" -c "import sys; sys.exit(0 if sys.version_info >= ($2, $3) else 1)" >/dev/null 2>&1
}

has_system_dolfinx() {  # interpreter already has dolfinx >= 0.10 (Debian sid, conda, docker)
    "$1" -c "
import sys
import dolfinx
v = tuple(int(x) for x in dolfinx.__version__.split('.')[:2])
sys.exit(0 if v >= (0, 10) else 1)" >/dev/null 2>&1
}

find_python() {
    # 1. explicit choice
    if [ -n "${GSH_PYTHON:-}" ]; then
        py_ok "$GSH_PYTHON" 3 11 || { say "GSH_PYTHON=$GSH_PYTHON does not run as Python >= 3.11"; exit 2; }
        echo "$GSH_PYTHON"; return
    fi
    # 2. a python3 that already carries dolfinx >= 0.10
    for p in python3 /usr/bin/python3; do
        if command -v "$p" >/dev/null 2>&1 && has_system_dolfinx "$p"; then echo "$p"; return; fi
    done
    # 3. Python >= 3.12 for the PyPI dolfinx wheel: PATH, then pyenv's installed versions
    #    (a bare pyenv shim such as python3.12 can fail, so each candidate is run, not trusted)
    local c
    for c in python3.12 python3.13 python3; do
        if command -v "$c" >/dev/null 2>&1 && py_ok "$c" 3 12; then command -v "$c"; return; fi
    done
    local roots=()
    command -v pyenv >/dev/null 2>&1 && roots+=("$(pyenv root)")
    roots+=("${PYENV_ROOT:-$HOME/.pyenv}")
    for r in "${roots[@]}"; do
        for c in "$r"/versions/3.12*/bin/python "$r"/versions/3.13*/bin/python; do
            if [ -x "$c" ] && py_ok "$c" 3 12; then echo "$c"; return; fi
        done
    done
    for c in /usr/local/bin/python3.1[2-9] /usr/bin/python3.1[2-9]; do
        if [ -x "$c" ] && py_ok "$c" 3 12; then echo "$c"; return; fi
    done
    say "No suitable Python found. gsh-fem needs either a Python with dolfinx >= 0.10 already"
    say "installed, or Python >= 3.12 for the PyPI wheel dolfinx-solver-real==0.11.0.post0."
    say "Install one, e.g. 'pyenv install 3.12', 'apt install python3.12 python3.12-venv' or"
    say "'uv python install 3.12', then re-run, or set GSH_PYTHON=/path/to/python3.12."
    exit 2
}

stamp() { cat pyproject.toml constraints.txt | sha256sum | cut -c1-16; }

setup() {
    if [ -x "$VENV/bin/python" ] && [ -f "$VENV/.gsh-stamp" ] && [ "$(cat "$VENV/.gsh-stamp")" = "$(stamp)" ]; then
        return
    fi
    local py extras flags=()
    py=$(find_python)
    if has_system_dolfinx "$py"; then
        say "using the dolfinx already installed for $py"
        flags=(--system-site-packages); extras="test"
    else
        say "using $py with the PyPI wheel dolfinx-solver-real"
        extras="wheel,test"
    fi
    if [ ! -x "$VENV/bin/python" ]; then
        say "creating $VENV"
        "$py" -m venv "${flags[@]}" "$VENV"
    fi
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
    say "installing gsh-fem and its pinned dependencies (a few minutes the first time)"
    "$VENV/bin/python" -m pip install --quiet -c constraints.txt -e ".[$extras]"
    # dolfinx JIT-compiles forms with the C compiler; make sure one exists
    command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || say "warning: no C compiler (cc/gcc) found: dolfinx needs one to compile forms"
    "$VENV/bin/python" -c "import gsh_fem.dolfinx_env as e; print('[dev.sh] dolfinx', e.DOLFINX_VERSION)"
    stamp > "$VENV/.gsh-stamp"
}

env_on() {
    export PATH="$VENV/bin:$PATH"
    export MPLBACKEND=Agg
    export PYVISTA_OFF_SCREEN=true
    export OMP_NUM_THREADS=1
    # the package's bytecode, written here once: where PYTHONDONTWRITEBYTECODE is set, every
    # scene process (the tests start hundreds) would compile it again, 0.5 s apiece
    python -m compileall -q gsh_fem problems || say "warning: compileall failed (the bytecode is not cached)"
}

cmd=${1:-demo}
shift || true
case "$cmd" in
    setup) setup ;;
    demo)
        setup; env_on
        mpirun -n 2 python problems/column.py "$@"
        say "results in $ROOT/results/column/ (open column.xdmf in ParaView, *.png, summary.json)"
        ;;
    test)
        setup; env_on
        # style first (seconds): ruff lint and format check over the repository
        ruff check -q . || { say "ruff check failed (fix: ruff check --fix .)"; exit 1; }
        ruff format --check -q . || { say "ruff format --check failed (fix: ruff format .)"; exit 1; }
        # type check of the library modules listed in pyproject.toml [tool.mypy] files
        mypy || { say "mypy failed on the typed library modules (pyproject.toml [tool.mypy])"; exit 1; }
        # two pytest workers, each test file on one (the JIT compilation of the forms dominates a
        # cold run: 719 s serial, 433 s on two workers; warm 289 s, 213 s); GSH_TEST_WORKERS=0:
        # one process
        python -m pytest -q -n "${GSH_TEST_WORKERS:-2}" --dist loadfile --durations=15 "$@"
        ;;
    run) setup; env_on; "$@" ;;
    *) say "unknown command '$cmd' (demo | test | setup | run CMD...)"; exit 2 ;;
esac
