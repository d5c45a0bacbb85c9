"""The drive's transport delay and current-loop lag, estimated from closed-loop FRFs.

A closed-loop FRF (tau_D -> tau_O, knee fixed, no Q loop) measured with a known controller
(:class:`~rsea_design.identify.frf.LoopController`: the log's record or the study's
statement) is the sampled loop of :func:`rsea_design.controller.linear.torque_loop_linear`
(the firmware's difference equations, as the sampled-loop check builds it)
on a plant whose delay ``d`` [samples, fractional] and first-order current-loop lag ``tau_c``
[s] are unknown; the spring, gears, inertia (at the plant's worm friction mu) and the bench's
viscous friction are known. :func:`fit_drive` fits both by weighted nonlinear least squares
(``scipy.optimize.least_squares``, trust region) on the complex log ratio of model and
measurement at every line::

    r_k = sqrt(v_k) [Re, Im] log(G(jw_k; d, tau_c) / G_k)      (log |.| error, phase error)

with ``v_k = c_k / (1 - c_k)`` from the line's coherence ``c_k`` (the inverse of the relative
variance of an FRF estimate, (1 - c)/c up to a factor common to the lines; 1 - c floored at
:data:`COHERENCE_FLOOR`; no coherence: equal weights). Standard errors from the Jacobian of the
weighted residuals at the optimum, ``cov = s^2 (J^T J)^-1`` with ``s^2`` the residual variance
per degree of freedom (so the weights' common scale drops out, and model error shows as a
larger s). Phase at high frequency is where delay shows: a delay adds ``-w d T`` to the plant's
phase, a lag about ``-w tau_c`` and a magnitude drop ``(w tau_c)^2/2``, so below ``1/tau_c``
the two are nearly one parameter; ``correlation`` says how far (near -1: only their sum
``d T + tau_c`` is measured; the sum's standard error is reported).

Lines where the command would exceed the torque limit are left out (the linear loop does not
saturate): the command amplitude is ``a |1/(N_S N_W) + C (1 - G) + H G / g|`` from the measured G
alone (:func:`.loop_response.law_response`), ``a`` the FRF's ``amplitude_Nm``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import least_squares

from ..errors import IdentificationError
from ..identify.frf import LoopController
from ..io import Frf
from ..results import Result
from ..bench.rig import default_rig
from ..controller.linear import torque_loop_linear
from .discrete import worm_plant_inertia
from .loop_response import firmware_of, law_response

__all__ = ["DriveFit", "fit_drive", "loop_response", "compare_drive", "COHERENCE_FLOOR"]

#: floor of 1 - coherence in the weights (a noise-free line, coherence 1, would weigh
#: infinitely): the 1e-6 relative variance of 7-significant-digit logged columns (logs.DIGITS)
COHERENCE_FLOOR = 1e-6
#: bounds of the fit: delay in [0, MAX_DELAY_SAMPLES] samples, lag in [0, MAX_LAG_SAMPLES] T
MAX_DELAY_SAMPLES = 6.0
MAX_LAG_SAMPLES = 6.0
#: an estimate this close to a bound of the fit [samples] is at the bound
AT_BOUND_SAMPLES = 1e-3
#: beyond this |correlation| of delay and lag (or a delay standard error above half a sample)
#: the fit measures only their sum, and its notes say so
SEPARABLE_CORRELATION = 0.9


def loop_response(params, c: LoopController, w_rad_s, delay_samples: float, current_lag_s: float,
                  mu: float = 0.0, viscous_Nm_s_per_rad: float | None = None) -> np.ndarray:
    """G(exp(j w T)) of the sampled loop of controller ``c`` on the plant of ``params`` at worm
    friction ``mu`` with the given delay and lag (the bench's viscous friction by default):
    :func:`rsea_design.controller.linear.torque_loop_linear` of :func:`.loop_response.firmware_of`."""
    a, j = worm_plant_inertia(params, mu)
    a3 = default_rig("crsea").motor_friction_a3_Nm_s_per_rad if viscous_Nm_s_per_rad is None \
        else float(viscous_Nm_s_per_rad)
    sys = torque_loop_linear(firmware_of(c, params), a, j, viscous_Nm_s_per_rad=a3,
                             current_lag_s=float(current_lag_s), delay_samples=float(delay_samples))
    z = np.exp(1j * np.asarray(w_rad_s, dtype=float) * c.sample_time_s)
    am, bm, cm, dm = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    eye = np.eye(am.shape[0])
    return np.array([(cm @ np.linalg.solve(zi * eye - am, bm) + dm)[0, 0] for zi in z])


@dataclasses.dataclass(frozen=True)
class DriveFit(Result):
    """Delay and current-loop lag estimated from closed-loop FRFs, with standard errors.

    ``sum_delay_s``: ``delay_samples T + current_lag_s`` (what the phase measures when the two
    are correlated) and its standard error. ``rms_residual``: unweighted RMS of the complex log
    error at the lines used (log magnitude and phase in rad together). ``lines_saturated``:
    lines left out because their command amplitude exceeds the torque limit.
    """

    kind = "drive_fit"
    delay_samples: float
    stderr_delay_samples: float
    current_lag_s: float
    stderr_current_lag_s: float
    correlation: float
    sum_delay_s: float
    stderr_sum_delay_s: float
    sample_time_s: float
    n_frfs: int
    n_lines: int
    lines_saturated: int
    max_frequency_rad_s: float
    rms_residual: float
    worm_friction_mu: float
    controller: LoopController
    sources: tuple[str, ...]
    notes: tuple[str, ...] = ()


def _command_ratio(g, c: LoopController, w, params) -> np.ndarray:
    """|u / tau_D| of the measured loop (module docstring), from G and the law alone:
    u = tau_D / (N_S N_W) + C (1 - G) tau_D + H G tau_D / g."""
    cz, h = law_response(firmware_of(c, params), w)
    gs = params.n_spur * params.spring_k_Nm_per_rad / params.n_worm
    return np.abs(1.0 / (params.n_spur * params.n_worm) + cz * (1 - g) + h * g / gs)


def fit_drive(frfs, controller: LoopController, params, *, mu: float = 0.0,
              viscous_Nm_s_per_rad: float | None = None, torque_limit_Nm: float | None = None,
              start: tuple[float, float] = (0.5, 0.5)) -> DriveFit:
    """Fit the delay [samples] and current-loop lag [s] of the sampled loop to closed-loop FRFs.

    Parameters
    ----------
    frfs : list of Frf
        Closed-loop FRFs tau_D -> tau_O measured with ``controller`` (no Q loop).
    controller : LoopController
        The measurement controller (gains, c_I, I_E, sample time, filters).
    params : CrseaParams
        The actuator (spring, gears, I_ww, I_M, worm geometry).
    mu : float
        Worm friction of the plant (the plant stage's).
    viscous_Nm_s_per_rad : float, optional
        Motor viscous friction (default the bench's, as the sampled-loop check).
    torque_limit_Nm : float, optional
        Lines whose command amplitude exceeds it are left out (needs ``amplitude_Nm`` metadata).
    start : (delay, lag) in samples
        Start of the fit.
    """
    ts = controller.sample_time_s
    ws, gs, vs, sat, sources = [], [], [], 0, []
    for f in frfs:
        w = np.asarray(f.w_rad_s, dtype=float)
        g = np.asarray(f.response, dtype=complex)
        keep = w < math.pi / ts
        amp = f.metadata.get("amplitude_Nm")
        if torque_limit_Nm is not None and amp is not None:
            ok = float(amp) * _command_ratio(g, controller, w, params) <= float(torque_limit_Nm)
            sat += int(np.sum(keep & ~ok))
            keep &= ok
        coh = None if f.coherence is None else np.asarray(f.coherence, dtype=float)
        v = np.ones(w.size) if coh is None else coh / np.maximum(1 - coh, COHERENCE_FLOOR)
        ws.append(w[keep])
        gs.append(g[keep])
        vs.append(v[keep])
        sources.append(f.source or "FRF")
    w, g, v = np.concatenate(ws), np.concatenate(gs), np.concatenate(vs)
    if w.size < 3:
        raise IdentificationError(f"drive fit: {w.size} usable FRF line(s) (of which {sat} left out "
                                  "at the torque limit); expected at least 3")
    wu, inv = np.unique(w, return_inverse=True)
    sq = np.sqrt(v / np.mean(v))

    def resid(x):
        gm = loop_response(params, controller, wu, x[0], x[1] * ts, mu, viscous_Nm_s_per_rad)[inv]
        e = np.log(gm / g)
        e = e.real + 1j * np.angle(np.exp(1j * e.imag))
        return np.concatenate([sq * e.real, sq * e.imag])

    sol = least_squares(resid, x0=np.asarray(start, dtype=float), bounds=(
        [0.0, 0.0], [MAX_DELAY_SAMPLES, MAX_LAG_SAMPLES]), x_scale=[1.0, 1.0], diff_step=1e-4)
    jac = sol.jac
    m, p = sol.fun.size, 2
    s2 = float(np.sum(sol.fun**2)) / max(m - p, 1)
    notes = []
    jtj = jac.T @ jac
    if np.linalg.cond(jtj) < 1e12:
        cov = s2 * np.linalg.inv(jtj)
        se_d, se_l = math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1]) * ts
        corr = float(cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1]))
    else:
        # delay and lag act alike on every line: only their sum is measured (its direction
        # is the one the data see; the pseudo-inverse gives its variance)
        cov = s2 * np.linalg.pinv(jtj, rcond=1e-12)
        se_d = se_l = math.inf
        corr = -1.0
        notes.append("delay and lag are not separable on these lines (J^T J singular): only "
                     "their sum is estimated")
    se_sum = math.sqrt(max(cov[0, 0] + cov[1, 1] + 2 * cov[0, 1], 0.0)) * ts
    wmax = float(w.max())
    if math.isfinite(se_d) and (se_d > DISAGREE_SAMPLES or abs(corr) > SEPARABLE_CORRELATION):
        # e.g. the shipped 4 kHz logs: lines up to 400 rad/s, where a whole sample of delay is
        # 0.1 rad of phase and the lag's magnitude drop (w tau_c)^2/2 below 1e-3
        notes.append(
            f"delay and lag not separated: correlation {corr:.3f}, standard errors "
            f"{se_d:.2g} samples (delay) and {se_l / ts:.2g} samples (lag); only their sum "
            f"d T + tau_c = {(sol.x[0] + sol.x[1]) * ts:.3g} +- {se_sum:.2g} s "
            f"({sol.x[0] + sol.x[1]:.3g} +- {se_sum / ts:.2g} samples) is measured: the lines "
            f"reach {wmax:.4g} rad/s, where one sample of delay is {wmax * ts:.3g} rad of phase "
            "(measure lines nearer pi/T to split them)")
    for k, name in ((0, "delay"), (1, "lag")):
        ub = (MAX_DELAY_SAMPLES, MAX_LAG_SAMPLES)[k]
        if sol.x[k] <= AT_BOUND_SAMPLES or sol.x[k] >= ub - AT_BOUND_SAMPLES:
            notes.append(f"the {name} is at the bound of the fit ({sol.x[k]:.3g} samples); its "
                         "standard error assumes an interior optimum")
    raw = np.concatenate([sol.fun[: m // 2], sol.fun[m // 2:]]) / np.concatenate([sq, sq])
    return DriveFit(
        delay_samples=float(sol.x[0]), stderr_delay_samples=float(se_d),
        current_lag_s=float(sol.x[1] * ts), stderr_current_lag_s=float(se_l), correlation=corr,
        sum_delay_s=float(sol.x[0] * ts + sol.x[1] * ts), stderr_sum_delay_s=float(se_sum),
        sample_time_s=ts, n_frfs=len(sources), n_lines=int(w.size), lines_saturated=int(sat),
        max_frequency_rad_s=wmax, rms_residual=float(np.sqrt(np.mean(raw**2) * 2)),
        worm_friction_mu=float(mu), controller=controller, sources=tuple(sources),
        notes=tuple(notes))


#: a disagreement is "more than the estimate's uncertainty" beyond this many standard errors
#: (two: the 95 % interval of a normal estimate; one would flag a third of agreeing drives)
DISAGREE_STDERRS = 2.0
#: ... or beyond half a sample
DISAGREE_SAMPLES = 0.5


def compare_drive(fit: DriveFit, stated_delay_samples: float, stated_current_lag_s: float,
                  where: str = "the drive", stated_sample_time_s: float | None = None) -> list[str]:
    """Named warnings when the estimate and the stated (or assumed) drive disagree by more than
    :data:`DISAGREE_SAMPLES` or by more than :data:`DISAGREE_STDERRS` standard errors: the
    effective delay ``delay T + lag`` (what the phase measures) always; the delay alone when
    the fit determines it to better than half a sample (its standard error below that; with
    the lag and delay correlated it is not). ``stated_sample_time_s``: the drive's sample time
    when it is not the FRFs' (the delay is compared in seconds).
    """
    ts = fit.sample_time_s
    out = []
    if stated_sample_time_s is not None and not math.isclose(stated_sample_time_s, ts, rel_tol=1e-9):
        # the drive's delay is in its own samples: compare seconds, in the FRFs' samples
        stated_delay_samples = float(stated_delay_samples) * float(stated_sample_time_s) / ts
        where += (f" (its delay in samples of T = {stated_sample_time_s:g} s, here in the FRFs' "
                  f"T = {ts:g} s)")
    d_sum = (fit.sum_delay_s - (float(stated_delay_samples) * ts + float(stated_current_lag_s))) / ts
    se_sum = fit.stderr_sum_delay_s / ts
    if abs(d_sum) > DISAGREE_SAMPLES or abs(d_sum) > DISAGREE_STDERRS * se_sum:
        out.append(
            f"drive delay disagrees with the FRFs: {where} has delay_samples = "
            f"{stated_delay_samples:g} and current_lag_s = {stated_current_lag_s:g} s, an effective "
            f"delay of {stated_delay_samples + stated_current_lag_s / ts:.3g} samples; the "
            f"closed-loop FRFs give {fit.sum_delay_s / ts:.3g} +- {se_sum:.2g} samples "
            f"({abs(d_sum):.3g} samples apart): state the measured drive.delay_samples and "
            "drive.current_lag_s, or check the controller the FRFs were measured with")
    dd = fit.delay_samples - float(stated_delay_samples)
    se_d = fit.stderr_delay_samples
    if se_d < DISAGREE_SAMPLES and (abs(dd) > DISAGREE_SAMPLES or abs(dd) > DISAGREE_STDERRS * se_d):
        out.append(f"drive delay_samples disagrees with the FRFs: {where} has "
                   f"{stated_delay_samples:g}, the FRFs give {fit.delay_samples:.3g} +- {se_d:.2g} "
                   f"samples ({abs(dd):.3g} apart)")
    return out
