"""The discrete closed loop of the cRSEA torque controller, linearized, as the bench runs it.

The firmware's equations (see :mod:`rsea_design.bench.sim`) without quantization,
noise, saturation and Coulomb friction, at sample time T::

    theta_M = z^-nd P_zoh(z) u              P(s) = 1 / ((J s^2 + a3 s + k/(N_W A)) (tau_c s + 1))
    tau_O   = (N_S k / N_W) theta_M         (knee frame fixed)
    u       = ie_scale I_E F(z) (1 - z^-1)^2 / T^2 theta_M + r/(N_S N_W) + C(z) (r - tau_O)
    C(z)    = K_P + K_D (1 - a_d)(1 - z^-1) / (T (1 - a_d z^-1)) + K_I T / (1 - z^-1)
    r       = tau_D - Q(z) z^-1 (tau_O - r)  (one-sample delay of the Q loop)

with J = I_ww/(N_W A) + I_M the motor-side inertia for the worm amplification
A(phi, mu), F(z) the acceleration-estimate biquad and a_d = exp(-w_d T). The
closed-loop poles are the eigenvalues of the interconnection (python-control
``interconnect``, built once for the whole toolkit by
:func:`rsea_design.controller.linear.torque_loop_linear`, which the export's check
uses too); the loop is stable when all have |z| < 1.

The firmware a design runs is its own: :func:`firmware_rig` is the shipped bench (current
lag, delay, encoders, motor friction) at the design's sample time with the design's
derivative filter, acceleration filter F(z) and damping, and ``ie_scale`` carries its
inertia-cancellation gain c_I (:func:`sampled_loop_check`, the Monte Carlo and
``pid: optimize`` all check that firmware, not the 4 kHz bench's 3000 rad/s filters).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..bench.rig import default_rig, drive_rig
from ..bench.sim import firmware_design
from ..controller.design import ControllerDesign
from ..controller.linear import (torque_loop_linear, torque_loop_motor_disturbance,
                                 torque_loop_open_at_command)
from ..drive import Drive
from ..errors import ConfigError
from ..models.worm import worm_amplification
from ..results import Result
from .margins import (LABEL, MARGIN_NAMES, FrictionCycle, LoopMargins, MarginTargets,
                      friction_limit_cycle, loop_margins, shortfall_lines, shortfalls,
                      unstable_margins, worst_margins)


def loop_design(params, rig, pid, ie_scale: float = 1.0, q_sos=()) -> ControllerDesign:
    """The bench firmware's torque controller as a :class:`~rsea_design.controller.ControllerDesign`.

    PID with backward-Euler integrator and the rig's first-order derivative filter,
    the rig's acceleration biquad, I_E scaled by ``ie_scale`` in the inertia term; Q(z) as
    the firmware's sections ``q_sos`` (none: :func:`discrete_loop` passes Q(z) itself).
    """
    kp, ki, kd = (pid.KP, pid.KI, pid.KD) if hasattr(pid, "KP") else (float(g) for g in pid)
    # the bench's own firmware design (the one the bench simulates), without the output clamp
    # (the linear loop has no saturation), with Q(z) as the given sections
    return dataclasses.replace(firmware_design(params, rig, (kp, ki, kd), None, ie_scale),
                               torque_limit_Nm=math.inf,
                               q_sos=tuple(tuple(float(c) for c in sec) for sec in q_sos))


def worm_plant_inertia(params, mu: float) -> tuple[float, float]:
    """(A, J) of the plant at worm friction ``mu``: the amplification A(phi, mu) of [TMECH12]
    eq. 3 and the motor-side inertia ``J = I_ww / (N_W A) + I_M`` (the sampled-loop check's and
    the export's, :func:`rsea_design.export.check_design`, one formula).

    >>> from rsea_design.params import load_params
    >>> a, j = worm_plant_inertia(load_params("kong2012_crsea"), 0.0)
    >>> round(a, 9), round(j * 1e4, 4)      # A(phi, 0) of the set's geometry: N_W to 3e-10
    (10.000000003, 4.255)
    """
    a = float(worm_amplification(params.worm_angle_rad, float(mu), params.worm_radius_ratio))
    return a, params.worm_wheel_inertia_kg_m2 / (params.n_worm * a) + params.motor_inertia_kg_m2


def discrete_loop(params, rig, pid, q_z=None, mu: float | None = None, ie_scale: float = 1.0,
                  motor_friction_a3_Nm_s_per_rad: float | None = None, q_sos=()):
    """Linear discrete closed loop tau_D -> tau_O (python-control StateSpace, dt = T).

    Built by :func:`rsea_design.controller.linear.torque_loop_linear` (the firmware's
    difference equations) for the controller of :func:`loop_design` and the bench's
    plant (current lag, delay, viscous friction, worm amplification A(phi, mu)).

    Parameters
    ----------
    params : CrseaParams
        The actuator.
    rig : RigSpec
        The bench (sample time, current lag, delay, filters, true mu).
    pid : PidGains or (KP, KI, KD)
    q_z : (num_z, den_z), optional
        Discrete Q (descending powers of z); None: PID loop only.
    mu : float, optional
        Worm friction of the plant (default ``rig.worm_mu_true``).
    ie_scale : float
        Scale of I_E in the controller's inertia cancellation.
    q_sos : sequence of (b0, b1, b2, a1, a2), optional
        Q(z) as the firmware's second-order sections (in place of ``q_z``).
    """
    return torque_loop_linear(*_loop_args(params, rig, pid, q_z, mu, ie_scale,
                                          motor_friction_a3_Nm_s_per_rad, q_sos))


def discrete_open_loop(params, rig, pid, q_z=None, mu: float | None = None, ie_scale: float = 1.0,
                       q_sos=()):
    """The loop of :func:`discrete_loop` broken at the motor command (the loop gain L(z) of
    :func:`rsea_design.controller.linear.torque_loop_open_at_command`, for the margins)."""
    return torque_loop_open_at_command(*_loop_args(params, rig, pid, q_z, mu, ie_scale, None, q_sos))


def _loop_args(params, rig, pid, q_z, mu, ie_scale, motor_friction_a3_Nm_s_per_rad, q_sos):
    mu_v = rig.worm_mu_true if mu is None else float(mu)
    if not (np.isfinite(mu_v) and mu_v >= 0):
        raise ConfigError(f"mu: found {mu_v}, expected >= 0")
    a, J = worm_plant_inertia(params, mu_v)
    a3 = rig.motor_friction_a3_Nm_s_per_rad if motor_friction_a3_Nm_s_per_rad is None \
        else motor_friction_a3_Nm_s_per_rad
    qz = None if q_z is None else tuple(np.atleast_1d(np.asarray(v, dtype=float)) for v in q_z)
    return (loop_design(params, rig, pid, ie_scale, q_sos), a, J, float(a3),
            float(rig.current_lag_s), float(rig.delay_samples), qz)


@dataclasses.dataclass(frozen=True)
class DiscreteCheck(Result):
    """Stability of the discrete closed loop at nominal and over a range of worm friction mu."""

    kind = "discrete_check"
    ts_s: float
    with_q: bool
    nominal_mu: float
    nominal_max_pole_abs: float
    nominal_stable: bool
    mu_grid: tuple[float, ...]
    max_pole_abs: tuple[float, ...]
    all_stable: bool
    stable_mu_min: float
    stable_mu_max: float
    ie_scale: float
    #: the firmware's filters the loop was checked with (the rig's; NaN: a result from before)
    derivative_filter_cutoff_rad_s: float = math.nan
    accel_filter_cutoff_rad_s: float = math.nan
    #: the plant's non-idealities the loop was checked with (the drive's first-order current-loop
    #: lag and transport delay in samples, fractional allowed; the bench's motor viscous friction
    #: a3); NaN lag: a result from before they were recorded (the export then checks the
    #: idealized plant, with a note)
    current_lag_s: float = math.nan
    delay_samples: float = 0.0
    motor_viscous_Nm_s_per_rad: float = math.nan
    #: the margins of the loop broken at the motor command (:mod:`.margins`): at the nominal mu,
    #: at each grid mu, the worst over both; none (NaN) where the loop is unstable; None: a
    #: result from before they were computed
    margin_targets: MarginTargets | None = None
    nominal_margins: LoopMargins | None = None
    margins: tuple[LoopMargins, ...] = ()
    worst_margins: LoopMargins | None = None
    #: one line per margin below its target (value, target, remedy); empty: all met
    margin_shortfalls: tuple[str, ...] = ()
    #: the Coulomb-friction limit cycle the describing function predicts at the nominal mu
    #: (:func:`.margins.friction_limit_cycle`: frequency, output p-p per N m of motor Coulomb
    #: friction), which no margin sees; None: unstable, or a result from before
    friction_cycle: FrictionCycle | None = None

    @property
    def meets_margin_targets(self) -> bool:
        """Stable over the grid with every margin at its target (True for a result from before
        the margins were computed)."""
        return self.all_stable and self.nominal_stable and not self.margin_shortfalls


def loop_margins_at(params, rig, pid, q_z=None, mu: float | None = None, ie_scale: float = 1.0,
                    q_sos=(), stable: bool = True) -> LoopMargins:
    """The margins of the sampled loop at worm friction ``mu`` (:func:`discrete_open_loop`);
    none (NaN) when the closed loop is not ``stable``."""
    if not stable:
        return unstable_margins()
    return loop_margins(discrete_open_loop(params, rig, pid, q_z, mu=mu, ie_scale=ie_scale,
                                           q_sos=q_sos))


def discrete_check(params, rig, pid, q_z=None, mu_range: tuple[float, float] = (0.15, 0.35),
                   n_mu: int = 21, ie_scale: float = 1.0,
                   nominal_mu: float | None = None, q_sos=(),
                   targets: MarginTargets | None = None) -> DiscreteCheck:
    """Largest closed-loop |pole| at the nominal mu and on a grid over ``mu_range``.

    ``nominal_mu``: the worm friction of the nominal plant (default the rig's
    ``worm_mu_true``; a study passes the identified one).

    ``q_sos``: Q(z) as the firmware's sections, in place of ``q_z``.

    ``stable_mu_min``/``stable_mu_max``: the smallest/largest grid mu with a stable loop
    (nan when none).

    ``targets``: margin targets (:class:`~.margins.MarginTargets`); given, the margins of the
    loop broken at the motor command are computed at the nominal mu and at each grid mu, and
    each one below its target is a line of ``margin_shortfalls``.

    >>> from rsea_design.bench import default_rig
    >>> from rsea_design.params import load_params
    >>> chk = discrete_check(load_params("kong2012_crsea"), default_rig("crsea"),
    ...                      (5.0, 25.08, 0.2508), n_mu=3)
    >>> chk.nominal_stable
    True
    """
    if not (0 <= mu_range[0] <= mu_range[1]) or n_mu < 1:
        raise ConfigError(f"mu_range: found {mu_range} with n_mu={n_mu}, expected 0 <= lo <= hi, n_mu >= 1")

    def maxpole(mu):
        sys = discrete_loop(params, rig, pid, q_z, mu=mu, ie_scale=ie_scale, q_sos=q_sos)
        p = np.linalg.eigvals(sys.A) if sys.nstates else np.zeros(0)
        return float(np.max(np.abs(p))) if len(p) else 0.0

    mu0 = rig.worm_mu_true if nominal_mu is None else float(nominal_mu)
    nom = maxpole(mu0)
    grid = np.linspace(mu_range[0], mu_range[1], n_mu)
    mp = [maxpole(m) for m in grid]
    ok = [m < 1.0 for m in mp]
    st = grid[np.array(ok)]
    extra: dict = {}
    if targets is not None:
        def marg(mu, stable):
            return loop_margins_at(params, rig, pid, q_z, mu, ie_scale, q_sos, stable)
        nom_m = marg(mu0, nom < 1.0)
        grid_m = tuple(marg(float(g), o) for g, o in zip(grid, ok))
        worst = worst_margins([nom_m, *grid_m])
        lines: list[str] = []
        # one line per margin short of its target, where it is worst (stable points only)
        worst_at: dict[str, tuple[float, str, LoopMargins]] = {}
        for where, m, stable in ((f"worm friction mu = {mu0:g} (nominal)", nom_m, nom < 1.0),
                                 *((f"worm friction mu = {float(g):g}", m, o)
                                   for g, m, o in zip(grid, grid_m, ok))):
            for name, v, _t, _u in shortfalls(m, targets) if stable else ():
                badness = v if name == "peak_sensitivity_db" else -v
                if name not in worst_at or badness > worst_at[name][0]:
                    worst_at[name] = (badness, where, m)
        for name in MARGIN_NAMES:
            if name in worst_at:
                _, where, m = worst_at[name]
                lines += [x for x in shortfall_lines(m, targets, where) if x.startswith(LABEL[name])]
        fc = None
        if nom < 1.0:
            ps = torque_loop_motor_disturbance(*_loop_args(params, rig, pid, q_z, mu0, ie_scale,
                                                           None, q_sos))
            fc = friction_limit_cycle(ps, params.n_spur * params.spring_k_Nm_per_rad / params.n_worm)
        extra = dict(margin_targets=targets, nominal_margins=nom_m, margins=grid_m,
                     worst_margins=worst, margin_shortfalls=tuple(lines), friction_cycle=fc)
    return DiscreteCheck(ts_s=rig.sample_time_s, with_q=q_z is not None or bool(q_sos), nominal_mu=mu0,
                         nominal_max_pole_abs=nom, nominal_stable=nom < 1.0,
                         mu_grid=tuple(float(g) for g in grid), max_pole_abs=tuple(mp),
                         all_stable=all(ok), stable_mu_min=float(st.min()) if len(st) else math.nan,
                         stable_mu_max=float(st.max()) if len(st) else math.nan,
                         ie_scale=float(ie_scale),
                         derivative_filter_cutoff_rad_s=float(rig.derivative_filter_cutoff_rad_s),
                         accel_filter_cutoff_rad_s=float(rig.accel_filter_cutoff_rad_s),
                         current_lag_s=float(rig.current_lag_s),
                         delay_samples=float(rig.delay_samples),
                         motor_viscous_Nm_s_per_rad=float(rig.motor_friction_a3_Nm_s_per_rad),
                         **extra)


def bench_rig(sample_time_s: float, derivative_filter_cutoff_rad_s: float | None = None,
              accel_filter_cutoff_rad_s: float | None = None,
              accel_filter_damping: float | None = None, drive: Drive | None = None):
    """The shipped cRSEA bench (``default_rig("crsea")``) running a firmware of its own on
    ``drive`` (a parameter set's :class:`~rsea_design.drive.Drive`).

    Sample time and filters are the firmware's; the current lag, delay, encoders and torque
    limit the drive's (default the shipped set's, ``kong2012_crsea``: the bench's own); the
    motor friction the bench's. A filter given as None is the drive's (damping 0.7); a
    derivative cut-off of 0 is no filter (a_d = exp(-inf T) = 0).

    >>> bench_rig(1e-3, 3000.0, 785.0).accel_filter_cutoff_rad_s
    785.0
    """
    base = default_rig("crsea") if drive is None else drive_rig(default_rig("crsea"), drive)

    def pick(v, default):
        return default if v is None or not math.isfinite(v) else float(v)

    wd = pick(derivative_filter_cutoff_rad_s, base.derivative_filter_cutoff_rad_s)
    wa = pick(accel_filter_cutoff_rad_s, base.accel_filter_cutoff_rad_s)
    if wa == 0.0:
        raise ConfigError("acceleration filter cut-off: found 0 (no filter); the bench runs the "
                          "acceleration estimate through its low-pass: expected a cut-off in "
                          f"(0, pi/T = {math.pi / sample_time_s:.0f}) rad/s")
    return dataclasses.replace(
        base, sample_time_s=float(sample_time_s),
        derivative_filter_cutoff_rad_s=math.inf if wd == 0.0 else wd,
        accel_filter_cutoff_rad_s=wa,
        accel_filter_damping=pick(accel_filter_damping, base.accel_filter_damping))


def firmware_rig(discrete, drive: Drive | None = None):
    """The bench running the firmware of ``discrete`` (a
    :class:`~rsea_design.synthesis.qfilter.DiscreteController`) on ``drive``: its sample time,
    derivative filter and acceleration filter, as the C header runs them (:func:`bench_rig`).

    A result from before the filters were recorded (NaN cut-offs) ran the bench firmware's.
    """
    return bench_rig(float(discrete.ts_s), discrete.pid.d_filter_cutoff_rad_s,
                     discrete.accel_filter_cutoff_rad_s, discrete.accel_filter_damping, drive)


def sampled_loop_check(params, ctl, plant, mu_range: tuple[float, float] | None = None,
                       n_mu: int = 11, targets: MarginTargets | None = None) -> DiscreteCheck:
    """The one check of the sampled firmware loop, used by ``synthesize`` and the study alike.

    ``ctl``: a :class:`~rsea_design.synthesis.qfilter.TorqueController` (its PID, Q(z) and
    firmware: derivative filter, acceleration filter F(z), inertia-cancellation gain c_I);
    ``plant``: a :class:`~rsea_design.analysis.plant.WormPlant` (the nominal worm friction: the
    identified one when there is an inertia log, else the parameter set's). The controller is
    the design's firmware as the C header runs it (:func:`firmware_rig`, c_I as ``ie_scale``),
    on the parameter set's actuator (its spring, gears, I_ww, I_M: J at A(mu)) and drive
    (``params.drive``: current lag and delay, fractional allowed) with the shipped bench's
    viscous friction; the grid spans ``mu_range`` (default the
    plant's range). Q(z) is the firmware's cascade of sections (``q_sos``) when the result
    has them, as the export's check (:func:`rsea_design.export.check_design`) evaluates it.
    The margins are checked against ``targets`` (default :data:`~.margins.DEFAULT_TARGETS`).
    """
    fw = ctl.discrete
    rng = tuple(mu_range) if mu_range is not None else tuple(plant.mu_range)
    sos = tuple(fw.q_sos) if fw.q_sos and all(math.isfinite(c) for s in fw.q_sos for c in s) else ()
    return discrete_check(params, firmware_rig(fw, params.drive), ctl.pid,
                          None if sos else (list(fw.q_num), list(fw.q_den)),
                          mu_range=rng, n_mu=n_mu, nominal_mu=plant.worm_friction_mu,
                          ie_scale=float(fw.inertia_compensation), q_sos=sos,
                          targets=MarginTargets() if targets is None else targets)
