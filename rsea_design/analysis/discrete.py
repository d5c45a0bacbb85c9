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
``interconnect``); the loop is stable when all have |z| < 1.
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np

from ..errors import ConfigError
from ..results import Result


def _tf(num, den, dt):
    return control.tf(list(np.atleast_1d(num).astype(float)), list(np.atleast_1d(den).astype(float)), dt)


def discrete_loop(params, rig, pid, q_z=None, mu: float | None = None, ie_scale: float = 1.0,
                  motor_friction_a3_Nm_s_per_rad: float | None = None):
    """Linear discrete closed loop tau_D -> tau_O (python-control StateSpace, dt = T).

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
    """
    from ..bench.sim import accel_filter_coefficients
    from ..models.worm import worm_amplification

    kp, ki, kd = (pid.KP, pid.KI, pid.KD) if hasattr(pid, "KP") else (float(g) for g in pid)
    T = rig.sample_time_s
    mu_v = rig.worm_mu_true if mu is None else float(mu)
    if not (np.isfinite(mu_v) and mu_v >= 0):
        raise ConfigError(f"mu: found {mu_v}, expected >= 0")
    a = float(worm_amplification(params.worm_angle_rad, mu_v, params.worm_radius_ratio))
    J = params.worm_wheel_inertia_kg_m2 / (params.n_worm * a) + params.motor_inertia_kg_m2
    a3 = rig.motor_friction_a3_Nm_s_per_rad if motor_friction_a3_Nm_s_per_rad is None \
        else motor_friction_a3_Nm_s_per_rad
    kk = params.spring_k_Nm_per_rad / (params.n_worm * a)
    den = np.array([J, a3, kk])
    if rig.current_lag_s > 0:
        den = np.polymul(den, [rig.current_lag_s, 1.0])
    pz = control.sample_system(control.tf([1.0], list(den)), T, method="zoh")
    if rig.delay_samples:
        pz = pz * _tf([1.0], [1.0] + [0.0] * int(rig.delay_samples), T)
    gamma = params.n_spur * params.spring_k_Nm_per_rad / params.n_worm
    b_a, a_a = accel_filter_coefficients(rig)
    ie = params.extended_inertia_kg_m2 * ie_scale
    acc = _tf(b_a, a_a, T) * _tf(np.array([1.0, -2.0, 1.0]) / T**2, [1.0, 0.0, 0.0], T)
    ad = math.exp(-rig.derivative_filter_cutoff_rad_s * T)
    c = (_tf([kp], [1.0], T) + _tf(np.array([1.0, -1.0]) * kd * (1 - ad) / T, [1.0, -ad], T)
         + _tf([ki * T, 0.0], [1.0, -1.0], T))
    P = control.ss(pz, inputs="u", outputs="thm", name="P")
    A = control.ss(ie * acc, inputs="thm", outputs="ua", name="acc")
    C = control.ss(c, inputs="e", outputs="uc", name="C")
    blocks = [P, A, C]
    ff = 1.0 / (params.n_spur * params.n_worm)
    sums = [control.summing_junction(["ua", "uc", "rff"], "u", name="su"),
            control.summing_junction(["r", "-tauo"], "e", name="se")]
    K_tau = control.ss([], [], [], [[gamma]], dt=T, inputs="thm", outputs="tauo", name="g")
    K_ff = control.ss([], [], [], [[ff]], dt=T, inputs="r", outputs="rff", name="ff")
    blocks += [K_tau, K_ff]
    if q_z is not None:
        nz, dz = (np.atleast_1d(np.asarray(v, dtype=float)) for v in q_z)
        Qd = control.ss(_tf(nz, dz, T) * _tf([1.0], [1.0, 0.0], T), inputs="v", outputs="y", name="Q")
        blocks += [Qd]
        sums += [control.summing_junction(["tau_d", "-y"], "r", name="sr"),
                 control.summing_junction(["tauo", "-r"], "v", name="sv")]
    else:
        sums += [control.summing_junction(["tau_d"], "r", name="sr")]
    return control.interconnect(blocks + sums, inputs="tau_d", outputs="tauo", dt=T)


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


def discrete_check(params, rig, pid, q_z=None, mu_range: tuple[float, float] = (0.15, 0.35),
                   n_mu: int = 21, ie_scale: float = 1.0) -> DiscreteCheck:
    """Largest closed-loop |pole| at the rig's mu and on a grid over ``mu_range``.

    ``stable_mu_min``/``stable_mu_max``: the smallest/largest grid mu with a stable loop
    (nan when none).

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
        sys = discrete_loop(params, rig, pid, q_z, mu=mu, ie_scale=ie_scale)
        p = np.linalg.eigvals(sys.A) if sys.nstates else np.zeros(0)
        return float(np.max(np.abs(p))) if len(p) else 0.0

    nom = maxpole(rig.worm_mu_true)
    grid = np.linspace(mu_range[0], mu_range[1], n_mu)
    mp = [maxpole(m) for m in grid]
    ok = [m < 1.0 for m in mp]
    st = grid[np.array(ok)]
    return DiscreteCheck(ts_s=rig.sample_time_s, with_q=q_z is not None, nominal_mu=rig.worm_mu_true,
                         nominal_max_pole_abs=nom, nominal_stable=nom < 1.0,
                         mu_grid=tuple(float(g) for g in grid), max_pole_abs=tuple(mp),
                         all_stable=all(ok), stable_mu_min=float(st.min()) if len(st) else math.nan,
                         stable_mu_max=float(st.max()) if len(st) else math.nan,
                         ie_scale=float(ie_scale))
