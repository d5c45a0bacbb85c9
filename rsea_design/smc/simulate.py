"""Closed-loop walking simulation of the RSEA torque loop on the virtual bench.

One controller sample (period T, default 1 ms) is compiled as a CasADi Function:

1. measure: seeded angle noise then encoder quantization of motor and knee angles
   (:func:`rsea_design.bench.rig.quantizer`, as on the bench: count flicker);
2. the controller: the firmware's law, :func:`rsea_design.controller.smc_law.law_function`
   (filtered differences for the speeds and the desired-torque rate, the ramp state of the
   layer schedule with stance from the contact flag, the rational tanh, the torque clamp),
   called on the measurements with the set-up's parameters and the candidate layer. It is
   the Function the export code-generates, so the optimizer tunes the controller that is
   flashed, and can only choose what the firmware implements;
3. transport delay of ``delay_samples`` samples, zero-order hold
   (:func:`~rsea_design.bench.rig.delay_line`);
4. ``substeps`` plant steps of length T/substeps with the current-loop lag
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
controller uses its own model (``model``) and never sees the truth. An independent
plain-Python loop of the same plant and law lives in ``tests/smc/oracle.py``.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from .. import jit as _jit
from ..bench import rig as blocks
from ..controller import smc_law
from ..errors import SimulationError
from ..models.rsea import backlash_step, backlash_step_problem
from .config import ControllerSection, LayersSection, RigSection

#: order of the per-sample exogenous input vector (``stance``: the contact flag, 1 or 0)
INPUT_NAMES = ("theta_h0", "theta_h1", "tau_d", "dtau_d", "ddtau_d", "stance", "noise_m",
               "noise_h")
#: order of the plant's states; the controller's state (``smc_law.STATE_NAMES``) follows,
#: then the delay line of the motor command (max(delay, 1))
PLANT_STATE_NAMES = ("theta_m", "omega_m", "tau_act", "theta_o", "omega_o")
STATE_NAMES = PLANT_STATE_NAMES + tuple(f"ctrl_{n}" for n in smc_law.STATE_NAMES)


def n_states(setup) -> int:
    """Length of the state vector of a set-up (states + delay buffer)."""
    return len(STATE_NAMES) + max(int(setup.delay_samples), 1)
#: order of the per-sample outputs
OUTPUT_NAMES = ("tau_o", "u", "theta_m", "s", "phi")
#: control laws (:data:`rsea_design.controller.smc_law.SWITCHING`)
LAWS = smc_law.SWITCHING


def _default(section, name):
    return section.model_fields[name].default


#: the rig's defaults: the study's (``smc.rig`` left out: ``default_rig("rsea")``, no play)
_RIG = RigSection().loop_keys()


@dataclasses.dataclass(frozen=True)
class LoopSetup:
    """Everything fixed in one closed-loop set-up (controller, rig and plant)."""

    model: tuple[float, float, float, float, float]     # controller's (a1, a2, a3, I, k)
    plant: tuple[float, float, float, float, float]     # truth (a1, a2, a3, I, k)
    lam_per_s: float
    gain_rad_s2: float
    inertia_hat_kg_m2: float
    # the rig's defaults are the config's (smc.rig: RigSection.loop_keys)
    sample_time_s: float = _RIG["sample_time_s"]
    substeps: int = _RIG["substeps"]
    encoder_counts_per_rev: float = _RIG["encoder_counts_per_rev"]
    motor_encoder_counts_per_rev: float | None = _RIG["motor_encoder_counts_per_rev"]  # None: the knee's
    torque_limit_Nm: float = _RIG["torque_limit_Nm"]
    current_lag_s: float = _RIG["current_lag_s"]
    delay_samples: int = _RIG["delay_samples"]
    # the controller's defaults are the config's (smc.controller, smc.layers)
    speed_filter_hz: float = _default(ControllerSection, "speed_filter_hz")
    knee_accel_filter_hz: float = _default(ControllerSection, "knee_accel_filter_hz")
    sign_width_rad_s: float = _default(ControllerSection, "sign_width_rad_s")
    shape: str = _default(LayersSection, "shape")
    fl_c0: float = 2500.0
    fl_c1: float = 100.0
    static_friction_ratio: float = _RIG["static_friction_ratio"]
    #: gearhead backlash [rad] (total play, output side; 0: none) and the output shaft behind it
    backlash_rad: float = _RIG["backlash_rad"]
    output_inertia_kg_m2: float = _RIG["output_inertia_kg_m2"]
    gear_stiffness_Nm_per_rad: float = _RIG["gear_stiffness_Nm_per_rad"]
    gear_damping_ratio: float = _RIG["gear_damping_ratio"]

    def __post_init__(self):
        if self.shape not in smc_law.SHAPES:
            raise ValueError(f"shape: found {self.shape!r}, expected one of "
                             f"{', '.join(smc_law.SHAPES)}")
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


def law_parameters(setup: LoopSetup, layer, law: str = "sat") -> list:
    """The law's parameter vector of a set-up, with ``layer`` = (Phi_SW, Phi_ST, transition)."""
    T = setup.sample_time_s
    p = smc_law.parameters(
        sample_time_s=T, phi_swing_rad_s=layer[0], phi_stance_rad_s=layer[1],
        phi_transition_s=layer[2], shape=setup.shape, lambda_per_s=setup.lam_per_s,
        gain_rad_s2=setup.gain_rad_s2, model=setup.model,
        inertia_hat_kg_m2=setup.inertia_hat_kg_m2,
        speed_filter_a=float(np.exp(-2 * np.pi * setup.speed_filter_hz * T)),
        accel_filter_a=float(np.exp(-2 * np.pi * setup.knee_accel_filter_hz * T)),
        sign_width_rad_s=setup.sign_width_rad_s, grf_threshold_N=0.0,
        torque_limit_Nm=setup.torque_limit_Nm)
    return p + ([setup.fl_c0, setup.fl_c1] if law == "fl" else [])


def build_step(setup: LoopSetup, law: str = "sat") -> ca.Function:
    """The per-sample step ``F(x[nx], w[8], p[3]) -> (x_next[nx], y[5])`` as a CasADi Function.

    ``p`` = (Phi_SW [rad/s], Phi_ST [rad/s], transition [s]); ignored by ``sgn`` and ``fl``.
    """
    ctrl = smc_law.law_function(law)          # raises on an unknown law
    T, n = setup.sample_time_s, int(setup.substeps)
    h = T / n
    quant_m = blocks.quantizer(setup.motor_encoder_counts_per_rev or setup.encoder_counts_per_rev)
    quant_h = blocks.quantizer(setup.encoder_counts_per_rev)
    lag = blocks.lag_step(setup.current_lag_s, h)
    delay = blocks.delay_line(int(setup.delay_samples))
    if setup.static_friction_ratio == 1.0:
        plant = blocks.plant_substep("rsea", h)
        substep = lambda xp, u, th: plant(xp, u, th, ca.DM(setup.plant))  # noqa: E731
    else:
        substep = lambda xp, u, th: plant_substep(xp, u, th, setup.plant, h,  # noqa: E731
                                                  setup.static_friction_ratio)
    n_pl, n_c = len(PLANT_STATE_NAMES), len(smc_law.STATE_NAMES)
    nb = max(int(setup.delay_samples), 1)
    x = ca.SX.sym("x", n_pl + n_c + nb)
    w = ca.SX.sym("w", len(INPUT_NAMES))
    p = ca.SX.sym("p", 3)
    th_m, om_m, tau_act, th_o, om_o = (x[i] for i in range(n_pl))
    xc = x[n_pl:n_pl + n_c]
    buf = x[n_pl + n_c:]
    th_h0, th_h1, tau_d, dtau_d, ddtau_d, stance, n_m, n_h = (w[i] for i in range(8))
    # measurement: angle noise, then the encoder's quantizer (bench convention)
    meas = ca.vertcat(quant_m(th_m + n_m), quant_h(th_h0 + n_h), tau_d, dtau_d, ddtau_d, 0.0,
                      stance)
    xc_next, u, s, phi = ctrl(xc, meas, ca.vertcat(*law_parameters(setup, [p[0], p[1], p[2]], law)))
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
    x_next = ca.vertcat(xp[0], xp[1], tau_act, xp[2], xp[3], xc_next, buf_next)
    y = ca.vertcat(tau_o, u, th_m, s, phi)
    return ca.Function(f"rsea_{law}_step", [x, w, p], [x_next, y], ["x", "w", "p"],
                       ["x_next", "y"])


def initial_state(theta_h0: float, tau_d0: float, k: float, delay_samples: int = 0) -> np.ndarray:
    """State at rest with the motor at the angle giving the first desired torque.

    The controller starts as the firmware's after ``rsea_controller_init``
    (:data:`~rsea_design.controller.smc_law.INITIAL_STATE`: its first sample takes the
    current measurements as the past ones).
    """
    th_m = theta_h0 + tau_d0 / k
    x = np.zeros(len(STATE_NAMES) + max(int(delay_samples), 1))
    x[0] = th_m
    x[3] = th_m                              # output shaft centred in the play
    n_pl = len(PLANT_STATE_NAMES)
    x[n_pl:n_pl + len(smc_law.STATE_NAMES)] = smc_law.INITIAL_STATE
    return x


#: the C compiler's flags of the JIT-compiled trial: ``-O2`` and flags that change no result
#: (:data:`rsea_design.jit.EXACT_FLAGS`); the trial's outputs are bit-identical to plain
#: ``-O2``'s and the CasADi VM's (``tests/smc/test_control.py``), the 60 s walking trial 1.2x
#: faster (``benchmarks/bench_smc.py``). ``-O3`` is another 10 % faster on the trial but
#: compiles 1.5x longer, which the study's optimization does not win back.
JIT_FLAGS = ("-O2", *_jit.EXACT_FLAGS)


def trial_function(setup: LoopSetup, law: str, n_samples: int, flags=JIT_FLAGS) -> ca.Function:
    """One whole trial ``(x0[nx], w[8 x N], p[3]) -> y[N x 5]`` (the outputs' time series as
    columns, so that a candidate ``map`` stacks them as (n, 5, N) in C order).

    The per-sample step (:func:`build_step`) is run over the walk with ``mapaccum``; the
    Function is JIT-compiled with ``flags`` (``None``: the CasADi VM). Cached by set-up, law,
    length and flags (the last :data:`TRIALS_KEPT`): a loop built again in the same process
    (another runner of the same walk, the study's evaluation of its tuning walk) is not
    compiled again; :func:`clear_trials` empties the cache.
    """
    key = (setup, law, int(n_samples), None if flags is None else tuple(flags))
    f = _TRIALS.get(key)
    if f is None:
        if len(_TRIALS) >= TRIALS_KEPT:
            del _TRIALS[next(iter(_TRIALS))]         # the oldest
        f = _TRIALS[key] = _build_trial(setup, law, int(n_samples), key[3])
    return f


def has_trial(setup: LoopSetup, law: str, n_samples: int, flags=JIT_FLAGS) -> bool:
    """True when :func:`trial_function` has this trial built (compiled) in this process."""
    return (setup, law, int(n_samples), None if flags is None else tuple(flags)) in _TRIALS


def clear_trials() -> None:
    """Forget every built trial (the next :func:`trial_function` call builds it again)."""
    _TRIALS.clear()


#: trials :func:`trial_function` keeps (set-up, law, length, flags -> Function)
TRIALS_KEPT = 16
_TRIALS: dict = {}


def _build_trial(setup: LoopSetup, law: str, n_samples: int, flags) -> ca.Function:
    step = build_step(setup, law)
    acc = step.mapaccum("trial", int(n_samples), [0], [0])
    x = ca.MX.sym("x", n_states(setup))
    w = ca.MX.sym("w", len(INPUT_NAMES), int(n_samples))
    p = ca.MX.sym("p", 3)
    _, ys = acc(x, w, ca.repmat(p, 1, int(n_samples)))
    args = (f"trial_{law}", [x, w, p], [ys.T], ["x0", "w", "p"], ["y"])
    return _jit.function(*args, flags=list(flags)) if flags is not None else ca.Function(*args)


def jit_available() -> bool:
    """True when a C compiler is on the PATH for CasADi's ``shell`` JIT."""
    return _jit.available()


class TrialRunner:
    """Compiled walking trials for one set-up and one walk; call :meth:`run` with layers.

    The per-sample step is run over the walk with ``mapaccum``; the whole trial is one
    CasADi Function (:func:`trial_function`, JIT-compiled to C when ``jit`` and a compiler is
    present, compiled once per set-up, law, length and flags in a process, on the first run
    of more than one candidate), mapped over candidate layers in chunks with
    ``map(..., "thread")``. A single candidate before that runs on the CasADi VM, which gives
    the compiled trial's bits: a runner used for one trial compiles nothing.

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
        Compile the trial to C (CasADi ``shell`` JIT, :data:`JIT_FLAGS`) when possible.
    fast_math : bool
        Add ``-ffast-math`` (about 1.5x faster here; floating-point reassociation can move a
        value across an encoder count and so change a trajectory, hence off by default).
    flags : sequence of str, optional
        The compiler's flags instead of :data:`JIT_FLAGS` (``fast_math`` still appends).
    """

    def __init__(self, setup: LoopSetup, inputs: np.ndarray, x0: np.ndarray, law: str = "sat",
                 threads: int = 2, chunk: int = 16, jit: bool = True, fast_math: bool = False,
                 flags=None):
        self.setup, self.law = setup, law
        if law not in LAWS:
            raise ValueError(f"unknown control law {law!r}; expected one of {', '.join(LAWS)}")
        inputs = np.asarray(inputs, dtype=float)
        if inputs.shape[0] != len(INPUT_NAMES):
            raise ValueError(f"inputs: {inputs.shape[0]} rows, expected {len(INPUT_NAMES)}")
        self.n_samples = int(inputs.shape[1])
        self.threads, self.chunk = int(threads), int(chunk)
        self.jit = bool(jit) and jit_available()
        flags = (*(JIT_FLAGS if flags is None else flags), *(("-ffast-math",) if fast_math else ()))
        self._flags = flags if self.jit else None
        #: the CasADi VM evaluates the same operations in order: the outputs of JIT_FLAGS'
        #: compiled trial to the last bit (tests/smc/test_control.py), so a runner asked for
        #: single trials only (the sgn run, a held-out walk, a trace) compiles nothing
        self._vm_is_exact = self._flags is None or tuple(self._flags) == JIT_FLAGS
        self._maps: dict[int, ca.Function] = {}
        self._buffers: dict = {}
        self._x0 = np.ascontiguousarray(np.asarray(x0, dtype=float).ravel())
        self._w = np.ascontiguousarray(inputs.T)            # 8 x N column-major

    @property
    def trial(self) -> ca.Function:
        """The whole trial, compiled with the runner's flags (built on first use, cached)."""
        return trial_function(self.setup, self.law, self.n_samples, self._flags)

    def _single(self) -> ca.Function:
        """The Function for one candidate: the compiled trial once it exists (or when the
        VM would not give its bits), else the CasADi VM's (no compile for a one-off trial)."""
        if not self._vm_is_exact or self._flags is None or \
                has_trial(self.setup, self.law, self.n_samples, self._flags):
            return self.trial
        return trial_function(self.setup, self.law, self.n_samples, None)

    def _mapped(self, n: int) -> ca.Function:
        if n not in self._maps:
            par = "thread" if self.threads > 1 and n > 1 else "serial"
            self._maps[n] = self.trial.map(f"many{n}", par, n, [0, 1], [])
        return self._maps[n]

    def _call(self, f: ca.Function, layers: np.ndarray, res: np.ndarray | None = None) -> np.ndarray:
        """Evaluate f on numpy buffers (no DM conversion): outputs (n, 5, N), C-contiguous,
        written into ``res`` when given (a C-contiguous (n, 5, N) array, e.g. rows of the
        caller's output)."""
        n = len(layers)
        if f not in self._buffers:
            self._buffers[f] = f.buffer()
        buf, run = self._buffers[f]
        p = np.ascontiguousarray(layers, dtype=float)          # 3 x n column-major
        if res is None:
            res = np.empty((n, len(OUTPUT_NAMES), self.n_samples))  # N x (5 n) column-major
        buf.set_arg(0, memoryview(self._x0))
        buf.set_arg(1, memoryview(self._w))
        buf.set_arg(2, memoryview(p))
        buf.set_res(0, memoryview(res.reshape(-1)))
        run()
        return res

    def run(self, layers) -> np.ndarray:
        """Outputs of every candidate: array (n_candidates, 5, N) in :data:`OUTPUT_NAMES` order.

        ``layers`` is an array (n_candidates, 3) of (Phi_SW, Phi_ST, transition_s).
        """
        layers = np.atleast_2d(np.asarray(layers, dtype=float))
        y = np.empty((len(layers), len(OUTPUT_NAMES), self.n_samples))
        for i in range(0, len(layers), self.chunk):
            blk = layers[i:i + self.chunk]
            m = len(blk)
            if m == 1:
                self._call(self._single(), blk, y[i:i + 1])
                continue
            # two map sizes only, each built once: full chunks, and the rest in maps of one
            # candidate a thread (padded by at most threads - 1 repeats, not to a full chunk)
            size = self.chunk if m == self.chunk else max(min(self.threads, self.chunk), 2)
            for j in range(0, m, size):
                part = blk[j:j + size]
                k = i + j
                if len(part) == size:                       # straight into the output
                    self._call(self._mapped(size), part, y[k:k + size])
                else:
                    pad = np.vstack([part, np.repeat(part[-1:], size - len(part), axis=0)])
                    y[k:k + len(part)] = self._call(self._mapped(size), pad)[:len(part)]
        if not np.all(np.isfinite(y)):
            raise SimulationError(f"walking simulation ({self.law}) diverged: non-finite outputs")
        return y
