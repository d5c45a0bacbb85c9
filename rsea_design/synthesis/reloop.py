"""Measured closed-loop FRFs carried over to the controller a design will flash.

A closed-loop FRF G_i (tau_D -> tau_O, knee fixed, no Q loop) describes the loop of the
controller it was measured with, C0; its uncertainty G_i - 1, the weight W fitted to it and
the pointwise small-gain check all belong to C0. When the design replaces C0 by C1 (other
PID gains, c_I, filters), the FRFs are re-looped: the plant's response is backed out of each
measured loop with the known C0 and the loop of C1 is formed on it.

The sampled loop, exact for the firmware law of :mod:`rsea_design.controller.design` (all
signals at the sample times, responses at z = exp(j w T); C and H from
:func:`rsea_design.analysis.loop_response.law_response`)::

    u       = r/(N_S N_W) + C(z) (r - tau_O) + H(z) theta_M,   tau_O = g theta_M,  g = N_S k/N_W

With the inertia loop closed, the plant from the PID's command to tau_O is
``P = g M / (1 - M H)`` (M: the sampled plant u -> theta_M, whatever its delay, lag,
friction or worm amplification), and ``G = P (1/(N_S N_W) + C) / (1 + P C)``. So::

    P0 = G0 / (1/(N_S N_W) + C0 - G0 C0)                 (closed_loop.equivalent_plant)
    P1 = P0 / (1 + P0 (H0 - H1) / g)                     (the inertia term of C1 for C0's)
    G1 = P1 (1/(N_S N_W) + C1) / (1 + P1 C1)             (closed_loop.loop_from_plant)

No model of M is used: the FRF's own values carry it. What cannot be carried over is refused
or warned by name (:func:`reloop_frfs`): a controller not recorded and not stated, another
sample time (the plant is sampled at the measurement's), a vanishing denominator. The new
loop's stability is not decided from the data here: the sampled-loop check does that.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ..analysis.loop_response import firmware_of, law_response
from ..errors import SynthesisError
from ..identify.frf import LoopController, frf_controller, missing_controller_keys
from ..io import Frf, as_frfs
from ..results import Result
from ..units import db
from .closed_loop import equivalent_plant, loop_from_plant
from ..uncertainty.weight import weight_nominal
from .qfilter import FIRMWARE_RIG
from .qproblem import measured_envelope, weight_tf

__all__ = ["ReloopReport", "reloop_frfs", "reloop",
           "design_controller", "stated_controller", "weight_shortfall", "raised_weight",
           "REFIT_ABOVE_DB"]

#: a re-loop that moves |G - 1| by at most this much [dB] does not call for a new fit of W: the
#: log-Chebyshev bisection of ``uncertainty.fit_weight`` resolves 0.05 dB (its step 1); W is
#: raised by its shortfall on the re-looped FRFs instead (:func:`raised_weight`, a gain)
REFIT_ABOVE_DB = 0.05


def design_controller(pid, ts: float, derivative_cutoff_rad_s: float | None,
                      accel_filter_cutoff_rad_s: float | None, inertia_compensation: float,
                      extended_inertia_kg_m2: float, accel_filter_damping: float | None = None,
                      source: str = "the design") -> LoopController:
    """The :class:`LoopController` a design flashes: ``pid`` (PidGains) at ``ts`` with the
    firmware's filters (None: the bench firmware's, :data:`~rsea_design.synthesis.qfilter.FIRMWARE_RIG`)."""
    def pick(v, default):
        return float(default if v is None else v)

    wd = pick(derivative_cutoff_rad_s, FIRMWARE_RIG.derivative_filter_cutoff_rad_s)

    return LoopController(
        float(pid.KP), float(pid.KI), float(pid.KD), float(ts),
        wd if math.isfinite(wd) else 0.0,         # inf (a drive's "no filter"): 0 here
        pick(accel_filter_cutoff_rad_s, FIRMWARE_RIG.accel_filter_cutoff_rad_s),
        pick(accel_filter_damping, FIRMWARE_RIG.accel_filter_damping),
        float(inertia_compensation), float(extended_inertia_kg_m2), source)


def stated_controller(values: dict, designed: LoopController,
                      where: str = "identify.frf.measured_with") -> tuple[LoopController, list[str]]:
    """The measurement controller a study states (``values``: kp, ki_per_s, kd_s and optional
    inertia_compensation, extended_inertia_kg_m2, sample_time_s and filters); a value left out
    is ``designed``'s (c_I: 1, the paper's law), listed in the returned notes as assumed."""
    defaults = dataclasses.asdict(designed)
    defaults["inertia_compensation"] = 1.0
    kw, assumed = {}, []
    for f in dataclasses.fields(LoopController):
        if f.name == "source":
            continue
        v = values.get(f.name)
        if v is None:
            assumed.append(f"{f.name} = {defaults[f.name]:g}")
            v = defaults[f.name]
        kw[f.name] = float(v)
    notes = ([f"{where}: not stated, assumed as the design's firmware: {', '.join(assumed)}"]
             if assumed else [])
    return LoopController(**kw, source=f"study: {where}"), notes


def reloop(g0, c0: LoopController, c1: LoopController, w_rad_s, params) -> np.ndarray:
    """G1 from a measured loop G0 of C0 (module docstring), at ``w_rad_s``, on the actuator
    ``params`` (gears and spring; :func:`rsea_design.analysis.loop_response.law_response`)."""
    w = np.asarray(w_rad_s, dtype=float)
    g = params.n_spur * params.spring_k_Nm_per_rad / params.n_worm
    cz0, h0 = law_response(firmware_of(c0, params), w)
    cz1, h1 = law_response(firmware_of(c1, params), w)
    p0 = equivalent_plant(g0, cz0, params.n_spur, params.n_worm)
    den = 1 + p0 * (h0 - h1) / g
    if np.any(np.abs(den) < 1e-12):
        raise SynthesisError("re-looped FRF: 1 + P0 (H0 - H1)/g vanishes at some frequency; the "
                             "inertia term of the new controller cannot be carried over")
    return loop_from_plant(p0 / den, cz1, params.n_spur, params.n_worm)


@dataclasses.dataclass(frozen=True)
class ReloopReport(Result):
    """What :func:`reloop_frfs` did with the FRFs.

    ``relooped``: at least one FRF was carried over to ``designed``. ``measured_with``: per
    FRF, the controller it was measured with (None: unknown). ``max_change``: the largest
    |G1 - G0| over the lines of the re-looped FRFs; ``max_change_db``: the largest change of the
    uncertainty |G - 1| [dB]. ``notes``: what was done; ``warnings``: what could not be
    done (the FRFs concerned are used as measured).
    """

    kind = "reloop_report"
    relooped: bool
    designed: LoopController
    measured_with: tuple[LoopController | None, ...]
    max_change: float
    max_change_db: float
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()


def _stated_for(frf: Frf, stated: LoopController | None) -> tuple[LoopController | None, list, list]:
    """The measurement controller of one FRF: the study's statement, else the log's record."""
    notes, warns = [], []
    name = Path(frf.source).name if frf.source else "FRF"    # a name: results stay folder-free
    recorded = frf_controller(frf)
    if stated is not None:
        if recorded is not None and recorded.differences(stated):
            warns.append(f"FRF controller mismatch: {name} records {recorded.describe()}; the study "
                         f"states (identify.frf.measured_with) {', '.join(recorded.differences(stated))}"
                         "; the study's statement is used")
        return stated, notes, warns
    if recorded is None:
        warns.append(
            f"FRF controller unknown: {name} does not record the controller it was measured with "
            f"(metadata {', '.join(missing_controller_keys(frf.metadata))} missing) and the study "
            "states none (identify.frf.measured_with: {kp, ki_per_s, kd_s, ...}): its loop is "
            "taken as the design's, W and the margin may belong to another loop")
    return recorded, notes, warns


def reloop_frfs(frfs, designed: LoopController, params,
                stated: LoopController | None = None) -> tuple[list[Frf], ReloopReport]:
    """The FRFs carried over to the loop of ``designed`` (module docstring), and a report.

    Each FRF's measurement controller is ``stated`` (a study's ``identify.frf.measured_with``)
    when given, else the one its metadata records (:func:`rsea_design.identify.frf.frf_controller`).
    An FRF measured with ``designed`` itself (equal to 12 digits) is returned unchanged; one
    with another controller at the same sample time is re-looped; one whose controller is
    unknown, or at another sample time, is returned as measured with a named warning in the
    report (``FRF controller unknown``, ``FRF not re-looped``).

    >>> c = LoopController(5.0, 25.1, 0.251, 2.5e-4, 3000.0, 3000.0, 0.7, 1.0, 4.255e-4)
    >>> g = Frf(np.array([1.0, 10.0]), np.array([1.0 + 0j, 0.9 - 0.1j]), source="g")
    >>> from rsea_design.params import load_params
    >>> out, rep = reloop_frfs([g], c, load_params("kong2012_crsea"), stated=c)
    >>> rep.relooped, rep.max_change
    (False, 0.0)
    """
    out, used, notes, warns = [], [], [], []
    max_change, max_db, any_relooped = 0.0, 0.0, False
    for f in as_frfs(frfs):
        if not isinstance(f, Frf):
            f = Frf.from_frd(f)
        c0, n, w_ = _stated_for(f, stated)
        notes += n
        warns += w_
        used.append(c0)
        if c0 is None or not c0.differences(designed):
            out.append(f)
            continue
        name = Path(f.source).name if f.source else "FRF"
        if not math.isclose(c0.sample_time_s, designed.sample_time_s, rel_tol=1e-9):
            warns.append(f"FRF not re-looped: {name} was measured at T = {c0.sample_time_s:g} s, the "
                         f"design runs at T = {designed.sample_time_s:g} s; the plant's response is "
                         "known only as sampled at the measurement's rate: measure the FRFs at the "
                         "design's sample time (W and the margin now belong to the measured loop)")
            out.append(f)
            continue
        w = np.asarray(f.w_rad_s, dtype=float)
        g0 = np.asarray(f.response, dtype=complex)
        g1 = reloop(g0, c0, designed, w, params)
        change = float(np.max(np.abs(g1 - g0)))
        with np.errstate(divide="ignore"):
            ddb = np.abs(db(np.abs(g1 - 1) / np.abs(g0 - 1)))
        ddb = float(np.max(np.where(np.isfinite(ddb), ddb, 0.0)))
        max_change, max_db = max(max_change, change), max(max_db, ddb)
        notes.append(f"{name}: re-looped from the measurement's controller to the design's "
                     f"({', '.join(c0.differences(designed))}); |G1 - G0| up to {change:.3g}, "
                     f"|G - 1| changed by up to {ddb:.3g} dB")
        md = dict(f.metadata)
        md["relooped_from"] = c0.describe()
        out.append(Frf(w, g1, f.coherence, md, f.source))
        any_relooped = True
    rep = ReloopReport(relooped=any_relooped,
                       designed=designed, measured_with=tuple(used), max_change=max_change,
                       max_change_db=max_db, notes=tuple(notes), warnings=tuple(warns))
    return out, rep


def weight_shortfall(weight, frfs) -> tuple[float, float]:
    """(dB, w): how far |W(jw)| falls below max_i |G_i/G_nom - 1| (the nominal W was fitted
    with, :func:`~rsea_design.uncertainty.weight_nominal`) at the worst measured line (<= 0: W
    covers the FRFs), and that line's frequency [rad/s]."""
    wtf = weight_tf(weight)
    w, env = measured_envelope(frfs, weight_nominal(weight), weight)
    with np.errstate(divide="ignore"):
        gap = db(np.maximum(env, 1e-300) / np.abs(np.asarray(wtf(1j * w)).reshape(-1)))
    k = int(np.argmax(gap))
    return float(gap[k]), float(w[k])


def raised_weight(weight, frfs) -> tuple[tuple[float, ...], tuple[float, ...], float]:
    """(num, den, dB): W raised by its shortfall on ``frfs`` (:func:`weight_shortfall`; 0 dB
    when it covers them), so that |W| >= max_i |G_i - 1| at every line again."""
    wtf = weight_tf(weight)
    gap, _ = weight_shortfall(weight, frfs)
    k = 10 ** (max(gap, 0.0) / 20)
    return (tuple(float(v) * k for v in wtf.num[0][0]), tuple(float(v) for v in wtf.den[0][0]),
            max(gap, 0.0))
