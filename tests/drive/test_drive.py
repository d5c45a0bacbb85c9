"""The drive the firmware runs on (issue 22): parameter-set ``drive:`` sections, conservative
defaults, overrides, the shipped sets' drives as the shipped bench's, and the exact ZOH with a
fractional transport delay."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import yaml

from rsea_design.bench.rig import DRIVE_FIELDS, RigSpec, default_rig, drive_rig
from rsea_design.controller.linear import zoh_delayed
from rsea_design.drive import DEFAULTS, FIELDS, Drive, default_drive
from rsea_design.errors import ConfigError
from rsea_design.params import PARAMS_DIR, load_params


def _old_file(tmp_path, drop_drive=True, drive=None):
    raw = yaml.safe_load((PARAMS_DIR / "kong2012_crsea.yaml").read_text(encoding="utf-8"))
    if drop_drive:
        raw.pop("drive", None)
    if drive is not None:
        raw["drive"] = drive
    p = tmp_path / "set.yaml"
    p.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return p


def test_shipped_sets_state_the_shipped_bench_drive():
    # the values default_rig used before the drive was stated (bench/rig.py at 00336f1):
    # crsea 0.25 ms, no delay, 50 us, 65536 counts, 2.29 N m, 3000 rad/s; rsea 1 ms, one
    # sample, 1 ms, 4096 counts, 15 N m, 200 rad/s
    want = {"kong2012_crsea": (2.5e-4, 0.0, 5e-5, 65536.0, 65536.0, 2.29, 3000.0, 3000.0),
            "bae2011_rsea": (1e-3, 1.0, 1e-3, 4096.0, 4096.0, 15.0, 200.0, 200.0)}
    for name, values in want.items():
        d = load_params(name).drive
        assert tuple(getattr(d, f) for f in FIELDS) == values
        # each is an assumption with its reason (the papers print none of them)
        assert set(d.assumed_fields()) >= {"delay_samples", "current_lag_s"}
        assert all(len(d.provenance[f]) > 20 for f in FIELDS)
    # the bench takes its drive from the set: one source
    for act, name in (("crsea", "kong2012_crsea"), ("rsea", "bae2011_rsea")):
        rig, d = default_rig(act), load_params(name).drive
        assert all(float(getattr(rig, f)) == getattr(d, f) for f in DRIVE_FIELDS)


def test_old_file_without_drive_gets_the_conservative_defaults(tmp_path):
    p = load_params(_old_file(tmp_path))
    d = p.drive
    assert d.sample_time_s == p.sample_time_s and d.encoder_counts_per_rev == p.encoder_counts_per_rev
    assert d.torque_limit_Nm == p.motor_stall_torque_Nm
    assert d.delay_samples == 1.0                 # one sample, not zero
    assert d.current_lag_s == DEFAULTS["current_lag_s"][0] > 0
    assert {"delay_samples", "current_lag_s", "output_encoder_counts_per_rev",
            "derivative_filter_cutoff_rad_s", "accel_filter_cutoff_rad_s"} <= set(d.assumed_fields())
    assert "one sample" in d.provenance["delay_samples"]
    # the values it has feed the drive with their own provenance
    assert d.provenance["sample_time_s"].startswith("assumed: values.sample_time_s")


def test_drive_section_is_read_with_provenance(tmp_path):
    p = load_params(_old_file(tmp_path, drive={
        "delay_samples": {"value": 1.5, "unit": "samples", "measured": "scope, ADC to PWM"},
        "current_lag_s": {"value": 2e-4, "unit": "s", "datasheet": "amplifier, 800 Hz"}}))
    assert p.drive.delay_samples == 1.5
    assert p.drive.provenance["delay_samples"] == "measured: scope, ADC to PWM"
    assert p.drive.provenance["current_lag_s"] == "datasheet: amplifier, 800 Hz"
    assert "delay_samples" not in p.drive.assumed_fields()
    assert type(p).from_json(p.to_json()) == p          # results carry the drive losslessly


@pytest.mark.parametrize("drive, words", [
    ({"delay_sample": {"value": 1, "unit": "samples", "measured": "x"}}, "did you mean 'delay_samples'"),
    ({"delay_samples": {"value": 1, "unit": "s", "measured": "x"}}, "expected 'samples'"),
    ({"delay_samples": {"value": 1, "unit": "samples"}}, "exactly one of measured"),
    ({"delay_samples": {"value": -1, "unit": "samples", "measured": "x"}}, "expected >= 0"),
    ({"sample_time_s": {"value": 1e-3, "unit": "s", "measured": "x"}}, "values.sample_time_s"),
    ({"current_lag_s": {"value": "fast", "unit": "s", "measured": "x"}}, "expected a number"),
])
def test_bad_drive_sections_are_one_line_errors(tmp_path, drive, words):
    path = _old_file(tmp_path, drive=drive)
    with pytest.raises(ConfigError) as err:
        load_params(path)
    msg = str(err.value)
    assert words in msg and str(path) in msg and "\n" not in msg


def test_misspelt_drive_section_is_refused(tmp_path):
    raw = yaml.safe_load((PARAMS_DIR / "kong2012_crsea.yaml").read_text(encoding="utf-8"))
    raw["drives"] = raw.pop("drive")
    path = tmp_path / "x.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    with pytest.raises(ConfigError, match="did you mean 'drive'"):
        load_params(path)


def test_override_and_replace():
    p = load_params("kong2012_crsea")
    q = p.with_drive("study key actuator.drive", delay_samples=1, current_lag_s=2e-4)
    assert (q.drive.delay_samples, q.drive.current_lag_s) == (1.0, 2e-4)
    assert q.drive.provenance["delay_samples"] == "stated: study key actuator.drive"
    assert "delay_samples" not in q.drive.assumed_fields()
    # a changed value that feeds the drive changes it there too (one copy)
    r = p.replace(sample_time_s=1e-3)
    assert r.drive.sample_time_s == 1e-3 and r.drive.delay_samples == p.drive.delay_samples
    with pytest.raises(ConfigError, match="unknown drive field"):
        p.drive.override("--x", delay=1.0)


def test_bench_refuses_a_fractional_delay_and_takes_a_whole_one():
    d = load_params("kong2012_crsea").with_drive("t", delay_samples=1.5).drive
    rig = drive_rig(default_rig("crsea"), d)
    assert rig.delay_samples == 1.5
    with pytest.raises(ConfigError, match="whole samples"):
        rig.whole_delay_samples()
    assert drive_rig(default_rig("crsea"), d.override("t", delay_samples=2.0)).whole_delay_samples() == 2
    assert RigSpec(actuator="crsea", delay_samples=1.0).delay_samples == 1   # whole: an int


def test_default_drive_of_values():
    d = default_drive(1e-3, 4096.0, 2.0)
    assert isinstance(d, Drive) and d.delay_samples == 1.0
    with pytest.raises(ConfigError, match="drive.sample_time_s"):
        default_drive(0.0, 4096.0, 2.0)


# --------------------------------------------------------------------------- fractional delay

def _fine_substeps(den, ts, delay, u, sub=1000):
    """The continuous plant 1/den driven by the held command u delayed by ``delay`` samples,
    integrated at ts/sub (exact ZOH per substep): an independent reference."""
    cd = control.sample_system(control.ss(control.tf([1.0], den)), ts / sub, "zoh")
    a, b, c = (np.asarray(m) for m in (cd.A, cd.B, cd.C))
    x = np.zeros((a.shape[0], 1))
    shift = int(round(delay * sub))
    out = []
    for k in range(len(u)):
        out.append((c @ x).item())
        for j in range(sub):
            i = (k * sub + j - shift) // sub
            x = a @ x + b * (u[i] if i >= 0 else 0.0)
    return np.array(out)


@pytest.mark.parametrize("delay", [0.0, 0.3, 1.0, 1.75])
def test_zoh_with_fractional_delay_matches_fine_substeps(delay):
    # the cRSEA plant 1/((J s^2 + a3 s + k/(N_W A)) (tau_c s + 1)) at 1 kHz with a 0.2 ms lag
    ts = 1e-3
    den = np.polymul([4.255e-4, 2e-5, 6 * 12.0 / 100 / 6], [2e-4, 1.0])
    u = np.random.default_rng(1).standard_normal(40)
    y = control.forced_response(zoh_delayed([1.0], den, ts, delay), T=np.arange(40) * ts, U=u).outputs
    ref = _fine_substeps(den, ts, delay, u)
    # the substeps are exact ZOH too: agreement to rounding (1e-9 of the peak)
    assert np.max(np.abs(y - ref)) <= 1e-9 * np.max(np.abs(ref))


def test_zoh_fractional_delay_closed_form():
    # an integrator 1/s with half a sample of delay at T = 0.1: the unit pulse at k = 0 acts on
    # [0.05, 0.1), so y = 0, 0.05, 0.1, 0.1 (closed form)
    def pulse(delay):
        sys = zoh_delayed([1.0], [1.0, 0.0], 0.1, delay)
        return control.forced_response(sys, T=[0, 0.1, 0.2, 0.3], U=[1.0, 0, 0, 0]).outputs

    assert np.allclose(pulse(0.5), [0.0, 0.05, 0.1, 0.1], atol=1e-12)
    assert np.allclose(pulse(1.0), [0.0, 0.0, 0.1, 0.1], atol=1e-12)
    assert np.allclose(pulse(1.25), [0.0, 0.0, 0.075, 0.1], atol=1e-12)
    with pytest.raises(ValueError):
        zoh_delayed([1.0], [1.0, 0.0], 0.1, -0.5)
    assert math.isfinite(float(pulse(0.0)[1]))
