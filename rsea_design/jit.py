"""Compiling CasADi Functions to C (gcc), in one place.

:func:`compiled` generates a Function's C code, compiles it with gcc into a shared library in a
private temporary folder (removed at exit; CasADi's own JIT writes into the working directory
and leaves its files there when the process is killed) and loads it. gcc runs as Python's
child, so a Ctrl-C is ``KeyboardInterrupt`` (CasADi compiles through ``system()``, which
ignores SIGINT in the caller: the failed compile looked like a machine without a compiler).
With ``cache`` the library is kept between processes in :func:`cache_directory`, named by the
SHA-256 of its C source, flags and machine: a Function compiles once a machine. A cached
library is loaded only from a folder, and as a file, that this user owns and no one else can
write (a folder shared with others: each process compiles for itself).
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

import casadi as ca

#: the environment variable naming the cache folder (``off``: none); libraries it keeps
CACHE_ENV, CACHE_KEPT = "RSEA_DESIGN_JIT_CACHE", 64


def available() -> bool:
    """True when a C compiler (gcc) is on the PATH."""
    return shutil.which("gcc") is not None


@functools.lru_cache(maxsize=1)
def _directory() -> Path:
    d = tempfile.mkdtemp(prefix="rsea-design-jit-")
    atexit.register(shutil.rmtree, d, True)
    return Path(d)


def cache_directory() -> Path | None:
    """The folder of compiled libraries kept between processes: ``$RSEA_DESIGN_JIT_CACHE``, else
    ``$XDG_CACHE_HOME/rsea-design/jit`` (``~/.cache`` without it); None when it is ``off``."""
    env = os.environ.get(CACHE_ENV, "")
    if env.lower() == "off":
        return None
    return Path(env or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
                / "rsea-design" / "jit")


def _private(path: Path | None) -> Path | None:
    """``path`` (a cache folder, created 0700, or a library in it) when only this user can write
    it: a library loaded from the cache is code, so it comes from no place another user could
    have put it; None otherwise (this process compiles for itself, in its private folder)."""
    if path is None:
        return None
    try:
        if path.suffix != ".so":
            path.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = path.lstat()
    except OSError:                         # not writable: this process compiles for itself
        return None
    mine = st.st_uid == os.getuid() and not st.st_mode & 0o022
    return path if mine and not path.is_symlink() else None


#: gcc flags that change no floating-point result: each operation of the generated C stays the
#: IEEE operation CasADi wrote, in its order. ``-fno-semantic-interposition``: CasADi's helpers
#: (``casadi_sign``, ``casadi_fabs``, ``casadi_copy``) have external linkage in the generated
#: unit, so in a ``-fPIC`` shared object gcc otherwise calls them through the PLT and spills
#: every xmm register around each call (about 70 calls a sample in the SMC walking step); with
#: it they are inlined (the SMC walking trial 1.2x faster, bit-identical). ``-ffp-contract=off``:
#: no fused multiply-add, so a machine whose baseline has FMA (aarch64) computes the same
#: bits as x86-64, which has none without ``-march``.
EXACT_FLAGS = ("-fno-semantic-interposition", "-ffp-contract=off")


def function(*args, flags=("-O2",), cache: bool = False) -> ca.Function:
    """``casadi.Function(*args)`` compiled: :func:`compiled`."""
    return compiled(ca.Function(*args), flags, cache)


def compiled(f: ca.Function, flags=("-O2",), cache: bool = True,
             build: bool = True) -> ca.Function | None:
    """``f`` compiled to C with gcc ``flags`` and loaded (its name and its inputs' and outputs'
    names are ``f``'s); ``cache``: the library kept in :func:`cache_directory` and reused by
    any process; ``build`` False: None rather than a compile when the cache does not have it.
    gcc's failure raises ``subprocess.CalledProcessError`` (with its messages), a Ctrl-C
    ``KeyboardInterrupt``."""
    name = f.name()
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    gen.add(f)
    src = gen.dump()
    digest = hashlib.sha256("\0".join([src, *flags, platform.machine()]).encode()).hexdigest()
    folder = _private(cache_directory()) if cache else None
    lib = (folder or _directory()) / f"{name}-{digest[:24]}.so"
    if lib.exists() and (folder is None or _private(lib) is not None):
        try:                                # another process may trim it from the cache
            loaded = ca.external(name, str(lib))     # between the check and the load, or
        except (OSError, RuntimeError):     # it may be unreadable: then compile it again
            loaded = None
        if loaded is not None:
            with contextlib.suppress(OSError):
                os.utime(lib)               # used: the last to be removed
            return loaded
    if not build:
        return None
    mine = f"{os.getpid()}.{threading.get_ident()}"      # this thread's files
    c, part = _directory() / f"{lib.stem}.{mine}.c", lib.with_name(f"{lib.name}.{mine}.part")
    c.write_text(src, encoding="utf-8")
    try:                                    # written whole: another process finds no file or it
        subprocess.run(["gcc", *flags, "-fPIC", "-shared", str(c), "-o", str(part)], check=True,
                       capture_output=True, text=True)
        os.replace(part, lib)
    finally:
        c.unlink(missing_ok=True)
        part.unlink(missing_ok=True)
    if folder is not None:                  # the cache keeps the CACHE_KEPT last used
        with contextlib.suppress(OSError):
            for old in sorted(folder.glob("*.so"), key=lambda p: p.stat().st_mtime)[:-CACHE_KEPT]:
                old.unlink()
    return ca.external(name, str(lib))
