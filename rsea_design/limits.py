"""The limits on what an input file may ask for, and the bounded readers, in one place.

Logs, FRFs, weights, study files, SMC configs, results.json and cache entries are data
from someone else: they must not make the toolkit block, run out of memory or run for
days by a number or a few bytes. Every reader of a user's file goes through
:func:`check_input_file` (or the readers built on it), so that a folder, a FIFO, a device
such as ``/dev/zero`` or a file larger than its bound is refused *before* anything is
read, and decoding errors (non-UTF-8 bytes), parser recursion (deep JSON or YAML) and
alias bombs become one error naming the file, never a traceback or a hang. Every size
knob of the schemas is bounded here and checked when the file is validated (before
anything runs), with a message naming the file and the key. The bounds are one or two
orders of magnitude above anything a design needs, so a real input never meets them; a
bigger job is split into several.

Errors are :class:`~rsea_design.errors.InputError` unless the caller names another
class (``error=ConfigError`` for a study). This module imports nothing of the toolkit
but :mod:`rsea_design.errors` (any package may use it).

>>> check_input_file("no/such/file.csv")
Traceback (most recent call last):
...
rsea_design.errors.InputError: no/such/file.csv: no such file
>>> bounded_yaml("a: [1, 2]\\nb: {c: d}\\n", "s.yaml")
{'a': [1, 2], 'b': {'c': 'd'}}
>>> bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\\n" + "".join(
...     f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\\n"
...     for p, c in zip("abcdefgh", "bcdefghi"))
>>> bounded_yaml(bomb, "bomb.yaml")   # doctest: +ELLIPSIS
Traceback (most recent call last):
...
rsea_design.errors.InputError: bomb.yaml: its aliases expand to more than 100000 values...
"""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path

import yaml

from .errors import ConfigError, InputError, yaml_problem

# ---- files ----------------------------------------------------------------------------------

#: a log, FRF or .mat file [bytes]: a 10^7-row, 6-column log is about 1.2 GB
MAX_INPUT_BYTES = 2 * 1024 ** 3
#: most data rows of a CSV log or FRF file (10^7: about 3 h at 1 kHz)
MAX_ROWS = 10_000_000
#: most columns of a CSV log or FRF file (the formats know 11; extras are declared)
MAX_COLUMNS = 1000
#: bytes the variables of a .mat file may hold once decompressed (16 M doubles, e.g. 10^6
#: rows of 16 columns): loading and checking take several times this in memory
MAX_MAT_DECODED_BYTES = 128 * 1024 ** 2
#: a JSON or YAML data file (weights, maps, controllers, transfer functions, SOURCE.md notes)
MAX_JSON_BYTES = 64 * 1024 ** 2
#: a study / SMC config YAML: the shipped ones are < 4 kB; 1 MiB is room for long comments
MAX_YAML_BYTES = 1024 ** 2
#: a results.json: a Monte Carlo of 10^5 samples writes ~100 MB at most
MAX_RESULTS_BYTES = 512 * 1024 ** 2
#: a cache entry (one stage record)
MAX_CACHE_ENTRY_BYTES = 512 * 1024 ** 2
#: values of a YAML document once its aliases are expanded (each key, each list item): a study
#: has a few hundred; an alias bomb ("billion laughs", 1 kB) expands to 10^9
MAX_YAML_NODES = 100_000
#: nesting depth of a JSON or YAML document: a study nests 4 deep, a results.json about 10;
#: deep nesting exhausts the parser's stack
MAX_NESTING_DEPTH = 64

# ---- study sizes ----------------------------------------------------------------------------

#: points of a sweep grid (product of the value counts): each point is a full design (seconds
#: to minutes); 1000 points is a day on a small machine, and the grid is checked point by point
MAX_SWEEP_POINTS = 1000
#: Monte Carlo samples: each a sampled-loop walk on the nonlinear bench (~0.1 s)
MAX_MONTE_CARLO_SAMPLES = 100_000

# ---- SMC optimizer and bench ----------------------------------------------------------------

#: Phi values per axis of a layer grid (the grid is n_phi^2 x n_transition walks): the default
#: coarse grid is 8, the verification grid 16
MAX_GRID_PHI = 100
#: transition values of a layer grid (default 3)
MAX_GRID_TRANSITION = 20
#: candidate layers of one grid (n_phi^2 x n_transition), each one walk simulation: 20000 is
#: hours; 100000^2 would allocate 10^10 candidates and abort the process
MAX_GRID_CANDIDATES = 20_000
#: cost evaluations of the refinement (default 60)
MAX_EVALUATIONS = 10_000
#: points of the Pareto front kept (default 12)
MAX_PARETO_POINTS = 1000
#: simulation threads
MAX_THREADS = 256
#: plant substeps per controller sample (default 10): 1000 steps the plant at 1 us at 1 kHz;
#: 10^9 hangs the walk (10^9 steps per sample)
MAX_PLANT_SUBSTEPS = 1000
#: the controller sample time's lower bound [s] (100 kHz): a walk of a few seconds then takes
#: 10^5..10^6 controller steps
MIN_SAMPLE_TIME_S = 1e-5
#: the largest safety margin [dB] an uncertainty weight may add on top of the envelope (the
#: study's ``uncertainty.margin_db``, ``rsea-design uncertainty --margin-db``, ``fit_weight``)
MAX_WEIGHT_MARGIN_DB = 20.0


def _mib(n: int) -> str:
    return f"{n} bytes" if n < 1024 ** 2 else f"{n / 1024 ** 2:.4g} MiB"


# ---- reading files --------------------------------------------------------------------------

def special_file_kind(mode: int) -> str:
    """What a path that is not a regular file or a folder is, from its ``st_mode``.

    >>> special_file_kind(os.stat("/dev/null").st_mode)
    'a character device'
    """
    return ("a FIFO (named pipe)" if stat.S_ISFIFO(mode) else
            "a character device" if stat.S_ISCHR(mode) else
            "a block device" if stat.S_ISBLK(mode) else
            "a socket" if stat.S_ISSOCK(mode) else "not a regular file")


def input_path(value: str, info, *, base_dir: str | os.PathLike | None = None) -> str:
    """The one path rule of what a file names: a relative ``value`` is relative to the folder of
    the file that names it (``info.context["base_dir"]``, a pydantic validation context: the
    study file's folder; ``base_dir`` when given; else the working directory). It must exist (a
    regular file or a folder); returns it absolute, or raises ValueError naming what was found
    and expected.
    """
    base = Path(base_dir if base_dir is not None
                else (getattr(info, "context", None) or {}).get("base_dir", "."))
    if len(value) > 4096 or "\x00" in value:
        raise ValueError(f"expected a file path, found {value[:60]!r}...")
    try:
        p = Path(value).expanduser()
        full = p if p.is_absolute() else base / p
        exists = full.exists()
    except (OSError, RuntimeError) as err:
        raise ValueError(f"{value[:60]!r}: not a usable path ({type(err).__name__})") from None
    if not exists:
        raise ValueError(f"file not found: {value} (looked for {full.resolve()}; "
                         f"paths are relative to the study file's folder)")
    if not (full.is_file() or full.is_dir()):
        raise ValueError(f"{value}: is {special_file_kind(full.stat().st_mode)}; expected a data "
                         "file (a regular file) or a folder of them")
    # a command's study (base_dir the cwd) keeps the paths as typed, so its results name them
    return value if (getattr(info, "context", None) or {}).get("paths_as_given") else str(full.resolve())


def check_input_file(path: str | os.PathLike, what: str = "a file",
                     max_bytes: int = MAX_INPUT_BYTES, error: type[Exception] = InputError) -> Path:
    """Refuse anything but an existing regular file of at most ``max_bytes``; return its path.

    ``os.stat`` follows symbolic links, so a link to a regular file is accepted and a link
    to ``/dev/zero`` is not. Nothing is opened, so a FIFO never blocks.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except OSError as err:
        raise error(f"{path}: cannot be read ({err.strerror or err}); expected {what}") from None
    mode = st.st_mode
    if stat.S_ISDIR(mode):
        raise error(f"{path}: is a directory, expected {what}")
    if not stat.S_ISREG(mode):
        raise error(f"{path}: is {special_file_kind(mode)}, expected {what} (a regular file)")
    if st.st_size > max_bytes:
        raise error(f"{path}: {_mib(st.st_size)}, larger than the {_mib(max_bytes)} read at "
                    f"most; expected {what} of at most that size")
    return path


def read_input_bytes(path: str | os.PathLike, what: str = "a file",
                     max_bytes: int = MAX_INPUT_BYTES, error: type[Exception] = InputError) -> bytes:
    """The bytes of a regular file, at most ``max_bytes`` (also if it grows while read)."""
    path = check_input_file(path, what, max_bytes, error)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as err:
        raise error(f"{path}: cannot be read ({err.strerror or err}); expected {what}") from None
    if len(raw) > max_bytes:
        raise error(f"{path}: larger than the {_mib(max_bytes)} read at most; expected "
                    f"{what} of at most that size")
    return raw


def read_input_text(path: str | os.PathLike, what: str = "a text file",
                    max_bytes: int = MAX_INPUT_BYTES, error: type[Exception] = InputError) -> str:
    """The UTF-8 text of a regular file (a leading BOM dropped); one-line errors."""
    raw = read_input_bytes(path, what, max_bytes, error)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise error(f"{Path(path)}: byte {err.start} (0x{raw[err.start]:02x}) is not UTF-8 "
                    f"text; expected {what} in UTF-8") from None
    return text[1:] if text.startswith("\ufeff") else text


# ---- JSON -----------------------------------------------------------------------------------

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
                   max_bytes: int = MAX_JSON_BYTES, max_depth: int = MAX_NESTING_DEPTH,
                   error: type[Exception] = InputError):
    """Parse a JSON file; every failure (size, decoding, syntax, nesting) is one ``error``.

    >>> import tempfile, os
    >>> d = tempfile.mkdtemp(); p = os.path.join(d, "deep.json")
    >>> _ = open(p, "w").write("[" * 100000 + "]" * 100000)
    >>> load_json_file(p)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    rsea_design.errors.InputError: ...deep.json: nested deeper than 64 levels; expected a JSON file
    """
    path = Path(path)
    text = read_input_text(path, what, max_bytes, error)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise error(f"{path}: not JSON (line {err.lineno}, column {err.colno}: {err.msg}); "
                    f"expected {what}") from None
    except RecursionError:
        raise error(f"{path}: nested deeper than {max_depth} levels; expected {what}") from None
    except ValueError as err:  # e.g. an integer literal of more than 4300 digits
        raise error(f"{path}: not readable JSON ({str(err).splitlines()[0]}); "
                    f"expected {what}") from None
    if _depth(data, max_depth) > max_depth:
        raise error(f"{path}: nested deeper than {max_depth} levels; expected {what}")
    return data


# ---- YAML -----------------------------------------------------------------------------------

def _expanded_size(root, max_nodes: int, max_depth: int, where: str, error) -> None:
    """Check the size of a composed YAML node graph as if its aliases were copies.

    Linear in the number of distinct nodes (sizes are memoized per node); a cycle
    (an anchor inside itself) is refused.
    """
    too_deep = (f"{where}: nested deeper than {max_depth} levels "
                f"(rsea_design.limits.MAX_NESTING_DEPTH)")
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_path: set[int] = set()
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        nid = id(node)
        if isinstance(node, yaml.MappingNode):
            kids = [n for kv in node.value for n in kv]
        elif isinstance(node, yaml.SequenceNode):
            kids = list(node.value)
        else:
            kids = []
        if done:
            on_path.discard(nid)
            size[nid] = 1 + sum(size[id(k)] for k in kids)
            depth[nid] = 1 + max((depth[id(k)] for k in kids), default=0)
            if size[nid] > max_nodes:
                raise error(f"{where}: its aliases expand to more than {max_nodes} values "
                            f"(rsea_design.limits.MAX_YAML_NODES); expected plain values")
            if depth[nid] > max_depth:
                raise error(too_deep)
            continue
        if nid in size:
            continue
        if nid in on_path:
            raise error(f"{where}: an anchor is used inside itself (a recursive alias, "
                        f"line {node.start_mark.line + 1}); expected plain values")
        on_path.add(nid)
        stack.append((node, True))
        if len(on_path) > max_depth:
            raise error(too_deep)
        for k in kids:
            if id(k) not in size:
                if id(k) in on_path:
                    raise error(f"{where}: an anchor is used inside itself (a recursive "
                                f"alias, line {k.start_mark.line + 1}); expected plain values")
                stack.append((k, False))


class UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's ``SafeLoader`` that refuses a key given twice in one mapping (PyYAML keeps the
    last silently). Merge keys (``<<: *base``) may still be overridden. The one YAML loader of
    the package (:func:`bounded_yaml`).

    >>> try:
    ...     yaml.load("a: 1\\nb: 2\\na: 3\\n", UniqueKeyLoader)
    ... except yaml.YAMLError as err:
    ...     print(yaml_problem(err))
    line 3, column 1: found duplicate key 'a' (first at line 1); expected each key once
    """

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.setdefault(key, key_node)
                except TypeError:           # an unhashable key: the base class says so
                    continue
                if first is not key_node:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"found duplicate key {key!r} (first at line {first.start_mark.line + 1}); "
                        "expected each key once", key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


def bounded_yaml(text: str, where: str, max_nodes: int = MAX_YAML_NODES,
                 max_depth: int = MAX_NESTING_DEPTH, error: type[Exception] = InputError):
    """``yaml.safe_load(text)``, refusing documents that expand beyond the limits and keys
    given twice (:class:`UniqueKeyLoader`).

    The document is composed (a graph of nodes, aliases shared) and its expanded
    size and depth checked before any Python object is built. Raises ``error``
    (too big, too deep, recursive) or ``yaml.YAMLError`` (not YAML, a duplicate key);
    ``where`` names the file in messages.
    """
    loader = UniqueKeyLoader(text)
    try:
        try:
            node = loader.get_single_node()
        except RecursionError:
            raise error(f"{where}: nested deeper than {max_depth} levels "
                        f"(rsea_design.limits.MAX_NESTING_DEPTH)") from None
        if node is None:
            return None
        _expanded_size(node, max_nodes, max_depth, where, error)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def read_yaml(path: str | Path, what: str = "study file") -> dict:
    """Read a study file (or another YAML ``what``) as a mapping, bounded as
    :func:`bounded_yaml` (ConfigError naming the file otherwise)."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: {what} not found")
    text = read_input_text(path, f"a {what}", MAX_YAML_BYTES, ConfigError)
    try:
        raw = bounded_yaml(text, str(path), error=ConfigError)
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML ({yaml_problem(err)})") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a mapping of sections (name, actuator, identify, ...), "
                          f"found {type(raw).__name__}")
    return raw

# ---- command-line numbers -------------------------------------------------------------------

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
