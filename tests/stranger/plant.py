"""A stranger's cRSEA: a second simulator, written apart from the bench and the test oracle.

Nothing here is imported or copied from ``rsea_design`` (its models, its bench) or from
``tests/bench/oracle.py``: the physics is written again from [TMECH12]'s description of the
compact RSEA (``/work/shared/reference/seed-papers.md`` sec. 2), with its own structure and
with effects that none of the toolkit's logs record.

Mechanics (motor side, the worm wheel rigid on the worm: theta_W = theta_M / N_W)::

    J dw/dt   = tau_m + tau_cog - F_f - tau_L
    tau_S     = k (theta_M / N_W - N_S theta_H)          torque in the spring (wheel side)
    tau_O     = N_S tau_S                                output torque, [TMECH12]
    tau_L     = tau_S / (N_W eta(P))                     reflected load through the worm

- ``J``: all the inertia on the motor side (I_M + I_ww / N_W^2, the paper's I_E);
- worm efficiency by the direction of power flow: ``eta = eta_fwd`` when the motor drives
  the spring (w tau_S > 0), ``1/eta_back`` when the spring back-drives the motor; the switch is
  smoothed over ``|w| < power_speed_rad_s`` (a tanh), so RK4 sees a continuous field;
- motor friction F_f: Karnopp stick-slip. Sliding (|w| >= ``stick_band_rad_s``): Coulomb with a
  Stribeck rise to the static level at low speed, plus viscous. Stuck (inside the band): the
  friction takes the net torque up to the static level (the motor holds until that is
  exceeded), and a step that carries w across zero while the net torque is below the static
  level, or ends it inside the band, ends stuck (w = 0), so the stick is caught whatever the
  step size;
- cogging and torque ripple ``tau_cog = c sin(n_c theta_M) + r tau_m sin(n_r theta_M)``;
- the drive: the command issued at sample m is applied at (m + d) T (``d`` samples of
  transport delay, integer part by a queue, fraction by the substep at which the applied value
  switches), clipped at the drive's torque limit, through a SECOND-order current loop
  ``tau_m'' = w_c^2 (u - tau_m) - 2 zeta w_c tau_m'`` with zeta = 0.7 and w_c = 2 zeta / lag
  (the same low-frequency group delay as a first-order lag of ``current_lag_s``);
- encoders: the motor angle and the small spur gear's angle theta_S = N_S theta_H, each
  quantized to its own counts per revolution; the firmware forms the deflection from them.

Integration: the current loop is linear and driven by the held command only, so it is
propagated exactly (its zero-order-hold transition over half and a whole substep, scipy's
``expm`` once); the mechanics (theta_M, w: modes near 20 rad/s) by a fixed-step classical RK4
in plain Python floats, ``substeps`` steps per sample (default 4, which also sets the
resolution of a fractional delay to a quarter sample), with the current loop's torque at
each RK4 stage time and the knee angle linear between samples.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.linalg import expm

TWO_PI = 2.0 * math.pi


@dataclasses.dataclass(frozen=True)
class StrangerActuator:
    """The mechanics of one compact RSEA (SI units, motor side unless named)."""

    n_worm: float
    n_spur: float
    spring_k_Nm_per_rad: float
    inertia_kg_m2: float                    # J = I_M + I_ww / N_W^2
    eta_forward: float = 0.92               # worm efficiency, motor driving the spring
    eta_back: float = 0.80                  # worm efficiency, spring back-driving the motor
    power_speed_rad_s: float = 0.5          # width of the efficiency switch in motor speed
    coulomb_Nm: float = 0.005
    static_Nm: float = 0.008
    stribeck_rad_s: float = 2.0
    viscous_Nm_s_per_rad: float = 3e-5
    stick_band_rad_s: float = 1e-3          # Karnopp: |w| below this is stuck
    cogging_Nm: float = 0.004
    cogging_per_rev: int = 12
    ripple_fraction: float = 0.02
    ripple_per_rev: int = 6


#: [TMECH12]'s cRSEA (kong2012_crsea: N_W 10, N_S 6, k 12 N m/rad, I_E 4.255e-4 kg m^2)
KONG = StrangerActuator(n_worm=10.0, n_spur=6.0, spring_k_Nm_per_rad=12.0, inertia_kg_m2=4.255e-4)
#: issue 22's new cRSEA (worm 30, spur 4, k = 25 N m/rad, I_E = 6.2e-5 kg m^2)
NEW = StrangerActuator(n_worm=30.0, n_spur=4.0, spring_k_Nm_per_rad=25.0, inertia_kg_m2=6.2e-5)


@dataclasses.dataclass(frozen=True)
class StrangerDrive:
    """The board and the motor drive the firmware runs on."""

    sample_time_s: float
    delay_samples: float = 1.0              # from measurement to applied command
    current_lag_s: float = 2e-4             # low-frequency group delay of the current loop
    current_zeta: float = 0.7
    torque_limit_Nm: float = 2.29           # the drive's current limit, as motor torque
    motor_counts_per_rev: float = 16384.0   # 4096-line quadrature
    output_counts_per_rev: float = 131072.0  # 17-bit absolute on the small spur gear
    substeps: int = 0                       # RK4 steps per sample (0: 4)


@dataclasses.dataclass
class Run:
    """One closed-loop run, sample by sample (lists of floats; numpy arrays by ``arrays``)."""

    t_s: list
    tau_d_Nm: list
    tau_o_Nm: list                          # true output torque at the sample instant
    u_Nm: list                              # the firmware's command
    theta_m_rad: list


def _current_loop_step(wc: float, zeta: float, h: float):
    """Zero-order-hold discretization over ``h`` of the current loop (Phi flattened, Gamma)."""
    if wc <= 0:
        return (1.0, 0.0, 0.0, 1.0), (0.0, 0.0)
    m = np.zeros((3, 3))
    m[0, 1] = 1.0
    m[1, 0], m[1, 1], m[1, 2] = -wc * wc, -2.0 * zeta * wc, wc * wc
    e = expm(m * h)
    return (e[0, 0], e[0, 1], e[1, 0], e[1, 1]), (e[0, 2], e[1, 2])


def quantize(x: float, counts_per_rev: float) -> float:
    q = TWO_PI / counts_per_rev
    return q * math.floor(x / q + 0.5)


class StrangerPlant:
    """The plant state and its RK4 integration over one sample."""

    def __init__(self, act: StrangerActuator, drive: StrangerDrive):
        self.act, self.drive = act, drive
        ts = drive.sample_time_s
        self.wc = 2.0 * drive.current_zeta / drive.current_lag_s if drive.current_lag_s > 0 else 0.0
        self.n_sub = drive.substeps or 4
        self.h = ts / self.n_sub
        self.cl = [_current_loop_step(self.wc, drive.current_zeta, f * self.h) for f in (0.5, 1.0)]
        d = float(drive.delay_samples)
        if d < 0:
            raise ValueError(f"delay_samples: found {d}, expected >= 0")
        self.d_int = int(math.floor(d))
        self.switch_sub = int(round((d - self.d_int) * self.n_sub))   # fraction, in substeps
        if self.switch_sub == self.n_sub:
            self.d_int, self.switch_sub = self.d_int + 1, 0
        self.queue = [0.0] * (self.d_int + 2)     # commands u[k - d_int - 1 .. k]
        # state: theta_M, w, tau_m, dtau_m
        self.x = [0.0, 0.0, 0.0, 0.0]

    def reset(self, theta_h: float) -> None:
        a = self.act
        self.x = [a.n_worm * a.n_spur * theta_h, 0.0, 0.0, 0.0]
        self.queue = [0.0] * len(self.queue)

    def output_torque(self, theta_h: float) -> float:
        a = self.act
        return a.n_spur * a.spring_k_Nm_per_rad * (self.x[0] / a.n_worm - a.n_spur * theta_h)

    def measure(self, theta_h: float) -> tuple[float, float]:
        """(motor angle, spring deflection theta_M/N_W - theta_S) from the two encoders."""
        dr, a = self.drive, self.act
        th_m = quantize(self.x[0], dr.motor_counts_per_rev)
        th_s = quantize(a.n_spur * theta_h, dr.output_counts_per_rev)
        return th_m, th_m / a.n_worm - th_s

    def _net(self, x, th_h):
        """Motor torque + cogging - reflected load: what the friction must hold or lose to."""
        a = self.act
        th, w, tm = x[0], x[1], x[2]
        tau_s = a.spring_k_Nm_per_rad * (th / a.n_worm - a.n_spur * th_h)
        # power flow: motor drives the spring when w tau_s > 0 (smoothed over power_speed)
        s = 0.5 * (1.0 + math.tanh(w * (1.0 if tau_s >= 0 else -1.0) / a.power_speed_rad_s))
        tau_l = tau_s / a.n_worm * (s / a.eta_forward + (1.0 - s) * a.eta_back)
        cog = (a.cogging_Nm * math.sin(a.cogging_per_rev * th)
               + a.ripple_fraction * tm * math.sin(a.ripple_per_rev * th))
        return tm + cog - tau_l

    def _f(self, th, w, tm, th_h):
        """(d theta_M, d w) at the applied motor torque ``tm``."""
        a = self.act
        net = self._net((th, w, tm), th_h)
        if abs(w) < a.stick_band_rad_s:          # stuck: friction holds up to the static level
            fric = max(-a.static_Nm, min(a.static_Nm, net))
        else:
            sw = 1.0 if w > 0 else -1.0
            fric = (sw * (a.coulomb_Nm + (a.static_Nm - a.coulomb_Nm)
                          * math.exp(-(w / a.stribeck_rad_s) ** 2))
                    + a.viscous_Nm_s_per_rad * w)
        return w, (net - fric) / a.inertia_kg_m2

    def _current(self, c, u, which):
        """The current loop's state after half (0) or a whole (1) substep at command ``u``."""
        (p00, p01, p10, p11), (g0, g1) = self.cl[which]
        return (p00 * c[0] + p01 * c[1] + g0 * u, p10 * c[0] + p11 * c[1] + g1 * u)

    def advance(self, u_cmd: float, th_h0: float, th_h1: float) -> None:
        """Issue ``u_cmd`` at this sample and integrate to the next one."""
        lim = self.drive.torque_limit_Nm
        self.queue.append(max(-lim, min(lim, u_cmd)))
        self.queue.pop(0)
        u_old = self.queue[-2 - self.d_int]        # issued at k - d_int - 1
        u_new = self.queue[-1 - self.d_int]        # issued at k - d_int
        h, n = self.h, self.n_sub
        th, w, tm, dtm = self.x
        f = self._f
        for j in range(n):
            u = u_new if j >= self.switch_sub else u_old
            if self.wc > 0:                         # exact: the current loop is linear
                cm = self._current((tm, dtm), u, 0)
                ce = self._current((tm, dtm), u, 1)
            else:                                   # no current loop: the torque is the command
                cm = ce = (u, 0.0)
            tm0 = tm if self.wc > 0 else u
            f0 = j / n
            tha, thm, thb = (th_h0 + (th_h1 - th_h0) * g for g in (f0, f0 + 0.5 / n, f0 + 1.0 / n))
            a1, b1 = f(th, w, tm0, tha)
            a2, b2 = f(th + 0.5 * h * a1, w + 0.5 * h * b1, cm[0], thm)
            a3, b3 = f(th + 0.5 * h * a2, w + 0.5 * h * b2, cm[0], thm)
            a4, b4 = f(th + h * a3, w + h * b3, ce[0], thb)
            th += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            w_new = w + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            tm, dtm = ce
            if ((w * w_new < 0 or abs(w_new) < self.act.stick_band_rad_s)
                    and abs(self._net((th, 0.0, tm), thb)) < self.act.static_Nm):
                w_new = 0.0                         # slowed to rest where friction holds: stuck
            w = w_new
        if not all(math.isfinite(v) for v in (th, w, tm, dtm)):
            raise FloatingPointError("stranger plant: state not finite")
        self.x = [th, w, tm, dtm]


def close_loop(plant: StrangerPlant, step, t, tau_d, theta_h) -> Run:
    """Run the firmware ``step(theta_m, deflection, tau_d) -> u`` on ``plant`` over the samples
    (``t``, ``tau_d``, ``theta_h``: sequences of one length)."""
    n = len(t)
    plant.reset(float(theta_h[0]))
    out = Run([], [], [], [], [])
    for k in range(n):
        th_h = float(theta_h[k])
        th_m, defl = plant.measure(th_h)
        u = step(th_m, defl, float(tau_d[k]))
        out.t_s.append(float(t[k]))
        out.tau_d_Nm.append(float(tau_d[k]))
        out.tau_o_Nm.append(plant.output_torque(th_h))
        out.u_Nm.append(u)
        out.theta_m_rad.append(plant.x[0])
        plant.advance(u, th_h, float(theta_h[k + 1]) if k + 1 < n else th_h)
    return out
