"""Issue 22's new 1 kHz cRSEA on the stranger's plant (worm 30, spur 4, k = 25 N m/rad,
I_E = 6.2e-5 kg m^2; drive: 0.2 ms current lag, one sample of transport delay).

The drive is the stranger's (plant.py: second-order current loop, stick-slip, worm efficiency by
the direction of power flow, cogging and ripple, 14/17-bit encoders); the firmware is the C that
``rsea-design export`` writes, compiled and stepped through ctypes.
"""

from __future__ import annotations

import dataclasses

import pytest

from designs import (FILTERS, NEW_W, STATED_DELAY_PID, ZERO_DELAY_PID, new_params,
                     paper_style_pid, stated_params, stated_pid, torque_design)
from plant import NEW, StrangerDrive
from rsea_design.analysis import sampled_loop_check, worm_plant
from rsea_design.analysis.margins import DEFAULT_TARGETS, loop_margins
from rsea_design.controller.linear import (max_pole_modulus, torque_loop_linear,
                                           torque_loop_open_at_command)
from rsea_design.controller.torque_law import NO_Q
from rsea_design.errors import DesignWarning
from rsea_design.export import check_design
from rsea_design.synthesis import design_torque_controller
from scenario import run_all, toolkit_friction_cycle, toolkit_max_pole

#: the user's drive (issue 22) and the same drive without the delay
DRIVE = StrangerDrive(sample_time_s=1e-3, delay_samples=1.0, current_lag_s=2e-4)
NO_DELAY = StrangerDrive(sample_time_s=1e-3, delay_samples=0.0, current_lag_s=2e-4)
#: the paper-style PID's K_P: the largest of 0.1, 0.2, 0.4 whose loop is stable on DRIVE
#: (the toolkit's linear check: |z| = 0.9904, 1.0020, 1.0911; the plant agrees below)
PID_KP = 0.1


@pytest.fixture(scope="module")
def params():
    return new_params()


@pytest.fixture(scope="module")
def zero_delay_warned(params):
    """The design the toolkit made in the issue: the PID of ``pid: optimize`` on its own 1 kHz
    bench (50 us, no delay), Q of order 2 at the 15 dB margin; and what the toolkit now says."""
    with pytest.warns(DesignWarning) as rec:
        d = torque_design(ZERO_DELAY_PID, params)
    return d, [str(w.message) for w in rec if issubclass(w.category, DesignWarning)]


@pytest.fixture(scope="module")
def zero_delay(zero_delay_warned):
    return zero_delay_warned[0]


def test_the_toolkit_now_warns_of_the_delay_margin(zero_delay_warned):
    # with the drive stated (wt-drive), the same design on the drive the set states (the bench's,
    # no delay, marked assumed) is flagged: a delay margin of 0.315 samples, below the 1-sample
    # target, which the stranger's drive (one sample) exceeds (the limit cycle below)
    _, msgs = zero_delay_warned
    assert any("delay margin 0.315 samples" in m and "below the target 1 samples" in m
               for m in msgs), msgs


@pytest.fixture(scope="module")
def stated():
    """The design made with the drive stated (c_I = 0: see designs.py)."""
    return torque_design(STATED_DELAY_PID, stated_params(), inertia_compensation=0.0)


@pytest.fixture(scope="module")
def paper_pid(params):
    return paper_style_pid(params, PID_KP)


@pytest.fixture(scope="module")
def outcomes(build, zero_delay, paper_pid):
    """The three runs with the 10 s walk (about 50 s on two busy cores: the slow tests)."""
    lim = zero_delay.torque_limit_Nm
    fz, fp = build(zero_delay), build(paper_pid)
    return {("zero_delay", "drive"): run_all(fz, NEW, DRIVE, lim),
            ("zero_delay", "no_delay"): run_all(fz, NEW, NO_DELAY, lim),
            ("paper_pid", "drive"): run_all(fp, NEW, DRIVE, lim)}


@pytest.fixture(scope="module")
def stated_walk(build, stated):
    return run_all(build(stated), NEW, DRIVE, stated.torque_limit_Nm)


def test_zero_delay_design_limit_cycles_sine_and_step(build, zero_delay):
    # the fast form of the issue's finding: 2 s of the sine and the step
    o = run_all(build(zero_delay), NEW, DRIVE, zero_delay.torque_limit_Nm, walk=False, sine_s=2.0)
    assert o.sine.oscillates and o.step.oscillates
    assert o.sine.saturated_fraction > 0.5 and o.sine.rms_error_Nm > 1.0
    assert o.step.overshoot > 1.0


def test_zero_delay_design_passes_the_toolkit_as_the_issue_says(zero_delay):
    # the toolkit's own assumption (the bench's 50 us, no delay): stable, and export accepts it
    assert max_pole_modulus(torque_loop_linear(zero_delay, current_lag_s=5e-5)) < 0.99
    chk = check_design(zero_delay)
    assert chk.max_pole_modulus < 1.0
    # told the drive, the same linear check says unstable
    assert toolkit_max_pole(zero_delay, DRIVE) > 1.02          # 1.0329
    assert toolkit_max_pole(zero_delay, NO_DELAY) < 1.0         # 0.9936


@pytest.mark.slow
def test_zero_delay_design_limit_cycles_on_the_delayed_drive(outcomes):
    o = outcomes[("zero_delay", "drive")]
    # the issue: a limit cycle, the motor at its limit most of the time, the sine lost
    assert o.oscillates and o.step.oscillates and o.sine.oscillates
    assert o.sine.saturated_fraction > 0.5                      # 0.717
    assert o.sine.rms_error_Nm > 1.0                            # 2.12 N m on a 1 N m sine
    assert o.step.overshoot > 1.0                               # 593 %
    assert o.walk.rms_error_Nm > 1.0 and o.walk.saturated_fraction > 0.5
    assert 20.0 < o.sine.tail_peak_hz < 60.0                    # 36 Hz


@pytest.mark.slow
def test_zero_delay_design_is_good_on_the_drive_it_assumed(outcomes):
    good, pid = outcomes[("zero_delay", "no_delay")], outcomes[("paper_pid", "drive")]
    assert not good.oscillates
    assert good.sine.saturated_fraction == 0.0 and good.walk.saturated_fraction == 0.0
    # tracks the walk far better than the paper-style PID does on the delayed drive
    assert good.walk.rms_error_Nm < 0.25 * pid.walk.rms_error_Nm    # 0.042 vs 0.225 N m


@pytest.mark.slow
def test_paper_style_pid_is_stable_on_the_delayed_drive(paper_pid, outcomes):
    assert toolkit_max_pole(paper_pid, DRIVE) < 1.0            # 0.9904
    o = outcomes[("paper_pid", "drive")]
    assert not o.oscillates
    assert o.walk.saturated_fraction == 0.0
    assert 0.1 < o.walk.rms_error_Nm < 0.4                      # 0.225 N m: a slow PID


@pytest.mark.parametrize("kp", [0.2, 0.4])
def test_toolkit_and_plant_agree_on_paper_pids(build, params, kp):
    d = paper_style_pid(params, kp)
    z = toolkit_max_pole(d, DRIVE)
    o = run_all(build(d), NEW, DRIVE, d.torque_limit_Nm, walk=False, sine_s=2.0)
    assert (z >= 1.0) == o.oscillates, (z, o)
    assert z > 1.0                                             # 1.0020 and 1.0911: both cycle


def test_design_with_the_delay_stated_is_stable_on_the_drive(build, stated):
    z = toolkit_max_pole(stated, DRIVE)
    assert z < 1.0                                              # 0.9823
    # with the default target delay margin (1 sample; analysis.margins.DEFAULT_TARGETS) on the
    # drive: 5.38 samples (its Q loop takes the phase margin to 27.8 deg, below the 30 deg target,
    # which the toolkit warns of)
    m = loop_margins(torque_loop_open_at_command(stated, current_lag_s=DRIVE.current_lag_s,
                                                 delay_samples=DRIVE.delay_samples))
    assert m.delay_margin_samples >= DEFAULT_TARGETS["delay_margin_samples"]
    o = run_all(build(stated), NEW, DRIVE, stated.torque_limit_Nm, walk=False, sine_s=2.0)
    assert o.sine.saturated_fraction == 0.0 and o.step.saturated_fraction == 0.0
    assert o.step.rms_error_Nm < 0.1


def test_design_with_the_delay_stated_hunts_on_friction_as_the_describing_function_says(
        build, stated):
    """Linearly stable with its margins, the design hunts (a 0.2 N m peak-to-peak cycle near
    4 Hz after the input stops) on the stranger's friction. Why (measured, 1 s sine and step):
    not the stiction itself nor K_I (K_I 0.5 to 2.8 with Q: 0.06 to 0.2 N m at 2 to 4 Hz; without
    the Q loop, K_I 2.8: 0.013 N m, no cycle), and not cogging (without it: 0.14 N m): it is the Q
    loop's integral action (Q(1) = 1) on top of the PID's, against Coulomb friction (static level =
    Coulomb: still 0.13 N m; no Coulomb friction: 0.002). The describing function of Coulomb
    friction on the linear loop (analysis.margins.friction_limit_cycle) predicts it; without the
    Q loop it predicts no cycle, and there is none."""
    act = NEW
    o = run_all(build(stated), act, DRIVE, stated.torque_limit_Nm, walk=False, sine_s=1.0)
    assert o.step.oscillates and 0.1 < o.step.tail_pp_Nm < 0.4 and o.step.tail_peak_hz < 10.0
    # predicted at the static level (the stuck motor's): 3.6 Hz, 0.18 N m; seen 4.0 Hz, 0.20 N m
    # (the tail's spectral lines are 1 Hz apart); within 30 % (the describing function's
    # first-harmonic error with a stick phase)
    cyc = toolkit_friction_cycle(stated, DRIVE, act.static_Nm)
    assert cyc.exists and abs(cyc.frequency_hz - o.step.tail_peak_hz) <= 1.0
    assert cyc.output_pp_Nm == pytest.approx(o.step.tail_pp_Nm, rel=0.3)
    # the toolkit's own discrete check (what `run` and `synthesize` report) says the same: its
    # friction_cycle at the drive the set states, per N m of Coulomb friction
    tc = design_torque_controller(NEW_W, None, STATED_DELAY_PID, order=2, margin_db=15.0, ts=1e-3,
                                  params=stated_params(), n_starts=2, inertia_compensation=0.0,
                                  warn_loop=False, **FILTERS)
    fc = sampled_loop_check(stated_params(), tc, worm_plant(stated_params()), n_mu=1).friction_cycle
    assert fc.exists and fc.frequency_hz == pytest.approx(cyc.frequency_hz, rel=0.05)
    assert fc.output_pp_per_Nm * act.static_Nm == pytest.approx(cyc.output_pp_Nm, rel=0.05)
    # the same PID without the Q loop: no cycle predicted, none seen
    no_q = dataclasses.replace(stated, q_sos=NO_Q)
    assert not toolkit_friction_cycle(no_q, DRIVE, act.static_Nm).exists
    o2 = run_all(build(no_q), act, DRIVE, stated.torque_limit_Nm, walk=False, sine_s=1.0)
    assert not o2.oscillates and o2.step.tail_pp_Nm < 0.05
    smooth = dataclasses.replace(NEW, coulomb_Nm=0.0, static_Nm=0.0, cogging_Nm=0.0,
                                 ripple_fraction=0.0)
    o3 = run_all(build(stated), smooth, DRIVE, stated.torque_limit_Nm, walk=False, sine_s=1.0)
    assert not o3.oscillates and o3.step.tail_pp_Nm < 0.01


@pytest.mark.slow
def test_design_with_the_delay_stated_tracks_a_walk_better_than_the_paper_pid(stated_walk,
                                                                               outcomes):
    pid = outcomes[("paper_pid", "drive")]
    assert stated_walk.walk.saturated_fraction == 0.0
    # 0.076 against 0.225 N m (measured): the Q loop on a PID that the delay allows
    assert stated_walk.walk.rms_error_Nm < 0.5 * pid.walk.rms_error_Nm
    assert stated_walk.sine.rms_error_Nm < 0.75 * pid.sine.rms_error_Nm


@pytest.mark.slow
def test_pid_optimize_told_the_drive():
    """``synthesis.pid: optimize`` on the stated drive (c_I = 0) gives designs.STATED_DELAY_PID."""
    pid, c_i = stated_pid(0.0)
    assert c_i == 0.0
    for k in ("KP", "KI", "KD"):
        assert getattr(pid, k) == pytest.approx(getattr(STATED_DELAY_PID, k), rel=1e-4)


@pytest.mark.parametrize("delay", [0.5, 1.5])
def test_toolkit_and_plant_agree_on_a_fractional_delay(build, params, delay):
    # K_P = 0.2: the toolkit's exact-ZOH loop says |z| = 0.9903 at 0.5 and 1.0277 at 1.5 samples
    d = paper_style_pid(params, 0.2)
    drive = StrangerDrive(sample_time_s=1e-3, delay_samples=delay, current_lag_s=2e-4)
    z = toolkit_max_pole(d, drive)
    o = run_all(build(d), NEW, drive, d.torque_limit_Nm, walk=False, sine_s=1.0)
    assert (z >= 1.0) == o.oscillates == (delay > 1.0), (z, o)


@pytest.mark.slow
def test_nothing_stated_is_refused_naming_the_assumed_delay_and_how_to_state_it():
    """Issue 22's "Done when": the new 1 kHz cRSEA whose user states nothing about the drive (a
    parameter set without a drive: section). The toolkit assumes one sample of delay and a
    0.2 ms current loop (rsea_design.drive.DEFAULTS: the stranger's drive, as it happens), and
    ``synthesis.pid: optimize`` with the paper's c_I = 1 finds no PID with the default margin
    targets there: it refuses, naming the delay, that it is assumed and how to state it (with
    c_I = 0, as the refusal suggests and ``rsea-design init`` chooses, the design of
    test_design_with_the_delay_stated_* is made on that same assumed drive)."""
    from rsea_design.errors import SynthesisError
    from rsea_design.study.schema import DiscretizationSection, PidSection
    from rsea_design.study.stages import design_pid_and_ci

    p = new_params().replace(drive=None)
    assert p.drive.delay_samples == 1.0 and p.drive.is_assumed("delay_samples")
    with pytest.raises(SynthesisError) as err:
        design_pid_and_ci(PidSection(method="optimize"), p, 1e-3, 0.0, DiscretizationSection(),
                          (0.0, 0.1))
    msg = str(err.value)
    assert "on the drive (delay 1 samples, current lag 0.0002 s" in msg
    assert "delay_samples and current_lag_s assumed, not stated" in msg
    assert "drive.delay_samples" in msg and "--delay-samples" in msg
    assert "lower c_I" in msg
