"""CasADi's just-in-time compilation (the ``shell`` compiler plugin), in one place.

CasADi writes the generated C, the object and the shared library of a JIT-compiled Function
into the working directory by default (``jit_tmp*.c``, ``tmp_casadi_compiler_shell*.so``),
and leaves them there when the process is killed. Here they go into one private temporary
folder per process, removed at exit, so a user's folder never receives them.

CasADi runs the compiler through the C library's ``system()``, which ignores SIGINT in the
calling process while the compiler runs: a Ctrl-C then kills only the compiler, and the
failed compile looked like a machine without one (the caller fell back to CasADi's virtual
machine and the run went on). The compiler is therefore called through a small shell
script whose trap marks an interrupted compile, and :func:`function` turns the mark into
``KeyboardInterrupt``.
"""

from __future__ import annotations

import atexit
import functools
import os
import shutil
import tempfile

import casadi as ca


def available() -> bool:
    """True when CasADi's ``shell`` JIT plugin and a C compiler (gcc) are present."""
    return ca.Importer.has_plugin("shell") and shutil.which("gcc") is not None


@functools.lru_cache(maxsize=1)
def _directory() -> str:
    d = tempfile.mkdtemp(prefix="rsea-design-jit-")
    atexit.register(shutil.rmtree, d, True)
    return d + "/"


#: the file the compiler's wrapper writes when SIGINT stopped a compile
_MARK = "interrupted"


@functools.lru_cache(maxsize=1)
def _compiler() -> str:
    """The compiler command CasADi runs: gcc, through a script that marks an interrupt."""
    path = os.path.join(_directory(), "cc")
    mark = os.path.join(_directory(), _MARK)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("#!/bin/sh\n"
                 "# rsea_design.jit: the JIT's C compiler; a SIGINT (Ctrl-C) leaves a mark\n"
                 f"trap ': > \"{mark}\"; exit 130' INT\n"
                 'gcc "$@"\n')
    os.chmod(path, 0o700)
    return path


def interrupted() -> bool:
    """True (once) when SIGINT stopped a JIT compile since the last call."""
    mark = os.path.join(_directory(), _MARK)
    if os.path.exists(mark):
        os.remove(mark)
        return True
    return False


def function(*args, flags=("-O2",)) -> ca.Function:
    """``casadi.Function(*args, options(flags))``, JIT-compiled; ``KeyboardInterrupt`` when
    SIGINT stopped the compiler (else the compiler's failure as CasADi raises it)."""
    interrupted()                        # a mark left from before is not this compile's
    try:
        f = ca.Function(*args, options(flags))
    except Exception:
        if interrupted():
            raise KeyboardInterrupt from None
        raise
    if interrupted():
        raise KeyboardInterrupt
    return f


#: gcc flags that change no floating-point result: each operation of the generated C stays the
#: IEEE operation CasADi wrote, in its order. ``-fno-semantic-interposition``: CasADi's helpers
#: (``casadi_sign``, ``casadi_fabs``, ``casadi_copy``) have external linkage in the generated
#: unit, so in a ``-fPIC`` shared object gcc otherwise calls them through the PLT and spills
#: every xmm register around each call (about 70 calls a sample in the SMC walking step); with
#: it they are inlined (the SMC walking trial 1.2x faster, bit-identical). ``-ffp-contract=off``:
#: no fused multiply-add, so a machine whose baseline has FMA (aarch64) computes the same
#: bits as x86-64, which has none without ``-march``.
EXACT_FLAGS = ("-fno-semantic-interposition", "-ffp-contract=off")


def options(flags=("-O2",)) -> dict:
    """Function options that JIT-compile with ``flags``, the files in a private temporary folder.

    >>> import os
    >>> opts = options(["-O2"])
    >>> opts["compiler"], opts["jit_options"]["flags"], os.path.isdir(opts["jit_options"]["directory"])
    ('shell', ['-O2'], True)
    """
    return {"jit": True, "compiler": "shell", "jit_cleanup": False,
            # the folder is removed at exit (CasADi's own clean-up would run after it and warn)
            "jit_options": {"flags": list(flags), "verbose": False, "directory": _directory(),
                            "cleanup": False, "compiler": _compiler(), "linker": _compiler()}}
