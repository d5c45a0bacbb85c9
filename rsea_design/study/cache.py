"""Stage results cached on disk by the hash of their inputs.

A stage's key is the SHA-256 of its inputs: the stage name, its config section,
the hashes of the upstream results it reads, the hashes of the input files it
reads, and the toolkit version. An entry is one JSON file
``<stage>-<key[:20]>.json`` holding a *stage record* (the same record that goes
into ``results.json``)::

    {"stage": "identify.friction", "key": "...", "type": "rsea_design.identify...:FrictionFit",
     "kind": "friction_fit", "hash": "<sha256 of the result's JSON>",
     "warnings": ["WeightFitWarning: ...", ...], "result": {...}, "cli": {...}}

(``cli``: the stage's command-line JSON, when its result has a ``cli_dict()``.)

A result is rebuilt with its class's ``from_dict``; a corrupt or stale entry is
ignored (and recomputed), never trusted.

>>> import tempfile
>>> from rsea_design.params import load_params
>>> c = ResultCache(tempfile.mkdtemp())
>>> p = load_params("bae2011_rsea")
>>> rec = c.put("actuator", "k1", p)
>>> c.get("actuator", "k1")["result_obj"] == p
True
>>> c.get("actuator", "other") is None
True
"""

from __future__ import annotations

import hashlib
import importlib
import json
from pathlib import Path
from typing import Any

from ..io import atomic_write
from ..results import Result
from .schema import canonical_hash


def file_hash(path: str | Path, _memo: dict | None = None) -> str:
    """SHA-256 of a file's bytes (a folder: of its files' names and bytes, sorted)."""
    p = Path(path)
    h = hashlib.sha256()
    if p.is_dir():
        for f in sorted(q for q in p.rglob("*") if q.is_file()):
            h.update(str(f.relative_to(p)).encode())
            h.update(f.read_bytes())
    else:
        with open(p, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


def type_name(obj: Result) -> str:
    """``module:QualName`` of a result's class, used to rebuild it."""
    cls = type(obj)
    return f"{cls.__module__}:{cls.__qualname__}"


def result_class(name: str) -> type[Result]:
    """The class named by :func:`type_name` (imports its module)."""
    mod, _, qual = name.partition(":")
    obj: Any = importlib.import_module(mod)
    for part in qual.split("."):
        obj = getattr(obj, part)
    if not (isinstance(obj, type) and issubclass(obj, Result)):
        raise TypeError(f"{name} is not a Result class")
    return obj


def make_record(stage: str, key: str, result: Result, warnings: list[str] | None = None) -> dict:
    """The JSON record of a stage result (see the module docstring)."""
    from ..results import to_jsonable

    data = result.to_dict()
    rec = {"stage": stage, "key": key, "type": type_name(result),
           "kind": getattr(type(result), "kind", "result"), "hash": canonical_hash(data),
           "warnings": list(warnings or []), "result": data}
    if callable(getattr(result, "cli_dict", None)):
        # the stage's command-line JSON (e.g. `rsea-design synthesize --json` keys), read by export
        rec["cli"] = to_jsonable(result.cli_dict())
    return rec


def rebuild(record: dict) -> Result:
    """The result object of a stage record."""
    return result_class(record["type"]).from_dict(record["result"])


class ResultCache:
    """A folder of stage records keyed by the hash of their inputs.

    Parameters
    ----------
    folder : str or Path
        Where entries live (created on first write).
    """

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)

    def _path(self, stage: str, key: str) -> Path:
        return self.folder / f"{stage}-{key[:20]}.json"

    def get(self, stage: str, key: str) -> dict | None:
        """The record for (stage, key) with ``result_obj`` rebuilt, or None when absent/unusable."""
        p = self._path(stage, key)
        if not p.is_file():
            return None
        try:
            rec = json.loads(p.read_text(encoding="utf-8"))
            if rec.get("key") != key or rec.get("stage") != stage:
                return None
            rec["result_obj"] = rebuild(rec)
        except (OSError, ValueError, TypeError, KeyError, AttributeError, ImportError):
            return None
        return rec

    def put(self, stage: str, key: str, result: Result, warnings: list[str] | None = None) -> dict:
        """Store a result (and the warnings its stage gave); returns its record (with ``result_obj``)."""
        rec = make_record(stage, key, result, warnings)
        atomic_write(self._path(stage, key), json.dumps(rec, indent=1, allow_nan=False))
        rec["result_obj"] = result
        return rec

    # ---- steps that write files into the output folder (export, report)

    def get_step(self, name: str, key: str, out_dir: str | Path) -> dict | None:
        """The record of a file-writing step, when its key matches and its files are unchanged."""
        p = self.folder / f"step-{name}.json"
        try:
            rec = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if rec.get("key") != key:
            return None
        out = Path(out_dir)
        for rel, h in rec.get("hashes", {}).items():
            f = out / rel
            if not f.is_file() or file_hash(f) != h:
                return None
        return rec.get("step")

    def put_step(self, name: str, key: str, out_dir: str | Path, step: dict) -> None:
        """Remember a file-writing step: its key, what it returned, the hashes of its files."""
        out = Path(out_dir)
        files = list(step.get("files", []))
        hashes = {rel: file_hash(out / rel) for rel in files if (out / rel).is_file()}
        atomic_write(self.folder / f"step-{name}.json",
                     json.dumps({"key": key, "step": step, "hashes": hashes}, indent=1,
                                allow_nan=False))
