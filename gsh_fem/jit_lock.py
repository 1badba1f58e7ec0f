"""A compile that was killed does not block the next run.

FFCx marks a form as being compiled by creating its C file in the cache and as compiled by
writing ``<module>.c.cached`` once the library is built; another process that finds the C file
waits for that mark. A compile ended by Ctrl-C or a kill leaves the C file without the mark, and
every later run of that form waited the whole JIT timeout (15 minutes here) and then failed
("JIT compilation timed out"). Here the compiling process also holds an exclusive lock
(``<module>.compiling``, flock: the kernel releases it when the process dies, however it dies)
until FFCx returns. A process that finds the lock held waits for it (up to the JIT timeout);
one that finds it free and the C file there without the mark knows the compile died, removes
the C file and compiles. A compile in a process without this module takes no lock: its C file
is left alone (FFCx waits for it as before) unless it is older than the JIT timeout.
A form already compiled is read without the lock.
"""

from __future__ import annotations

import fcntl
import functools
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO

import ffcx.codegeneration.jit as ffcx_jit

_held = threading.local()  # the locks this thread holds while FFCx compiles
_installed = False


def _lock_file(cache_dir: Path, module_name: str) -> TextIO:
    return open(cache_dir / f"{module_name}.compiling", "w")  # noqa: SIM115 (held across the compile)


def cached_module(original: Callable, module_name: str, object_names: Any, cache_dir: Any, timeout: int):
    """FFCx's ``get_cached_module`` with the compile lock: (objects, module) when compiled,
    (None, None) when this process is to compile it (and then holds the lock). A compile that
    another process holds the lock of is waited for up to ``timeout`` seconds, as FFCx waits."""
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    c_file = cache_dir / f"{module_name}.c"
    ready = cache_dir / f"{module_name}.c.cached"
    lock_path = cache_dir / f"{module_name}.compiling"
    waited = 0.0
    while not ready.exists():
        locked_before = lock_path.exists()  # a compile with this lock has been started here
        try:
            lock = _lock_file(cache_dir, module_name)
        except OSError:  # a cache that cannot take the lock file: FFCx's own wait
            break
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:  # another process compiles it: wait for it, as FFCx would
            lock.close()
            if waited >= timeout:
                raise TimeoutError(
                    f"JIT compilation of {module_name} by another process took more than {timeout} s"
                ) from None
            time.sleep(0.2)
            waited += 0.2
            continue
        except OSError:  # a file system without flock: FFCx's own wait
            lock.close()
            break
        if not ready.exists() and c_file.exists() and _dead(c_file, locked_before, timeout):
            c_file.unlink(missing_ok=True)
        try:
            found = original(module_name, object_names, cache_dir, timeout)
        except BaseException:
            lock.close()
            raise
        if found[0] is None:  # this process compiles: keep the lock until FFCx returns
            if not hasattr(_held, "locks"):
                _held.locks = []
            _held.locks.append(lock)
        else:
            lock.close()
        return found
    return original(module_name, object_names, cache_dir, timeout)


def _dead(c_file: Path, locked_before: bool, timeout: int) -> bool:
    """A C file without its 'compiled' mark, whose lock this process now holds, is a dead
    compile if a compile with the lock started it (the lock file was there), or if it is older
    than the JIT timeout (FFCx would give up on it: a compile from before this lock, or by a
    process without it; a younger one may still be running there and is waited for by FFCx)."""
    return locked_before or time.time() - c_file.stat().st_mtime > timeout


def _releasing(compile_: Callable) -> Callable:
    @functools.wraps(compile_)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return compile_(*args, **kwargs)
        finally:
            for lock in getattr(_held, "locks", []):
                lock.close()  # closing releases the flock
            _held.locks = []

    return wrapper


def install() -> None:
    """Put the lock into FFCx's JIT (once)."""
    global _installed
    if _installed:
        return
    original = ffcx_jit.get_cached_module
    ffcx_jit.get_cached_module = functools.partial(cached_module, original)
    ffcx_jit.compile_forms = _releasing(ffcx_jit.compile_forms)
    ffcx_jit.compile_expressions = _releasing(ffcx_jit.compile_expressions)
    _installed = True
