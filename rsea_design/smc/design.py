"""Gait-phase boundary layers optimized on a real walk: the :class:`SmcDesign` stage.

:func:`design_smc` prepares the walk (knee angle imposed on the human side, phase from
force or contact, desired torque), builds the compiled closed loop, and optimizes
(Phi_SW, Phi_ST, transition time) against the cost of :mod:`rsea_design.smc.config`:

* weighted: ``J = w_e,SW e_SW + w_e,ST e_ST + w_c,SW c_SW + w_c,ST c_ST``;
* constrained: the same error terms plus ``penalty * sum(max(0, c - limit))`` (an exact
  penalty: with a large enough penalty the minimizer has each phase's chattering at most the
  limit; the reported optimum is the best *feasible* point evaluated).

``e`` are RMS torque errors and ``c`` chattering indices ([N m], :mod:`.metrics`). The search
is a coarse grid (all candidates in one CasADi ``map``), then a refinement in
(log Phi_SW, log Phi_ST, transition) from the best grid point: zoom grids (each one
batched ``map``; default) and/or Nelder-Mead; the optimum is then checked
against a dense grid it was not chosen from (``dense_grid_best_cost``; expected within 1 %).
The best fixed layer is found by the same search in one dimension under the same cost.

Why the phases differ -- and here, why they hardly do. [JMD11] expects a thin layer in swing
(the knee is fast, so the model error the layer absorbs -- inertia mismatch times the motor's
acceleration, lag of the knee-acceleration estimate -- is large, and the error inside the
layer, about ``k Phi |f - f_hat| / (K lambda)``, grows with Phi) and a thick one in stance (the
knee hardly moves, the motor speed keeps crossing zero, and stick-slip makes a thin layer
hunt). What this bench (``default_rig("rsea")``: one sample of delay, 1 ms current lag,
4096-count encoders; true inertia 15 % above the model; the study's 2-3 N m profile) shows on
the young walk, measured term by term:

* the error side is as [JMD11] says, only weaker: the RMS error grows with Phi faster in
  swing than in stance (0.112 against 0.065 N m at Phi = 10 rad/s; the swing model error is
  larger, 30 vs 11 rad/s^2 of inertia mismatch x motor acceleration), but stance error grows
  too: a stuck motor breaks away only once ``I K |S| / Phi`` exceeds the Coulomb level a2
  (the friction compensation is zero at zero speed), a dead band of ``|S| ~ a2 Phi / (I K)``
  (a2/I = 48 rad/s^2); without Coulomb friction the stance error at Phi = 10 rad/s
  is 0.045 N m;
* the chattering side is not: thin layers chatter in *both* phases, and *more* in swing, at
  every layer (Phi = 0.1 / 1 / 4 rad/s: 0.0121 / 0.0045 / 0.0027 N m in swing against
  0.0103 / 0.0032 / 0.0019 in stance). Below Phi ~ 1 rad/s it is a limit cycle of the sampled
  loop (``K T_d / Phi`` large, T_d: delay + ZOH + current lag + speed filter; 0.0061 / 0.0057
  N m at Phi = 0.1 without the sample of delay). It is the same in both phases without
  Coulomb friction (0.0102 / 0.0102 N m) and stays higher in swing with ideal sensors
  (0.0122 / 0.0104): the motor sticking in stance *damps* the ripple rather than making it
  hunt. Static friction 50 % above Coulomb (``rig.static_friction_ratio: 1.5``) or the plain
  sgn of eq. 14 in f_hat (``sign_width_rad_s: 0``) change stance chattering by under 7 %
  (0.0032 -> 0.0032 and 0.0034 N m at Phi = 1);
* so the chattering limit binds in swing first, and the constrained optimum is nearly a fixed
  layer (Phi_SW 0.90, Phi_ST 0.85 rad/s against a fixed 0.90: swing error +0.05 %, stance
  -5.3 %, cost -2.0 %, with the firmware's law simulated since issue 15; -0.8 %, -3.9 % and
  -2 % before, with tanh and an offline phase clock). The study file sets ``layers.swing_thinner: false`` so that the
  optimizer may order the layers either way; the tests assert what holds and record the
  literal [JMD11] ordering as an expected failure. That is the optimizer's protocol; the
  paper's own (a fixed layer, the swing thinned) is :mod:`rsea_design.smc.protocol`.

A scan of the bench's assumptions through the whole optimization (output-side inertia
0.02-0.1 kg m^2 with k 5-10 N m/rad, motor encoder 4096 or 204800 counts per output turn,
constrained limits 0.004-0.005 N m and weighted costs with chattering weights 3-30) found no
set-up with the [JMD11] ordering and a swing gain above 6.4 %; on a sampled loop with Coulomb
friction the phase-specific hunting that [JMD11] tuned against by hand does not arise.

What does make stance the chattering phase is gearhead backlash, which the rig does not have
by default (``smc.rig.backlash_rad``, :func:`rsea_design.models.rsea.backlash_step`): in
the Fig. 8 profile the desired torque is zero over 65 % of stance, and there the output shaft
rattles in the play, more the thinner the layer. With 0.5 deg of play, an output shaft of
2e-4 kg m^2 and mesh damping 0.1, stance chatters more than swing at every layer and the
young walk's optimum is Phi_SW 0.90 < Phi_ST 4.09 rad/s (swing -44.8 %, stance +0.1 %
against the fixed 3.58; with the play rounded to 0.0087266 rad, as in the sweep study, Phi_ST
3.82 and -45.7 % / -4.5 %: the rattle is that sensitive). But it is not robust. Over play
0.25 / 0.5 / 1 deg x output inertia 2e-4 / 5e-4 / 1e-3 kg m^2 x mesh damping 0.1 / 0.5 x the
two walks (36 runs, ``studies/sweep_smc_backlash.yaml``):

* Phi_SW < Phi_ST in 29;
* both phases within the 0.005 N m limit in 17 (none at 1 deg);
* every [JMD11] criterion (ordering, swing -20 %, stance +-10 %, limit) in 5, never on both
  walks with one set-up.

[JMD11] gives none of these gear properties, so the shipped study keeps the default rig.
The desired-torque rate in S goes through the same first-order filter as the measured speeds
(the firmware's law, :mod:`rsea_design.controller.smc_law`). Without that, ``de`` carries the
filter lag times the motor acceleration, a bias the layer cannot remove: measured with the
unfiltered variant the simulation offered before the law was written once (issue 15), at the
fixed optimum it was 64 % of the swing error and 53 % of the stance error on the young walk
(0.0314 -> 0.0112, 0.0148 -> 0.0070 N m), with less chattering too.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import optimize

from .. import progress
from ..bench.rig import noise
from ..errors import ConfigError
from ..models.rsea import param_vector
from ..params import RseaParams, load_params
from ..results import Result
from . import gait as gaitmod
from .config import SmcConfig
from .control import gain_bound, parameter_box
from .metrics import trial_metrics
from .simulate import LoopSetup, TrialRunner, initial_state

PHASES = ("swing", "stance")


@dataclasses.dataclass(frozen=True)
class FixedLayer(Result):
    """The best fixed layer under the same cost."""

    kind = "smc_fixed_layer"
    phi: float
    rms_error_Nm: dict[str, float]
    chatter_Nm: dict[str, float]
    cost: float


@dataclasses.dataclass(frozen=True)
class SgnResult(Result):
    """Plain sign SMC ([JMD11] eq. 21) on the same walk."""

    kind = "smc_sgn"
    rms_error_Nm: dict[str, float]
    chatter_Nm: dict[str, float]
    input_chatter_Nm: dict[str, float]


@dataclasses.dataclass(frozen=True)
class ParetoPoint(Result):
    """One non-dominated (total RMS error, total chattering) point."""

    kind = "smc_pareto_point"
    layer: str              # "fixed" or "varying"
    phi_swing: float
    phi_stance: float
    transition_s: float
    rms_error_Nm: float
    chatter_Nm: float


@dataclasses.dataclass(frozen=True)
class SmcDesign(Result):
    """Optimized gait-phase boundary layers of the RSEA sliding-mode torque controller.

    Layers ``phi_*`` are in rad/s (units of S = de + lambda e); ``rms_error_Nm`` and
    ``chatter_Nm`` per phase (``swing``, ``stance``); ``cost`` the optimized cost; ``fixed``
    the best fixed layer, ``sgn`` plain sign SMC, ``pareto`` the fronts (total RMS error
    and chattering over the whole walk); ``trace`` a decimated trace of the optimized trial
    for figures; ``evaluated`` the metrics of the layers of ``smc.evaluate`` when given.
    ``lambda_per_s``, ``K_rad_s2`` and ``stance_grf_fraction`` are what the firmware export
    writes as RSEA_SMC_LAMBDA, RSEA_SMC_K and RSEA_STANCE_GRF_FRACTION.
    """

    kind = "smc_design"
    #: boundary-layer thickness Phi in swing [rad/s] (the optimum)
    phi_swing: float
    #: boundary-layer thickness Phi in stance [rad/s] (the optimum)
    phi_stance: float
    #: time the layer takes to move between the two phases [s]
    transition_s: float
    rms_error_Nm: dict[str, float]
    chatter_Nm: dict[str, float]
    input_chatter_Nm: dict[str, float]
    #: the optimum's cost (cost_form: how error and chattering are weighed)
    cost: float
    #: how the layer optimization weighs error and chattering (constrained: RMS error under a chattering
    #: limit)
    cost_form: str
    #: the chattering limit per phase of the constrained cost [N m]
    chatter_limit_Nm: float
    fixed: FixedLayer
    sgn: SgnResult
    #: the error/chattering trade-off: the non-dominated layers the search evaluated
    pareto: tuple[ParetoPoint, ...]
    #: the best cost of the dense grid the optimizer started from
    dense_grid_best_cost: float
    #: layers the search evaluated
    n_candidates: int
    #: sliding-surface slope lambda [1/s]
    lambda_per_s: float
    #: switching gain K of the gain bound [rad/s^2]
    K_rad_s2: float
    #: reaching margin eta [rad/s^2]
    eta_rad_s2: float
    #: controller sample time [s]
    sample_time_s: float
    #: stance when the ground reaction force exceeds this fraction of body weight
    stance_grf_fraction: float
    #: the walker's body weight [N]
    body_weight_N: float
    params: str
    gait_file: str
    n_strides: int
    duration_s: float
    desired_method: str
    trace: dict[str, tuple[float, ...]]
    evaluated: dict[str, float | dict[str, float]] | None = None
    #: the +- fractions of (a1, a2, a3, inertia, k) behind K_rad_s2 (``smc.controller.uncertainty``)
    uncertainty: dict[str, float] | None = None
    #: every fixed layer the search evaluated, by Phi: ``phi_rad_s`` and per-phase
    #: ``rms_error_<phase>_Nm`` and ``chatter_<phase>_Nm`` (why the phases want different layers)
    fixed_scan: dict[str, tuple[float, ...]] | None = None
    # the law the firmware runs, as the stage simulated it (the export writes these numbers):
    #: the controller's model (a1 [N m], a2 [N m], a3 [N m s/rad], I [kg m^2], k [N m/rad])
    model: tuple[float, ...] = ()
    #: I_hat = sqrt(I_min I_max) of the inertia box, the gain b_hat of the switching term
    inertia_hat_kg_m2: float = float("nan")
    #: poles a = exp(-2 pi f_c T) of the first-order filtered differences (speeds; knee accel)
    speed_filter_a: float = float("nan")
    knee_accel_filter_a: float = float("nan")
    #: width of tanh(w / width) in f_hat's Coulomb sign (0: sgn)
    sign_width_rad_s: float = float("nan")
    #: the layers' transition shape (``layers.shape``)
    shape: str = ""
    #: the motor torque command limit of the loop [N m]
    torque_limit_Nm: float = float("nan")
    #: the parameter set the design used (identified values when the study identified friction)
    param_set: RseaParams | None = None


@dataclasses.dataclass
class Prepared:
    """A walk on the compiled closed loop: inputs, masks and runners (internal)."""

    cfg: SmcConfig
    walk: gaitmod.Walk
    tau_d: np.ndarray
    inputs: np.ndarray
    setup: LoopSetup
    x0: np.ndarray
    valid: np.ndarray
    body_weight_N: float
    gain: float
    params_name: str
    gait_file: str
    _runners: dict = dataclasses.field(default_factory=dict)
    param_set: RseaParams | None = None

    def runner(self, law: str) -> TrialRunner:
        if law not in self._runners:
            self._runners[law] = TrialRunner(self.setup, self.inputs, self.x0, law,
                                             threads=self.cfg.optimizer.threads,
                                             jit=self.cfg.optimizer.jit,
                                             fast_math=self.cfg.optimizer.jit_fast_math)
        return self._runners[law]

    def simulate(self, layers, law: str = "sat") -> np.ndarray:
        """Outputs (n, 5, N) of the candidate layers (n, 3)."""
        return self.runner(law).run(layers)

    def metrics(self, layers, law: str = "sat", input_chatter: bool = True) -> dict:
        """:func:`.metrics.trial_metrics` of the candidate layers (n, 3) (on the trials' threads)."""
        parts = self.runner(law).run(layers, lambda y: self.metrics_of(y, input_chatter))
        return _joined(parts)

    def metrics_of(self, y: np.ndarray, input_chatter: bool = True) -> dict:
        """:func:`.metrics.trial_metrics` of simulated outputs ``y`` (n, 5, N) on this walk
        (``input_chatter`` False: without the motor command's)."""
        return trial_metrics(y[:, 0], y[:, 1] if input_chatter else None, self.tau_d,
                             self.walk.stance, self.valid, self.setup.sample_time_s,
                             self.cfg.cost.cutoff_hz)


def _row(m: dict, r: int) -> dict:
    """Candidate ``r``'s metrics of ``m`` (:func:`.metrics.trial_metrics`) as floats."""
    return {k: _row(v, r) if isinstance(v, dict) else float(v[r]) for k, v in m.items()}


def _joined(parts: list[dict]) -> dict:
    """Metrics of consecutive blocks of candidates as one (each array concatenated)."""
    return {k: _joined([p[k] for p in parts]) if isinstance(v, dict)
            else np.concatenate([p[k] for p in parts]) for k, v in parts[0].items()}


_SCALE_INDEX = {"a1": 0, "a2": 1, "a3": 2, "inertia": 3, "k": 4}


def prepare(cfg: SmcConfig, params: "str | RseaParams", gait_file: str | None = None,
            time_stretch: float = 1.0) -> Prepared:
    """Build the walk, desired torque, gain and compiled loop of a config (no optimization).

    ``params``: a parameter-set object, or its name or file; ``gait_file``: another walk than
    ``cfg.gait.file`` (a path as Python opens it; the study's are resolved when it is validated);
    ``time_stretch``: the walk that many times slower (:func:`.gait.stretch_time`).
    """
    pset = load_params(params)
    if pset.kind != "rsea_params":
        raise ConfigError(f"actuator.params: '{pset.name}' is a {pset.kind} set; expected an RSEA "
                          "parameter set (model: rsea) for the smc section, e.g. bae2011_rsea")
    model = tuple(float(v) for v in param_vector(pset))
    rig = cfg.rig.spec()
    T = rig.sample_time_s
    gpath = gait_file or cfg.gait.file
    log = gaitmod.read_gait(gpath, cfg.gait.side)
    if time_stretch != 1.0:
        log = gaitmod.stretch_time(log, time_stretch)
    bw_cfg = cfg.gait.body_weight_N
    walk = gaitmod.walk_from_log(log, T, cfg.gait.duration_s, bw_cfg, cfg.gait.grf_fraction)
    if "grf" in log:
        bw = bw_cfg if bw_cfg is not None else gaitmod.estimate_body_weight(log["grf"])
    else:
        bw = bw_cfg if bw_cfg is not None else cfg.gait.body_mass_kg * gaitmod.G
    d = cfg.desired
    if d.method == "profile":
        tau = gaitmod.profile_torque(walk, d.profile.stance_flexion_Nm, d.profile.swing_flexion_Nm,
                                     d.profile.swing_extension_Nm)
    else:
        seg = gaitmod.winter_segments(cfg.gait.body_mass_kg, cfg.gait.height_m)
        tau = gaitmod.fictitious_gain_torque(walk, seg, d.fictitious_gain.a,
                                             d.fictitious_gain.w_b_rad_s,
                                             cfg.gait.likelihood_transition_s)
    dtau = np.gradient(tau, T)
    ddtau = np.gradient(dtau, T)
    n = len(walk.t)
    nz = noise(rig, n, rig.seed)
    th1 = np.r_[walk.theta_h[1:], walk.theta_h[-1]]
    inputs = np.vstack([walk.theta_h, th1, tau, dtau, ddtau, walk.stance, nz["angle"],
                        nz["angle_out"]])
    plant = np.array(model)
    for name, scale in cfg.rig.plant_scale.items():
        plant[_SCALE_INDEX[name]] *= scale
    unc = cfg.controller.uncertainty
    if unc.source == "identification":
        raise ConfigError("smc.controller.uncertainty.source: 'identification' takes the ranges "
                          "from the standard errors of a study's friction identification; run the "
                          "study (rsea-design run, with identify.friction), or give the +- "
                          "fractions with source: configured")
    rel = [unc.a1, unc.a2, unc.a3, unc.inertia, unc.k]
    lower, upper = parameter_box(model, rel)
    lam = cfg.controller.lambda_per_s
    if cfg.controller.gain == "bound":
        # worst case of the bound along the nominal (perfectly tracked) trajectory
        th_md = tau / model[4] + walk.theta_h
        w_md = np.gradient(th_md, T)
        dd_md = np.gradient(w_md, T)
        gain = float(np.max(gain_bound(th_md, w_md, walk.theta_h, dd_md, np.zeros(n), lam,
                                       cfg.controller.eta_rad_s2, model, lower, upper)))
    else:
        gain = float(cfg.controller.gain)
    inertia_hat = float(np.sqrt(lower[3] * upper[3]))
    try:
        setup = _loop_setup(cfg, model, plant, lam, gain, inertia_hat)
    except ValueError as err:
        raise ConfigError(f"smc.rig: {err}") from None
    x0 = initial_state(walk.theta_h[0], tau[0], model[4], rig.delay_samples)
    valid = walk.t - walk.t[0] >= cfg.gait.skip_s
    if not valid.any():
        raise ConfigError(f"smc.gait.skip_s: found {cfg.gait.skip_s:g} s, expected less than the "
                          f"walk's {walk.t[-1] - walk.t[0]:g} s ({gpath}): the metrics leave out "
                          "the first skip_s")
    return Prepared(cfg, walk, tau, inputs, setup, x0, valid, float(bw), gain, pset.name, str(gpath),
                    param_set=pset)


def _loop_setup(cfg, model, plant, lam, gain, inertia_hat) -> LoopSetup:
    """The closed loop of a config on its rig (raises ValueError on an impossible rig)."""
    return LoopSetup(model=model, plant=tuple(float(v) for v in plant), lam_per_s=lam,
                     gain_rad_s2=gain, inertia_hat_kg_m2=inertia_hat, **cfg.rig.loop_keys(),
                     speed_filter_hz=cfg.controller.speed_filter_hz,
                     knee_accel_filter_hz=cfg.controller.knee_accel_filter_hz,
                     sign_width_rad_s=cfg.controller.sign_width_rad_s, shape=cfg.layers.shape)


def phase_cost(m: dict, cfg: SmcConfig) -> np.ndarray:
    """Cost of each candidate from its metrics (see module docstring)."""
    c = cfg.cost
    e, ch = m["rms_error_Nm"], (m["chatter_Nm"] if c.chatter_signal == "output" else m["input_chatter_Nm"])
    j = c.error_swing * e["swing"] + c.error_stance * e["stance"]
    if c.form == "weighted":
        j = j + c.chatter_swing * ch["swing"] + c.chatter_stance * ch["stance"]
    else:
        j = j + c.penalty * (np.maximum(ch["swing"] - c.chatter_limit_Nm, 0)
                             + np.maximum(ch["stance"] - c.chatter_limit_Nm, 0))
    return np.asarray(j, dtype=float)


def _feasible(m: dict, cfg: SmcConfig) -> np.ndarray:
    c = cfg.cost
    ch = m["chatter_Nm"] if c.chatter_signal == "output" else m["input_chatter_Nm"]
    if c.form == "weighted":
        return np.ones_like(ch["swing"], dtype=bool)
    return (ch["swing"] <= c.chatter_limit_Nm) & (ch["stance"] <= c.chatter_limit_Nm)


class _Search:
    """Evaluations of one prepared walk, remembered (candidates -> metrics, cost)."""

    def __init__(self, prep: Prepared, bar: progress.Task | None = None):
        self.prep, self.cfg, self.bar = prep, prep.cfg, bar
        self.layers: list[np.ndarray] = []
        self.metrics: list[dict] = []
        self.cost: list[float] = []
        self.feasible: list[bool] = []
        #: layer bytes -> (metrics, cost, feasible) of every candidate simulated
        self._seen: dict[bytes, tuple[dict, float, bool]] = {}
        self.n_simulated = 0

    def eval(self, layers: np.ndarray) -> np.ndarray:
        """Costs of the candidate ``layers`` (n, 3); every candidate is recorded, but one
        already evaluated (the same three floats: a zoom level's centre, a grid point met
        again; a fixed layer at another transition) is not simulated again (a trial is
        deterministic). The motor command's
        chattering is computed only when the cost ranks by it (``cost.chatter_signal:
        input``; :func:`design_smc` computes it for the optimum)."""
        layers = np.atleast_2d(np.asarray(layers, dtype=float))
        # a fixed layer's transition moves nothing (phi = Phi_SW + (Phi_ST - Phi_SW) w = Phi_SW)
        keys = [(row if row[0] != row[1] else np.r_[row[:2], 0.0]).tobytes() for row in layers]
        todo = [i for i, k in enumerate(keys) if k not in self._seen and keys.index(k) == i]
        if todo:
            m = self.prep.metrics(layers[todo],
                                  input_chatter=self.cfg.cost.chatter_signal == "input")
            j, f = phase_cost(m, self.cfg), _feasible(m, self.cfg)
            for r, i in enumerate(todo):
                self._seen[keys[i]] = (_row(m, r), float(j[r]), bool(f[r]))
        for layer, key in zip(layers, keys):
            self.layers.append(layer)
            for out, v in zip((self.metrics, self.cost, self.feasible), self._seen[key]):
                out.append(v)
        self.n_simulated += len(todo)
        if self.bar is not None:
            self.bar.update(len(layers))
        return np.array([self._seen[k][1] for k in keys])

    def fixed(self) -> np.ndarray:
        """Which candidates evaluated are fixed layers (Phi_SW = Phi_ST)."""
        return np.array([abs(l[0] - l[1]) < 1e-12 for l in self.layers])

    def best(self, mask=None) -> int:
        j = np.array(self.cost)
        ok = np.array(self.feasible)
        if mask is not None:
            ok &= mask
        if not ok.any():
            ok = np.ones_like(ok) if mask is None else mask
        j = np.where(ok, j, np.inf)
        return int(np.argmin(j))


def _grid(lo, hi, n):
    return np.geomspace(lo, hi, n)


def _zoom(search: _Search, x0: np.ndarray, fixed: bool, cfg: SmcConfig, spans) -> None:
    """Zoom grids around the best point (each level one batched ``map`` of candidates).

    Level i evaluates a 5 x 5 x 3 grid (5 for a fixed layer) in (log Phi_SW, log Phi_ST,
    transition) of half-widths ``spans[i]`` x the coarse spacing around the best point so far;
    robust against the small ripple that stick-slip and noise put on the cost.
    """
    L, O = cfg.layers, cfg.optimizer
    lo, hi = np.log(L.phi_min_rad_s), np.log(L.phi_max_rad_s)
    d_phi = (hi - lo) / max(O.grid_phi - 1, 1)
    d_tr = (L.transition_max_s - L.transition_min_s) / max(O.grid_transition - 1, 1)
    best = np.asarray(x0, dtype=float)
    for span in spans:
        offs = np.linspace(-1, 1, 5) * span
        if fixed:
            c = np.clip(np.log(best[0]) + offs * d_phi, lo, hi)
            cand = np.array([[np.exp(v), np.exp(v), best[2]] for v in c])
        else:
            a = np.clip(np.log(best[0]) + offs * d_phi, lo, hi)
            b = np.clip(np.log(best[1]) + offs * d_phi, lo, hi)
            t = np.clip(best[2] + np.linspace(-1, 1, 3) * span * d_tr, L.transition_min_s,
                        L.transition_max_s)
            cand = np.array([[np.exp(x), np.exp(y), z] for x in a for y in b for z in t
                             if not (L.swing_thinner and x > y)])
        search.eval(np.unique(cand, axis=0))
        best = search.layers[search.best(search.fixed() if fixed else None)]


def _refine(search: _Search, x0: np.ndarray, fixed: bool, cfg: SmcConfig) -> None:
    """Refine from x0 by the configured method (zoom grids, then Nelder-Mead if asked)."""
    O = cfg.optimizer
    if O.refine in ("zoom", "zoom+nelder-mead"):
        _zoom(search, x0, fixed, cfg, (0.5, 0.25, 0.125))
        x0 = search.layers[search.best(search.fixed() if fixed else None)]
    if O.refine in ("nelder-mead", "zoom+nelder-mead"):
        _nelder_mead(search, x0, fixed, cfg)


def _nelder_mead(search: _Search, x0: np.ndarray, fixed: bool, cfg: SmcConfig) -> None:
    """Nelder-Mead in (log Phi_SW, log Phi_ST, transition) or (log Phi) from x0."""
    L = cfg.layers
    lo, hi = np.log(L.phi_min_rad_s), np.log(L.phi_max_rad_s)

    def to_layer(z):
        if fixed:
            p = float(np.exp(np.clip(z[0], lo, hi)))
            return np.array([p, p, x0[2]]), 0.0
        a, b = np.clip(z[:2], lo, hi)
        tr = float(np.clip(z[2], L.transition_min_s, L.transition_max_s))
        viol = float(np.sum(np.abs(z[:2] - np.clip(z[:2], lo, hi))) + abs(z[2] - tr))
        if L.swing_thinner and a > b:
            viol += a - b
            a = b = 0.5 * (a + b)
        return np.array([np.exp(a), np.exp(b), tr]), viol

    def f(z):
        layer, viol = to_layer(z)
        return float(search.eval(layer[None, :])[0]) + 10.0 * viol

    if fixed:
        z0 = np.array([np.log(x0[0])])
        simplex = np.array([z0, z0 + 0.25])
    else:
        z0 = np.array([np.log(x0[0]), np.log(x0[1]), x0[2]])
        simplex = np.array([z0, z0 + [0.25, 0, 0], z0 + [0, 0.25, 0],
                            z0 + [0, 0, 0.25 * (L.transition_max_s - L.transition_min_s)]])
    optimize.minimize(f, z0, method="Nelder-Mead",
                      options={"maxfev": cfg.optimizer.max_evaluations, "initial_simplex": simplex,
                               "xatol": 1e-3, "fatol": 1e-7})


def varying_grid(cfg: SmcConfig, n_phi: int, n_tr: int) -> np.ndarray:
    """Grid of (Phi_SW, Phi_ST, transition) candidates (Phi_SW <= Phi_ST when required)."""
    L = cfg.layers
    phis = _grid(L.phi_min_rad_s, L.phi_max_rad_s, n_phi)
    trs = np.linspace(L.transition_min_s, L.transition_max_s, n_tr) if n_tr > 1 else \
        np.array([0.5 * (L.transition_min_s + L.transition_max_s)])
    out = [(a, b, t) for a in phis for b in phis for t in trs
           if not (L.swing_thinner and a > b)]
    return np.array(out)


def _pareto(points: list[tuple]) -> list[tuple]:
    pts = sorted(points, key=lambda p: (p[4], p[5]))
    front, best_c = [], np.inf
    for p in pts:
        if p[5] < best_c:
            front.append(p)
            best_c = p[5]
    return front


def design_smc(cfg: SmcConfig, params: "str | RseaParams | None" = None,
               gait_file: str | None = None, prepared: Prepared | None = None) -> SmcDesign:
    """Optimize the gait-phase layers of a config on its walk (see module docstring).

    Parameters
    ----------
    cfg : SmcConfig
        The ``smc`` section.
    params : RseaParams or str
        Parameter set (the object, or its name or file): the study's actuator, or its
        identified set; required unless ``prepared`` is given (it carries its own).
    gait_file : str, optional
        Another walk than ``cfg.gait.file`` (e.g. the held-out one).
    prepared : Prepared, optional
        A walk already prepared with :func:`prepare`.
    """
    if prepared is None and params is None:
        raise ConfigError("design_smc: no parameter set; expected params (an RSEA parameter set, "
                          "e.g. 'bae2011_rsea') or a walk prepared with prepare(cfg, params)")
    prep = prepared or prepare(cfg, params, gait_file)
    L, O = cfg.layers, cfg.optimizer
    # progress: the candidates simulated (coarse grids, refinements, dense verification grid)
    search = _Search(prep, progress.task("SMC boundary layers", unit="candidate"))
    tr_mid = 0.5 * (L.transition_min_s + L.transition_max_s)
    # fixed layers: coarse grid + refinement
    fixed_grid = np.array([[p, p, tr_mid] for p in _grid(L.phi_min_rad_s, L.phi_max_rad_s, O.grid_phi)])
    search.eval(fixed_grid)
    if O.refine != "none":
        _refine(search, search.layers[search.best(search.fixed())], True, cfg)
    # phase-varying layers
    search.eval(varying_grid(cfg, O.grid_phi, O.grid_transition))
    if O.refine != "none":
        _refine(search, search.layers[search.best()], False, cfg)
    n_opt = len(search.layers)
    # the optimizer's results: a fixed layer is a special case of the schedule, so the
    # phase-varying optimum is the best of everything the optimizer evaluated
    i_fix, i_var_best = search.best(search.fixed()), search.best()
    # verification on a dense grid (not used to choose the optimum)
    search.eval(varying_grid(cfg, O.verify_grid_phi, O.verify_grid_transition))
    i_dense = search.best(np.arange(len(search.layers)) >= n_opt)
    fmask = search.fixed()
    search.bar.close()
    ms = evaluate_layers(prep, 1.0, 1.0, tr_mid, law="sgn")
    sgn = SgnResult(ms["rms_error_Nm"], ms["chatter_Nm"], ms["input_chatter_Nm"])
    mf, mv = search.metrics[i_fix], search.metrics[i_var_best]
    fixed = FixedLayer(float(search.layers[i_fix][0]), dict(mf["rms_error_Nm"]),
                       dict(mf["chatter_Nm"]), search.cost[i_fix])
    # Pareto fronts over everything evaluated
    pts = [("fixed" if fmask[i] else "varying", *map(float, search.layers[i]),
            search.metrics[i]["rms_error_total_Nm"], search.metrics[i]["chatter_total_Nm"])
           for i in range(len(search.layers))]
    pareto = []
    for kind in ("fixed", "varying"):
        front = _pareto([p for p in pts if p[0] == kind])
        if len(front) > O.pareto_points:
            idx = np.unique(np.linspace(0, len(front) - 1, O.pareto_points).round().astype(int))
            front = [front[i] for i in idx]
        pareto += [ParetoPoint(*p) for p in front]
    best = search.layers[i_var_best]
    y_best = prep.simulate(best[None, :])            # the trace's trial, and its input chatter
    if "input_chatter_Nm" not in mv:
        mv = {**mv, "input_chatter_Nm": _row(prep.metrics_of(y_best), 0)["input_chatter_Nm"]}
    evaluated = None
    if cfg.evaluate is not None:
        ev = cfg.evaluate
        m = evaluate_layers(prep, ev.phi_swing_rad_s, ev.phi_stance_rad_s, ev.transition_s)
        evaluated = {"phi_swing": ev.phi_swing_rad_s, "phi_stance": ev.phi_stance_rad_s,
                     "transition_s": ev.transition_s, "rms_error_Nm": m["rms_error_Nm"],
                     "chatter_Nm": m["chatter_Nm"], "cost": m["cost"]}
    return SmcDesign(
        phi_swing=float(best[0]), phi_stance=float(best[1]), transition_s=float(best[2]),
        rms_error_Nm=dict(mv["rms_error_Nm"]), chatter_Nm=dict(mv["chatter_Nm"]),
        input_chatter_Nm=dict(mv["input_chatter_Nm"]), cost=search.cost[i_var_best],
        cost_form=cfg.cost.form, chatter_limit_Nm=cfg.cost.chatter_limit_Nm, fixed=fixed,
        sgn=sgn, pareto=tuple(pareto), dense_grid_best_cost=search.cost[i_dense],
        n_candidates=len(search.layers), lambda_per_s=prep.setup.lam_per_s, K_rad_s2=prep.gain,
        eta_rad_s2=cfg.controller.eta_rad_s2, sample_time_s=prep.setup.sample_time_s,
        stance_grf_fraction=cfg.gait.grf_fraction, body_weight_N=prep.body_weight_N,
        params=prep.params_name, gait_file=prep.gait_file, n_strides=prep.walk.n_strides,
        duration_s=float(prep.walk.t[-1] - prep.walk.t[0]), desired_method=cfg.desired.method,
        trace=_trace(prep, y_best[0]), evaluated=evaluated, fixed_scan=_fixed_scan(search, fmask),
        uncertainty={k: float(getattr(cfg.controller.uncertainty, k))
                     for k in ("a1", "a2", "a3", "inertia", "k")},
        **firmware_law(prep))


def firmware_law(prep: Prepared) -> dict:
    """The law's numbers of a prepared loop, as :class:`SmcDesign` carries them for the export
    (the filter poles as the simulation computes them, :mod:`.simulate`)."""
    st = prep.setup
    T = st.sample_time_s
    return dict(model=tuple(float(v) for v in st.model),
                inertia_hat_kg_m2=float(st.inertia_hat_kg_m2),
                speed_filter_a=float(np.exp(-2 * np.pi * st.speed_filter_hz * T)),
                knee_accel_filter_a=float(np.exp(-2 * np.pi * st.knee_accel_filter_hz * T)),
                sign_width_rad_s=float(st.sign_width_rad_s), shape=str(st.shape),
                torque_limit_Nm=float(st.torque_limit_Nm), param_set=prep.param_set)


def _fixed_scan(search: _Search, fmask: np.ndarray) -> dict[str, tuple[float, ...]]:
    """Per-phase metrics of every distinct fixed layer evaluated, sorted by Phi."""
    rows = {}
    for i in np.flatnonzero(fmask):
        phi = float(search.layers[i][0])
        rows.setdefault(round(phi, 12), search.metrics[i])
    phis = sorted(rows)
    out: dict[str, tuple[float, ...]] = {"phi_rad_s": tuple(phis)}
    for ph in PHASES:
        out[f"rms_error_{ph}_Nm"] = tuple(rows[p]["rms_error_Nm"][ph] for p in phis)
        out[f"chatter_{ph}_Nm"] = tuple(rows[p]["chatter_Nm"][ph] for p in phis)
    return out


def _trace(prep: Prepared, y: np.ndarray, decimate: int = 10, seconds: float = 5.0) -> dict:
    """Decimated trace (a few strides) of a trial's outputs ``y`` (5, N), for figures."""
    T = prep.setup.sample_time_s
    i0 = int(np.argmax(prep.valid))
    sl = slice(i0, min(i0 + int(seconds / T), len(prep.tau_d)), decimate)
    t = prep.walk.t[sl]
    return {"t_s": tuple(map(float, t - t[0])), "theta_h_rad": tuple(map(float, prep.walk.theta_h[sl])),
            "theta_m_rad": tuple(map(float, y[2][sl])), "tau_d_Nm": tuple(map(float, prep.tau_d[sl])),
            "tau_o_Nm": tuple(map(float, y[0][sl])), "u_Nm": tuple(map(float, y[1][sl])),
            "phi_rad_s": tuple(map(float, y[4][sl])), "stance": tuple(map(float, prep.walk.stance[sl]))}


def evaluate_layers(prep: Prepared, phi_swing: float, phi_stance: float, transition_s: float,
                    law: str = "sat") -> dict:
    """Per-phase metrics and cost of given layers on a prepared walk."""
    m = prep.metrics(np.array([[phi_swing, phi_stance, transition_s]]), law)
    out = _row(m, 0)
    out["cost"] = float(phase_cost(m, prep.cfg)[0])
    return out
