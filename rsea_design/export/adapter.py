"""The export stage's input: the design built from typed results, or read from a document.

:func:`design_from_results` builds a :class:`~rsea_design.controller.TorqueLoopDesign` or a
:class:`~rsea_design.controller.SlidingModeDesign` from typed stage results (``synthesis``: a
TorqueController, ``smc``: an SmcDesign, ``plant``, ``discrete_check``, ``actuator``,
``identify.*``); a study passes its results in memory. :func:`load_design` reads one
document of the kind it declares (:data:`DOCUMENT_KINDS`, one shape each) into those results:

- ``"format": "rsea-design-results/1"``: a study's ``results.json`` (or its folder), its stage
  records rebuilt through the registry of result kinds;
- ``"kind": "torque_controller"``: ``synthesize --out``, a TorqueController with the ``plant``
  and ``discrete_check`` its sampled loop was checked on;
- ``"kind": "synthesize"``: ``synthesize --json``, read for its keys of :class:`TorqueInputs`
  and ``plant``, ``discrete_check``;
- ``"kind": "smc_design"``: an SmcDesign.

Every firmware number is the result's own; the parameter set is the one the results record
(the export never looks for a file). Checked here: consistency (Q(z) sections against Q(z),
the discrete PID against the continuous one) and the robust-stability margin, recomputed
from Q(s) and W(s) (:mod:`.bounds`); the sampled loop and the bounds by
:func:`~rsea_design.export.check_design`. Malformed results raise
:class:`~rsea_design.errors.InputError` naming the file and the key; results without what
the firmware needs :class:`~rsea_design.errors.ExportError` saying what to re-run.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Mapping

from .. import __version__
from ..analysis.discrete import DiscreteCheck
from ..analysis.plant import WormPlant
from ..controller.design import (DESIGN_TYPES, ControllerDesign, SlidingModeDesign,
                                 TorqueLoopDesign)
from ..controller.sos import firmware_sos
from ..document import RESULTS_FORMAT, results_path
from ..errors import ExportError, InputError
from ..limits import MAX_RESULTS_BYTES, load_json_file
from ..params import CrseaParams, RseaParams, load_params
from ..results import Result, merge_timings, result_class
from ..smc.design import SmcDesign
from ..synthesis.closed_loop import PidGains
from ..synthesis.qfilter import DiscreteController, TorqueController
from ..units import field_unit
from .bounds import check_number, verified_margin
from .sos import check_sos

#: the SMC stage's metrics: stored numbers that must be finite (a NaN means the optimization
#: never measured the design, e.g. a skip longer than the walk)
SMC_METRICS = ("rms_error_Nm", "chatter_Nm", "input_chatter_Nm")
#: the document kinds :func:`load_design` reads (the declared ``format`` of a results.json,
#: else the declared ``kind``), and what writes each
DOCUMENT_KINDS = {RESULTS_FORMAT: "a study's results.json (rsea-design run)",
                  "torque_controller": "rsea-design synthesize --out",
                  "synthesize": "rsea-design synthesize --json",
                  "smc_design": "an SmcDesign (rsea-design smc --json)"}


def _read(source: str | Path | Mapping) -> tuple[dict, str]:
    if isinstance(source, Mapping):
        return dict(source), "<results>"
    p = results_path(source)
    if not p.is_file():
        raise InputError(f"{p}: no such file; expected a study results.json, the JSON of "
                         "rsea-design synthesize --json / --out or of rsea-design smc --json")
    doc = load_json_file(p, "a results file", MAX_RESULTS_BYTES, error=InputError)
    if not isinstance(doc, dict):
        raise InputError(f"{p}: expected a JSON object, found {type(doc).__name__}")
    return doc, str(p)


def document_kind(doc: Mapping, name: str) -> str:
    """The kind a document declares (its ``format``, else its ``kind``: a key of
    :data:`DOCUMENT_KINDS`); InputError naming what was found and what is expected."""
    expected = ("expected a study results.json ('format': " + repr(RESULTS_FORMAT) + ") or a "
                "document declaring its 'kind': " + ", ".join(
                    f"{k!r} ({v})" for k, v in DOCUMENT_KINDS.items() if k != RESULTS_FORMAT))
    if "format" in doc or "stages" in doc:
        if doc.get("format") != RESULTS_FORMAT:
            raise InputError(f"{name}: 'format': found {doc.get('format')!r:.60}, expected "
                             f"{RESULTS_FORMAT!r} (a results.json written by `rsea-design run`)")
        return RESULTS_FORMAT
    kind = doc.get("kind")
    if kind is None:
        raise InputError(f"{name}: holds no design to export: declares no document kind (no "
                         f"'format' or 'kind' key); {expected}; found top-level keys: "
                         f"{', '.join(sorted(map(str, doc)))[:300]}")
    if kind not in DOCUMENT_KINDS or kind == RESULTS_FORMAT:
        raise InputError(f"{name}: 'kind': found {kind!r:.60}; {expected}")
    return kind


def _decode(cls, data: Any, where: str, timings: Any = None):
    """``cls.from_dict(data)`` (with a stage record's ``timings`` merged back when given);
    InputError naming ``where`` when the data is not such a result."""
    try:
        return cls.from_dict(data if timings is None else merge_timings(cls, dict(data), timings))
    except (LookupError, AttributeError, TypeError, ValueError, RecursionError,
            ArithmeticError) as err:
        raise InputError(f"{where}: not a {cls.__name__} "
                         f"({' '.join(str(err).split())[:300]})") from None


def _record(doc: Mapping, stage: str, expected: tuple[type, ...], name: str):
    """The result of stage record ``stage`` (None when absent), rebuilt via the registry."""
    stages = doc.get("stages")
    if not isinstance(stages, Mapping):
        raise InputError(f"{name}: 'stages': found {type(stages).__name__}, expected the JSON "
                         "object of stage records")
    rec = stages.get(stage)
    if rec is None:
        return None
    where = f"{name}: stages.{stage}"
    if not isinstance(rec, Mapping) or not isinstance(rec.get("result"), Mapping):
        raise InputError(f"{where}: expected a stage record with a 'result' object")
    try:
        cls = result_class(rec.get("type"), rec.get("kind"))
    except LookupError as err:
        raise InputError(f"{where}.type: {err}") from None
    if not any(issubclass(cls, e) for e in expected):
        raise InputError(f"{where}.type: found {cls.__name__}, expected "
                         f"{' or '.join(e.__name__ for e in expected)}")
    return _decode(cls, rec["result"], f"{where}.result", timings=rec.get("timings", {}))


@dataclasses.dataclass(frozen=True)
class TfData(Result):
    """A transfer function's ``{num, den}`` (descending powers of s) in synthesize's JSON."""

    num: tuple[float, ...]
    den: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class TorqueInputs(Result):
    """What the torque-loop export reads: of a TorqueController (:meth:`of`), or the keys of
    these names of ``synthesize --json`` (:meth:`from_document`; its other keys are views)."""

    firmware: DiscreteController
    Q: TfData
    pid: PidGains
    margin_db: float
    margin_target_db: float
    weight: TfData | None = None
    margin_w_db: float = math.nan
    params: CrseaParams | RseaParams | None = None

    @classmethod
    def of(cls, tc: TorqueController) -> "TorqueInputs":
        w = TfData(tuple(tc.weight_num), tuple(tc.weight_den)) if tc.weight_num else None
        return cls(tc.discrete, TfData(tuple(tc.q_num), tuple(tc.q_den)), tc.pid, tc.margin_db,
                   tc.margin_target_db, w, tc.verification.margin_w_db, tc.params)

    @classmethod
    def from_document(cls, doc: Mapping, name: str) -> "TorqueInputs":
        keys = {f.name for f in dataclasses.fields(cls)}
        return _decode(cls, {k: v for k, v in doc.items() if k in keys}, name)


def _staged(doc: dict, name: str) -> dict[str, Any]:
    """The typed results of a results.json that the export reads (absent stages left out)."""
    out = {}
    for stage, expected in (("synthesis", (TorqueController,)), ("smc", (SmcDesign,)),
                            ("plant", (WormPlant,)), ("actuator", (CrseaParams, RseaParams)),
                            ("discrete_check", (DiscreteCheck,))):
        res = _record(doc, stage, expected, name)
        if res is not None:
            out[stage] = res
    # the identify stages give the header's provenance comments and the cRSEA's identified
    # friction: their numbers only, each checked where it is used (a hand-edited record too)
    for stage in _IDENTIFIED:
        rec = doc["stages"].get(stage) if stage != "plant" else None
        if isinstance(rec, Mapping) and isinstance(rec.get("result"), Mapping):
            out[stage] = SimpleNamespace(**{str(k): v for k, v in rec["result"].items()})
    return out


def _bare(doc: Mapping, name: str, kind: str) -> dict[str, Any]:
    """The typed results of a document of ``kind`` other than a results.json (synthesize's
    carry the ``plant`` and ``discrete_check`` its loop was checked on)."""
    body = {k: v for k, v in doc.items() if k != "kind"}
    if kind == "smc_design":
        return {"smc": _decode(SmcDesign, body, name)}
    out = {k: _decode(cls, body[k], f"{name}: {k}") for k, cls in
           (("plant", WormPlant), ("discrete_check", DiscreteCheck)) if body.get(k) is not None}
    ctl = {k: v for k, v in body.items() if k not in ("plant", "discrete_check")}
    out["synthesis"] = (TorqueInputs.from_document(ctl, name) if kind == "synthesize"
                        else _decode(TorqueController, ctl, name))
    return out


def _friction_used(doc: Mapping) -> bool:
    """A results.json's ``config.identify.friction.use_in_design`` (default true; false: the
    friction test is another actuator's, the kong study's TRO 2021 worm drive)."""
    cfg = doc.get("config") if isinstance(doc.get("config"), Mapping) else {}
    ident = cfg.get("identify") if isinstance(cfg.get("identify"), Mapping) else {}
    sec = ident.get("friction") if isinstance(ident.get("friction"), Mapping) else {}
    return sec.get("use_in_design", True) is True


def provenance_of(doc: Mapping) -> dict[str, str]:
    """A results.json's provenance as a design records it."""
    prov = doc.get("provenance") if isinstance(doc.get("provenance"), Mapping) else {}
    return {"toolkit_version": str(prov.get("toolkit_version", __version__)),
            "study_name": str(doc.get("study", "") or ""),
            "config_hash": str(prov.get("config_hash", "") or "")}


def _check_plant_fields(chk: DiscreteCheck | None, fields: Mapping, name: str) -> dict[str, Any]:
    """The plant non-idealities and the mu grid of the stage's sampled-loop check, when it
    recorded them and checked this very firmware (sample time, nominal mu, c_I)."""
    if chk is None or not math.isfinite(chk.current_lag_s):
        return {}
    where = f"{name}: discrete_check"
    for key, found, expected in (("ts_s", chk.ts_s, fields["sample_time_s"]),
                                 ("nominal_mu", chk.nominal_mu, fields["plant_worm_mu"]),
                                 ("ie_scale", chk.ie_scale, fields["inertia_compensation"])):
        if abs(found - expected) > 1e-12 * max(1.0, abs(expected)):
            raise InputError(f"{where}.{key}: found {found:g}, but the design has {expected:g}; "
                             "expected the check of this design's firmware and plant (re-run "
                             "the study or synthesize)")
    for key in ("current_lag_s", "motor_viscous_Nm_s_per_rad", "delay_samples"):
        v = getattr(chk, key)
        if not (math.isfinite(v) and v >= 0):
            raise InputError(f"{where}.{key}: found {v}, expected a finite number >= 0")
    t = chk.margin_targets          # the study's margin targets: export checks them too
    targets = {} if t is None else {
        f"target_{k}": check_number(f"target_{k}", getattr(t, k), f"{where}.margin_targets.{k}")
        for k in ("delay_margin_samples", "gain_margin_db", "phase_margin_deg", "peak_sensitivity_db")}
    return dict(plant_current_lag_s=float(chk.current_lag_s),
                plant_delay_samples=float(chk.delay_samples), **targets,
                plant_motor_viscous_Nm_s_per_rad=float(chk.motor_viscous_Nm_s_per_rad),
                plant_nonidealities_source="the sampled-loop check's bench (discrete_check)",
                plant_mu_range=tuple(dict.fromkeys(
                    check_number("plant_worm_mu", m, f"{where}.mu_grid[{i}]")
                    for i, m in enumerate(chk.mu_grid))))


#: identified quantities the header's provenance lists: stage -> ((field, label)); the unit is
#: the field's (:func:`~rsea_design.units.field_unit`), the standard error the result's
#: ``stderr[field]`` or ``stderr_<field>``
_IDENTIFIED = {
    "identify.friction": (("a1_Nm", "friction a1"), ("a2_Nm", "friction a2"),
                          ("a3_Nm_s_per_rad", "friction a3")),
    "identify.spring": (("k_Nm_per_rad", "spring k"),),
    "identify.inertia": (("IE_kg_m2", "effective inertia I_E"),),
    "plant": (("worm_friction_mu", "worm friction mu"),),
}


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _identified_lines(results: Mapping[str, Any], friction_used: bool) -> tuple[str, ...]:
    """``value +- stderr unit (stage)`` of each quantity the study identified (finite numbers
    only), for the header's provenance comments."""
    out = []
    for stage, items in _IDENTIFIED.items():
        res = results.get(stage)
        if res is None or (stage == "identify.friction" and not friction_used) \
                or (stage == "plant" and not getattr(res, "identified", False)):
            continue        # absent, or another actuator's friction (use_in_design: false)
        errs = getattr(res, "stderr", None)
        for key, label in items:
            v = getattr(res, key, None)
            se = (errs[key] if isinstance(errs, Mapping) and key in errs
                  else getattr(res, f"stderr_{key}", None))
            unit = field_unit(key)
            if _finite(v):
                out.append(f"{label} = {float(v):.7g}{f' +- {float(se):.3g}' if _finite(se) else ''}"
                           f"{' ' + unit if unit else ''} ({stage})")
    return tuple(out)


def _identified_friction(results: Mapping[str, Any], friction_used: bool,
                         name: str) -> dict[str, float]:
    """A cRSEA study's identified friction a1, a2, a3 (``identify.friction`` used in the
    design, ``use_in_design``), for the header's RSEA_FRICTION_A*: the identified values,
    not the parameter set's zeros. Empty without them."""
    res = results.get("identify.friction")
    keys = ("a1_Nm", "a2_Nm", "a3_Nm_s_per_rad")
    if res is None or not friction_used or not all(hasattr(res, k) for k in keys):
        return {}
    return {f"friction_{k}": check_number(f"friction_{k}", _num(getattr(res, k),
                                                               f"{name}: identify.friction.{k}"),
                                          f"{name}: stages.identify.friction.result.{k}")
            for k in keys}


def _num(v: Any, where: str) -> float:
    if v is None or (isinstance(v, str) and v in ("nan", "inf", "-inf")):
        return math.nan if v is None else float(v)      # JSON null: NaN (rsea_design.results)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{where}: found {v!r:.40}, expected a number")
    return float(v)


def _actuator_fields(p) -> dict[str, Any]:
    if isinstance(p, CrseaParams):
        return dict(actuator=p.name, n_spur=p.n_spur, n_worm=p.n_worm,
                    spring_k_Nm_per_rad=p.spring_k_Nm_per_rad,
                    extended_inertia_kg_m2=p.extended_inertia_kg_m2, friction_a1_Nm=0.0,
                    friction_a2_Nm=0.0, friction_a3_Nm_s_per_rad=0.0,
                    torque_limit_Nm=p.motor_stall_torque_Nm, sample_time_s=p.sample_time_s,
                    output_torque_range_Nm=p.output_torque_range_Nm, params=p)
    return dict(actuator=p.name, n_spur=1.0, n_worm=1.0, spring_k_Nm_per_rad=p.spring_k_Nm_per_rad,
                extended_inertia_kg_m2=p.inertia_kg_m2, friction_a1_Nm=p.friction_a1_Nm,
                friction_a2_Nm=p.friction_a2_Nm, friction_a3_Nm_s_per_rad=p.friction_a3_Nm_s_per_rad,
                torque_limit_Nm=p.motor_torque_limit_Nm, sample_time_s=p.sample_time_s, params=p)


def _check_pid(fw: DiscreteController, pid: PidGains, where: str) -> None:
    """The discrete PID is the continuous one's (compared, not believed)."""
    d, ts = fw.pid, fw.ts_s
    for label, disc, cont in (("KP", d.KP, pid.KP), ("KI_Ts", d.KI_Ts, pid.KI * ts),
                              ("KD_over_Ts", d.KD_over_Ts, pid.KD / ts),
                              ("d_b", d.d_b, pid.KD * (1.0 - d.d_alpha) / ts)):
        if not (math.isfinite(disc) and math.isfinite(cont)):
            continue
        if abs(disc - cont) > 1e-9 * max(1.0, abs(cont)):
            raise InputError(f"{where}.discrete.pid.{label}: found {disc:g}, but pid gives "
                             f"{cont:g} (K_P {pid.KP:g}, K_I {pid.KI:g}, K_D {pid.KD:g}) at T = "
                             f"{ts:g} s; expected the same gain (the discrete PID is compared with "
                             "the continuous one, not believed)")


def _torque_fields(t: TorqueInputs, where: str) -> dict[str, Any]:
    fw = t.firmware
    ts = check_number("sample_time_s", fw.ts_s, f"{where}.discrete.ts_s")
    if not fw.accel_sos or math.isnan(fw.pid.d_b):
        raise ExportError(f"{where}.discrete: the result carries no firmware filters (accel_sos, "
                          "pid.d_b): it was written by an older toolkit; re-run the synthesis "
                          "(rsea-design run --force, or synthesize) and export its result")
    if len(fw.accel_sos) != 5:
        raise InputError(f"{where}.discrete.accel_sos: found {len(fw.accel_sos)} numbers, "
                         "expected 5 (b0, b1, b2, a1, a2)")
    _check_pid(fw, t.pid, where)
    finite = all(math.isfinite(c) for c in fw.q_num + fw.q_den)
    for i, s in enumerate(fw.q_sos):
        if finite and s[3] != 1.0:
            raise InputError(f"{where}.discrete.q_sos[{i}]: found a0 = {s[3]:g}, expected 1 "
                             "(b0, b1, b2, 1, a1, a2)")
    sos = firmware_sos(fw.q_sos)          # the firmware's (b0, b1, b2, a1, a2)
    if finite:
        try:
            check_sos(sos, fw.q_num, fw.q_den)
        except ExportError as err:
            raise ExportError(f"{where}.discrete.q_sos: {err}") from None
    wd = fw.pid.d_filter_cutoff_rad_s
    return dict(
        sample_time_s=ts, pid_kp=t.pid.KP, pid_ki_per_s=t.pid.KI,
        pid_kd_s=t.pid.KD, pid_i_b0=fw.pid.KI_Ts, pid_i_b1=0.0, pid_d_a=fw.pid.d_alpha,
        pid_d_b=fw.pid.d_b,
        pid_method=(f"backward Euler, derivative filter {wd:g} rad/s" if wd > 0
                    else "backward Euler"),
        accel_sos=tuple(float(c) for c in fw.accel_sos),
        inertia_compensation=float(fw.inertia_compensation), q_method=fw.method,
        q_num=tuple(fw.q_num), q_den=tuple(fw.q_den), q_cont_num=t.Q.num, q_cont_den=t.Q.den,
        q_sos=sos if finite else ((math.nan,) * 5,),
        margin_db=(verified_margin(t.Q.num, t.Q.den, fw.q_num, fw.q_den, ts,
                                   None if t.weight is None else (t.weight.num, t.weight.den),
                                   t.margin_db, t.margin_w_db, where) if finite else math.nan))


def _check_smc_metrics(smc: SmcDesign, where: str) -> None:
    for key, x in [*((f"{m}.{k}", x) for m in SMC_METRICS for k, x in getattr(smc, m).items()),
                   ("cost", smc.cost)]:
        if not math.isfinite(x):
            raise ExportError(f"{where}.{key}: found {x}, expected a finite metric; the SMC "
                              "design was never measured (e.g. skip_s longer than the walk), refused")


def _smc_fields(smc: SmcDesign, where: str) -> dict[str, Any]:
    _check_smc_metrics(smc, where)
    if len(smc.model) != 5 or not smc.shape:
        raise ExportError(f"{where}: the result carries no firmware law (model, "
                          "inertia_hat_kg_m2, filter poles, shape): it was written by an older "
                          "toolkit; re-run the smc stage (rsea-design run --force, or smc) and "
                          "export its result")
    m = smc.model
    return dict(
        sample_time_s=check_number("sample_time_s", smc.sample_time_s,
                                                 f"{where}.sample_time_s"),
        friction_a1_Nm=m[0], friction_a2_Nm=m[1], friction_a3_Nm_s_per_rad=m[2],
        extended_inertia_kg_m2=m[3], spring_k_Nm_per_rad=m[4], smc_model_inertia_kg_m2=m[3],
        phi_swing_rad_s=smc.phi_swing, phi_stance_rad_s=smc.phi_stance,
        phi_transition_s=smc.transition_s, phi_shape=smc.shape,
        smc_lambda_per_s=smc.lambda_per_s, smc_k_rad_per_s2=smc.K_rad_s2,
        smc_inertia_hat_kg_m2=smc.inertia_hat_kg_m2, smc_speed_filter_a=smc.speed_filter_a,
        smc_accel_filter_a=smc.knee_accel_filter_a, smc_sign_width_rad_s=smc.sign_width_rad_s,
        stance_grf_fraction=smc.stance_grf_fraction, body_weight_N=smc.body_weight_N,
        torque_limit_Nm=smc.torque_limit_Nm)


def load_design(source: str | Path | Mapping, *, params: Any = None,
                controller: str | None = None, min_margin_db: float | None = None,
                torque_limit_Nm: float | None = None) -> ControllerDesign:
    """The design held by one document (a file or its parsed JSON) of a declared kind
    (:data:`DOCUMENT_KINDS`), built by :func:`design_from_results`.

    ``source``: a file, a results folder, or the parsed JSON; the other arguments as
    :func:`design_from_results`.

    Examples
    --------
    >>> from rsea_design.export.examples import paper_results
    >>> d = load_design(paper_results())
    >>> type(d).__name__, len(d.q_sos), d.pid_kp
    ('TorqueLoopDesign', 1, 5.0)
    """
    doc, name = _read(source)
    kind = document_kind(doc, name)
    staged = kind == RESULTS_FORMAT
    return design_from_results(
        _staged(doc, name) if staged else _bare(doc, name, kind), name=name, staged=staged,
        provenance=provenance_of(doc), friction_used=_friction_used(doc), params=params,
        controller=controller, min_margin_db=min_margin_db, torque_limit_Nm=torque_limit_Nm)


def _design_type(results: Mapping[str, Any], controller: str | None,
                 name: str) -> type[ControllerDesign]:
    """The design type asked for (``controller``), else the torque loop when the results hold
    a synthesis, else the sliding mode; ExportError when the results do not hold it."""
    if controller is None:
        controller = "torque_loop" if results.get("synthesis") is not None else "smc"
    cls = DESIGN_TYPES.get(controller)
    if cls is None:
        raise ExportError(f"controller: found {controller!r}, expected "
                          f"{' or '.join(map(repr, DESIGN_TYPES))}")
    what = "synthesis result (a TorqueController)" if cls is TorqueLoopDesign else \
        "SMC result (an SmcDesign)"
    if results.get("synthesis" if cls is TorqueLoopDesign else "smc") is None:
        if results.get("synthesis") is None and results.get("smc") is None:
            raise InputError(f"{name}: holds no design to export: expected a 'synthesis' or an "
                             "'smc' stage result")
        raise ExportError(f"{name}: controller {controller!r} asked for, but the file holds no "
                          f"{what}")
    return cls


def design_from_results(results: Mapping[str, Any], *, name: str = "<results>",
                        staged: bool = True, provenance: Mapping[str, str] | None = None,
                        friction_used: bool = True, params: Any = None,
                        controller: str | None = None, min_margin_db: float | None = None,
                        torque_limit_Nm: float | None = None) -> ControllerDesign:
    """The :class:`TorqueLoopDesign` or :class:`SlidingModeDesign` of typed stage results.

    ``results``: stage name -> result (``synthesis``: a TorqueController, or the
    :class:`TorqueInputs` of a document; ``smc``: an SmcDesign; optionally ``plant``,
    ``discrete_check``, ``actuator``, ``identify.*``). ``name``: the source in messages;
    ``staged``: its results are stage records (``stages.synthesis.result``).
    ``provenance``: ``toolkit_version``, ``study_name``, ``config_hash`` (default this toolkit,
    none); ``friction_used``: the study's ``identify.friction.use_in_design``. ``params``:
    another parameter set than the recorded one (the SMC result's own set, else the actuator
    stage's, else the synthesis result's); ``controller``: ``"torque_loop"`` or ``"smc"``
    when the results hold both (default the torque loop); ``min_margin_db``: the required
    margin (default the synthesis's ``margin_target_db``); ``torque_limit_Nm``: the command
    limit (default the SMC loop's, else the set's stall torque).
    """
    cls = _design_type(results, controller, name)
    act, smc, syn = results.get("actuator"), results.get("smc"), results.get("synthesis")
    torque = syn if syn is None or isinstance(syn, TorqueInputs) else TorqueInputs.of(syn)
    where = (f"{name}: stages.{'synthesis' if cls is TorqueLoopDesign else 'smc'}.result"
             if staged else name)
    if params is not None:
        p = load_params(params)
    elif cls is SlidingModeDesign:
        p = smc.param_set if smc.param_set is not None else act
    else:
        p = torque.params if torque.params is not None else act
    if p is None:
        raise ExportError(f"{where}: the results record no parameter set (the design's actuator); "
                          "re-run the stage with this toolkit, or name one with --params")
    need = CrseaParams if cls is TorqueLoopDesign else RseaParams
    if not isinstance(p, need):
        raise ExportError(f"parameter set '{p.name}': a {type(p).kind} set; " + (
            "the torque loop of [TMECH12] needs a compact-RSEA set (model: crsea)"
            if cls is TorqueLoopDesign else
            "the sliding mode of [JMD11] needs an RSEA set (model: rsea)"))
    fields: dict[str, Any] = {**(provenance or provenance_of({})), **_actuator_fields(p)}
    if cls is TorqueLoopDesign:
        fields.update(_torque_fields(torque, where))
        fields.update(_identified_friction(results, friction_used, name),
                      identified=_identified_lines(results, friction_used))
        if min_margin_db is not None:
            check_number("margin_required_db", min_margin_db, "--min-margin-db")
        fields["margin_required_db"] = float(min_margin_db if min_margin_db is not None
                                             else torque.margin_target_db)
        fields.update(_plant_fields(results.get("plant"), p, name))
        fields.update(_check_plant_fields(results.get("discrete_check"), fields, name))
    else:
        fields.update(_smc_fields(smc, where))
    if torque_limit_Nm is not None:
        fields["torque_limit_Nm"] = float(torque_limit_Nm)
    return cls(**fields)


def _plant_fields(plant: WormPlant | None, p: CrseaParams, name: str) -> dict[str, Any]:
    """The worm friction the torque loop is verified on: the study's plant, else the set's."""
    if plant is None:
        return dict(plant_worm_mu=p.worm_friction_mu,
                    plant_worm_mu_source=f"parameter set '{p.name}' (worm_friction_mu)")
    return dict(plant_worm_mu=plant.worm_friction_mu, plant_worm_mu_source=plant.source,
                plant_mu_range=tuple(dict.fromkeys(
                    check_number("plant_worm_mu", m, f"{name}: stages.plant.result.mu_range[{i}]")
                    for i, m in enumerate(plant.mu_range))))
