"""Frozen, JSON-serializable result objects passed between stages.

Every stage returns a subclass of :class:`Result`: a frozen dataclass whose
fields are plain values (float, int, str, bool, None), tuples of them, dicts
with string keys, or other ``Result`` objects. Units go in the field names
(``inertia_kg_m2``). ``to_dict``/``from_dict`` round-trip without loss;
NaN is written as JSON ``null`` (a value that is not there) and infinities as the strings
``"inf"``, ``"-inf"`` so the JSON stays standard (the string ``"nan"`` of earlier files is still
read), and complex numbers as ``{"re": .., "im": ..}``.

Every subclass registers itself under its ``module:QualName`` (the ``type`` of a
stage record) and, when it names its own ``kind``, under that kind: a record read
from a file is decoded by :func:`result_class`, a lookup in that registry (loading
only the toolkit modules of :data:`RESULT_MODULES`), never by importing a name the
file gives.

Wall-clock fields (a solve time) are marked with :func:`timing_field`: they are
not part of what a run computes, so :func:`split_timings` takes them out of the
data that is hashed and cached (the stage record keeps them under ``timings``)
and :func:`merge_timings` puts them back (NaN when absent).

>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Fit(Result):
...     k_Nm_per_rad: float
...     residuals: tuple[float, ...]
>>> f = Fit(2.5, (0.1, -0.2))
>>> Fit.from_json(f.to_json()) == f
True
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib
import inspect
import json
import math
import re
import sys
import types
import typing
from typing import Any, ClassVar

import numpy as np

_NONFINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}

#: the field metadata that marks a wall-clock measurement (see :func:`timing_field`)
TIMING = "rsea_timing"


def timing_field(default: Any = dataclasses.MISSING, **kw):
    """A dataclass field holding a wall-clock time (or a rate from one): outside the hash.

    (Without a default the field keeps its place among the required fields.)

    >>> @dataclasses.dataclass(frozen=True)
    ... class Solve(Result):
    ...     x: float
    ...     solve_time_s: float = timing_field()
    >>> split_timings(Solve, Solve(1.0, 0.25).to_dict())
    ({'x': 1.0}, {'solve_time_s': 0.25})
    """
    return dataclasses.field(default=default, metadata={TIMING: True}, **kw)


def timing_column(column: int, default: Any = dataclasses.MISSING, **kw):
    """A dataclass field of rows (a table) whose column ``column`` is a wall-clock time.

    The column is outside the hash: :func:`split_timings` writes it as NaN in the data
    and keeps the values in the timings (``"<field>[*][<column>]": [...]``).
    """
    return dataclasses.field(default=default, metadata={TIMING: ("column", int(column))}, **kw)


def to_jsonable(value: Any) -> Any:
    """Convert a value (Result, numpy array, tuple, complex, ...) to JSON-able data."""
    if isinstance(value, Result):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isfinite(v):
            return v
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(value, (complex, np.complexfloating)):
        return {"re": to_jsonable(value.real), "im": to_jsonable(value.imag)}
    if isinstance(value, np.ndarray):
        return [to_jsonable(v) for v in value.tolist()] if value.ndim else to_jsonable(value.item())
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if value is None or isinstance(value, str):
        return value
    raise TypeError(f"cannot serialize {type(value).__name__} to JSON: {value!r}")


def canonical_hash(data: Any) -> str:
    """SHA-256 of the canonical JSON of ``data`` (sorted keys): stable across runs."""
    text = json.dumps(to_jsonable(data), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _from_jsonable(tp: Any, data: Any) -> Any:
    """Rebuild a value of type ``tp`` from JSON data (inverse of :func:`to_jsonable`)."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return data
    if origin in (typing.Union, types.UnionType):
        if data is None and type(None) in args:
            return None
        last_err: Exception | None = None
        for a in args:
            if a is type(None):
                continue
            try:
                return _from_jsonable(a, data)
            except (TypeError, ValueError, KeyError) as err:
                last_err = err
        raise TypeError(f"no member of {tp} accepts {data!r}: {last_err}")
    if isinstance(tp, type) and issubclass(tp, Result):
        return tp.from_dict(data)
    if tp is float:
        if data is None:
            return math.nan
        if isinstance(data, str):
            if data not in _NONFINITE:
                raise ValueError(f"expected a number, found {data!r}")
            return _NONFINITE[data]
        if isinstance(data, bool) or not isinstance(data, (int, float)):
            raise TypeError(f"expected a number, found {data!r}")
        return float(data)
    if tp is complex:
        return complex(_from_jsonable(float, data["re"]), _from_jsonable(float, data["im"]))
    if tp in (int, str, bool):
        if not isinstance(data, tp) or (tp is int and isinstance(data, bool)):
            raise TypeError(f"expected {tp.__name__}, found {data!r}")
        return data
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_from_jsonable(args[0], d) for d in data)
        if args:
            return tuple(_from_jsonable(a, d) for a, d in zip(args, data, strict=True))
        return tuple(data)
    if origin is list:
        return [_from_jsonable(args[0] if args else Any, d) for d in data]
    if origin is dict:
        vt = args[1] if args else Any
        return {k: _from_jsonable(vt, v) for k, v in data.items()}
    if tp in (dict, list, tuple):
        return tp(data)
    raise TypeError(f"unsupported field type {tp!r}")


@dataclasses.dataclass(frozen=True)
class Result:
    """Base of every stage result: frozen, JSON round-trip, units in field names."""

    #: a short name of the kind of result, written as ``"kind"`` in JSON
    kind: ClassVar[str] = "result"

    def to_dict(self) -> dict[str, Any]:
        """The result as JSON-able data (see module docstring for the encoding)."""
        return to_jsonable(self)

    def to_json(self, indent: int | None = 2) -> str:
        """The result as a JSON string."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    @classmethod
    def from_dict(cls, data: dict[str, Any]):
        """Rebuild the result from :meth:`to_dict` data; unknown keys are errors."""
        if not isinstance(data, dict):
            raise TypeError(f"{cls.__name__}: expected a JSON object, found {type(data).__name__}")
        hints = typing.get_type_hints(cls)
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise ValueError(f"{cls.__name__}: unknown keys {sorted(unknown)}")
        kwargs = {}
        for f in dataclasses.fields(cls):
            if f.name in data:
                kwargs[f.name] = _from_jsonable(hints[f.name], data[f.name])
        return cls(**kwargs)

    @classmethod
    def from_json(cls, text: str):
        """Rebuild the result from :meth:`to_json` text."""
        return cls.from_dict(json.loads(text))

    def __repr__(self) -> str:
        """A short repr (under ~1,000 characters): scalar fields as they are, sequences and
        tables summarized by length and range, nested results by their own short repr."""
        return _short_repr(self)

    def _repr_html_(self) -> str:
        """How Jupyter shows a result: a table of its fields, value +- standard error and unit a
        row, its transfer functions written out and its verdict (:mod:`rsea_design.notebook`)."""
        return _notebook().html_table(self)

    def _repr_markdown_(self) -> str:
        """The same table in Markdown (:func:`rsea_design.notebook.markdown_table`)."""
        return _notebook().markdown_table(self)

    def plot(self, ax=None, **kw):
        """The report's figure of this result, into ``ax`` (Axes, or a sequence of them as the
        figure needs; None: a new figure); returns the ``matplotlib.figure.Figure``
        (:func:`rsea_design.notebook.plot`; ``kw``: the figure function's other arguments, e.g.
        ``frfs=`` the measured FRFs). ``ValueError`` when the report draws no figure of it."""
        return _notebook().plot(self, ax=ax, **kw)

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        # keep the short repr: @dataclass adds its own __repr__ only when the class has none
        if "__repr__" not in cls.__dict__:
            cls.__repr__ = Result.__repr__
        _REGISTRY[type_name(cls)] = cls
        own = cls.__dict__.get("kind")
        if isinstance(own, str) and own != "result":
            _KINDS.setdefault(own, cls)


# ---------------------------------------------------------------------------------------------
# short reprs (a notebook shows results; the dataclass repr of a fit with its data is 80 k chars)

#: the longest repr of a result (characters), and of one field's value in it
REPR_MAX_CHARS = 1000
_FIELD_MAX_CHARS = 110


def _num(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return repr(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (complex, np.complexfloating)):
        return f"{complex(v):.6g}"
    text = f"{float(v):.6g}"
    return text if any(c in text for c in ".en") else text + ".0"     # 2500.0, not 2500


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float, complex, np.number, np.bool_)) and not isinstance(v, bool)


def _summary(v: Any, depth: int = 0) -> str:
    """One value, shortened: numbers to 6 digits, long sequences as count and range."""
    if isinstance(v, Result):
        return _inline(v, depth + 1)
    if isinstance(v, np.ndarray):
        v = v.tolist() if v.ndim <= 1 else v
        if isinstance(v, np.ndarray):
            return f"<array {'x'.join(map(str, v.shape))}>"
    if isinstance(v, (list, tuple)):
        if not v:
            return "()" if isinstance(v, tuple) else "[]"
        if all(_is_num(x) and not isinstance(x, complex) for x in v) and len(v) > 6:
            arr = np.asarray(v, dtype=float)
            fin = arr[np.isfinite(arr)]
            rng = f", {_num(fin.min())} to {_num(fin.max())}" if fin.size else ""
            return f"<{len(v)} values{rng}>"
        if len(v) > 6 or depth > 1:
            kinds = sorted({type(x).__name__ for x in v})
            return f"<{len(v)} {'/'.join(kinds)}>"
        open_, close = ("(", ")") if isinstance(v, tuple) else ("[", "]")
        inner = ", ".join(_summary(x, depth + 1) for x in v)
        return open_ + inner + ("," if isinstance(v, tuple) and len(v) == 1 else "") + close
    if isinstance(v, dict):
        if len(v) > 6 or depth > 1:
            keys = ", ".join(map(str, list(v)[:4])) + (", ..." if len(v) > 4 else "")
            return f"<dict of {len(v)}: {keys}>"
        return "{" + ", ".join(f"{k!r}: {_summary(x, depth + 1)}" for k, x in v.items()) + "}"
    if isinstance(v, str):
        return repr(v if len(v) <= 60 else v[:57] + "...")
    if _is_num(v) or isinstance(v, bool):
        return _num(v) if not isinstance(v, bool) else repr(v)
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _cut(text: str, n: int) -> str:
    return text if len(text) <= n else text[:n - 3] + "..."


def _inline(res: "Result", depth: int) -> str:
    name = type(res).__name__
    if depth > 2:
        return f"<{name}>"
    parts = [f"{f.name}={_summary(getattr(res, f.name), depth)}" for f in dataclasses.fields(res)]
    return _cut(f"{name}(" + ", ".join(parts) + ")", 90)


def _short_repr(res: "Result") -> str:
    name = type(res).__name__
    fields = dataclasses.fields(res)
    lines = [_cut(f"{f.name}={_summary(getattr(res, f.name), 0)}", _FIELD_MAX_CHARS) for f in fields]
    one = f"{name}(" + ", ".join(lines) + ")"
    if len(one) <= 100:
        return one
    out, used = [f"{name}("], len(name) + 3
    for i, ln in enumerate(lines):
        if used + len(ln) + 4 > REPR_MAX_CHARS - 30:
            out.append(f"  ... ({len(lines) - i} more fields)")
            break
        out.append(f"  {ln},")
        used += len(ln) + 4
    out.append(")")
    return "\n".join(out)


#: the module that shows a result in a notebook (its tables and figure, the report's): above
#: this leaf in the pipeline, so looked up by this one fixed name when a notebook asks
NOTEBOOK_MODULE = "rsea_design.notebook"


def _notebook():
    return importlib.import_module(NOTEBOOK_MODULE)


# ---------------------------------------------------------------------------------------------
# the registry of result kinds

_REGISTRY: dict[str, type[Result]] = {}
_KINDS: dict[str, type[Result]] = {}

#: the toolkit modules that define the Result classes a stage record may hold; only these are
#: ever loaded to decode a record (tests/test_results.py checks that the list is complete)
RESULT_MODULES = (
    "rsea_design.params",
    "rsea_design.bench.rig",
    "rsea_design.drive",
    "rsea_design.bench.logs",
    "rsea_design.bench.person",
    "rsea_design.identify.friction",
    "rsea_design.identify.friction_map",
    "rsea_design.identify.spring",
    "rsea_design.identify.inertia",
    "rsea_design.identify.frf",
    "rsea_design.io.validate",
    "rsea_design.io.importers.epos",
    "rsea_design.uncertainty.envelope",
    "rsea_design.uncertainty.weight",
    "rsea_design.synthesis.closed_loop",
    "rsea_design.synthesis.discretize",
    "rsea_design.synthesis.pid",
    "rsea_design.synthesis.qsolve",
    "rsea_design.synthesis.qfilter",
    "rsea_design.synthesis.joint",
    "rsea_design.synthesis.reloop",
    "rsea_design.analysis.plant",
    "rsea_design.analysis.drive_fit",
    "rsea_design.analysis.margins",
    "rsea_design.analysis.discrete",
    "rsea_design.analysis.montecarlo",
    "rsea_design.analysis.smc_trial",
    "rsea_design.analysis.walking",
    "rsea_design.controller.design",
    "rsea_design.smc.design",
    "rsea_design.smc.protocol",
    "rsea_design.export.adapter",
    "rsea_design.export.checks",
    "rsea_design.export.verify",
    "rsea_design.export.target",
    "rsea_design.export.writer",
    "rsea_design.report.verdict",
    "rsea_design.study.stages",
    "rsea_design.study.sweep",
)


def type_name(cls: type) -> str:
    """``module:QualName`` of a result class: the ``type`` of its stage record."""
    return f"{cls.__module__}:{cls.__qualname__}"


def _load_known(module: str | None = None) -> None:
    """Import the modules of :data:`RESULT_MODULES` (or the one named, when it is one of them)
    so that their Result classes are registered: decoding looks a record's ``type`` up by
    name, and those modules are above this leaf in the pipeline (none of them is missing
    from an installation of the toolkit)."""
    for m in RESULT_MODULES if module is None else (module,):
        if m in RESULT_MODULES:
            importlib.import_module(m)


def _defined_in_known(type_: str) -> type[Result] | None:
    """The top-level Result class ``module:Name`` of a module of :data:`RESULT_MODULES`, as that
    module defines it now (a test runner may have loaded a second copy of this module)."""
    mod, _, name = type_.partition(":")
    m = sys.modules.get(mod) if mod in RESULT_MODULES else None
    obj = vars(m).get(name) if m is not None and name.isidentifier() else None
    if isinstance(obj, type) and dataclasses.is_dataclass(obj) and any(
            b.__name__ == "Result" and b.__module__ == __name__ for b in obj.__mro__):
        return obj
    return None


def result_class(type_: Any = None, kind: Any = None) -> type[Result]:
    """The registered Result class of a record's ``type`` (``module:QualName``) or ``kind``.

    Only a lookup: the one module of :data:`RESULT_MODULES` the ``type`` names (or all of
    them, for a ``kind``) is loaded; a name outside the registry is a ``LookupError``.

    >>> result_class("rsea_design.synthesis.closed_loop:PidGains").__name__
    'PidGains'
    >>> result_class("os:system")
    Traceback (most recent call last):
    ...
    LookupError: unknown result type 'os:system' (not a result kind of this toolkit)
    """
    if isinstance(type_, str) and type_:
        if type_ not in _REGISTRY:
            _load_known(type_.partition(":")[0])
        cls = _REGISTRY.get(type_) or _defined_in_known(type_)
        if cls is None:
            raise LookupError(f"unknown result type {type_!r} (not a result kind of this toolkit)")
        own = getattr(cls, "kind", "result")
        if isinstance(kind, str) and isinstance(own, str) and kind != own:
            raise LookupError(f"type {type_!r} is of kind {own!r}, but the record says {kind!r}")
        return cls
    if isinstance(kind, str) and kind:
        if kind not in _KINDS:
            _load_known()
        cls = _KINDS.get(kind)
        if cls is None:
            for name in list(_REGISTRY):
                c = _defined_in_known(name)
                if c is not None and c.__dict__.get("kind") == kind:
                    cls = c
                    break
        if cls is not None:
            return cls
        raise LookupError(f"unknown result kind {kind!r} (not a result kind of this toolkit)")
    raise LookupError(f"no result type: found type {type_!r}, kind {kind!r}; expected a "
                      "'type' string such as 'rsea_design.synthesis.qfilter:TorqueController'")


# ---------------------------------------------------------------------------------------------
# timings: wall-clock fields, outside the hashed data


def _result_in(tp: Any) -> tuple[str, type[Result]] | None:
    """(``"one"``/``"seq"``/``"map"``, class) when the type hint holds Result objects."""
    if isinstance(tp, type) and issubclass(tp, Result):
        return "one", tp
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        for a in args:
            r = _result_in(a)
            if r is not None and r[0] == "one":
                return r
        return None
    if origin in (tuple, list) and args and isinstance(args[0], type) and issubclass(args[0], Result):
        return "seq", args[0]
    if origin is dict and len(args) == 2 and isinstance(args[1], type) and issubclass(args[1], Result):
        return "map", args[1]
    return None


def _walk(cls: type, data: Any, path: str, fn) -> Any:
    """Apply ``fn(cls, data, path)`` to the data of ``cls`` and of each Result inside it."""
    if not isinstance(data, dict) or not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        return data
    data = fn(cls, data, path)
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name not in data or f.metadata.get(TIMING):
            continue
        r = _result_in(hints[f.name])
        if r is None:
            continue
        how, sub = r
        v, p = data[f.name], f"{path}{f.name}"
        if how == "one":
            data[f.name] = _walk(sub, v, p + ".", fn)
        elif how == "seq" and isinstance(v, list):
            data[f.name] = [_walk(sub, x, f"{p}[{i}].", fn) for i, x in enumerate(v)]
        elif how == "map" and isinstance(v, dict):
            data[f.name] = {k: _walk(sub, x, f"{p}.{k}.", fn) for k, x in v.items()}
    return data


def split_timings(cls: type, data: dict) -> tuple[dict, dict[str, Any]]:
    """(``data`` without the timing fields, ``{"path.to.field": value}`` of them).

    ``data`` is a ``to_dict()`` of ``cls`` (not changed).
    """
    timings: dict[str, Any] = {}

    def take(c, d, path):
        d = dict(d)
        for f in dataclasses.fields(c):
            mark = f.metadata.get(TIMING)
            if not mark or f.name not in d:
                continue
            if mark is True:
                timings[path + f.name] = d.pop(f.name)
            elif isinstance(d[f.name], list):
                col = mark[1]
                rows = [list(r) if isinstance(r, list) else r for r in d[f.name]]
                timings[f"{path}{f.name}[*][{col}]"] = [
                    r[col] if isinstance(r, list) and len(r) > col else None for r in rows]
                for r in rows:
                    if isinstance(r, list) and len(r) > col:
                        r[col] = None
                d[f.name] = rows
        return d

    return _walk(cls, copy_json(data), "", take), timings


def merge_timings(cls: type, data: dict, timings: Any) -> dict:
    """``data`` with the timing fields put back from ``timings`` (NaN where absent)."""
    timings = timings if isinstance(timings, dict) else {}

    def number(v):
        return v if isinstance(v, (int, float, str)) and not isinstance(v, bool) else None

    def put(c, d, path):
        d = dict(d)
        for f in dataclasses.fields(c):
            mark = f.metadata.get(TIMING)
            if mark is True:
                v = timings.get(path + f.name, d.get(f.name, dataclasses.MISSING))
                if isinstance(v, dict):
                    d[f.name] = v
                elif v is not dataclasses.MISSING or (f.default is dataclasses.MISSING
                                                      and f.default_factory is dataclasses.MISSING):
                    d[f.name] = number(v)
            elif mark and isinstance(d.get(f.name), list):
                col = mark[1]
                col_vals = timings.get(f"{path}{f.name}[*][{col}]")
                rows = [list(r) if isinstance(r, list) else r for r in d[f.name]]
                if isinstance(col_vals, list) and len(col_vals) == len(rows):
                    for r, v in zip(rows, col_vals):
                        if isinstance(r, list) and len(r) > col:
                            r[col] = number(v)
                d[f.name] = rows
        return d

    return _walk(cls, data, "", put)


def copy_json(data: Any) -> Any:
    """A deep copy of JSON data (dicts and lists)."""
    if isinstance(data, dict):
        return {k: copy_json(v) for k, v in data.items()}
    if isinstance(data, list):
        return [copy_json(v) for v in data]
    return data


def lookup(results: dict[str, Result], ref: str) -> Any:
    """The value at ``"<stage>:<field path>"`` (dots into fields and dict keys), or None.

    >>> import dataclasses
    >>> @dataclasses.dataclass(frozen=True)
    ... class R(Result):
    ...     x: dict
    >>> lookup({"s": R({"a": 1.5})}, "s:x.a"), lookup({"s": R({"a": 1.5})}, "s:x.b")
    (1.5, None)
    """
    stage, _, fpath = ref.partition(":")
    obj: Any = results.get(stage)
    if obj is None:
        return None
    for part in fpath.split(".") if fpath else ():
        if isinstance(obj, dict):
            if part not in obj:
                return None
            obj = obj[part]
        elif dataclasses.is_dataclass(obj) and hasattr(obj, part):
            obj = getattr(obj, part)
        else:
            return None
    return obj


# ---------------------------------------------------------------------------------------------
# field docs: what a field means, from the class that declares it

_ENTRY = re.compile(r"^(\w+(?:\s*,\s*\w+)*)\s*:\s*\S")
_FIELD = re.compile(r"^\s+(\w+)\s*:\s*[^=#]+(?:=[^#]*)?(?:#\s*(.*))?$")


def _doc_sections(doc: str) -> dict[str, str]:
    """Field name -> description from a numpy-style ``Attributes`` or ``Parameters`` section."""
    out: dict[str, str] = {}
    lines = inspect.cleandoc(doc or "").splitlines()
    section, names, text = None, [], []

    def flush():
        for n in names:
            out.setdefault(n, " ".join(text).strip())
    for i, line in enumerate(lines):
        if i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"} and line.strip():
            flush()
            section, names, text = line.strip(), [], []
            continue
        if section not in ("Attributes", "Parameters") or set(line.strip()) == {"-"}:
            continue
        m = _ENTRY.match(line)
        if m and not line.startswith(" "):
            flush()
            names, text = [n.strip() for n in m.group(1).split(",")], []
        elif line.strip():
            text.append(line.strip())
    flush()
    return out


@functools.cache
def field_docs(cls: type) -> dict[str, str]:
    """What each field of a result class means: its ``#:`` comment (the lines above the
    field), its trailing ``# comment``, or its entry in the class docstring's ``Attributes`` /
    ``Parameters`` section; inherited from the base classes.

    >>> from rsea_design.analysis.smc_trial import SmcTrial
    >>> field_docs(SmcTrial)["role"]
    '"design" or "held_out"'
    >>> field_docs(SmcTrial)["saturated_fraction"][:38]
    'fraction of the evaluated samples with'
    >>> from rsea_design.uncertainty.weight import UncertaintyWeight
    >>> field_docs(UncertaintyWeight)["margin_db"]
    'Safety margin put on top of the envelope.'
    """
    out: dict[str, str] = {}
    for base in reversed(cls.__mro__[1:]):
        if dataclasses.is_dataclass(base):
            out.update(field_docs(base))
    out.update(_doc_sections(cls.__doc__ or ""))
    try:
        src = inspect.getsource(cls).splitlines()
    except (OSError, TypeError):
        return out
    names = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    comment: list[str] = []
    for line in src[1:]:
        s = line.strip()
        if s.startswith("#:"):
            comment.append(s[2:].strip())
            continue
        m = _FIELD.match(line)
        if m and m.group(1) in names:
            doc = " ".join(comment) or (m.group(2) or "").strip()
            if doc:
                out[m.group(1)] = doc
        comment = []
    return out
