"""Atomic file writes: a file is either written whole or not at all."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import OutputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename).

    Parent folders are created. Text is written as UTF-8 with ``\\n`` line ends,
    so the same data gives byte-identical files on every platform.
    """
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as err:
        raise OutputError(f"{path}: cannot write ({err.strerror or err}); "
                          "expected a path in a writable folder") from err
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual file mode
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as err:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(err, OSError) and not isinstance(err, OutputError):
            raise OutputError(f"{path}: cannot write ({err.strerror or err}); "
                              "expected a writable file path") from err
        raise
    return path


def _same_file(a: Path, b: Path) -> bool:
    """True when two paths name one file (hard or symbolic links, ``..``, relative paths)."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


def refuse_overwriting_inputs(outputs, inputs, flag: str = "--out") -> None:
    """Raise :class:`OutputError` when an output path would overwrite (or is) an input file.

    ``outputs`` and ``inputs`` are paths (or a single path); ``flag`` names the option
    the output came from in the message. Call it before anything is written: a
    command whose ``--out`` resolves to one of its inputs must not destroy the raw file.

    >>> refuse_overwriting_inputs("out.csv", ["in.csv"])
    >>> refuse_overwriting_inputs("a/../in.csv", ["in.csv"])
    Traceback (most recent call last):
    ...
    rsea_design.errors.OutputError: --out a/../in.csv: is the input in.csv; expected an output path that is not one of the inputs (they would be overwritten)
    """
    if outputs is None or isinstance(outputs, (str, os.PathLike)):
        outputs = [outputs]
    if inputs is None or isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    ins = [Path(p) for p in inputs if p is not None]
    for out in outputs:
        if out is None:
            continue
        o = Path(out)
        for i in ins:
            if _same_file(o, i):
                raise OutputError(f"{flag} {out}: is the input {i}; expected an output path that "
                                  "is not one of the inputs (they would be overwritten)")


def child_path(folder: str | os.PathLike, name: str) -> Path:
    """``folder / name`` for a plain file name, refusing anything that leaves ``folder``.

    Output names are built by the toolkit (from an input's own file name and an
    index), never from data; this is the last check that a name holds no folder part.

    >>> child_path("out", "run_frf.csv").as_posix()
    'out/run_frf.csv'
    >>> child_path("out", "../x.csv")
    Traceback (most recent call last):
    ...
    rsea_design.errors.OutputError: out: output name '../x.csv' is not a plain file name; expected a name without folders
    """
    folder = Path(folder)
    bad = (not name or name in (".", "..") or "/" in name or "\\" in name or "\x00" in name
           or Path(name).name != name)
    if bad:
        raise OutputError(f"{folder}: output name {name!r} is not a plain file name; expected a "
                          "name without folders")
    return folder / name
