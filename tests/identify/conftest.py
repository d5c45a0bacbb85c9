"""Friction-test logs for the identification tests.

``make_friction_log`` is the bench's own friction test (``rsea_design.bench.run_experiment``);
``multisine_friction_log`` runs the same rig blocks (``bench.rig.plant_sample``: ZOH,
transport delay, current-loop lag, stick-slip plant at 10 substeps, encoder quantization
with angle noise) on a multisine torque, which keeps the motor turning (few rests).
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from rsea_design.bench import rig as R
from rsea_design.io import Log
from rsea_design.params import load_params

# truth values other than the paper's (1.509, 0.9572, 0.1414, I 0.02)
TRUTHS = {
    "A": dict(friction_a1_Nm=1.2, friction_a2_Nm=0.7, friction_a3_Nm_s_per_rad=0.18, inertia_kg_m2=0.03),
    "B": dict(friction_a1_Nm=0.6, friction_a2_Nm=1.1, friction_a3_Nm_s_per_rad=0.09, inertia_kg_m2=0.012),
}


def _rig_log(truth: dict, seed: int, duration_s: float, noise_mult: float) -> Log:
    rig = R.default_rig("rsea")
    rig = dataclasses.replace(rig, angle_noise_std_rad=rig.angle_noise_std_rad * noise_mult)
    params = load_params("bae2011_rsea").replace(**truth)
    p = R.plant_params(params, rig, free_output=True)
    h = rig.sample_time_s
    n = int(round(duration_s / h))
    t = np.arange(n) * h
    rng = np.random.default_rng(seed)
    a1, a2 = truth["friction_a1_Nm"], truth["friction_a2_Nm"]
    amp = 4.5 * (abs(a1) + a2) / 4
    u = a1 + sum(amp * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) for f in (0.3, 0.7, 1.3, 2.1))
    u = np.clip(u, -rig.torque_limit_Nm, rig.torque_limit_Nm)
    sample = R.plant_sample(rig)
    delay = R.delay_line(rig.delay_samples)
    nb = max(rig.delay_samples, 1)
    z = ca.SX.sym("z", 3 + nb)
    uc = ca.SX.sym("u")
    y, buf = delay(z[3:], uc)
    xn, i_n = sample(z[:2], z[2], y, 0.0, ca.DM(p))
    run = ca.Function("run", [z, uc], [ca.vertcat(xn, i_n, buf)]).mapaccum(n)
    z0 = np.concatenate([[0.0, 0.0, u[0]], np.full(nb, u[0])])
    zs = np.array(run(z0, u[None, :]))
    theta = np.concatenate([[0.0], zs[0, :-1]])          # angle at t_k, before command k acts
    noise = rng.standard_normal(n) * rig.angle_noise_std_rad
    step = rig.encoder_step_rad
    theta_q = step * np.floor((theta + noise) / step + 0.5)
    meta = {"experiment": "friction", "actuator": "rsea", "seed": str(seed),
            "rig_current_lag_s": repr(rig.current_lag_s), "rig_delay_samples": str(rig.delay_samples)}
    meta.update({f"truth_{k}": repr(v) for k, v in truth.items()})
    return Log({"t": t, "tau_m": u, "theta_m": theta_q}, meta, f"friction_seed{seed}.csv")


def make_friction_log(truth: dict, seed: int = 0, level_s: float = 1.5, noise_mult: float = 1.0) -> Log:
    """The bench's friction test (staircase torque, 200 Hz log) with the given truth values."""
    from rsea_design.bench import default_rig, run_experiment

    rig = default_rig("rsea")
    rig = dataclasses.replace(rig, angle_noise_std_rad=rig.angle_noise_std_rad * noise_mult)
    params = load_params("bae2011_rsea").replace(**truth)
    return run_experiment("friction", params=params, rig=rig, seed=seed, level_s=level_s)


def multisine_friction_log(truth: dict, seed: int = 0, duration_s: float = 10.0,
                           noise_mult: float = 1.0) -> Log:
    """A friction test on the same rig blocks driven by a multisine torque (1 kHz log, few rests)."""
    return _rig_log(truth, seed, duration_s, noise_mult)


def truth_vector(truth: dict) -> np.ndarray:
    return np.array([truth["friction_a1_Nm"], truth["friction_a2_Nm"], truth["friction_a3_Nm_s_per_rad"],
                     truth["inertia_kg_m2"]])
