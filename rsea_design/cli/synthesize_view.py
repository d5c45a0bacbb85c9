"""The JSON of ``rsea-design synthesize --json``: a view of the stage results (its keys are a
contract: the command's epilog), in a module of its own so that ``rsea-design --help`` does not
import what it needs (scipy.signal, through :mod:`rsea_design.controller.sos`)."""

from __future__ import annotations

import math

from ..controller.sos import firmware_sos


def synthesize_json(ctl, plant, chk, params) -> dict:
    """The view of the synthesis's TorqueController ``ctl`` (:func:`controller_keys`), the
    ``plant`` and sampled-loop check ``chk`` it was checked on and the parameter set ``params``;
    ``kind`` declares the document for ``rsea-design export``."""
    return {
        "kind": "synthesize", **controller_keys(ctl),
        "plant": plant.to_dict(),
        "discrete_check": chk.to_dict(),       # the loop export checks again
        "drive": params.drive.to_dict(),
        "inertia_compensation": float(ctl.discrete.inertia_compensation),
        "margins": {"worst": chk.worst_margins.to_dict(), "targets": chk.margin_targets.to_dict(),
                    "shortfalls": list(chk.margin_shortfalls),
                    "meets_targets": chk.meets_margin_targets},
        "discrete_closed_loop": {
            "rig": "default_rig('crsea') running the design's firmware (--ts, its filters) on the "
                   "parameter set's drive (its delay and current lag)",
            "nominal_mu": chk.nominal_mu,
            "nominal_mu_source": plant.source,
            "nominal_max_pole_abs": chk.nominal_max_pole_abs, "nominal_stable": chk.nominal_stable,
            "mu_range": [chk.mu_grid[0], chk.mu_grid[-1]], "stable_mu_min": chk.stable_mu_min,
            "stable_mu_max": chk.stable_mu_max},
    }


def controller_keys(ctl) -> dict:
    """The keys of ``synthesize --json`` that the TorqueController ``ctl`` alone gives."""
    d, v = ctl.discrete, ctl.verification
    return {
        "Q": {"num": list(ctl.q_num), "den": list(ctl.q_den)},
        "pid": {"KP": ctl.pid.KP, "KI": ctl.pid.KI, "KD": ctl.pid.KD},
        "margin_db": ctl.margin_db,
        "margin_target_db": ctl.margin_target_db,
        "margin_at_rad_s": ctl.margin_at_rad_s,
        "q_bandwidth_rad_s": ctl.q_bandwidth_rad_s,
        "closed_loop_bandwidth_rad_s": ctl.closed_loop_bandwidth_rad_s,
        "discrete": {
            "ts": d.ts_s, "method": d.method, "Q_num": list(d.q_num), "Q_den": list(d.q_den),
            "Q_sos": [list(s) for s in firmware_sos(d.q_sos)],     # (b0, b1, b2, a1, a2)
            "pid_KP": d.pid.KP, "pid_KI_Ts": d.pid.KI_Ts, "pid_KD_over_Ts": d.pid.KD_over_Ts,
            "pid_q0": d.pid.q0, "pid_q1": d.pid.q1, "pid_q2": d.pid.q2,
            "pid_den_z": list(d.pid.den_z),
            "derivative_filter_cutoff_rad_s": d.pid.d_filter_cutoff_rad_s,
            "q_max_mismatch_db": d.q_max_mismatch_db,
        },
        "order": ctl.order,
        "source": ctl.source,
        **{k: (float(x) if math.isfinite(x := getattr(v, k)) else None) for k in (
            "margin_w_db", "margin_frf_db", "margin_between_lines_db",
            "margin_between_lines_at_rad_s", "weight_dip_db", "weight_dip_at_rad_s")},
        "weight_nominal": ctl.weight_nominal_key,
        "solve_time_s": ctl.stats.solve_time_s if ctl.stats else 0.0,
        "diagnostics": list(ctl.diagnostics),
        # what `rsea-design export` needs: W(s) to re-verify the margin, the firmware
        # controller (typed: DiscreteController.to_dict()) and the actuator (its content)
        "weight": ({"num": list(ctl.weight_num), "den": list(ctl.weight_den)}
                   if ctl.weight_num else None),
        "firmware": d.to_dict(),
        "params": ctl.params.to_dict() if ctl.params is not None else None,
    }
