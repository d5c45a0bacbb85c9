"""Read a design to export: a study's ``results.json``, a synthesis JSON or an SMC JSON.

:func:`load_design` accepts any of

- a study's ``results.json`` (``{"format": "rsea-design-results/1", "study",
  "provenance", "config", "stages"}``, written by ``rsea-design run``): the
  ``synthesis`` and ``smc`` stage results, the parameter set of
  ``config.actuator.params``, the required margin of
  ``config.synthesis.q_filter.margin_db`` and the provenance;
- what ``rsea-design synthesize --json`` prints (keys ``Q``, ``pid``,
  ``margin_db``, ``discrete``);
- what ``rsea-design smc --json`` prints (keys ``phi_swing``, ``phi_stance``,
  ``transition_s``, ...);

and returns a :class:`~rsea_design.controller.ControllerDesign`. Nothing is
computed here beyond unit-free rearrangements (SOS from Q(z), filter poles from
cut-off frequencies). Missing or malformed fields raise
:class:`~rsea_design.errors.InputError` naming the file and the key.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .. import __version__
from ..controller.design import ControllerDesign
from ..errors import ExportError, InputError, did_you_mean
from ..params import CrseaParams, RseaParams, load_params
from .bounds import check_number, recorded_weight, verified_margin
from .sos import check_sos, tf_to_sos

#: the paper's robust-stability requirement [TMECH12] (and synthesize's default), dB
DEFAULT_MARGIN_DB = 15.0
_MISSING = object()


def _is_synthesis(d: Any) -> bool:
    """The CLI form (``Q``, ``pid``, ``discrete``) or a ``TorqueController`` (``q_num``, ...)."""
    return isinstance(d, Mapping) and "pid" in d and "discrete" in d and (
        "Q" in d or ("q_num" in d and "q_den" in d))


def _cli_form(syn: Mapping) -> Mapping:
    """A ``TorqueController.to_dict()`` (study results.json) in the CLI's key names."""
    if "Q" in syn:
        return syn
    out = dict(syn)
    out["Q"] = {"num": syn["q_num"], "den": syn["q_den"]}
    disc = syn["discrete"]
    if isinstance(disc, Mapping):
        d = dict(disc)
        for a, b in (("ts_s", "ts"), ("q_num", "Q_num"), ("q_den", "Q_den"), ("q_sos", "Q_sos")):
            if a in d and b not in d:
                d[b] = d.pop(a)
        out["discrete"] = d
    return out


def _is_smc(d: Any) -> bool:
    return isinstance(d, Mapping) and "phi_swing" in d and "phi_stance" in d


def _walk(d: Any, path: str = ""):
    """Yield (path, mapping) for every mapping in a JSON tree, depth first."""
    if isinstance(d, Mapping):
        yield path, d
        for k, v in d.items():
            yield from _walk(v, f"{path}.{k}" if path else str(k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _walk(v, f"{path}[{i}]")


def _find(doc: Any, pred) -> tuple[str, Mapping] | None:
    for path, d in _walk(doc):
        if pred(d):
            return path, d
    return None


def _get(d: Mapping, names: tuple[str, ...], where: str, default: Any = _MISSING,
         nested: tuple[str, ...] = ("setup", "controller", "loop", "design", "layer")) -> Any:
    """First of ``names`` in ``d`` (or in one of its ``nested`` sub-mappings)."""
    for n in names:
        if n in d:
            return d[n]
    for sub in nested:
        if isinstance(d.get(sub), Mapping):
            for n in names:
                if n in d[sub]:
                    return d[sub][n]
    if default is _MISSING:
        raise InputError(f"{where}: missing key '{names[0]}'"
                         + (f" (or {', '.join(repr(n) for n in names[1:])})" if len(names) > 1 else "")
                         + f"{did_you_mean(names[0], d.keys())}; found keys: {', '.join(sorted(d))}")
    return default


def _num(v: Any, where: str) -> float:
    if isinstance(v, str) and v in ("nan", "inf", "-inf"):
        return float(v)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{where}: found {v!r}, expected a number")
    return float(v)


def _nums(v: Any, where: str) -> tuple[float, ...]:
    if not isinstance(v, (list, tuple)) or not v:
        raise InputError(f"{where}: found {v!r}, expected a non-empty list of numbers")
    return tuple(_num(x, f"{where}[{i}]") for i, x in enumerate(v))


def _read(source: str | Path | Mapping) -> tuple[dict, str]:
    if isinstance(source, Mapping):
        return dict(source), "<results>"
    p = Path(source)
    if p.is_dir():
        p = p / "results.json"
    if not p.is_file():
        raise InputError(f"{p}: no such file; expected a study results.json, a synthesis JSON "
                         "(rsea-design synthesize --json) or an SMC JSON (rsea-design smc --json)")
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except ValueError as err:
        raise InputError(f"{p}: not valid JSON ({err})") from None
    if not isinstance(doc, dict):
        raise InputError(f"{p}: expected a JSON object, found {type(doc).__name__}")
    return doc, str(p)


def _stage_result(doc: dict, pred) -> tuple[str, Mapping] | None:
    stages = doc.get("stages")
    if isinstance(stages, Mapping):
        for name, rec in stages.items():
            res = rec.get("result") if isinstance(rec, Mapping) else None
            if pred(res):
                return f"stages.{name}.result", res
    return _find(doc, pred)


def _params_name(doc: dict, kind: str, params: str | None) -> str:
    if params:
        return params
    act = doc.get("config", {}).get("actuator") if isinstance(doc.get("config"), Mapping) else None
    if isinstance(act, Mapping) and isinstance(act.get("params"), str):
        return act["params"]
    for key in ("actuator", "params"):
        v = doc.get(key)
        if isinstance(v, str):
            return v
        if isinstance(v, Mapping) and isinstance(v.get("params"), str):
            return v["params"]
    return "kong2012_crsea" if kind == "torque_loop" else "bae2011_rsea"


def _required_margin(doc: dict, syn: Mapping, where: str = "") -> float:
    for n in ("margin_required_db", "margin_target_db", "required_margin_db", "target_margin_db"):
        if n in syn:
            return _num(syn[n], f"{where}.{n}")
    cfg = doc.get("config")
    try:
        v = cfg["synthesis"]["q_filter"]["margin_db"]
        if isinstance(v, (int, float)):
            return float(v)
    except (KeyError, TypeError):
        pass
    return DEFAULT_MARGIN_DB


def plant_result(doc: Mapping) -> Mapping | None:
    """The ``plant`` stage result (``WormPlant.to_dict()``) of a study results.json, if any."""
    stages = doc.get("stages") if isinstance(doc, Mapping) else None
    rec = stages.get("plant") if isinstance(stages, Mapping) else None
    res = rec.get("result") if isinstance(rec, Mapping) else None
    return res if isinstance(res, Mapping) and "worm_friction_mu" in res else None


def _plant_worm(doc: Mapping, p, name: str) -> dict[str, Any]:
    """``plant_worm_mu`` (and its source): the study's plant stage, else the parameter set's mu."""
    res = plant_result(doc)
    if res is not None:
        mu = _num(res["worm_friction_mu"], f"{name}: stages.plant.result.worm_friction_mu")
        return {"plant_worm_mu": mu, "plant_worm_mu_source": str(res.get("source", "stages.plant"))}
    mu = float(getattr(p, "worm_friction_mu", 0.0))
    return {"plant_worm_mu": mu,
            "plant_worm_mu_source": f"parameter set '{p.name}' (worm_friction_mu)"}


def _rig_filters() -> dict[str, float]:
    """The bench firmware's filter settings (``default_rig("crsea")``), the default here."""
    try:
        from ..bench.rig import default_rig

        rig = default_rig("crsea")
        return {"derivative_filter_cutoff_rad_s": rig.derivative_filter_cutoff_rad_s,
                "accel_filter_cutoff_rad_s": rig.accel_filter_cutoff_rad_s,
                "accel_filter_damping": rig.accel_filter_damping}
    except ImportError:  # pragma: no cover - the bench is part of the toolkit
        return {"derivative_filter_cutoff_rad_s": 300.0, "accel_filter_cutoff_rad_s": 300.0,
                "accel_filter_damping": 0.7}


def _setting(name: str, *sources: Mapping) -> float:
    for src in sources:
        if isinstance(src, Mapping) and name in src:
            v = src[name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0 or v > 1e6:
                raise InputError(f"{name}: found {v!r:.40}, expected a finite number in [0, 1e6]")
            return float(v)
    return _rig_filters()[name]


def _cutoff(name: str, v: float, ts: float) -> float:
    """A filter cut-off [rad/s] below the Nyquist frequency pi/T (0: no filter)."""
    if not 0.0 <= v < math.pi / ts:
        raise InputError(f"{name}: found {v:g} rad/s, expected 0 (no filter) up to the Nyquist "
                         f"frequency pi/T = {math.pi / ts:.0f} rad/s")
    return v


def accel_biquad(cutoff_rad_s: float, damping: float, ts: float) -> tuple[float, ...]:
    """Tustin of w^2 / (s^2 + 2 zeta w s + w^2) as (b0, b1, b2, a1, a2): the acceleration
    low-pass of the bench firmware (:func:`rsea_design.bench.sim.accel_filter_coefficients`).

    >>> b = accel_biquad(300.0, 0.7, 1e-3)
    >>> round((b[0] + b[1] + b[2]) / (1 + b[3] + b[4]), 12)     # unit DC gain
    1.0
    """
    if cutoff_rad_s <= 0:
        return (1.0, 0.0, 0.0, 0.0, 0.0)
    import scipy.signal

    b, a = scipy.signal.bilinear([cutoff_rad_s**2], [1.0, 2 * damping * cutoff_rad_s,
                                                      cutoff_rad_s**2], fs=1.0 / ts)
    b, a = np.asarray(b, float) / a[0], np.asarray(a, float) / a[0]
    return (float(b[0]), float(b[1]), float(b[2]), float(a[1]), float(a[2]))


def _discrete_pid(disc: Mapping, pid: Mapping, syn: Mapping, ts: float,
                  where: str) -> dict[str, Any]:
    """The firmware PID: backward-Euler integral, first-order filtered derivative.

    The gains are the synthesis result's (``pid``; ``discrete.pid.KP``/``KI_Ts`` when
    present); the derivative filter cut-off is the result's
    ``derivative_filter_cutoff_rad_s`` if it names one, else the bench firmware's.
    """
    if "pid_KI_Ts" in disc:        # the flat keys of `rsea-design synthesize --json`
        disc = {**disc, "pid": {"KP": disc.get("pid_KP", pid.get("KP")), "KI_Ts": disc["pid_KI_Ts"]}}
    found = _find(disc, lambda d: isinstance(d, Mapping) and "KI_Ts" in d)
    kp = _num(_get(pid, ("KP", "kp"), f"{where}.pid"), f"{where}.pid.KP")
    ki = _num(_get(pid, ("KI", "ki", "ki_per_s"), f"{where}.pid"), f"{where}.pid.KI")
    kd = _num(_get(pid, ("KD", "kd", "kd_s"), f"{where}.pid"), f"{where}.pid.KD")
    i_b0 = ki * ts
    for key, cont, scale in (("KI_Ts", ki, ts), ("KD_over_Ts", kd, 1.0 / ts)):
        stored, label = disc.get(key), f"{where}.discrete.{key}"
        if found is not None and key in found[1]:
            stored = found[1][key]
            label = f"{where}.discrete.{found[0]}.{key}" if found[0] else label
        if stored is None or not math.isfinite(cont):
            continue
        sv = _num(stored, label)
        if math.isfinite(sv) and abs(sv - cont * scale) > 1e-9 * max(1.0, abs(cont * scale)):
            raise InputError(f"{label}: found {sv:g}, but {where}.pid gives "
                             f"{cont * scale:g} at T = {ts:g} s; expected the same gain (the "
                             "discrete PID is compared with the continuous one, not believed)")
    if found is not None:
        p, d = found
        w = f"{where}.discrete.{p}" if p else f"{where}.discrete"
        kp_d = _num(d.get("KP", kp), f"{w}.KP")
        if math.isfinite(kp) and math.isfinite(kp_d) and abs(kp_d - kp) > 1e-12 * max(1.0, abs(kp)):
            raise InputError(f"{w}.KP: found {kp_d}, but {where}.pid.KP is {kp}; expected the "
                             "same proportional gain")
        i_b0 = _num(d["KI_Ts"], f"{w}.KI_Ts")
    wd = _cutoff("derivative_filter_cutoff_rad_s",
                 _setting("derivative_filter_cutoff_rad_s", disc, syn,
                          found[1] if found is not None else {}), ts)
    alpha = float(np.exp(-wd * ts)) if wd > 0 else 0.0
    return {"kp": kp, "ki": ki, "kd": kd, "i_b0": i_b0, "i_b1": 0.0, "d_a": alpha,
            "d_b": kd * (1.0 - alpha) / ts,
            "method": (f"backward Euler, derivative filter {wd:g} rad/s" if wd > 0
                       else "backward Euler"),
            "accel_sos": accel_biquad(
                _cutoff("accel_filter_cutoff_rad_s", _setting("accel_filter_cutoff_rad_s", disc, syn),
                        ts),
                _damping(_setting("accel_filter_damping", disc, syn)), ts)}


def _damping(z: float) -> float:
    if not 0.0 < z <= 10.0:
        raise InputError(f"accel_filter_damping: found {z:g}, expected (0, 10]")
    return z


def _sos(disc: Mapping, num: tuple[float, ...], den: tuple[float, ...], where: str):
    """Q(z) as biquads: the result's own (checked against Q_num/Q_den) or factored here."""
    if not all(math.isfinite(c) for c in num + den):
        return ((math.nan,) * 5,)        # refused by check_design, naming the field
    for n in ("Q_sos", "sos", "q_sos"):
        if n in disc:
            rows = disc[n]
            if not isinstance(rows, list) or not rows:
                raise InputError(f"{where}.discrete.{n}: expected a list of [b0, b1, b2, a1, a2]")
            out = []
            for i, r in enumerate(rows):
                r = _nums(r, f"{where}.discrete.{n}[{i}]")
                if len(r) != 5:
                    raise InputError(f"{where}.discrete.{n}[{i}]: found {len(r)} numbers, expected "
                                     "5 (b0, b1, b2, a1, a2)")
                out.append(r)
            try:
                check_sos(out, num, den)
            except ExportError as err:
                raise ExportError(f"{where}.discrete.{n}: {err}") from None
            return tuple(out)
    try:
        return tf_to_sos(num, den)
    except ExportError as err:
        raise ExportError(f"{where}.discrete.Q_num/Q_den: {err}") from None


def _smc_config(doc: Mapping) -> Mapping:
    cfg = doc.get("config")
    smc = cfg.get("smc") if isinstance(cfg, Mapping) else None
    return smc if isinstance(smc, Mapping) else {}


def _smc_defaults() -> dict[str, Any]:
    """Controller settings of the SMC stage when neither result nor config names them."""
    try:
        from ..smc.config import ControllerSection, LayersSection, UncertaintySection

        c, lay, u = ControllerSection(), LayersSection(), UncertaintySection()
        return {"speed_filter_hz": c.speed_filter_hz, "knee_accel_filter_hz": c.knee_accel_filter_hz,
                "sign_width_rad_s": c.sign_width_rad_s, "shape": lay.shape,
                "inertia_uncertainty": u.inertia}
    except ImportError:  # pragma: no cover - the smc package is part of the toolkit
        return {"speed_filter_hz": 50.0, "knee_accel_filter_hz": 30.0, "sign_width_rad_s": 0.3,
                "shape": "smoothstep", "inertia_uncertainty": 0.2}


def _filter_pole(hz: float, ts: float, where: str = "filter") -> float:
    """a = exp(-2 pi f T) of a first-order filtered difference (0 when f = 0: none); a
    negative, non-finite or above-Nyquist frequency is refused."""
    if not (math.isfinite(hz) and 0.0 <= hz < 0.5 / ts):
        raise InputError(f"{where}: found {hz:g} Hz, expected 0 (no filter) up to the Nyquist "
                         f"frequency 1/(2T) = {0.5 / ts:g} Hz")
    return float(np.exp(-2.0 * np.pi * hz * ts)) if hz > 0 else 0.0


#: the SMC stage's metrics: stored numbers that must be finite when present (a NaN means the
#: optimization never measured the design, e.g. a skip longer than the walk)
SMC_METRICS = ("rms_error_Nm", "chatter_Nm", "input_chatter_Nm", "cost")


def _check_smc_metrics(smc: Mapping, where: str) -> None:
    for key in SMC_METRICS:
        if key not in smc:
            continue
        v = smc[key]
        items = v.items() if isinstance(v, Mapping) else [(None, v)]
        for k, x in items:
            label = f"{where}.{key}" + (f".{k}" if k is not None else "")
            if isinstance(x, bool) or not isinstance(x, (int, float, str)):
                raise InputError(f"{label}: found {x!r:.40}, expected a number")
            xv = _num(x, label) if not isinstance(x, str) or x in ("nan", "inf", "-inf") else None
            if xv is None or not math.isfinite(xv):
                raise ExportError(f"{label}: found {x!r:.40}, expected a finite metric; the SMC "
                                  "design was never measured (e.g. skip_s longer than the walk), "
                                  "refused")


def load_design(source: str | Path | Mapping, *, params: str | None = None,
                controller: str | None = None, min_margin_db: float | None = None,
                torque_limit_Nm: float | None = None) -> ControllerDesign:
    """The :class:`ControllerDesign` held by a results file (or its parsed JSON).

    Parameters
    ----------
    source : path or mapping
        A study ``results.json`` (or its folder), a synthesis JSON or an SMC JSON.
    params : str, optional
        Parameter set (name or YAML path); default the study's ``actuator.params``,
        else ``kong2012_crsea`` for a torque loop and ``bae2011_rsea`` for an SMC design.
    controller : {"torque_loop", "smc"}, optional
        Which design to export when the results hold both (default the torque loop);
        only that one is exported.
    min_margin_db : float, optional
        Required robust-stability margin [dB]; default the study's
        ``synthesis.q_filter.margin_db``, else 15 dB ([TMECH12]).
    torque_limit_Nm : float, optional
        Motor torque command limit; default the SMC set-up's, else the parameter
        set's stall torque (cRSEA) or motor torque limit (RSEA).

    Examples
    --------
    >>> from rsea_design.export.examples import paper_results
    >>> d = load_design(paper_results())
    >>> d.controller, len(d.q_sos), d.pid_kp
    ('torque_loop', 1, 5.0)
    """
    doc, name = _read(source)
    syn_hit = _stage_result(doc, _is_synthesis)
    smc_hit = _stage_result(doc, _is_smc)
    if syn_hit is None and smc_hit is None:
        raise InputError(f"{name}: holds no design to export: expected a synthesis result (keys Q, "
                         f"pid, margin_db, discrete) or an SMC result (keys phi_swing, phi_stance, "
                         f"transition_s); found top-level keys: {', '.join(sorted(doc))}")
    if controller is None:
        controller = "torque_loop" if syn_hit is not None else "smc"
    if controller not in ("torque_loop", "smc"):
        raise ExportError(f"controller: found {controller!r}, expected 'torque_loop' or 'smc'")
    if controller == "torque_loop" and syn_hit is None:
        raise ExportError(f"{name}: controller 'torque_loop' asked for, but the file holds no "
                          "synthesis result (keys Q, pid, margin_db, discrete)")
    if controller == "smc" and smc_hit is None:
        raise ExportError(f"{name}: controller 'smc' asked for, but the file holds no SMC result "
                          "(keys phi_swing, phi_stance, transition_s)")

    if params is None and controller == "smc" and isinstance(smc_hit[1].get("params"), str):
        params = smc_hit[1]["params"]
        # a study whose SMC used identified parameters writes them beside its results.json
        beside = Path(name).parent / "params_identified.yaml"
        if params.endswith("+identified") and name != "<results>" and beside.is_file():
            params = str(beside)
    pname = _params_name(doc, controller, params)
    p = load_params(pname)
    prov = doc.get("provenance") if isinstance(doc.get("provenance"), Mapping) else {}
    fields: dict[str, Any] = {
        "controller": controller,
        "toolkit_version": str(prov.get("toolkit_version", doc.get("toolkit_version", __version__))),
        "study_name": str(doc.get("study", doc.get("study_name", "")) or ""),
        "config_hash": str(prov.get("config_hash", doc.get("config_hash", "")) or ""),
        "actuator": p.name,
    }
    if isinstance(p, CrseaParams):
        fields.update(n_spur=p.n_spur, n_worm=p.n_worm, spring_k_Nm_per_rad=p.spring_k_Nm_per_rad,
                      extended_inertia_kg_m2=p.extended_inertia_kg_m2, friction_a1_Nm=0.0,
                      friction_a2_Nm=0.0, friction_a3_Nm_s_per_rad=0.0,
                      torque_limit_Nm=p.motor_stall_torque_Nm, sample_time_s=p.sample_time_s)
    elif isinstance(p, RseaParams):
        fields.update(n_spur=1.0, n_worm=1.0, spring_k_Nm_per_rad=p.spring_k_Nm_per_rad,
                      extended_inertia_kg_m2=p.inertia_kg_m2, friction_a1_Nm=p.friction_a1_Nm,
                      friction_a2_Nm=p.friction_a2_Nm,
                      friction_a3_Nm_s_per_rad=p.friction_a3_Nm_s_per_rad,
                      torque_limit_Nm=p.motor_torque_limit_Nm, sample_time_s=p.sample_time_s,
                      stance_grf_fraction=p.stance_grf_fraction, body_weight_N=p.body_weight_N)
    else:  # pragma: no cover - load_params returns one of the two
        raise InputError(f"parameter set {pname!r}: unsupported model {type(p).__name__}")

    if controller == "torque_loop":
        where, syn = syn_hit
        syn = _cli_form(syn)
        where = f"{name}: {where}" if where else name
        disc = syn["discrete"]
        if not isinstance(disc, Mapping):
            raise InputError(f"{where}.discrete: expected a mapping (ts, method, Q_num, Q_den, ...)")
        ts = check_number("sample_time_s", _num(_get(disc, ("ts", "ts_s", "sample_time_s"),
                                                     f"{where}.discrete"), f"{where}.discrete.ts"),
                          f"{where}.discrete.ts")
        q_num = _nums(_get(disc, ("Q_num",), f"{where}.discrete"), f"{where}.discrete.Q_num")
        q_den = _nums(_get(disc, ("Q_den",), f"{where}.discrete"), f"{where}.discrete.Q_den")
        pid = syn["pid"]
        if not isinstance(pid, Mapping):
            raise InputError(f"{where}.pid: expected a mapping with KP, KI, KD")
        dp = _discrete_pid(disc, pid, syn, ts, where)
        qc = syn["Q"] if isinstance(syn["Q"], Mapping) else {}
        qc_num = _nums(qc["num"], f"{where}.Q.num") if "num" in qc else ()
        qc_den = _nums(qc["den"], f"{where}.Q.den") if "den" in qc else ()
        ic = syn.get("inertia_compensation", disc.get("inertia_compensation", True))
        if not isinstance(ic, bool):
            ic = _num(ic, f"{where}.inertia_compensation")
        stored_margin = _num(_get(syn, ("margin_db",), where), f"{where}.margin_db")
        ver = syn.get("verification")
        stored_w = (ver.get("margin_w_db") if isinstance(ver, Mapping) else syn.get("margin_w_db"))
        stored_w = None if stored_w is None else _num(stored_w, f"{where}.margin_w_db")
        if min_margin_db is not None:
            check_number("margin_required_db", min_margin_db, "--min-margin-db")
        fields.update(
            has_torque_loop=True, sample_time_s=ts,
            pid_kp=dp["kp"], pid_ki_per_s=dp["ki"], pid_kd_s=dp["kd"], pid_i_b0=dp["i_b0"],
            pid_i_b1=dp["i_b1"], pid_d_a=dp["d_a"], pid_d_b=dp["d_b"], pid_method=dp["method"],
            accel_sos=dp["accel_sos"],
            inertia_compensation=float(1.0 if ic is True else (0.0 if ic is False else ic)),
            q_method=str(disc.get("method", "")), q_num=q_num, q_den=q_den,
            q_cont_num=qc_num, q_cont_den=qc_den,
            q_sos=_sos(disc, q_num, q_den, where),
            margin_db=verified_margin(qc_num, qc_den, q_num, q_den, ts,
                                      recorded_weight(doc, syn, where), stored_margin, stored_w,
                                      where) if all(math.isfinite(c) for c in q_num + q_den)
            else math.nan,
            margin_required_db=(float(min_margin_db) if min_margin_db is not None
                                else _required_margin(doc, syn, where)),
        )
        fields.update(_plant_worm(doc, p, name))
    if controller == "smc":
        where, smc = smc_hit
        where = f"{name}: {where}" if where else name
        smc_cfg = _smc_config(doc)
        ctl, lay, rig = (smc_cfg.get(k, {}) for k in ("controller", "layers", "rig"))
        defaults = _smc_defaults()

        def setting(key, section, default_key=None):
            v = _get(smc, (key,), where, None)
            if v is None and isinstance(section, Mapping):
                v = section.get(key)
            return defaults[default_key or key] if v is None else v

        ts = check_number("sample_time_s", _num(_get(smc, ("sample_time_s", "ts"), where,
                                                     fields["sample_time_s"]),
                                                f"{where}.sample_time_s"), f"{where}.sample_time_s")
        _check_smc_metrics(smc, where)
        model = _get(smc, ("model",), where, None)
        if model is not None:
            m = _nums(model, f"{where}.model")
            if len(m) != 5:
                raise InputError(f"{where}.model: found {len(m)} numbers, expected 5 (a1, a2, a3, I, k)")
        else:
            m = (fields["friction_a1_Nm"], fields["friction_a2_Nm"],
                 fields["friction_a3_Nm_s_per_rad"], fields["extended_inertia_kg_m2"],
                 fields["spring_k_Nm_per_rad"])
        unc = ctl.get("uncertainty", {}) if isinstance(ctl, Mapping) else {}
        r_i = _num(unc.get("inertia", defaults["inertia_uncertainty"]),
                   "config.smc.controller.uncertainty.inertia") if isinstance(unc, Mapping) \
            else defaults["inertia_uncertainty"]
        if not 0.0 <= r_i < 1.0:
            raise InputError(f"config.smc.controller.uncertainty.inertia: found {r_i:g}, expected "
                             "a fraction in [0, 1)")
        # the SMC stage's b_hat: I_hat = sqrt(I_min I_max) of the +-r inertia box
        i_hat_default = m[3] * math.sqrt((1.0 - r_i) * (1.0 + r_i))
        fields.update(
            has_smc=True, sample_time_s=ts,
            friction_a1_Nm=m[0], friction_a2_Nm=m[1], friction_a3_Nm_s_per_rad=m[2],
            extended_inertia_kg_m2=m[3], spring_k_Nm_per_rad=m[4], smc_model_inertia_kg_m2=m[3],
            phi_swing_rad_s=_num(smc["phi_swing"], f"{where}.phi_swing"),
            phi_stance_rad_s=_num(smc["phi_stance"], f"{where}.phi_stance"),
            phi_transition_s=_num(_get(smc, ("transition_s",), where), f"{where}.transition_s"),
            phi_shape=str(setting("shape", lay)),
            smc_lambda_per_s=_num(_get(smc, ("lambda_per_s", "lam_per_s", "lambda"), where),
                                  f"{where}.lambda_per_s"),
            smc_k_rad_per_s2=_num(_get(smc, ("K_rad_s2", "K_rad_per_s2", "gain_rad_s2", "K"), where),
                                  f"{where}.K_rad_s2"),
            smc_inertia_hat_kg_m2=_num(_get(smc, ("inertia_hat_kg_m2",), where, i_hat_default),
                                       f"{where}.inertia_hat_kg_m2"),
            smc_speed_filter_a=_filter_pole(_num(setting("speed_filter_hz", ctl),
                                                 f"{where}.speed_filter_hz"), ts,
                                            f"{where}.speed_filter_hz"),
            smc_accel_filter_a=_filter_pole(_num(setting("knee_accel_filter_hz", ctl),
                                                 f"{where}.knee_accel_filter_hz"), ts,
                                            f"{where}.knee_accel_filter_hz"),
            smc_sign_width_rad_s=_num(setting("sign_width_rad_s", ctl), f"{where}.sign_width_rad_s"),
            stance_grf_fraction=_num(_get(smc, ("stance_grf_fraction",), where,
                                          fields.get("stance_grf_fraction", 0.05)),
                                     f"{where}.stance_grf_fraction"),
            body_weight_N=_num(_get(smc, ("body_weight_N",), where, fields.get("body_weight_N", 0.0)),
                               f"{where}.body_weight_N"),
        )
        lim = _get(smc, ("torque_limit_Nm",), where, None)
        if lim is None and isinstance(rig, Mapping):
            lim = rig.get("torque_limit_Nm")
        if lim is not None:
            fields["torque_limit_Nm"] = _num(lim, f"{where}.torque_limit_Nm")
    if torque_limit_Nm is not None:
        fields["torque_limit_Nm"] = float(torque_limit_Nm)
    return ControllerDesign(**fields)
