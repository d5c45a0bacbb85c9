"""Run a study: validate, run the stages in order (cached), write results, header and report.

:func:`run_study` only wires stages together: each stage's adapter
(:mod:`rsea_design.study.stages`) calls that stage's package API with its config
section and the upstream results; nothing is computed here.

Output folder ``DIR``:

- ``DIR/results.json``: ``{"format": "rsea-design-results/1", "study", "description",
  "provenance", "config", "stages"}`` (and ``"exported"``: the names of the files the
  export wrote, or ``"export_refused"`` when it refused the design); ``stages`` maps a stage name (``identify.friction``, ``synthesis``, ...,
  ``export``) to its record ``{"stage", "key", "type", "kind", "hash", "warnings",
  "result", "timings"}``: ``result`` is the stage result's ``to_dict()`` less its wall-clock
  fields (those are in ``timings``, outside ``hash``), ``type`` the ``module:Class`` looked up
  in the registry of result kinds to rebuild it, ``warnings`` what the stage warned, and ``cli``
  (when the result has a ``cli_dict()``) the stage's command-line JSON, e.g. the keys
  of ``rsea-design synthesize --json``. A compact-RSEA study with a synthesis or a
  Monte Carlo also has ``plant`` (:class:`rsea_design.analysis.WormPlant`: the worm
  friction mu of the verification plant, identified from ``identify.inertia`` when the
  study has it, its source and the worm-friction range) and ``discrete_check`` (the
  synthesized loop's largest |z| at that mu and over the range); ``provenance`` holds ``toolkit_version``,
  ``config_hash`` (of the validated config with every input path replaced by
  its file's SHA-256, so it does not depend on where the files live),
  ``study_file``, ``inputs`` (file -> SHA-256) and ``python``; ``warnings`` lists what a
  user must look at (``"<stage>: <warning>"``: an unstable sampled loop, a Monte Carlo
  below 100 % stable, a saturated motor, a margin short of its target, an optimizer at a
  bound, FRFs without a pointwise check, a refused export), also printed on stderr.

  One path rule: a relative path is relative to the file that names it. The study's
  paths are relative to the study file; the paths results.json stores (``config``,
  ``provenance.inputs``, ``provenance.study_file``) are relative to results.json's own
  folder (a shipped file: ``<rsea-design>/...``), so the output folder can be read from
  any working directory.
- ``DIR/figures/*.png``, ``*.svg`` and ``DIR/report.html``: see :mod:`rsea_design.report`.
- the firmware header named in the ``export`` section, when the study has one.
- ``DIR/.cache/``: stage records keyed by the hash of their inputs (see :mod:`.cache`);
  the export and the report are keyed too (by the hash of ``results.json`` and of the
  toolkit's source) and are redone only when either changed or a file they wrote is gone.

Nothing is written when the config does not validate.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any, Callable

from .. import __version__
from .. import progress as _progress
from ..document import RESULTS_FORMAT, load_results, make_record, rebuild, stored_path
from ..diagnostics import collect
from ..errors import ExportError, RseaError
from ..atomic import atomic_write, check_outputs
from ..report import build_report, report_outputs
from ..report.verdict import RankedWarning, study_verdict
from ..results import Result
from .cache import ResultCache, StageRecord, file_hash
from .schema import StudyConfig, canonical_hash, load_study, validate_study
from .graph import StageEnv
from .stages import REGISTRY, executor_of, run_export


@dataclasses.dataclass
class StudyRun:
    """What a run did and wrote, and its verdict (:func:`rsea_design.report.verdict.study_verdict`).

    ``verdict``: "ready to flash", "flash with care" or "do not flash"; ``reasons``: the checks
    that set it; ``warnings``: every stage's warnings, ranked (those that change the verdict
    first, those about discarded candidates last); ``results.json`` holds the same under
    ``verdict``.
    """

    out_dir: Path
    results_path: Path
    report_path: Path | None
    figures: list[Path]
    ran: list[str]
    cached: list[str]
    exported: list[Path]
    results: dict[str, Result]
    seconds: dict[str, float]
    verdict: str = ""
    reasons: tuple[str, ...] = ()
    warnings: tuple[RankedWarning, ...] = ()


class Progress:
    """Stage progress of a run, through :mod:`rsea_design.progress` (the hook every step shares).

    ``quiet``: nothing; ``enabled=True``: plain lines (``--progress``); ``enabled=False``:
    nothing; default: the hook's mode (``"auto"``: tqdm bars on a terminal or in a notebook
    when tqdm is installed, plain lines otherwise, e.g. in a CI log).
    """

    def __init__(self, enabled: bool | None = None, quiet: bool = False, stream=None):
        self.stream = stream
        if quiet or enabled is False:
            self.mode = "off"
        elif enabled:
            self.mode = "lines"
        else:
            self.mode = _progress.mode()
        self.enabled = self.mode != "off"

    def using(self):
        """The block in which every step's progress follows this run's mode."""
        return _progress.using(self.mode, self.stream)

    def line(self, text: str) -> None:
        """Print one line (when enabled)."""
        with self.using():
            _progress.line(f"rsea-design run: {text}")

    def jobs(self, label: str) -> Callable[[int, int], None] | None:
        """A ``progress(done, total)`` callback for :func:`run_jobs` (None when disabled)."""
        if not self.enabled:
            return None
        state: dict[str, Any] = {}

        def cb(done: int, total: int) -> None:
            if "task" not in state:
                with self.using():
                    state["task"] = _progress.task(f"    {label}", total=total, unit="job")
            t = state["task"]
            t.jobs_callback()(done, total)
            if done >= total:
                t.close()
        return cb


#: package folders that cannot change a stage's result (they only draw, write C or parse args)
_NOT_STAGE_CODE = ("report", "export", "cli")


def code_hash(exclude: tuple[str, ...] = ()) -> str:
    """SHA-256 of the toolkit's source (``*.py`` and templates), without the top-level package
    folders in ``exclude``. The whole source keys the export and report steps; the source
    without report/export/cli keys every stage, so that a changed model or simulation never
    serves a stale cached result (the version string alone does not change between commits)."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for f in sorted(root.rglob("*")):
        rel = f.relative_to(root)
        if len(rel.parts) > 1 and rel.parts[0] in exclude:
            continue
        if f.is_file() and (f.suffix in (".py", ".j2") or "templates" in f.parts) \
                and "__pycache__" not in f.parts:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def _input_path(data: str, file_hashes: dict[str, str]) -> str | None:
    """The SHA-256 of ``data`` when it is an input path, or a folder holding input files (the
    folder of a friction map: the hash of its input files' names and hashes); else None."""
    if data in file_hashes:
        return file_hashes[data]
    if len(data) < 4096 and os.path.isabs(data) and os.path.isdir(data):
        base = Path(data)
        inside = sorted((str(Path(f).relative_to(base)), h) for f, h in file_hashes.items()
                        if Path(f).is_relative_to(base) and Path(f) != base)
        if inside:
            file_hashes[data] = canonical_hash(inside)
            return file_hashes[data]
    return None


def _portable(data: Any, file_hashes: dict[str, str]) -> Any:
    """``data`` with every input path replaced by ``sha256:<its hash>``."""
    if isinstance(data, dict):
        return {k: _portable(v, file_hashes) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_portable(v, file_hashes) for v in data]
    if isinstance(data, str):
        h = _input_path(data, file_hashes)
        if h is not None:
            return f"sha256:{h}"
    return data


#: warning categories that go into results.json's ``warnings`` and onto stderr
_USER_WARNINGS = ("DesignWarning", "PlantWarning", "WeightFitWarning", "InertiaFitWarning")


def _user_warnings(records: dict[str, dict]) -> list[str]:
    out = []
    for name, rec in records.items():
        for w in rec.get("warnings") or []:
            if str(w).split(":", 1)[0] in _USER_WARNINGS:
                out.append(f"{name}: {w}")
    return out


def run_study(path: "str | Path | StudyConfig", out_dir: str | Path, force: bool = False,
              quiet: bool = False, progress: bool | None = None,
              cache_dir: str | Path | None = None, stages=None) -> StudyRun:
    """Run the study ``path`` into ``out_dir``.

    Parameters
    ----------
    path : str, Path or StudyConfig
        The study YAML (validated before anything runs or is written), or a config made in
        memory: a :class:`StudyConfig` from :func:`~rsea_design.study.schema.validate_study`
        (its relative paths resolved against the ``base_dir`` given there), re-validated here.
    out_dir : str or Path
        Output folder (created).
    force : bool
        Recompute every stage, ignoring the cache.
    quiet : bool
        No progress output.
    progress : bool, optional
        Force plain progress lines on (True, ``--progress``) or progress off (False); default:
        the mode of :mod:`rsea_design.progress` (tqdm bars on a terminal or in a notebook when
        tqdm is installed, plain lines otherwise, e.g. in a CI log).
    cache_dir : str or Path, optional
        Cache folder; default ``out_dir/.cache``.
    stages : Registry, optional
        The stage registry (default :data:`rsea_design.study.stages.REGISTRY`).

    Returns
    -------
    StudyRun
        Paths written, which stages ran and which came from the cache.

    Raises
    ------
    ConfigError
        The study does not validate (nothing written).
    OutputError
        Something the run would write is one of its inputs, a link, or outside ``out_dir``
        (:func:`rsea_design.atomic.check_outputs`; nothing written).
    RseaError
        A stage failed on its input (the message names the stage).
    """
    prog = Progress(progress, quiet)
    with prog.using():      # every step of the run (Monte Carlo, report, ...) in the run's mode
        return _run_study(path if isinstance(path, StudyConfig) else Path(path), Path(out_dir),
                          force, quiet, prog, cache_dir, stages)


def _config(path: "Path | StudyConfig", out_dir: Path, cache_dir) -> tuple[StudyConfig, Path, bool]:
    """(validated config, the study file, in memory?): nothing is written before this."""
    if isinstance(path, StudyConfig):
        base = Path(path.smc_base_dir).resolve()
        name = f"<in-memory study '{path.name or 'study'}'>"
        # the dependency checks and path resolution of a file, on what the caller set
        cfg = validate_study(path.model_dump(mode="json", exclude_unset=True), name, base)
        return cfg, base / f"{cfg.name}.yaml", True       # names the study in messages
    check_outputs(_outputs(None, out_dir, cache_dir), [path], root=out_dir, flag="--out")
    return load_study(path), Path(path), False


@dataclasses.dataclass
class _Ran:
    """What the stage loop did."""

    records: dict[str, StageRecord] = dataclasses.field(default_factory=dict)
    ran: list[str] = dataclasses.field(default_factory=list)
    cached: list[str] = dataclasses.field(default_factory=list)
    seconds: dict[str, float] = dataclasses.field(default_factory=dict)


def _run_stages(registry, cfg: StudyConfig, path: Path, file_hashes: dict[str, str],
                cache: ResultCache, force: bool, quiet: bool, prog: Progress) -> _Ran:
    """Each active stage from the cache when its key matches, else run; in order."""
    active = registry.active(cfg)
    env = StageEnv(path.resolve(), executor=executor_of(cfg), progress=prog)
    stage_code = code_hash(exclude=_NOT_STAGE_CODE)
    out = _Ran()
    for i, s in enumerate(active, 1):
        upstream = registry.upstream_of(s, active)
        key = canonical_hash({
            "stage": s.name,
            "config": _portable(s.config_data(cfg), file_hashes),
            "upstream": {n: out.records[n].record["hash"] for n in upstream},
            "inputs": sorted(file_hashes[f] for f in s.inputs(cfg)),
            "toolkit_version": __version__,
            "code": stage_code,
        })
        with collect() as refused_entry:
            rec = None if force else cache.get(s.name, key)
        notes = [str(d) for d in refused_entry]
        for n in notes:
            if not quiet:
                print(f"rsea-design run: warning: {n}", file=sys.stderr, flush=True)
        label = f"[{i}/{len(active)}] {s.name}"
        if rec is not None:
            out.cached.append(s.name)
            prog.line(f"{label} (cached)")
        else:
            prog.line(f"{label} ...")
            t0 = time.perf_counter()
            with collect() as caught:       # this thread's warnings only
                result = s.call(cfg, {n: out.records[n].result for n in upstream}, env)
            if not isinstance(result, Result):
                raise TypeError(f"stage {s.name} returned {type(result).__name__}, expected a Result")
            out.seconds[s.name] = time.perf_counter() - t0
            notes += [m for m in dict.fromkeys(str(d) for d in caught) if m not in notes]
            rec = cache.put(s.name, key, result, warnings=notes)
            for n in notes:
                prog.line(f"    warning: {n}")
            out.ran.append(s.name)
            prog.line(f"{label} done in {out.seconds[s.name]:.1f} s")
        out.records[s.name] = rec
    return out


def _export(cfg: StudyConfig, doc: dict, results: dict[str, Result], results_path: Path,
            out: Path, cache: ResultCache, code: str, force: bool, prog: Progress) -> tuple[list[Path], str | None]:
    """The export step (cached by what the run computed): (files written, refusal or None);
    ``doc`` and ``results`` get its record."""
    # keyed by what the run computed (results.json less the timings), so that two identical
    # runs give the same export record
    computed = {**doc, "stages": {n: {k: v for k, v in r.items() if k != "timings"}
                                  for n, r in doc["stages"].items()}}
    key = canonical_hash({"results": canonical_hash(computed), "export": doc["config"]["export"],
                          "code": code, "force": False})
    step = None if force else cache.get_step("export", key, out)
    if step is not None and step.get("refused") is not None:
        step = None     # a refusal is never replayed: it may depend on a file since changed
    if step is not None:
        prog.line("export (cached)")
    else:
        prog.line("export ...")
        try:
            rep, extra = run_export(cfg, results_path, out, results)
        except RseaError as err:
            step = {"refused": f"{type(err).__name__}: {err}", "files": [], "record": None}
        else:
            files = [Path(f) for f in rep.files] + extra
            # the record names the files inside the output folder (not where it is)
            named = dataclasses.replace(rep, files=tuple(Path(f).name for f in rep.files))
            step = {"refused": None, "files": [p.name for p in files],
                    "record": make_record("export", key, named)}
        cache.put_step("export", key, out, step)
    if step["refused"] is not None:
        doc["export_refused"] = step["refused"]
        doc["warnings"].append(f"export: refused, no header written: {step['refused']}")
        return [], step["refused"]
    exported = [out / n for n in step["files"]]
    doc["exported"] = list(step["files"])
    doc["stages"]["export"] = step["record"]
    results["export"] = rebuild(step["record"])
    for p in exported:
        prog.line(f"wrote {p}")
    return exported, None


def _report(out: Path, results_path: Path, exported: list[Path], cache: ResultCache, code: str,
            force: bool, prog: Progress) -> tuple[Path, list[Path]]:
    """The report step (cached by the hash of results.json and of the toolkit)."""
    key = canonical_hash({"results": file_hash(results_path), "code": code})
    step = None if force else cache.get_step("report", key, out)
    if step is not None:
        prog.line(f"report (cached): {out / 'report.html'}")
        return out / "report.html", [out / "figures" / n for n in step["figures"]]
    rep = build_report(out, exported=exported)
    cache.put_step("report", key, out,
                   {"files": ["report.html"] + [f"figures/{p.name}" for p in rep.figures],
                    "figures": [p.name for p in rep.figures]})
    prog.line(f"wrote {rep.html_path} ({len(rep.figures)} figure files)")
    return rep.html_path, rep.figures


def _run_study(path: "Path | StudyConfig", out_dir: Path, force: bool, quiet: bool, prog: Progress,
               cache_dir, stages) -> StudyRun:
    out = Path(out_dir)
    cfg, path, in_memory = _config(path, out, cache_dir)
    registry = REGISTRY if stages is None else stages
    file_hashes: dict[str, str] = {}      # the input files, hashed once
    for s in registry.active(cfg):
        for f in s.inputs(cfg):
            if f not in file_hashes:
                file_hashes[f] = file_hash(f)
    inputs = dict(file_hashes)   # provenance: the files the stages read
    # the one output rule, before any stage runs: nothing the run writes is an input or a
    # link, and figures/ and .cache/ are folders the run creates itself
    check_outputs(_outputs(cfg, out, cache_dir), [*([] if in_memory else [path]), *inputs],
                  root=out, flag="--out")
    cache = ResultCache(Path(cache_dir) if cache_dir is not None else out / ".cache")
    run = _run_stages(registry, cfg, path, file_hashes, cache, force, quiet, prog)
    results: dict[str, Result] = {n: r.result for n, r in run.records.items()}

    config_dump = cfg.model_dump(mode="json")
    doc = {
        "format": RESULTS_FORMAT,
        "study": cfg.name,
        "description": cfg.description,
        "provenance": {
            "toolkit_version": __version__,
            "config_hash": canonical_hash(_portable(config_dump, file_hashes)),
            "study_file": None if in_memory else stored_path(str(path), out),
            "inputs": {stored_path(f, out): h for f, h in sorted(inputs.items())},
            "python": platform.python_version(),
        },
        "config": _portable_paths(config_dump, file_hashes, out),
        "stages": {n: r.record for n, r in run.records.items()},
        "warnings": _user_warnings({n: r.record for n, r in run.records.items()}),
    }
    results_path = out / "results.json"
    atomic_write(results_path, json.dumps(doc, indent=1, allow_nan=False), root=out)
    prog.line(f"wrote {results_path}")

    code = code_hash()
    exported, refused = ([], None) if cfg.export is None else \
        _export(cfg, doc, results, results_path, out, cache, code, force, prog)
    verdict = study_verdict(doc, results)
    doc["verdict"] = verdict.to_dict()
    atomic_write(results_path, json.dumps(doc, indent=1, allow_nan=False), root=out)

    if not quiet:
        for w in doc["warnings"]:
            print(f"rsea-design run: warning: {w}", file=sys.stderr, flush=True)
    report_path, figures = None, []
    if cfg.report is not None:
        report_path, figures = _report(out, results_path, exported, cache, code, force, prog)
    if refused is not None:
        wrote = f"{results_path}" + (f" and {report_path}" if report_path else "")
        raise ExportError(f"{verdict.verdict}: export refused the design, no header written ({wrote} are written "
                          f"and show the design): {refused}")
    return StudyRun(out_dir=out, results_path=results_path, report_path=report_path,
                    figures=figures, ran=run.ran, cached=run.cached, exported=exported,
                    results=results, seconds=run.seconds, verdict=verdict.verdict,
                    reasons=verdict.reasons, warnings=verdict.warnings)


def _outputs(cfg: StudyConfig | None, out: Path, cache_dir) -> list[Path]:
    """What a run writes into ``out`` (``cfg`` None: what every run writes)."""
    out = Path(out)
    paths = [out / "results.json", *report_outputs(out), out / "params_identified.yaml"]
    if cache_dir is None:
        paths.append(out / ".cache")
    sec = cfg.export if cfg is not None else None
    if sec is not None:
        paths.append(out / sec.header)
        if sec.source:
            paths += [out / sec.source, (out / sec.source).with_suffix(".h")]
    return paths


def _portable_paths(data: Any, file_hashes: dict[str, str], base: Path) -> Any:
    """The config with input paths written relative to the study file (for results.json)."""
    if isinstance(data, dict):
        return {k: _portable_paths(v, file_hashes, base) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_portable_paths(v, file_hashes, base) for v in data]
    if isinstance(data, str) and _input_path(data, file_hashes) is not None:
        return stored_path(data, base)
    return data


__all__ = ["run_study", "load_results", "StudyRun", "Progress", "RESULTS_FORMAT", "make_record"]
