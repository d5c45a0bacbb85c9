"""Sweeps: a grid over study settings, one independent job per point, run by an executor.

The ``sweep`` section maps dotted key paths to lists of values::

    sweep:
      parameters:
        synthesis.q_filter.margin_db: [10, 15, 20]
        synthesis.q_filter.order: [2, 3]
        bench.worm_mu_true: [0.2, 0.3]

The grid is the Cartesian product, in the order the keys are written (the last
key varies fastest). Each point is the study with those values set, validated
like the study itself, and re-runs the stages whose config it changes and every stage
downstream of them in the stage graph (:func:`rsea_design.study.stages.point_stages`:
``synthesis.*`` re-runs the syntheses, the discrete check and the analyses; ``smc.*``, e.g.
``smc.rig.backlash_rad`` or ``smc.gait.file``, the SMC design and its evaluation), reusing the
results of the stages before (identification, W) from the main run. ``bench.worm_mu_true`` (the bench's true worm friction) and
``bench.current_lag_s`` pin the Monte Carlo's range of that quantity to the point's
value (the other ranges are still sampled).

A point is the job :func:`rsea_design.study.stages.run_point`: plain data in, plain data out, so the
``local`` process pool and a dask cluster give identical results in the same
order. A point whose design is infeasible (e.g. no Q meets the margin) is kept,
with the error message, rather than failing the whole sweep.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
from typing import Any

from ..document import make_record
from ..results import Result, lookup, timing_field

#: bench settings a sweep may vary -> the Monte Carlo range they pin to one value
SWEEP_BENCH_KEYS = {"worm_mu_true": "worm_friction_mu", "current_lag_s": "current_lag_s"}


@dataclasses.dataclass(frozen=True)
class SweepPoint(Result):
    """One grid point: its values, the stage results it produced (JSON), or the error."""

    kind = "sweep_point"
    values: dict[str, Any]
    ok: bool
    error: str
    metrics: dict[str, float]
    results: dict[str, dict[str, Any]]
    #: what the point's stages warned (``Category: message``), collected in the worker
    warnings: tuple[str, ...] = ()
    #: the wall-clock fields of each stage's result (outside the hash, see rsea_design.results)
    timings: dict[str, Any] = timing_field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class SweepResult(Result):
    """All points of a sweep, in grid order."""

    kind = "sweep"
    parameters: tuple[str, ...]
    grid: dict[str, tuple[Any, ...]]
    points: tuple[SweepPoint, ...]
    executor: str
    stages: tuple[str, ...]

    def table(self) -> list[dict[str, Any]]:
        """One row per point: the values, then the metrics (and ``error`` when it failed)."""
        rows = []
        for p in self.points:
            row = dict(p.values)
            row.update(p.metrics)
            if not p.ok:
                row["error"] = p.error
            rows.append(row)
        return rows


def expand(parameters: dict[str, list]) -> list[dict[str, Any]]:
    """The Cartesian product of the parameter lists (last key fastest).

    >>> expand({"a": [1, 2], "b": ["x", "y"]})
    [{'a': 1, 'b': 'x'}, {'a': 1, 'b': 'y'}, {'a': 2, 'b': 'x'}, {'a': 2, 'b': 'y'}]
    """
    keys = list(parameters)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(parameters[k] for k in keys))]


def apply_point(raw: dict, point: dict[str, Any]) -> tuple[dict, dict[str, Any]]:
    """(study mapping with the point's config values set, bench overrides).

    >>> apply_point({"synthesis": {"q_filter": {"order": 2}}},
    ...             {"synthesis.q_filter.order": 3, "bench.worm_mu_true": 0.25})[0]
    {'synthesis': {'q_filter': {'order': 3}}, 'analysis': {'monte_carlo': {'worm_friction_mu': [0.25, 0.25]}}}
    """
    out = copy.deepcopy(raw)
    out.pop("sweep", None)
    bench: dict[str, Any] = {}
    for key, value in point.items():
        parts = key.split(".")
        if parts[0] == "bench":
            bench[parts[1]] = value
            mc = out.setdefault("analysis", {}).setdefault("monte_carlo", {})
            mc[SWEEP_BENCH_KEYS[parts[1]]] = [value, value]
            continue
        cur = out
        for part in parts[:-1]:
            nxt = cur.get(part)
            if not isinstance(nxt, dict):
                nxt = {}
                cur[part] = nxt
            cur = nxt
        cur[parts[-1]] = value
    return out, bench


def point_metrics(results: dict[str, Result]) -> dict[str, float]:
    """Scalar headline numbers of a point, for the sweep table and figure."""
    out: dict[str, float] = {}
    wanted = {
        "margin_db": ("synthesis:margin_db",),
        "margin_at_rad_s": ("synthesis:margin_at_rad_s",),
        "q_bandwidth_rad_s": ("synthesis:q_bandwidth_rad_s",),
        "closed_loop_bandwidth_rad_s": ("synthesis:closed_loop_bandwidth_rad_s",),
        "fraction_stable": ("analysis:fraction_stable",),
        "worst_sine_rms_error_Nm": ("analysis:worst_sine_rms_error_Nm",),
        "worst_walking_rms_error_Nm": ("analysis:worst_walking_rms_error_Nm",),
        "median_walking_rms_error_Nm": ("analysis:walking_rms_error_median_Nm",),
        "phi_swing_rad_s": ("smc:phi_swing",),
        "phi_stance_rad_s": ("smc:phi_stance",),
        "fixed_phi_rad_s": ("smc:fixed.phi",),
        "smc_cost": ("smc:cost",),
        "smc_fixed_cost": ("smc:fixed.cost",),
    }
    for name, refs in wanted.items():
        for ref in refs:
            v = lookup(results, ref)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                out[name] = float(v)
                break
    d = results.get("smc")
    if d is not None:
        # [JMD11] Table 2 in kind: the varying layer's error change against the best fixed one
        for ph in ("swing", "stance"):
            out[f"{ph}_error_change"] = d.rms_error_Nm[ph] / d.fixed.rms_error_Nm[ph] - 1
        out["chatter_max_Nm"] = max(d.chatter_Nm.values())
        out["within_chatter_limit"] = float(out["chatter_max_Nm"] <= d.chatter_limit_Nm)
        out["jmd11_in_kind"] = float(d.phi_swing < d.phi_stance and out["swing_error_change"] <= -0.2
                                     and abs(out["stance_error_change"]) <= 0.1
                                     and bool(out["within_chatter_limit"]))
    return out


def point_records(produced: dict[str, Result]) -> dict[str, dict]:
    """``results`` (the stage records, without their timings) and ``timings`` of a point."""
    results, timings = {}, {}
    for n, r in produced.items():
        rec = make_record(n, "", r)
        timings[n] = rec.pop("timings", {})
        results[n] = rec
    return {"results": results, "timings": timings}
