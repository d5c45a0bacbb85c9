"""The virtual rig: its settings (:class:`RigSpec`) and CasADi building blocks.

A real bench differs from the ideal model of :mod:`rsea_design.models` in ways
that every identification and design downstream has to survive:

- the controller runs at a fixed sample time T (RSEA 1 ms, cRSEA 0.25 ms) and
  holds its output (zero-order hold) while the plant is integrated at
  ``plant_substeps`` per sample (>= 8 kHz);
- the commanded motor torque is clipped at ``torque_limit_Nm`` (amplifier /
  stall torque) and reaches the shaft through a first-order current loop with
  time constant ``current_lag_s``, ``delay_samples`` samples late (transport
  delay: computation, bus, PWM update);
- the encoders count: angles are multiples of 2 pi / counts_per_rev, with
  count flicker from angle noise (noise added before the quantizer, so the
  logged angle still takes only multiples of the encoder step);
- the friction sticks and slips (Karnopp update of
  :func:`rsea_design.models.friction.stick_slip_velocity_step`), and the worm
  gear's true friction coefficient ``worm_mu_true`` may differ from the nominal 0
  (``default_rig("crsea_1khz")``: 0.2);
- randomness is seeded (numpy ``default_rng(seed)``), generated up front and fed
  to the simulation as inputs, so that a log is byte-identical for a seed.

The blocks below are CasADi Functions so that a closed-loop simulator can
compose one controller sample and run it with ``mapaccum``:

======================  ====================================================
:func:`quantizer`        ``q(x) -> x_q``, nearest multiple of 2 pi / cpr
:func:`lag_step`         ``(y, u) -> y_next``, exact first-order lag over h
:func:`delay_line`       ``(buf[n], u) -> (y, buf_next)``, n-sample delay
:func:`saturation`       ``u -> clip(u, -limit, limit)``
:func:`plant_substep`    the model's stick-slip step (``models.*.stick_slip_step``)
:func:`plant_sample`     one controller sample: lag + substeps under ZOH
======================  ====================================================

>>> rig = default_rig("crsea")
>>> rig.sample_time_s, rig.plant_substeps
(0.00025, 2)
>>> float(quantizer(2000)(0.0040))  # nearest count of a 2000-count encoder
0.0031415926535897933
"""

from __future__ import annotations

import dataclasses
import functools
import math

import casadi as ca
import numpy as np

from ..drive import Drive
from ..errors import ConfigError
from ..models import crsea as _crsea
from ..models import rsea as _rsea
from ..params import load_params
from ..results import Result

ACTUATORS = ("rsea", "crsea")


#: significant digits of the float metadata of a log (fixed, so that a last-bit difference of
#: another numpy or libm build does not change the file; the columns have ``logs.DIGITS``)
META_DIGITS = 12


def meta_float(x: float) -> str:
    """``x`` rounded to :data:`META_DIGITS` significant digits, in Python's shortest form.

    >>> meta_float(50.310304925409056), meta_float(50.31030492540905)
    ('50.3103049254', '50.3103049254')
    >>> meta_float(4096.0), meta_float(31.124000000000002), meta_float(2e-05)
    ('4096.0', '31.124', '2e-05')
    """
    return repr(float(f"{float(x):.{META_DIGITS}g}"))


@dataclasses.dataclass(frozen=True)
class RigSpec(Result):
    """Settings of a virtual test bench (everything the ideal model lacks).

    Attributes
    ----------
    actuator : str
        ``"rsea"`` [JMD11] or ``"crsea"`` [TMECH12].
    sample_time_s : float
        Controller sample time T (ZOH on the motor torque command).
    plant_substeps : int
        Plant integration steps per sample (T / substeps <= 1e-4 s).
    encoder_counts_per_rev : float
        Motor encoder counts per revolution (quadrature counts).
    output_encoder_counts_per_rev : float
        Counts per revolution of the second encoder (RSEA: knee side theta_H;
        cRSEA: small spur gear theta_S).
    angle_noise_std_rad : float
        Standard deviation of the angle noise added before quantization.
    torque_sensor_noise_std_Nm : float
        Noise of the load cell / measured output torque.
    torque_limit_Nm : float
        Motor torque saturation (cRSEA: Maxon RE40 stall torque).
    current_lag_s : float
        Time constant of the first-order current loop.
    delay_samples : int or float
        Transport delay of the motor command, in samples (a drive's
        :attr:`~rsea_design.drive.Drive.delay_samples`). The simulator delays by whole samples
        (a fractional delay is refused there); the linear analysis
        (:func:`rsea_design.analysis.discrete_loop`) takes a fractional one.
    worm_mu_true : float
        The rig's true worm friction coefficient (cRSEA; nominal is 0).
    motor_friction_a1_Nm, motor_friction_a2_Nm, motor_friction_a3_Nm_s_per_rad : float
        cRSEA motor-side bias, Coulomb and viscous friction (stick-slip).
    accel_filter_cutoff_rad_s, accel_filter_damping : float
        Second-order low-pass applied to the double difference of the motor
        encoder that gives the controller's acceleration estimate.
    derivative_filter_cutoff_rad_s : float
        First-order low-pass of the PID's derivative term.
    seed : int
        Seed of the rig's noise for simulators that take no seed of their own (the
        SMC walking simulator); :func:`run_experiment` and :func:`simulate_torque_loop`
        use their ``seed`` argument.
    """

    kind = "rig_spec"
    actuator: str
    sample_time_s: float = 1e-3
    plant_substeps: int = 10
    encoder_counts_per_rev: float = 2000.0
    output_encoder_counts_per_rev: float = 4096.0
    angle_noise_std_rad: float = 0.0
    torque_sensor_noise_std_Nm: float = 0.0
    torque_limit_Nm: float = 2.29
    current_lag_s: float = 2e-4
    delay_samples: int | float = 1
    worm_mu_true: float = 0.0
    motor_friction_a1_Nm: float = 0.0
    motor_friction_a2_Nm: float = 0.0
    motor_friction_a3_Nm_s_per_rad: float = 0.0
    accel_filter_cutoff_rad_s: float = 300.0
    accel_filter_damping: float = 0.7
    derivative_filter_cutoff_rad_s: float = 300.0
    seed: int = 0

    def __post_init__(self):
        if self.actuator not in ACTUATORS:
            raise ConfigError(f"RigSpec.actuator: found {self.actuator!r}, expected one of {ACTUATORS}")
        checks = [
            ("sample_time_s", self.sample_time_s > 0, "> 0"),
            ("plant_substeps", int(self.plant_substeps) == self.plant_substeps and self.plant_substeps >= 1,
             "an integer >= 1"),
            ("encoder_counts_per_rev", self.encoder_counts_per_rev > 0, "> 0"),
            ("output_encoder_counts_per_rev", self.output_encoder_counts_per_rev > 0, "> 0"),
            ("angle_noise_std_rad", self.angle_noise_std_rad >= 0, ">= 0"),
            ("torque_sensor_noise_std_Nm", self.torque_sensor_noise_std_Nm >= 0, ">= 0"),
            ("torque_limit_Nm", self.torque_limit_Nm > 0, "> 0"),
            ("current_lag_s", self.current_lag_s >= 0, ">= 0"),
            ("delay_samples", math.isfinite(self.delay_samples) and self.delay_samples >= 0,
             "a number of samples >= 0"),
            ("worm_mu_true", self.worm_mu_true >= 0, ">= 0"),
            ("motor_friction_a2_Nm", self.motor_friction_a2_Nm >= 0, ">= 0"),
            ("motor_friction_a3_Nm_s_per_rad", self.motor_friction_a3_Nm_s_per_rad >= 0, ">= 0"),
            ("accel_filter_cutoff_rad_s", self.accel_filter_cutoff_rad_s > 0, "> 0"),
            ("accel_filter_damping", self.accel_filter_damping > 0, "> 0"),
            ("derivative_filter_cutoff_rad_s", self.derivative_filter_cutoff_rad_s > 0, "> 0"),
        ]
        for name, ok, expected in checks:
            if not ok:
                raise ConfigError(f"RigSpec.{name}: found {getattr(self, name)!r}, expected {expected}")
        if float(self.delay_samples) == int(self.delay_samples):   # whole samples: an int (metadata)
            object.__setattr__(self, "delay_samples", int(self.delay_samples))

    def whole_delay_samples(self) -> int:
        """The delay in whole samples, as the simulator's delay line holds it (ConfigError for a
        fractional one)."""
        if not isinstance(self.delay_samples, int):
            raise ConfigError(f"RigSpec.delay_samples: found {self.delay_samples:g}, expected whole "
                              "samples: the bench simulates whole samples of delay (the sampled-loop "
                              "analysis takes a fractional one)")
        return self.delay_samples

    @property
    def substep_s(self) -> float:
        """Plant integration step h = T / substeps [s]."""
        return self.sample_time_s / self.plant_substeps

    @property
    def encoder_step_rad(self) -> float:
        """Motor encoder resolution 2 pi / counts [rad]."""
        return 2 * math.pi / self.encoder_counts_per_rev

    def metadata(self) -> dict[str, str]:
        """The settings as ``rig_<field>`` log metadata."""
        return {f"rig_{f.name}": meta_float(getattr(self, f.name)) if isinstance(getattr(self, f.name), float)
                else str(getattr(self, f.name)) for f in dataclasses.fields(self)}


#: the named rigs of :func:`default_rig`: the actuator names give the shipped bench
#: (``"crsea"`` is ``"crsea_nominal"``, what ``data/logs/`` is made with); ``"crsea_1khz"`` is
#: the earlier cRSEA bench (``benchmarks/search_crsea_rig.py --rig NAME`` prints each against
#: [TMECH12])
RIG_NAMES = ("rsea", "crsea", "crsea_1khz", "crsea_nominal")


def default_rig(actuator: str) -> RigSpec:
    """The shipped bench for ``"rsea"`` [JMD11] or ``"crsea"`` [TMECH12], or a named rig.

    Names: :data:`RIG_NAMES`. ``"crsea"`` is ``"crsea_nominal"``: the paper's nominal
    model (ideal worm, mu = 0) with the values [TMECH12] does not print chosen by
    ``benchmarks/search_crsea_rig.py`` so that its printed figures hold together (4 kHz
    controller, 3000 rad/s derivative and acceleration filters, 50 us current loop,
    16-bit encoders; ``data/logs/README.md`` has the figure table).

    ``"crsea_1khz"`` is the earlier cRSEA bench, kept by name so that its findings (the
    mu = 0.2 analysis, the limit cycles at low mu) stay reproducible: the paper's PID
    (K_D = 0.251) on the motor inertia is a velocity feedback of gain
    N_S k K_D / N_W = 1.8 N m s/rad; sampled at 1 kHz it is stable only when the
    reflected inertia is large enough (K_D N_S k T / (N_W J) below about 1.6).
    With the nominal mu = 0 (J = I_E = 4.255e-4 kg m^2) that loop is unstable (one
    closed-loop pole at |z| = 1.18), so that rig's true worm friction is mu = 0.2
    (A = 3.5, J = 1.18e-3 kg m^2), which stabilizes it and puts the 2.29 N m
    stall-torque saturation at 1 N m near 120-130 rad/s; no transport delay beyond the
    ZOH, a 0.1 ms current loop, and 300 rad/s derivative and acceleration filters.

    >>> default_rig("crsea_nominal") == default_rig("crsea")
    True
    >>> default_rig("crsea_1khz").sample_time_s, default_rig("crsea_1khz").worm_mu_true
    (0.001, 0.2)
    """
    if actuator == "rsea":
        # the drive of bae2011_rsea.yaml: 1 ms, one sample of delay, 1 ms current loop, 4096-count
        # encoders, 15 N m, 200 rad/s filters
        return drive_rig(RigSpec(actuator="rsea", angle_noise_std_rad=2e-4,
                                 torque_sensor_noise_std_Nm=0.01), _shipped_drive("bae2011_rsea"))
    if actuator == "crsea_1khz":
        return RigSpec(actuator="crsea", encoder_counts_per_rev=4096.0, output_encoder_counts_per_rev=4096.0,
                       angle_noise_std_rad=2e-4, torque_sensor_noise_std_Nm=0.005, torque_limit_Nm=2.29,
                       current_lag_s=1e-4, delay_samples=0, worm_mu_true=0.2,
                       motor_friction_a1_Nm=0.0, motor_friction_a2_Nm=0.004,
                       motor_friction_a3_Nm_s_per_rad=2e-5, accel_filter_cutoff_rad_s=300.0,
                       accel_filter_damping=0.7, derivative_filter_cutoff_rad_s=300.0)
    if actuator in ("crsea", "crsea_nominal"):
        # benchmarks/search_crsea_rig.py: the best candidate with the parameter set's k = 12 N m/rad
        # (the search's overall best needs k = 10, a parameter-set change), on the paper's
        # nominal model; every value below is assumed (the paper prints none of them):
        # - 4 kHz controller: K_D N_S k T/(N_W I_E) = 1.06 < 1.6; linear gain margin x2.27;
        # - 3000 rad/s derivative and acceleration filters (x0 gain margin at a 0.1 ms current loop,
        #   x2.27 at 50 us; 1000 rad/s: x1.72);
        # - 50 us current loop (a 3.2 kHz servo amplifier);
        # - 16-bit (65536 counts/rev) encoders, count flicker 0.13 count: with 4096 counts the
        #   count steps through K_D saturate the command (walking error 80-100 %);
        # - no load-cell noise in the controller's tau_O (the paper computes it from the encoders);
        # - the ideal worm mu = 0, so the open-loop test measures I_E itself.
        # the drive (sample time, delay, current loop, encoders, torque limit, filters) is
        # kong2012_crsea.yaml's: 0.25 ms, no delay, 50 us, 65536 counts, 2.29 N m, 3000 rad/s
        drive = _shipped_drive("kong2012_crsea")
        step = 2 * math.pi / drive.encoder_counts_per_rev
        return drive_rig(RigSpec(actuator="crsea", plant_substeps=2, angle_noise_std_rad=0.13 * step,
                                 torque_sensor_noise_std_Nm=0.0, worm_mu_true=0.0,
                                 motor_friction_a1_Nm=0.0, motor_friction_a2_Nm=0.004,
                                 motor_friction_a3_Nm_s_per_rad=2e-5, accel_filter_damping=0.7), drive)
    raise ConfigError(f"default_rig: found {actuator!r}, expected one of {', '.join(RIG_NAMES)}")


@functools.lru_cache(maxsize=None)
def _shipped_drive(name: str) -> Drive:
    """The drive of a shipped parameter set (read once)."""
    return load_params(name).drive


#: the rig fields a :class:`~rsea_design.drive.Drive` sets (the same names)
DRIVE_FIELDS = ("sample_time_s", "delay_samples", "current_lag_s", "encoder_counts_per_rev",
                "output_encoder_counts_per_rev", "torque_limit_Nm", "derivative_filter_cutoff_rad_s",
                "accel_filter_cutoff_rad_s")


def drive_rig(rig: RigSpec, drive: Drive, keep_step: bool = False) -> RigSpec:
    """``rig`` running on ``drive``: its sample time, delay, current lag, encoders, torque limit
    and filters are the drive's (one source); the rest (noise, friction, substeps) the rig's;
    ``keep_step``: the substeps follow the drive's sample time so that the plant keeps the
    rig's integration step T/substeps (a named bench run on another actuator's drive).

    >>> from rsea_design.params import load_params
    >>> r = drive_rig(default_rig("crsea"), load_params("kong2012_crsea").with_drive("test", delay_samples=1).drive)
    >>> r.delay_samples, r.current_lag_s
    (1, 5e-05)
    """
    changes = {f: getattr(drive, f) for f in DRIVE_FIELDS}
    if keep_step:       # the plant keeps the rig's integration step T/substeps
        changes["plant_substeps"] = max(1, round(drive.sample_time_s * rig.plant_substeps
                                                 / rig.sample_time_s))
    return dataclasses.replace(rig, **changes)


# --------------------------------------------------------------------------- building blocks

def quantizer(counts_per_rev: float) -> ca.Function:
    """``q(x) -> x_q``: x rounded to the nearest multiple of 2 pi / counts_per_rev."""
    step = 2 * math.pi / counts_per_rev
    x = ca.SX.sym("x")
    return ca.Function("quantizer", [x], [step * ca.floor(x / step + 0.5)], ["x"], ["x_q"])


def lag_step(time_constant_s: float, h: float) -> ca.Function:
    """``(y, u) -> y_next``: first-order lag tau dy/dt = u - y, exact for u held over h.

    ``time_constant_s == 0`` passes u through.
    """
    y, u = ca.SX.sym("y"), ca.SX.sym("u")
    alpha = 1.0 if time_constant_s <= 0 else 1.0 - math.exp(-h / time_constant_s)
    return ca.Function("lag_step", [y, u], [y + alpha * (u - y)], ["y", "u"], ["y_next"])


def delay_line(n: int) -> ca.Function:
    """``(buf[n], u) -> (y, buf_next)``: y is u delayed by n calls (n = 0: y = u).

    ``buf[0]`` is the oldest value; for ``n == 0`` the buffer has size 1 and is unused.
    """
    n = int(n)
    buf, u = ca.SX.sym("buf", max(n, 1)), ca.SX.sym("u")
    if n == 0:
        return ca.Function("delay_line", [buf, u], [u, buf], ["buf", "u"], ["y", "buf_next"])
    nxt = ca.vertcat(buf[1:], u) if n > 1 else u
    return ca.Function("delay_line", [buf, u], [buf[0], nxt], ["buf", "u"], ["y", "buf_next"])


def saturation(limit: float) -> ca.Function:
    """``u -> clip(u, -limit, limit)``."""
    u = ca.SX.sym("u")
    return ca.Function("saturation", [u], [ca.fmin(ca.fmax(u, -limit), limit)], ["u"], ["y"])


def plant_substep(actuator: str, h: float) -> ca.Function:
    """The model's stick-slip step ``F(x[2], u, theta_ext, p) -> x_next[2]`` of length h.

    ``theta_ext`` is theta_H for the RSEA and theta_S for the cRSEA; ``p`` the
    model's parameter vector (:func:`plant_params`).
    """
    if actuator == "rsea":
        return _rsea.step_function(h)
    if actuator == "crsea":
        return _crsea.step_function(h)
    raise ConfigError(f"plant_substep: actuator {actuator!r}, expected one of {', '.join(ACTUATORS)}")


def plant_params(params, rig: RigSpec, free_output: bool = False) -> np.ndarray:
    """The plant parameter vector of a parameter set on a rig (the rig's true values).

    RSEA: (a1, a2, a3, I_M, k); ``free_output`` sets k = 0 (spring disconnected).
    cRSEA: :data:`rsea_design.models.crsea.PARAM_NAMES` with ``mu = rig.worm_mu_true``
    and the rig's motor friction.
    """
    if rig.actuator == "rsea":
        p = _rsea.param_vector(params)
        if free_output:
            p[4] = 0.0
        return p
    return _crsea.param_vector(params, mu=rig.worm_mu_true,
                               motor_friction=(rig.motor_friction_a1_Nm, rig.motor_friction_a2_Nm,
                                               rig.motor_friction_a3_Nm_s_per_rad))


def n_plant_params(actuator: str) -> int:
    """Length of the plant parameter vector."""
    return len(_rsea.PARAM_NAMES) if actuator == "rsea" else len(_crsea.PARAM_NAMES)


def plant_sample(rig: RigSpec) -> ca.Function:
    """One controller sample of the plant under ZOH.

    ``G(x[2], i, u_cmd, theta_ext, p) -> (x_next[2], i_next)``: the command
    ``u_cmd`` (already delayed) is clipped at the torque limit and held for T;
    over each of the ``plant_substeps`` substeps the shaft torque ``i`` follows
    it through the current lag and the plant takes one stick-slip step with
    ``theta_ext`` held.
    """
    h = rig.substep_s
    step = plant_substep(rig.actuator, h)
    lag = lag_step(rig.current_lag_s, h)
    sat = saturation(rig.torque_limit_Nm)
    x, i, u, th = ca.SX.sym("x", 2), ca.SX.sym("i"), ca.SX.sym("u_cmd"), ca.SX.sym("theta_ext")
    p = ca.SX.sym("p", n_plant_params(rig.actuator))
    us = sat(u)
    xk, ik = x, i
    for _ in range(int(rig.plant_substeps)):
        ik = lag(ik, us)
        xk = step(xk, ik, th, p)
    return ca.Function("plant_sample", [x, i, u, th, p], [xk, ik],
                       ["x", "i", "u_cmd", "theta_ext", "p"], ["x_next", "i_next"])


def noise(rig: RigSpec, n: int, seed: int) -> dict[str, np.ndarray]:
    """Seeded noise sequences of length n: ``angle``, ``angle_out``, ``torque`` (std of the rig)."""
    rng = np.random.default_rng(seed)
    return {
        "angle": rng.standard_normal(n) * rig.angle_noise_std_rad,
        "angle_out": rng.standard_normal(n) * rig.angle_noise_std_rad,
        "torque": rng.standard_normal(n) * rig.torque_sensor_noise_std_Nm,
    }
