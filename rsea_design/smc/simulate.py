"""Closed-loop walking simulation of the RSEA torque loop on the virtual bench.

One controller sample (period T, default 1 ms) is compiled as a CasADi Function:

1. measure: seeded angle noise then encoder quantization of motor and knee angles
   (:func:`rsea_design.bench.rig.quantizer`, as on the bench: count flicker);
2. estimate speeds by first-order filtered differences (knee acceleration likewise); the
   desired-torque rate goes through the same filter as the speeds, so that ``de`` in
   S = de + lambda e is the filtered derivative of the error (an unfiltered reference rate
   against a filtered motor speed biases S by the filter's lag times the motor's
   acceleration: about 0.02 N m of RMS swing error on the shipped walk);
3. the control law (:mod:`rsea_design.smc.control`) with the layer schedule;
4. torque limit, transport delay of ``delay_samples`` samples, zero-order hold
   (:func:`~rsea_design.bench.rig.saturation`, :func:`~rsea_design.bench.rig.delay_line`);
5. ``substeps`` plant steps of length T/substeps with the current-loop lag
   (:func:`~rsea_design.bench.rig.lag_step`) and the true stick-slip friction of
   :func:`rsea_design.bench.rig.plant_substep` (the model's ``stick_slip_step``; the local
   :func:`plant_substep` when a static friction level above Coulomb is asked for; with
   ``backlash_rad > 0`` the gearhead's play between the motor side and an output shaft of
   its own inertia, :func:`rsea_design.models.rsea.backlash_step`); the knee angle is
   interpolated linearly within the sample. The output torque is the true spring torque
   (of the output shaft's angle when there is backlash; the controller, which knows no
   backlash, computes it from the motor angle).

A trial is that step run with ``mapaccum`` over the whole walk; many candidate layers are
run at once with ``map`` (threads). The plant is the truth (``plant`` parameters), the
controller uses its own model (``model``) and never sees the truth.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from .. import jit as _jit
from ..models.rsea import backlash_step, backlash_step_problem
from .control import feedback_linearization_torque, f_hat, layer_schedule, smc_torque

#: order of the per-sample exogenous input vector
INPUT_NAMES = ("theta_h0", "theta_h1", "tau_d", "dtau_d", "ddtau_d", "stance", "t_since_s",
               "noise_m", "noise_h")
#: order of the state vector; the delay line of the motor command follows (max(delay, 1))
STATE_NAMES = ("theta_m", "omega_m", "tau_act", "meas_m_prev", "omega_hat", "meas_h_prev",
               "omega_h_hat", "alpha_h_hat", "dtau_d_hat", "theta_o", "omega_o")


def n_states(setup) -> int:
    """Length of the state vector of a set-up (states + delay buffer)."""
    return len(STATE_NAMES) + max(int(setup.delay_samples), 1)
#: order of the per-sample outputs
OUTPUT_NAMES = ("tau_o", "u", "theta_m", "s", "phi")
#: control laws
LAWS = ("sat", "sgn", "fl")


@dataclasses.dataclass(frozen=True)
class LoopSetup:
    """Everything fixed in one closed-loop set-up (controller, rig and plant)."""

    model: tuple[float, float, float, float, float]     # controller's (a1, a2, a3, I, k)
    plant: tuple[float, float, float, float, float]     # truth (a1, a2, a3, I, k)
    lam_per_s: float
    gain_rad_s2: float
    inertia_hat_kg_m2: float
    sample_time_s: float = 1e-3
    substeps: int = 10
    encoder_counts_per_rev: float = 4096.0
    motor_encoder_counts_per_rev: float | None = None   # None: same as the knee encoder
    torque_limit_Nm: float = 15.0
    current_lag_s: float = 5e-4
    delay_samples: int = 0
    speed_filter_hz: float = 150.0
    knee_accel_filter_hz: float = 30.0
    sign_width_rad_s: float = 0.0
    shape: str = "smoothstep"
    fl_c0: float = 2500.0
    fl_c1: float = 100.0
    static_friction_ratio: float = 1.0
    #: the desired-torque rate through the speeds' filter (as the firmware); False gives the
    #: unfiltered rate against the filtered speeds, kept to measure what the filter buys
    filter_reference_rate: bool = True
    #: gearhead backlash [rad] (total play, output side; 0: none) and the output shaft behind it
    backlash_rad: float = 0.0
    output_inertia_kg_m2: float = 5e-4
    gear_stiffness_Nm_per_rad: float = 2000.0
    gear_damping_ratio: float = 0.1

    def __post_init__(self):
        problem = backlash_step_problem(self.backlash_rad, self.output_inertia_kg_m2,
                                        self.gear_stiffness_Nm_per_rad, self.gear_damping_ratio,
                                        self.sample_time_s / self.substeps,
                                        self.static_friction_ratio)
        if problem:
            raise ValueError(problem)

    @property
    def gear_damping_Nm_s_per_rad(self) -> float:
        """Mesh damping c_c = 2 zeta sqrt(k_c J_O) [N m s/rad]."""
        return 2 * self.gear_damping_ratio * float(np.sqrt(self.gear_stiffness_Nm_per_rad
                                                           * self.output_inertia_kg_m2))


def plant_substep(x, u, theta_h, plant, h, static_ratio: float = 1.0):
    """One plant step of length h [s]: symplectic Euler with Karnopp stick-slip.

    Same as :func:`rsea_design.models.rsea.stick_slip_step` when ``static_ratio == 1``;
    with ``static_ratio > 1`` a shaft at rest breaks away only when the driving torque net
    of the bias exceeds ``static_ratio * a2`` (static friction above the Coulomb level).
    """
    a1, a2, a3, inertia, k = plant
    w = x[1]
    net = u + k * (theta_h - x[0]) - a1
    at_rest = w == 0
    stuck = ca.logic_and(at_rest, ca.fabs(net) <= static_ratio * a2)
    direction = ca.if_else(at_rest, ca.sign(net), ca.sign(w))
    w_free = (w + h * (net - a2 * direction) / inertia) / (1 + h * a3 / inertia)
    crossed = w_free * direction < 0
    w_next = ca.if_else(ca.logic_or(stuck, crossed), 0 * w, w_free)
    return ca.vertcat(x[0] + h * w_next, w_next)


def build_step(setup: LoopSetup, law: str = "sat") -> ca.Function:
    """The per-sample step ``F(x[nx], w[9], p[3]) -> (x_next[nx], y[5])`` as a CasADi Function.

    ``p`` = (Phi_SW [rad/s], Phi_ST [rad/s], transition [s]); ignored by ``sgn`` and ``fl``.
    """
    if law not in LAWS:
        raise ValueError(f"unknown control law {law!r}; expected one of {', '.join(LAWS)}")
    from ..bench import rig as blocks

    T, n = setup.sample_time_s, int(setup.substeps)
    h = T / n
    a_w = float(np.exp(-2 * np.pi * setup.speed_filter_hz * T))
    a_acc = float(np.exp(-2 * np.pi * setup.knee_accel_filter_hz * T))
    quant_m = blocks.quantizer(setup.motor_encoder_counts_per_rev or setup.encoder_counts_per_rev)
    quant_h = blocks.quantizer(setup.encoder_counts_per_rev)
    lag = blocks.lag_step(setup.current_lag_s, h)
    limit = blocks.saturation(setup.torque_limit_Nm)
    delay = blocks.delay_line(int(setup.delay_samples))
    if setup.static_friction_ratio == 1.0:
        plant = blocks.plant_substep("rsea", h)
        substep = lambda xp, u, th: plant(xp, u, th, ca.DM(setup.plant))  # noqa: E731
    else:
        substep = lambda xp, u, th: plant_substep(xp, u, th, setup.plant, h,  # noqa: E731
                                                  setup.static_friction_ratio)
    k_hat = setup.model[4]
    nb = max(int(setup.delay_samples), 1)
    x = ca.SX.sym("x", len(STATE_NAMES) + nb)
    w = ca.SX.sym("w", len(INPUT_NAMES))
    p = ca.SX.sym("p", 3)
    th_m, om_m, tau_act, mm_prev, om_hat, mh_prev, omh_hat, alh_hat, dtd_hat, th_o, om_o = (
        x[i] for i in range(11))
    buf = x[11:]
    th_h0, th_h1, tau_d, dtau_d, ddtau_d, stance, t_since, n_m, n_h = (w[i] for i in range(9))
    # measurement: angle noise, then the encoder's quantizer (bench convention)
    meas_m = quant_m(th_m + n_m)
    meas_h = quant_h(th_h0 + n_h)
    om_hat_n = a_w * om_hat + (1 - a_w) * (meas_m - mm_prev) / T
    omh_n = a_w * omh_hat + (1 - a_w) * (meas_h - mh_prev) / T
    alh_n = a_acc * alh_hat + (1 - a_acc) * (omh_n - omh_hat) / T
    dtd_n = a_w * dtd_hat + (1 - a_w) * dtau_d if setup.filter_reference_rate else dtau_d
    th_md = tau_d / k_hat + meas_h
    dth_md = dtd_n / k_hat + omh_n
    ddth_md = ddtau_d / k_hat + alh_n
    e = meas_m - th_md
    de = om_hat_n - dth_md
    s = de + setup.lam_per_s * e
    phi = layer_schedule(stance, t_since, p[0], p[1], p[2], setup.shape)
    if law == "fl":
        u = feedback_linearization_torque(meas_m, om_hat_n, meas_h, th_md, dth_md, ddth_md,
                                          setup.fl_c0, setup.fl_c1, setup.model,
                                          setup.sign_width_rad_s)
    else:
        fh = f_hat(meas_m, om_hat_n, meas_h, ddth_md, de, setup.lam_per_s, setup.model,
                   setup.sign_width_rad_s)
        u = smc_torque(s, fh, setup.gain_rad_s2, setup.inertia_hat_kg_m2,
                       None if law == "sgn" else phi)
    u = limit(u)
    u_apply, buf_next = delay(buf, u)
    k_true = setup.plant[4]
    bl = setup.backlash_rad > 0
    tau_o = k_true * ((th_o if bl else th_m) - th_h0)
    xp = ca.vertcat(th_m, om_m, th_o, om_o) if bl else ca.vertcat(th_m, om_m)
    for j in range(n):
        tau_act = lag(tau_act, u_apply)
        th_h = th_h0 + (th_h1 - th_h0) * (j + 1) / n
        if bl:
            xp = backlash_step(xp, tau_act, th_h, setup.plant, h, setup.backlash_rad,
                               setup.output_inertia_kg_m2, setup.gear_stiffness_Nm_per_rad,
                               setup.gear_damping_Nm_s_per_rad)
        else:
            xp = substep(xp, tau_act, th_h)
    if not bl:
        xp = ca.vertcat(xp, xp[0], 0)       # no play: the output shaft is the motor shaft
    x_next = ca.vertcat(xp[0], xp[1], tau_act, meas_m, om_hat_n, meas_h, omh_n, alh_n, dtd_n,
                       xp[2], xp[3], buf_next)
    y = ca.vertcat(tau_o, u, th_m, s, phi)
    return ca.Function(f"rsea_{law}_step", [x, w, p], [x_next, y], ["x", "w", "p"],
                       ["x_next", "y"])


def initial_state(theta_h0: float, tau_d0: float, k: float, q_m: float,
                  q_h: float | None = None, delay_samples: int = 0) -> np.ndarray:
    """State at rest with the motor at the angle giving the first desired torque.

    ``q_m``, ``q_h`` are the motor and knee encoder quanta [rad] (``q_h`` defaults to ``q_m``).
    The speed estimates and the filtered desired-torque rate start at zero, as the firmware's.
    """
    q_h = q_m if q_h is None else q_h
    th_m = theta_h0 + tau_d0 / k
    x = np.zeros(len(STATE_NAMES) + max(int(delay_samples), 1))
    x[0] = th_m
    x[9] = th_m                              # output shaft centred in the play
    x[3] = q_m * np.floor(th_m / q_m + 0.5)
    x[5] = q_h * np.floor(theta_h0 / q_h + 0.5)
    return x


def jit_available() -> bool:
    """True when a C compiler is on the PATH for CasADi's ``shell`` JIT."""
    return _jit.available()


class TrialRunner:
    """Compiled walking trials for one set-up and one walk; call :meth:`run` with layers.

    The per-sample step is run over the walk with ``mapaccum``; the whole trial is one
    CasADi Function (JIT-compiled to C when ``jit`` and a compiler is present), mapped over
    candidate layers in chunks with ``map(..., "thread")``.

    Parameters
    ----------
    setup : LoopSetup
    inputs : ndarray, shape (9, N)
        Per-sample exogenous inputs in the order :data:`INPUT_NAMES`.
    x0 : ndarray
        Initial state.
    law : str
        ``"sat"`` (layer), ``"sgn"`` or ``"fl"``.
    threads : int
        Threads of the candidate ``map`` (1: serial).
    chunk : int
        Candidates per ``map`` call.
    jit : bool
        Compile the trial to C (CasADi ``shell`` JIT, ``-O2``) when possible.
    fast_math : bool
        Add ``-ffast-math`` (about 3x faster here; floating-point reassociation can move a
        value across an encoder count and so change a trajectory, hence off by default).
    """

    def __init__(self, setup: LoopSetup, inputs: np.ndarray, x0: np.ndarray, law: str = "sat",
                 threads: int = 2, chunk: int = 16, jit: bool = True, fast_math: bool = False):
        self.setup, self.law = setup, law
        inputs = np.asarray(inputs, dtype=float)
        if inputs.shape[0] != len(INPUT_NAMES):
            raise ValueError(f"inputs: {inputs.shape[0]} rows, expected {len(INPUT_NAMES)}")
        self.inputs = ca.DM(inputs)
        self.n_samples = int(inputs.shape[1])
        self.x0 = ca.DM(np.asarray(x0, dtype=float))
        self.threads, self.chunk = int(threads), int(chunk)
        self.jit = bool(jit) and jit_available()
        step = build_step(setup, law)
        acc = step.mapaccum("trial", self.n_samples, [0], [0])
        x = ca.MX.sym("x", n_states(setup))
        w = ca.MX.sym("w", len(INPUT_NAMES), self.n_samples)
        p = ca.MX.sym("p", 3)
        _, ys = acc(x, w, ca.repmat(p, 1, self.n_samples))
        flags = ["-O2", "-ffast-math"] if fast_math else ["-O2"]
        opts = _jit.options(flags) if self.jit else {}
        self.trial = ca.Function(f"trial_{law}", [x, w, p], [ys], ["x0", "w", "p"], ["y"], opts)
        self._maps: dict[int, ca.Function] = {}
        self._buffers: dict = {}
        self._x0 = np.ascontiguousarray(np.asarray(x0, dtype=float).ravel())
        self._w = np.ascontiguousarray(inputs.T)            # 9 x N column-major

    def _mapped(self, n: int) -> ca.Function:
        if n not in self._maps:
            par = "thread" if self.threads > 1 and n > 1 else "serial"
            self._maps[n] = self.trial.map(f"many{n}", par, n, [0, 1], [])
        return self._maps[n]

    def _call(self, f: ca.Function, layers: np.ndarray) -> np.ndarray:
        """Evaluate f on numpy buffers (no DM conversion): outputs (n, 5, N)."""
        n = len(layers)
        if f not in self._buffers:
            self._buffers[f] = f.buffer()
        buf, run = self._buffers[f]
        p = np.ascontiguousarray(layers, dtype=float)          # 3 x n column-major
        res = np.empty((n * self.n_samples, 5))               # 5 x (n N) column-major
        buf.set_arg(0, memoryview(self._x0))
        buf.set_arg(1, memoryview(self._w))
        buf.set_arg(2, memoryview(p))
        buf.set_res(0, memoryview(res))
        run()
        return res.reshape(n, self.n_samples, 5).transpose(0, 2, 1)

    def run(self, layers) -> np.ndarray:
        """Outputs of every candidate: array (n_candidates, 5, N) in :data:`OUTPUT_NAMES` order.

        ``layers`` is an array (n_candidates, 3) of (Phi_SW, Phi_ST, transition_s).
        """
        layers = np.atleast_2d(np.asarray(layers, dtype=float))
        out = []
        for i in range(0, len(layers), self.chunk):
            blk = layers[i:i + self.chunk]
            m = len(blk)
            f = self.trial if m == 1 else self._mapped(self.chunk)
            # one map size only (the last chunk padded), so the map is built once
            pad = blk if m == 1 else np.vstack([blk, np.repeat(blk[-1:], self.chunk - m, axis=0)])
            out.append(self._call(f, pad)[:m])
        y = np.concatenate(out, axis=0)
        if not np.all(np.isfinite(y)):
            from ..errors import SimulationError

            raise SimulationError(f"walking simulation ({self.law}) diverged: non-finite outputs")
        return y


def python_loop_trial(setup: LoopSetup, inputs: np.ndarray, x0: np.ndarray, layer,
                      law: str = "sat") -> np.ndarray:
    """The same closed loop as :func:`build_step`, as a plain per-sample Python loop.

    A reference for tests (it must give the same numbers as the compiled trial) and the
    baseline of ``benchmarks/bench_smc.py``. Returns outputs (5, N).
    """
    import math

    from .control import transition_shape

    if law not in ("sat", "sgn"):
        raise ValueError(f"python_loop_trial: law {law!r}; expected 'sat' or 'sgn'")
    T, n = setup.sample_time_s, int(setup.substeps)
    h = T / n
    q = 2 * np.pi / setup.encoder_counts_per_rev
    q_m = 2 * np.pi / (setup.motor_encoder_counts_per_rev or setup.encoder_counts_per_rev)
    a_w = math.exp(-2 * np.pi * setup.speed_filter_hz * T)
    a_acc = math.exp(-2 * np.pi * setup.knee_accel_filter_hz * T)
    alpha = 1.0 - math.exp(-h / setup.current_lag_s) if setup.current_lag_s > 0 else 1.0
    a1, a2, a3, inertia, k_hat = setup.model
    pa1, pa2, pa3, p_inertia, pk = setup.plant
    lam, gain, i_hat, lim = (setup.lam_per_s, setup.gain_rad_s2, setup.inertia_hat_kg_m2,
                             setup.torque_limit_Nm)
    sw_w = setup.sign_width_rad_s
    phi_sw, phi_st, tr = (float(v) for v in layer)
    th_m, om_m, tau_act, mm_prev, om_hat, mh_prev, omh_hat, alh_hat, dtd_hat, th_o, om_o = map(
        float, x0[:11])
    nd = int(setup.delay_samples)
    buf = [float(v) for v in x0[11:]]
    bl = setup.backlash_rad > 0
    gap, j_o, k_c, c_c = (0.5 * setup.backlash_rad, setup.output_inertia_kg_m2,
                          setup.gear_stiffness_Nm_per_rad, setup.gear_damping_Nm_s_per_rad)
    W = np.asarray(inputs, dtype=float).T.tolist()
    N = len(W)
    out = np.empty((5, N))
    sign = lambda v: 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)  # noqa: E731
    for i in range(N):
        th_h0, th_h1, tau_d, dtau_d, ddtau_d, stance, t_since, n_m, n_h = W[i]
        meas_m = q_m * math.floor((th_m + n_m) / q_m + 0.5)
        meas_h = q * math.floor((th_h0 + n_h) / q + 0.5)
        om_hat_n = a_w * om_hat + (1 - a_w) * (meas_m - mm_prev) / T
        omh_n = a_w * omh_hat + (1 - a_w) * (meas_h - mh_prev) / T
        alh_n = a_acc * alh_hat + (1 - a_acc) * (omh_n - omh_hat) / T
        dtd_n = a_w * dtd_hat + (1 - a_w) * dtau_d if setup.filter_reference_rate else dtau_d
        th_md = tau_d / k_hat + meas_h
        dth_md = dtd_n / k_hat + omh_n
        ddth_md = ddtau_d / k_hat + alh_n
        e = meas_m - th_md
        de = om_hat_n - dth_md
        s = de + lam * e
        r = transition_shape(t_since / tr, setup.shape)
        w_st = stance * r + (1 - stance) * (1 - r)
        phi = phi_sw + (phi_st - phi_sw) * w_st
        sg = sign(om_hat_n) if sw_w == 0 else math.tanh(om_hat_n / sw_w)
        fh = (k_hat * (meas_h - meas_m) - (a1 + a2 * sg + a3 * om_hat_n)) / inertia - ddth_md + lam * de
        swf = sign(s) if law == "sgn" else min(max(s / phi, -1.0), 1.0)
        u = min(max(i_hat * (-fh - gain * swf), -lim), lim)
        if nd == 0:
            u_apply = u
        else:
            u_apply = buf[0]
            buf = buf[1:] + [u]
        out[:, i] = (pk * ((th_o if bl else th_m) - th_h0), u, th_m, s, phi)
        for j in range(n):
            tau_act = tau_act + alpha * (u_apply - tau_act)
            th_h = th_h0 + (th_h1 - th_h0) * (j + 1) / n
            if bl:
                d = th_m - th_o
                tau_c = (k_c * (d - gap * sign(d)) + c_c * (om_m - om_o)) if abs(d) > gap else 0.0
                net = tau_act - tau_c - pa1
            else:
                net = tau_act + pk * (th_h - th_m) - pa1
            at_rest = om_m == 0
            if at_rest and abs(net) <= setup.static_friction_ratio * pa2:
                om_next = 0.0
            else:
                direction = sign(net) if at_rest else sign(om_m)
                w_free = (om_m + h * (net - pa2 * direction) / p_inertia) / (1 + h * pa3 / p_inertia)
                om_next = 0.0 if w_free * direction < 0 else w_free
            th_m = th_m + h * om_next
            om_m = om_next
            if bl:
                om_o = om_o + h * (tau_c - pk * (th_o - th_h)) / j_o
                th_o = th_o + h * om_o
        mm_prev, om_hat, mh_prev, omh_hat, alh_hat, dtd_hat = (meas_m, om_hat_n, meas_h, omh_n,
                                                               alh_n, dtd_n)
    return out
