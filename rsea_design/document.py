"""The results document: ``results.json``, the stage records it holds, and its path rule.

A leaf module (errors, limits, results): the study runner writes the document, the report
and the findings table read it, and the cache stores the same stage records, so none of
them imports another to read or write one.

A *stage record* is ``{"stage", "key", "type", "kind", "hash", "warnings", "result",
"timings"}``: ``result`` is the result's
``to_dict()`` less its wall-clock fields (those are in ``timings``, outside ``hash``), and
``type`` the ``module:QualName`` looked up in the registry of :mod:`rsea_design.results` to
rebuild it (nothing named in a file is imported).

The paths results.json stores are relative to its own folder (a file of the toolkit:
``<rsea-design>/...``), so an output folder can be read from any working directory.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import InputError
from .limits import MAX_RESULTS_BYTES, load_json_file
from .results import Result, canonical_hash, merge_timings, result_class, split_timings
from .results import type_name as _class_name

#: the ``format`` of a study's results.json
RESULTS_FORMAT = "rsea-design-results/1"

#: the folder holding the ``rsea_design`` package (a checkout, or site-packages)
_TOOLKIT = Path(__file__).resolve().parents[1]


def type_name(obj: Result) -> str:
    """``module:QualName`` of a result's class: the record's ``type``, looked up to rebuild it."""
    return _class_name(type(obj))


def make_record(stage: str, key: str, result: Result, warnings: list[str] | None = None) -> dict:
    """The JSON record of a stage result (see the module docstring)."""
    data, timings = split_timings(type(result), result.to_dict())
    rec = {"stage": stage, "key": key, "type": type_name(result),
           "kind": getattr(type(result), "kind", "result"), "hash": canonical_hash(data),
           "warnings": list(warnings or []), "result": data, "timings": timings}
    return rec


def record_problem(record) -> str | None:
    """Why a stage record cannot be used as it stands (None: it can).

    The record must be a mapping with a known ``type``, a ``result`` mapping and a
    ``hash`` equal to the canonical hash of that ``result``.
    """
    if not isinstance(record, dict):
        return f"expected a stage record (a JSON object), found {type(record).__name__}"
    data = record.get("result")
    if not isinstance(data, dict):
        return "'result': missing or not a JSON object"
    try:
        result_class(record.get("type"), record.get("kind"))
    except LookupError as err:
        return str(err)
    try:
        h = canonical_hash(data)
    except (TypeError, ValueError) as err:
        return f"'result' cannot be hashed ({err})"
    if record.get("hash") != h:
        return (f"'hash': found {str(record.get('hash'))[:16]!r}..., but the result hashes to "
                f"{h[:16]!r}... (the entry was edited or is corrupt)")
    return None


def rebuild(record: dict) -> Result:
    """The result object of a stage record (looked up in the registry of result kinds).

    Raises ``LookupError`` (unknown type), ``TypeError``/``ValueError``/``KeyError``
    (data that does not fit the class).
    """
    if not isinstance(record, dict):
        raise TypeError(f"expected a stage record (a JSON object), found {type(record).__name__}")
    cls = result_class(record.get("type"), record.get("kind"))
    data = record.get("result")
    if not isinstance(data, dict):
        raise TypeError("'result': missing or not a JSON object")
    return cls.from_dict(merge_timings(cls, data, record.get("timings")))


def stored_path(path: str, base: Path) -> str:
    """``path`` as results.json stores it: a file of the toolkit as ``<rsea-design>/...``,
    else relative to ``base`` (the folder of results.json), else absolute."""
    p, b = Path(path).resolve(), base.resolve()
    if p.is_relative_to(_TOOLKIT) and not b.is_relative_to(_TOOLKIT):
        return f"<rsea-design>/{p.relative_to(_TOOLKIT)}"
    try:
        return os.path.relpath(p, b)
    except ValueError:            # another drive (Windows)
        return str(p)


def resolve_stored_path(value: str, results_dir: str | Path) -> Path:
    """A path that results.json stores (see :func:`stored_path`) as an absolute path."""
    if value.startswith("<rsea-design>/"):
        return _TOOLKIT / value[len("<rsea-design>/"):]
    p = Path(value)
    return p if p.is_absolute() else (Path(results_dir) / p).resolve()


def results_path(path: str | Path) -> Path:
    """The results file a command is given: ``path/results.json`` for a folder, else ``path``.

    >>> results_path("no/such/file.json").as_posix()
    'no/such/file.json'
    """
    p = Path(path)
    return p / "results.json" if p.is_dir() else p


def load_results(path: str | Path) -> tuple[dict, dict[str, Result]]:
    """Read ``results.json`` (a file or the folder holding it): (document, stage -> Result).

    Every result is rebuilt by its class's ``from_dict``; nothing is recomputed.

    Raises
    ------
    InputError
        The file is missing, not JSON, or not a study results file.
    """
    p = results_path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such file; expected the results.json that `rsea-design run` writes")
    doc = load_json_file(p, "the results.json that `rsea-design run` writes", MAX_RESULTS_BYTES)
    if not isinstance(doc, dict) or doc.get("format") != RESULTS_FORMAT:
        raise InputError(f"{p}: 'format': found {doc.get('format') if isinstance(doc, dict) else None!r}, "
                         f"expected {RESULTS_FORMAT!r} (a results.json written by `rsea-design run`)")
    stages = doc.get("stages", {})
    if not isinstance(stages, dict):
        raise InputError(f"{p}: 'stages': found {type(stages).__name__}, expected a JSON object "
                         "of stage records")
    out: dict[str, Result] = {}
    for name, rec in stages.items():
        try:
            out[name] = rebuild(rec)
        except (LookupError, AttributeError, TypeError, ValueError, RecursionError,
                ArithmeticError) as err:
            what = rec.get("type") if isinstance(rec, dict) else None
            raise InputError(f"{p}: stages.{name}: cannot rebuild {what!r} "
                             f"({' '.join(str(err).split())[:300]})") from None
    return doc, out


__all__ = ["RESULTS_FORMAT", "load_results", "make_record", "rebuild", "record_problem",
           "resolve_stored_path", "stored_path", "type_name"]
