"""Compiling CasADi Functions to C (gcc), in one place.

:func:`function` generates a Function's C code (CasADi's code generator), compiles it into a
shared library with gcc and loads it (``casadi.external``): what CasADi's ``shell`` JIT does,
but the files go into one private temporary folder per process, removed at exit (CasADi's JIT
writes ``jit_tmp*.c`` and ``tmp_casadi_compiler_shell*.so`` into the working directory by
default and leaves them when the process is killed), and gcc runs as a child process of
Python's own, so a Ctrl-C interrupts the compile with ``KeyboardInterrupt`` (CasADi compiles
through the C library's ``system()``, which ignores SIGINT in the caller: the failed compile
looked like a machine without a compiler).

With ``cache=True`` the library is kept between processes in :func:`cache_directory`, named by
the SHA-256 of the C source, the flags and the compiler's version: the same Function compiles
once per machine (a study run again, every fresh worker), and a changed one compiles anew.
"""

from __future__ import annotations

import atexit
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

#: the environment variable naming the folder of compiled libraries kept between processes
#: (``off``: none, every process compiles)
CACHE_ENV = "RSEA_DESIGN_JIT_CACHE"
#: libraries the cache keeps (the oldest used are removed beyond)
CACHE_KEPT = 64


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
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rsea-design" / "jit"


@functools.lru_cache(maxsize=1)
def _compiler_version() -> str:
    out = subprocess.run(["gcc", "--version"], capture_output=True, text=True, check=True)
    return out.stdout.splitlines()[0] if out.stdout else ""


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
    digest = hashlib.sha256("\0".join([src, *flags, _compiler_version()]).encode()).hexdigest()
    folder = cache_directory() if cache else None
    if folder is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:                     # not writable: this process compiles for itself
            folder = None
    lib = (folder or _directory()) / f"{name}-{digest[:24]}.so"
    if lib.exists():
        os.utime(lib)                       # used: the last to be removed
    elif not build:
        return None
    else:
        _compile(src, lib, flags)
        if folder is not None:
            _prune(folder)
    return ca.external(name, str(lib))


def _compile(src: str, lib: Path, flags) -> None:
    """gcc ``flags`` on the C source ``src`` into the shared library ``lib``, written whole
    (another process finds either no file or the finished one)."""
    work = Path(tempfile.mkdtemp(prefix="compile-", dir=_directory()))
    try:
        (work / "f.c").write_text(src, encoding="utf-8")
        subprocess.run(["gcc", *flags, "-fPIC", "-shared", "f.c", "-o", "f.so"], cwd=work,
                       check=True, capture_output=True, text=True)
        part = lib.with_name(f"{lib.name}.{os.getpid()}.part")     # lib's folder: one rename
        shutil.move(str(work / "f.so"), str(part))
        os.replace(part, lib)
    finally:
        shutil.rmtree(work, True)


def _prune(folder: Path) -> None:
    """Keep the :data:`CACHE_KEPT` most recently used libraries of the cache."""
    libs = sorted(folder.glob("*.so"), key=lambda p: p.stat().st_mtime, reverse=True)
    for old in libs[CACHE_KEPT:]:
        old.unlink(missing_ok=True)
