"""Stage results cached on disk by the hash of their inputs.

A stage's key is the SHA-256 of its inputs: the stage name, its config section,
the hashes of the upstream results it reads, the hashes of the input files it
reads, and the toolkit version. An entry is one JSON file
``<stage>-<key[:20]>.json`` holding a *stage record* (the same record that goes
into ``results.json``)::

    {"stage": "identify.friction", "key": "...", "type": "rsea_design.identify...:FrictionFit",
     "kind": "friction_fit", "hash": "<sha256 of the result's JSON>",
     "warnings": ["WeightFitWarning: ...", ...], "result": {...}, "timings": {...},
     "cli": {...}}

(``cli``: the stage's command-line JSON, when its result has a ``cli_dict()``;
``timings``: the result's wall-clock fields, ``"stats.solve_time_s": 1.2``, which
are neither in ``result`` nor in ``hash``, so two identical runs give identical
results and keys.)

A result is rebuilt with the ``from_dict`` of the class the registry of
:mod:`rsea_design.results` knows under its ``type`` (nothing named in the file is
imported). Before a cache entry is used, the canonical hash of its ``result`` is
recomputed and compared with its ``hash``: an entry edited by hand (or corrupt,
stale, of an unknown kind) is refused with a warning and the stage re-runs.

>>> import tempfile
>>> from rsea_design.params import load_params
>>> c = ResultCache(tempfile.mkdtemp())
>>> p = load_params("bae2011_rsea")
>>> rec = c.put("actuator", "k1", p)
>>> c.get("actuator", "k1").result == p
True
>>> c.get("actuator", "other") is None
True
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

from ..document import make_record, rebuild, record_problem
from ..diagnostics import warn
from ..errors import InputError
from ..io import atomic_write
from ..limits import MAX_CACHE_ENTRY_BYTES, load_json_file
from ..results import Result


class CacheEntryWarning(UserWarning):
    """A cache entry was refused (edited, corrupt, unknown kind); its stage re-runs."""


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


@dataclasses.dataclass(frozen=True)
class StageRecord:
    """A stage's record (the JSON that results.json and the cache hold) and its result."""

    record: dict
    result: Result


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

    def get(self, stage: str, key: str) -> StageRecord | None:
        """The record for (stage, key) with its result rebuilt, or None when absent/unusable."""
        p = self._path(stage, key)
        if not p.is_file():
            return None
        try:
            rec = load_json_file(p, "a cache entry", MAX_CACHE_ENTRY_BYTES)
        except InputError as err:
            return self._refuse(p, str(err).removeprefix(f"{p}: "))
        if not isinstance(rec, dict) or rec.get("key") != key or rec.get("stage") != stage:
            return self._refuse(p, "its stage or key is not the one asked for")
        problem = record_problem(rec)
        if problem is not None:
            return self._refuse(p, problem)
        try:
            return StageRecord(rec, rebuild(rec))
        except Exception as err:   # whatever a corrupt entry does: refused, the stage re-runs
            return self._refuse(p, f"cannot rebuild its result ({type(err).__name__}: {err})")

    @staticmethod
    def _refuse(p: Path, why: str) -> None:
        warn(f"{p}: cache entry refused, the stage re-runs: {why}", CacheEntryWarning,
                      stacklevel=3)
        return None

    def put(self, stage: str, key: str, result: Result,
            warnings: list[str] | None = None) -> StageRecord:
        """Store a result (and the warnings its stage gave); returns its record."""
        rec = make_record(stage, key, result, warnings)
        atomic_write(self._path(stage, key), json.dumps(rec, indent=1, allow_nan=False))
        return StageRecord(rec, result)

    # ---- steps that write files into the output folder (export, report)

    def get_step(self, name: str, key: str, out_dir: str | Path) -> dict | None:
        """The record of a file-writing step, when its key matches and its files are unchanged."""
        p = self.folder / f"step-{name}.json"
        try:
            rec = load_json_file(p, "a step record", MAX_CACHE_ENTRY_BYTES)
        except InputError:
            return None
        if not isinstance(rec, dict) or rec.get("key") != key:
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
