"""The stage graph, read from the stage functions' signatures.

A stage is a function whose parameters are its inputs::

    @REGISTRY.stage("analysis", section="analysis", config={"sec": "analysis"})
    def run_analysis(sec: AnalysisSection, actuator: CrseaParams, synthesis: TorqueController,
                     plant: WormPlant | None = None, *, env: StageEnv) -> MonteCarloReport: ...

- a parameter named in ``config`` gets the study's value at that dotted key path (None when the
  study leaves it out); the values are the stage's part of its cache key;
- every other parameter is the result of the stage of that name (``identify_frf``: the stage
  ``identify.frf``), declared before it: without a default it is required (a study that has
  the stage's section but not that stage is refused at validation), with ``= None`` it is
  used when the study has it;
- the keyword ``env`` (a :class:`StageEnv`) gives the study file, the executor and progress.

From these the registry derives the dependency graph (which stages a stage reads), the
schema's dependency checks, the cache key's parts (config values, upstream results, the input
files named in the config values) and what a sweep point re-runs (the stages whose config a
point changes, and every stage downstream of them). A stage with a ``section`` runs when the
study has that section (and ``when``, a named predicate, holds); a stage without one runs when
``when`` holds and every stage it requires runs.
"""

from __future__ import annotations

import dataclasses
import inspect
import os
import typing
from pathlib import Path
from typing import Any, Callable

from pydantic import BaseModel

from ..errors import ConfigError
from ..results import Result


@dataclasses.dataclass(frozen=True)
class StageEnv:
    """What a stage gets besides its config and upstream results."""

    study_path: Path
    executor: dict[str, Any] = dataclasses.field(default_factory=dict)
    progress: Any = None
    #: sweep-point settings: ``bench`` overrides, ``inner_executor`` (Monte Carlo in-process)
    overrides: dict[str, Any] = dataclasses.field(default_factory=dict)
    #: a stage declared ``reads_all`` (the sweep, which re-runs the stages before it): the
    #: validated study and every result before it
    cfg: Any = None
    results: dict[str, Result] = dataclasses.field(default_factory=dict)

    def run_jobs_kwargs(self) -> dict[str, Any]:
        """``run_jobs`` keyword arguments for jobs inside a stage (Monte Carlo samples); inside a
        sweep point (already one job of the sweep's executor) they run in-process."""
        if self.overrides.get("inner_executor"):
            return {"executor": "local", "max_workers": 1}
        return dict(self.executor)

    def jobs_progress(self, label: str):
        """A ``progress(done, total)`` callback for run_jobs (None when quiet)."""
        return self.progress.jobs(label) if self.progress is not None else None


def config_value(cfg: Any, path: str) -> Any:
    """The study's value at the dotted key path (None when a level is left out)."""
    cur = cfg
    for part in path.split("."):
        if cur is None:
            return None
        cur = cur.get(part) if isinstance(cur, dict) else getattr(cur, part, None)
    return cur


def _jsonable(v: Any) -> Any:
    if isinstance(v, BaseModel):
        return v.model_dump(mode="json")
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    return v


def _paths_in(data: Any, out: list[str]) -> None:
    """The existing absolute file paths among the strings of ``data`` (a folder: its files)."""
    if isinstance(data, dict):
        for v in data.values():
            _paths_in(v, out)
    elif isinstance(data, list):
        for v in data:
            _paths_in(v, out)
    elif isinstance(data, str) and len(data) < 4096 and os.path.isabs(data):
        p = Path(data)
        if p.is_file():
            out.append(str(p))
        elif p.is_dir():
            out.extend(sorted(str(f) for f in p.iterdir() if f.is_file()))


def _overlaps(a: str, b: str) -> bool:
    return a == b or a.startswith(b + ".") or b.startswith(a + ".")


@dataclasses.dataclass(frozen=True)
class Stage:
    """One stage: its function and what the registry read from its signature."""

    name: str
    fn: Callable[..., Result]
    section: str | None
    #: (parameter, dotted config path)
    config: tuple[tuple[str, str], ...]
    #: (parameter, upstream stage, required)
    upstream: tuple[tuple[str, str, bool], ...]
    when: Callable[[Any], bool] | None = None
    #: input files the config values do not name as paths (a shipped parameter set's file)
    files: Callable[[Any], list[str]] | None = None
    #: named checks of the validated study, each returning an error message or None
    checks: tuple[Callable[[Any], str | None], ...] = ()
    takes_env: bool = False
    #: reads every result before it (``env.results``) and the study (``env.cfg``): the sweep
    reads_all: bool = False
    #: config its key holds besides its own (the sweep: that of the stages its points re-run)
    key_extra: Callable[[Any], dict] | None = None

    @property
    def needs(self) -> tuple[str, ...]:
        """Every upstream stage it reads (required or not)."""
        return tuple(s for _, s, _ in self.upstream)

    @property
    def requires(self) -> tuple[str, ...]:
        return tuple(s for _, s, req in self.upstream if req)

    def config_data(self, cfg) -> dict[str, Any]:
        """The stage's config values (JSON), its part of the cache key."""
        out = {path: _jsonable(config_value(cfg, path)) for _, path in self.config}
        if self.key_extra is not None:
            out["+"] = self.key_extra(cfg)
        return out

    def inputs(self, cfg) -> list[str]:
        """The files the stage reads: the paths its config values name, and ``files``."""
        out: list[str] = []
        _paths_in(list(self.config_data(cfg).values()), out)
        if self.files is not None:
            out.extend(self.files(cfg))
        return list(dict.fromkeys(out))

    def call(self, cfg, results: dict[str, Result], env: StageEnv) -> Result:
        """Run the stage on the study and the results before it."""
        kw: dict[str, Any] = {p: config_value(cfg, path) for p, path in self.config}
        for p, s, req in self.upstream:
            if s in results:
                kw[p] = results[s]
            elif req:
                raise ConfigError(f"{env.study_path}: stage '{self.name}' needs the result of "
                                  f"'{s}', which the study leaves out")
        if self.reads_all:
            env = dataclasses.replace(env, cfg=cfg, results=dict(results))
        if self.takes_env:
            kw["env"] = env
        return self.fn(**kw)

    def return_types(self) -> tuple[type, ...]:
        """The result classes its signature declares (resolved on demand, for checks)."""
        hint = typing.get_type_hints(self.fn).get("return")
        args = typing.get_args(hint)
        return tuple(a for a in (args or (hint,)) if isinstance(a, type))


class Registry:
    """The stages of a study, in the order they are declared (each after what it reads)."""

    def __init__(self):
        self.stages: list[Stage] = []

    def __iter__(self):
        return iter(self.stages)

    def __getitem__(self, name: str) -> Stage:
        for s in self.stages:
            if s.name == name:
                return s
        raise KeyError(name)

    def stage(self, name: str, *, section: str | None = None, config: dict[str, str] | None = None,
              when=None, files=None, checks=(), reads_all: bool = False, key_extra=None):
        """Declare the decorated function as the stage ``name`` (see the module docstring)."""
        def deco(fn):
            known = {s.name.replace(".", "_"): s.name for s in self.stages}
            cfg_params = dict(config or {})
            upstream, takes_env = [], False
            for p in inspect.signature(fn).parameters.values():
                if p.name == "env" and p.kind is p.KEYWORD_ONLY:
                    takes_env = True
                elif p.name in cfg_params:
                    continue
                elif p.name in known:
                    upstream.append((p.name, known[p.name], p.default is p.empty))
                else:
                    raise TypeError(f"stage {name}: parameter '{p.name}' is neither a config key "
                                    f"nor an earlier stage ({', '.join(known.values())})")
            self.stages.append(Stage(name, fn, section, tuple(cfg_params.items()), tuple(upstream),
                                     when, files, tuple(checks), takes_env, reads_all, key_extra))
            return fn
        return deco

    def active(self, cfg) -> list[Stage]:
        """The stages the study runs, in order."""
        out: list[Stage] = []
        names: set[str] = set()
        for s in self.stages:
            if s.section is not None:
                on = config_value(cfg, s.section) is not None and (s.when is None or s.when(cfg))
            else:
                on = (s.when is None or s.when(cfg)) and all(r in names for r in s.requires)
            if on:
                out.append(s)
                names.add(s.name)
        return out

    def problems(self, cfg) -> list[str]:
        """What the study lacks for the stages it has (the schema's dependency checks)."""
        if not self.stages:
            raise RuntimeError("the stage registry is empty: rsea_design.study.stages declares "
                               "the stages (the study package imports it)")
        active = self.active(cfg)
        names = {s.name for s in active}
        out = []
        for s in active:
            for r in s.requires:
                if r not in names:
                    sec = self[r].section
                    what = f"the '{sec}' section" if sec else f"the '{r}' stage's result"
                    out.append(f"{s.name}: needs {what}, which the study leaves out")
            out.extend(m for c in s.checks if (m := c(cfg)) is not None)
        return out

    def upstream_of(self, s: Stage, active: list[Stage]) -> list[str]:
        """The active stages ``s`` reads (every one before it when it ``reads_all``)."""
        names = [a.name for a in active]
        if s.reads_all:
            return names[:names.index(s.name)]
        return [n for n in s.needs if n in names]

    def downstream(self, changed: set[str], active: list[Stage]) -> list[str]:
        """The active stages that re-run when the stages ``changed`` do, in order."""
        out: list[str] = []
        for s in active:
            if s.name in changed or any(n in out for n in s.needs):
                out.append(s.name)
        return out

    def reruns(self, keys, active: list[Stage]) -> list[str]:
        """The active stages a sweep point re-runs when it sets the config ``keys``: those whose
        config it changes and every stage downstream of them, in order."""
        hit = {s.name for s in active if any(_overlaps(k, path) for k in keys for _, path in s.config)}
        return self.downstream(hit, active)


#: the stages of a study, in the order :mod:`rsea_design.study.stages` declares them
REGISTRY = Registry()
