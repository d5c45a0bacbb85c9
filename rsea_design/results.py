"""Frozen, JSON-serializable result objects passed between stages.

Every stage returns a subclass of :class:`Result`: a frozen dataclass whose
fields are plain values (float, int, str, bool, None), tuples of them, dicts
with string keys, or other ``Result`` objects. Units go in the field names
(``inertia_kg_m2``). ``to_dict``/``from_dict`` round-trip without loss;
non-finite floats are written as the strings ``"nan"``, ``"inf"``, ``"-inf"``
so the JSON stays standard, and complex numbers as ``{"re": .., "im": ..}``.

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
import json
import math
import types
import typing
from typing import Any, ClassVar

import numpy as np

_NONFINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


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
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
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
