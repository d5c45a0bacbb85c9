"""Margins of the sampled torque loop that will run, broken at the motor command.

The loop gain ``L(z)`` is the sampled loop of :func:`rsea_design.analysis.discrete.discrete_loop`
(the design's firmware on the parameter set's actuator and drive) broken where the transport
delay acts, at the motor command (:func:`rsea_design.controller.linear.torque_loop_open_at_command`,
negative feedback: the closed loop is ``1 / (1 + L)``). From its frequency response
``L(e^{j w T})`` on a dense grid of ``0 < w < pi/T`` (:data:`GRID_POINTS` points, log-spaced,
plus the Nyquist frequency; each crossing refined by root finding on the exact response):

- gain margin: ``1 / |L|`` at the phase crossovers (``angle L = -180 deg``) where ``|L| < 1``,
  the smallest, in dB: how far the loop gain may rise (inf: no such crossover; a crossover with
  ``|L| > 1``, e.g. of an integrator and a lightly damped mode at low frequency, bounds how far
  it may fall, which a drive's delay does not do);
- phase margin: ``180 deg + angle L`` at the gain crossovers (``|L| = 1``), the smallest;
- delay margin: the extra delay, in samples, that brings the loop to instability, the
  smallest ``PM_i / (w_i T)`` over the gain crossovers (an extra delay ``d`` multiplies
  ``L`` by ``e^{-j w d T}``; exact for whole samples, and for a fraction of a sample up to the
  aliasing of the held command, which the sampled loop's own plant rolls off);
- peak sensitivity: ``max |1 / (1 + L)|`` in dB.

They are computed here from the frequency response, not with python-control's
``stability_margins`` (its polynomial root finding on a loop of order ~15 with lightly damped
modes near z = 1 finds spurious crossings); the tests check both against the closed form of a
sampled integrator with delay, ``L = a z^-n / (z - 1)``.

:data:`DEFAULT_TARGETS` (study keys ``synthesis.margins``): delay margin >= 1 sample, gain
margin >= 6 dB, phase margin >= 30 deg, peak sensitivity <= 6 dB (|S| <= 2): the textbook
minimums for a loop that must survive an unmodelled sample of delay and a factor of two in
gain (Skogestad & Postlethwaite, Multivariable Feedback Control, sec. 2.4.3: GM > 2, PM > 30 deg,
M_S < 2).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from .. import LazyModule
from ..results import Result
from ..units import db

control = LazyModule("control")   # python-control loads on first use

#: points of the frequency grid in (0, pi/T)
GRID_POINTS = 2000

#: the default margin targets (see the module docstring)
DEFAULT_TARGETS = {"delay_margin_samples": 1.0, "gain_margin_db": 6.0, "phase_margin_deg": 30.0,
                   "peak_sensitivity_db": 6.0}


@dataclasses.dataclass(frozen=True)
class MarginTargets(Result):
    """What the margins of the sampled loop must reach (:data:`DEFAULT_TARGETS`)."""

    kind = "margin_targets"
    delay_margin_samples: float = DEFAULT_TARGETS["delay_margin_samples"]
    gain_margin_db: float = DEFAULT_TARGETS["gain_margin_db"]
    phase_margin_deg: float = DEFAULT_TARGETS["phase_margin_deg"]
    peak_sensitivity_db: float = DEFAULT_TARGETS["peak_sensitivity_db"]


@dataclasses.dataclass(frozen=True)
class LoopMargins(Result):
    """Margins of one sampled loop (see the module docstring); NaN when the loop is unstable."""

    kind = "loop_margins"
    gain_margin_db: float
    phase_crossover_rad_s: float
    phase_margin_deg: float
    gain_crossover_rad_s: float
    delay_margin_samples: float
    peak_sensitivity_db: float
    peak_sensitivity_rad_s: float


def _response(sys, w, ts: float) -> np.ndarray:
    """L(e^{j w T}) at the frequencies ``w`` (one linear solve of the state space each)."""
    z = np.exp(1j * np.atleast_1d(np.asarray(w, dtype=float)) * ts)
    if isinstance(sys, control.StateSpace):
        a, b, c, d = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
        if a.shape[0] == 0:
            return np.full(z.shape, complex(d[0, 0]))
        n = a.shape[0]
        m = z[:, None, None] * np.eye(n)[None] - a[None]
        x = np.linalg.solve(m, np.broadcast_to(b, (len(z), n, 1)))
        return (c @ x)[:, 0, 0] + d[0, 0]
    return np.asarray(sys(z, warn_infinite=False)).reshape(-1)


def _refine(f, a: float, b: float) -> float:
    try:
        return float(brentq(f, a, b, xtol=1e-12 * max(b, 1.0), maxiter=200))
    except ValueError:
        return 0.5 * (a + b)


def loop_margins(loop: control.StateSpace, grid_points: int = GRID_POINTS) -> LoopMargins:
    """The margins of the discrete loop gain ``loop`` (SISO, negative feedback ``1/(1+L)``).

    >>> import control
    >>> ts = 1e-3                                   # integrator + one sample: L = 0.5 z^-1/(z - 1)
    >>> m = loop_margins(control.tf([0.5], [1.0, -1.0, 0.0], ts))
    >>> round(m.phase_margin_deg, 4), round(m.delay_margin_samples, 4)     # closed form below
    (46.5675, 1.6083)
    """
    ts = float(loop.dt)
    nyq = math.pi / ts
    w = np.geomspace(nyq * 1e-5, nyq * (1 - 1e-9), grid_points)
    h = _response(loop, w, ts)
    mag = np.abs(h)
    ph = np.unwrap(np.angle(h))

    def mag_db(x):
        return float(db(_response(loop, [x], ts)[0]))

    # gain crossovers: |L| = 1
    pm, wc, dm = math.inf, math.nan, math.inf
    lm = np.log(np.maximum(mag, 1e-300))
    for i in np.nonzero(np.sign(lm[:-1]) * np.sign(lm[1:]) < 0)[0]:
        x = _refine(mag_db, w[i], w[i + 1])
        p = 180.0 + math.degrees(float(np.angle(_response(loop, [x], ts)[0])))
        p = (p + 180.0) % 360.0 - 180.0          # in [-180, 180)
        d = math.radians(p % 360.0) / (x * ts)   # extra delay to bring this crossing to -180 deg
        if p < pm:
            pm, wc = p, x
        dm = min(dm, d)
    # phase crossovers: angle L = -180 deg (mod 360)
    gm, wp = math.inf, math.nan
    k = np.floor((ph + math.pi) / (2 * math.pi))
    for i in np.nonzero(np.diff(k) != 0)[0]:
        target = -math.pi + 2 * math.pi * max(k[i], k[i + 1])   # the -180 deg + 360 n line crossed

        def f(x, t=target, i=i):
            a = float(np.angle(_response(loop, [x], ts)[0]))
            ref = ph[i]                          # unwrap near the grid value
            a += 2 * math.pi * round((ref - a) / (2 * math.pi))
            return a - t
        x = _refine(f, w[i], w[i + 1])
        g = -mag_db(x)
        if 0 <= g < gm:          # the gain may rise by this much (a crossing with |L| > 1 bounds
            gm, wp = g, x        # how far it may fall: a conditionally stable loop's, not reported)
    # the Nyquist frequency itself (a real L there, e.g. a loop whose phase reaches -180 at pi/T)
    hn = _response(loop, [nyq], ts)[0]
    if np.isfinite(hn) and abs(hn.imag) <= 1e-9 * max(abs(hn), 1e-300) and hn.real < 0:
        g = -float(db(hn))
        if 0 <= g < gm:
            gm, wp = g, nyq
    s = np.abs(1.0 / (1.0 + h))
    j = int(np.argmax(s))
    return LoopMargins(gain_margin_db=float(gm), phase_crossover_rad_s=float(wp),
                       phase_margin_deg=float(pm), gain_crossover_rad_s=float(wc),
                       delay_margin_samples=float(dm),
                       peak_sensitivity_db=float(db(s[j])),
                       peak_sensitivity_rad_s=float(w[j]))


def shortfalls(m: LoopMargins, targets: MarginTargets) -> list[tuple[str, float, float, str]]:
    """The margins below their targets: ``(name, value, target, unit)`` each."""
    out = []
    for name, unit, low_is_bad in (("delay_margin_samples", "samples", True),
                                   ("gain_margin_db", "dB", True),
                                   ("phase_margin_deg", "deg", True),
                                   ("peak_sensitivity_db", "dB", False)):
        v, t = getattr(m, name), getattr(targets, name)
        bad = (not v >= t) if low_is_bad else (not v <= t)
        if bad:
            out.append((name, float(v), float(t), unit))
    return out


def worst_margins(per_mu: list[LoopMargins]) -> LoopMargins:
    """The worst of each margin over a grid (smallest margins, largest peak sensitivity)."""
    def pick(name, fn):
        vals = [getattr(m, name) for m in per_mu]
        if any(math.isnan(v) for v in vals):
            return math.nan
        return fn(vals)
    return LoopMargins(
        gain_margin_db=pick("gain_margin_db", min), phase_crossover_rad_s=math.nan,
        phase_margin_deg=pick("phase_margin_deg", min), gain_crossover_rad_s=math.nan,
        delay_margin_samples=pick("delay_margin_samples", min),
        peak_sensitivity_db=pick("peak_sensitivity_db", max), peak_sensitivity_rad_s=math.nan)


def unstable_margins() -> LoopMargins:
    """The margins of an unstable loop: none (NaN; a margin is a distance from instability)."""
    nan = math.nan
    return LoopMargins(nan, nan, nan, nan, nan, nan, nan)


#: what to change when a margin falls short (the study's keys, the CLI's flags)
REMEDY = {
    "delay_margin_samples": "state the drive's delay if it is known to be shorter (drive.delay_samples "
                            "in the parameter set, actuator.drive.delay_samples, --delay-samples), "
                            "lower K_P and K_D (synthesis.pid.method: optimize), lower c_I "
                            "(synthesis.pid.inertia_compensation) or sample faster",
    "gain_margin_db": "lower K_P and K_D (synthesis.pid.method: optimize) or lower c_I "
                      "(synthesis.pid.inertia_compensation)",
    "phase_margin_deg": "lower K_P, lower c_I (synthesis.pid.inertia_compensation), lower the Q "
                        "bandwidth, or state the drive's delay and lag if they are shorter",
    "peak_sensitivity_db": "lower K_P and K_D, lower c_I (synthesis.pid.inertia_compensation) or "
                           "lower the Q bandwidth",
}

#: the margins, in the order they are reported, and their names in words
MARGIN_NAMES = ("delay_margin_samples", "gain_margin_db", "phase_margin_deg", "peak_sensitivity_db")
LABEL = {"delay_margin_samples": "delay margin", "gain_margin_db": "gain margin",
          "phase_margin_deg": "phase margin", "peak_sensitivity_db": "peak sensitivity"}


def shortfall_lines(m: LoopMargins, targets: MarginTargets, where: str) -> list[str]:
    """One line per margin below its target: the margin, its value, the target and the remedy.

    >>> m = LoopMargins(3.0, 1.0, 40.0, 1.0, 1.5, 5.0, 1.0)
    >>> shortfall_lines(m, MarginTargets(), "mu = 0")[0]     # doctest: +ELLIPSIS
    'gain margin 3 dB at mu = 0 is below the target 6 dB (synthesis.margins.gain_margin_db): lower K_P...'
    """
    out = []
    for name, v, t, unit in shortfalls(m, targets):
        word = "above" if name == "peak_sensitivity_db" else "below"
        out.append(f"{LABEL[name]} {v:.3g} {unit} at {where} is {word} the target {t:g} {unit} "
                   f"(synthesis.margins.{name}): {REMEDY[name]}")
    return out


@dataclasses.dataclass(frozen=True)
class FrictionCycle(Result):
    """The limit cycle of the motor's Coulomb friction with the sampled loop, by the describing
    function (:func:`friction_limit_cycle`): ``exists`` when the loop seen by the friction
    crosses -180 deg below ``max_frequency_hz``; then its frequency and the peak-to-peak output
    torque it predicts: ``output_pp_per_Nm`` per N m of the motor's Coulomb friction, and
    ``output_pp_Nm`` at ``coulomb_Nm`` (0 when no friction was given)."""

    kind = "friction_cycle"
    exists: bool
    frequency_hz: float
    output_pp_per_Nm: float
    output_pp_Nm: float
    coulomb_Nm: float


#: the friction cycles that matter are slow (the Q loop's and the integrator's band); a -180 deg
#: crossing above this frequency [Hz] has a predicted amplitude of encoder counts (the new 1 kHz
#: cRSEA: 144 Hz, 1e-3 N m) and is not reported
FRICTION_CYCLE_MAX_HZ = 50.0


def friction_limit_cycle(disturbance_to_angle: control.StateSpace, output_gain_Nm_per_rad: float,
                         coulomb_Nm: float = 0.0, max_frequency_hz: float = FRICTION_CYCLE_MAX_HZ,
                         grid_points: int = GRID_POINTS) -> FrictionCycle:
    """The describing-function prediction of a Coulomb-friction limit cycle (hunting).

    Friction ``F = F_c sign(v)`` opposes the motor speed v; its describing function is
    ``N(A) = 4 F_c / (pi A)`` for a speed amplitude A. With ``G(jw) = jw P S(e^{jwT})`` the loop
    from a motor torque to the motor speed (``disturbance_to_angle``: P S, from
    :func:`rsea_design.controller.linear.torque_loop_motor_disturbance`), a cycle exists where
    ``1 + N G = 0``: ``angle G = -180 deg``, with ``A = 4 F_c |G| / pi``; the output torque
    ``g theta_M`` (``output_gain_Nm_per_rad`` g = N_S k / N_W) then swings ``2 g A / w`` peak
    to peak. A PID alone leaves ``G`` at +180 deg only as w -> 0 (no cycle); an integral action
    more (the Q loop's Q(1) = 1 on top of the PID's K_I) puts ``angle G`` near +270 deg at low
    frequency, so it crosses -180 deg at a finite frequency: the loop hunts on any Coulomb
    friction. Measured on tests/stranger's plant (stick-slip 0.005/0.008 N m): predicted 3.6 Hz,
    0.11 / 0.18 N m p-p for Coulomb / static level; seen 4 Hz, 0.13 N m (no stiction) and
    0.20 N m (with it).
    """
    ts = float(disturbance_to_angle.dt)
    top = min(max_frequency_hz * 2 * math.pi, 0.999 * math.pi / ts)
    w = np.logspace(-2, math.log10(top), grid_points)
    ps = _response(disturbance_to_angle, w, ts)
    ph = np.unwrap(np.angle(1j * w * ps))
    for k in range(w.size - 1):
        for m in (-3, -1, 1, 3):            # -180 deg, modulo 360
            if (ph[k] - m * math.pi) * (ph[k + 1] - m * math.pi) < 0:
                x = (m * math.pi - ph[k]) / (ph[k + 1] - ph[k])
                wc = float(w[k] * (w[k + 1] / w[k]) ** x)
                r = abs(_response(disturbance_to_angle, np.array([wc]), ts)[0])
                per = 2 * output_gain_Nm_per_rad * 4 / math.pi * r
                return FrictionCycle(True, wc / (2 * math.pi), per, per * float(coulomb_Nm),
                                     float(coulomb_Nm))
    return FrictionCycle(False, math.nan, 0.0, 0.0, float(coulomb_Nm))
