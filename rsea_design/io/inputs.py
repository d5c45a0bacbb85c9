"""Reading untrusted input files: regular files only, bounded size, one-line errors.

Every reader of a user's file goes through :func:`check_input_file` (or the
helpers built on it), so that a directory, a FIFO, a device such as ``/dev/zero``
or a file larger than the stated bound is refused *before* anything is read, and
so that decoding errors (non-UTF-8 bytes) and parser recursion (deeply nested
JSON or YAML) become an :class:`~rsea_design.errors.InputError` naming the file,
never a traceback or a hang.

>>> check_input_file("no/such/file.csv")
Traceback (most recent call last):
...
rsea_design.errors.InputError: no/such/file.csv: no such file
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

from ..errors import InputError

#: largest log, FRF or .mat file read [bytes] (a 10^7-row, 6-column log is about 1.2 GB)
MAX_INPUT_BYTES = 2 * 1024 ** 3
#: largest JSON or YAML file read [bytes] (weights, maps, controllers, studies)
MAX_JSON_BYTES = 64 * 1024 ** 2
#: deepest nesting of a JSON document that is accepted
MAX_JSON_DEPTH = 64


def _mib(n: int) -> str:
    return f"{n} bytes" if n < 1024 ** 2 else f"{n / 1024 ** 2:.4g} MiB"


def check_input_file(path: str | os.PathLike, what: str = "a file",
                     max_bytes: int = MAX_INPUT_BYTES) -> Path:
    """Refuse anything but an existing regular file of at most ``max_bytes``.

    Returns the path. ``os.stat`` follows symbolic links, so a link to a regular
    file is accepted and a link to ``/dev/zero`` is not. Nothing is opened, so a
    FIFO never blocks.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except OSError as err:
        raise InputError(f"{path}: cannot be read ({err.strerror or err}); expected {what}") from None
    mode = st.st_mode
    if stat.S_ISDIR(mode):
        raise InputError(f"{path}: is a directory, expected {what}")
    if not stat.S_ISREG(mode):
        kind = ("a FIFO (named pipe)" if stat.S_ISFIFO(mode) else
                "a character device" if stat.S_ISCHR(mode) else
                "a block device" if stat.S_ISBLK(mode) else
                "a socket" if stat.S_ISSOCK(mode) else "not a regular file")
        raise InputError(f"{path}: is {kind}, expected {what} (a regular file)")
    if st.st_size > max_bytes:
        raise InputError(f"{path}: {_mib(st.st_size)}, larger than the {_mib(max_bytes)} read at "
                         f"most; expected {what} of at most that size")
    return path


def read_input_bytes(path: str | os.PathLike, what: str = "a file",
                     max_bytes: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of a regular file, at most ``max_bytes`` (also if it grows while read)."""
    path = check_input_file(path, what, max_bytes)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as err:
        raise InputError(f"{path}: cannot be read ({err.strerror or err}); expected {what}") from None
    if len(raw) > max_bytes:
        raise InputError(f"{path}: larger than the {_mib(max_bytes)} read at most; expected "
                         f"{what} of at most that size")
    return raw


def read_input_text(path: str | os.PathLike, what: str = "a text file",
                    max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of a regular file (a leading BOM dropped); one-line errors."""
    raw = read_input_bytes(path, what, max_bytes)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(f"{Path(path)}: byte {err.start} (0x{raw[err.start]:02x}) is not UTF-8 "
                         f"text; expected {what} in UTF-8") from None
    return text[1:] if text.startswith("\ufeff") else text


def _depth(obj, limit: int) -> int:
    """Nesting depth of lists/dicts, without recursion (stops counting past ``limit``)."""
    deepest = 0
    stack = [(obj, 1)]
    while stack:
        node, d = stack.pop()
        if isinstance(node, (list, dict)):
            deepest = max(deepest, d)
            if deepest > limit:
                return deepest
            stack.extend((v, d + 1) for v in (node.values() if isinstance(node, dict) else node))
    return deepest


def load_json_file(path: str | os.PathLike, what: str = "a JSON file",
                   max_bytes: int = MAX_JSON_BYTES, max_depth: int = MAX_JSON_DEPTH):
    """Parse a JSON file; every failure (size, decoding, syntax, nesting) is one ``InputError``.

    >>> import tempfile, os
    >>> d = tempfile.mkdtemp(); p = os.path.join(d, "deep.json")
    >>> _ = open(p, "w").write("[" * 100000 + "]" * 100000)
    >>> load_json_file(p)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    rsea_design.errors.InputError: ...deep.json: nested deeper than 64 levels; expected a JSON file
    """
    path = Path(path)
    text = read_input_text(path, what, max_bytes)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(f"{path}: not JSON (line {err.lineno}, column {err.colno}: {err.msg}); "
                         f"expected {what}") from None
    except RecursionError:
        raise InputError(f"{path}: nested deeper than {max_depth} levels; expected {what}") from None
    except ValueError as err:  # e.g. an integer literal of more than 4300 digits
        raise InputError(f"{path}: not readable JSON ({str(err).splitlines()[0]}); "
                         f"expected {what}") from None
    if _depth(data, max_depth) > max_depth:
        raise InputError(f"{path}: nested deeper than {max_depth} levels; expected {what}")
    return data


def check_number_options(args, spec: dict) -> None:
    """Refuse NaN, infinite or out-of-range numeric command-line options, naming the flag.

    ``spec`` maps an ``args`` attribute to ``(flag, lo, hi)``: the value (or each value of
    a list) must be finite and in ``(lo, hi]``; ``None`` bounds are open; an option
    left at ``None`` is not checked.

    >>> import argparse
    >>> check_number_options(argparse.Namespace(n_spur=float("inf")), {"n_spur": ("--n-spur", 0, None)})
    Traceback (most recent call last):
    ...
    rsea_design.errors.InputError: --n-spur: found inf, expected a finite number
    """
    import math

    for attr, (flag, lo, hi) in spec.items():
        value = getattr(args, attr, None)
        if value is None:
            continue
        for v in (value if isinstance(value, (list, tuple)) else [value]):
            if not math.isfinite(v):
                raise InputError(f"{flag}: found {v!r}, expected a finite number")
            if (lo is not None and v <= lo) or (hi is not None and v > hi):
                rng = f"({'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"
                raise InputError(f"{flag}: found {v:g}, expected a number in {rng}")
