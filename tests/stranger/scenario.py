"""Running a design's exported C on the stranger's plant: the runs and what the toolkit says."""

from __future__ import annotations

import dataclasses

from metrics import measure, sine_input, step_input, walk_input
from plant import StrangerDrive, StrangerPlant, close_loop
from rsea_design.analysis.margins import friction_limit_cycle
from rsea_design.controller.linear import (max_pole_modulus, torque_loop_linear,
                                           torque_loop_motor_disturbance)


@dataclasses.dataclass(frozen=True)
class Outcome:
    sine: object          # metrics.Measures of each run
    step: object
    walk: object | None

    @property
    def oscillates(self) -> bool:
        return any(m.oscillates for m in (self.sine, self.step, self.walk) if m is not None)


def run_all(fw, act, drive: StrangerDrive, limit_Nm: float, walk: bool = True,
            sine_s: float = 4.0, walk_s: float = 10.0) -> Outcome:
    ts = drive.sample_time_s
    out = {}
    runs = [("sine", sine_input(ts, sine_s)), ("step", step_input(ts))]
    if walk:
        runs.append(("walk", walk_input(ts, walk_s)))
    for name, (t, tau, knee, n1) in runs:
        run = close_loop(StrangerPlant(act, drive), fw.fresh(), t, tau, knee)
        out[name] = measure(run, limit_Nm, n1, step_amp=0.5 if name == "step" else None)
    return Outcome(out["sine"], out["step"], out.get("walk"))


def toolkit_max_pole(design, drive: StrangerDrive) -> float:
    """The toolkit's sampled-loop check (the export's linear loop) told the stranger's drive:
    its current lag (first order) and its delay in samples (fractional: exact ZOH), the ideal worm."""
    return max_pole_modulus(torque_loop_linear(design, current_lag_s=drive.current_lag_s,
                                               delay_samples=float(drive.delay_samples)))


def toolkit_friction_cycle(design, drive: StrangerDrive, coulomb_Nm: float):
    """The toolkit's describing-function prediction of a Coulomb-friction cycle
    (``analysis.margins.friction_limit_cycle``) on the loop of :func:`toolkit_max_pole`."""
    ps = torque_loop_motor_disturbance(design, current_lag_s=drive.current_lag_s,
                                       delay_samples=float(drive.delay_samples))
    g = design.n_spur * design.spring_k_Nm_per_rad / design.n_worm
    return friction_limit_cycle(ps, g, coulomb_Nm)
