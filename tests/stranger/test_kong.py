"""[TMECH12]'s cRSEA (kong2012_crsea) on the stranger's plant, at its drive.

Fast: the export tests' design (the paper's Q(s) and pole-placement PID at K_P = 2, 1 kHz,
``rsea_design.export.examples.paper_design``) on a 1 kHz drive with the 1 kHz rig's 0.1 ms
current lag. Slow: the shipped study ``studies/kong2012_crsea.yaml`` run, its design exported as
``rsea-design export`` reads it, on the bench's drive (4 kHz, 50 us, no delay).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plant import KONG, StrangerDrive
from rsea_design.cli import main
from rsea_design.export import load_design, verify_design
from rsea_design.export.examples import paper_design
from scenario import run_all, toolkit_max_pole

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def design():
    return paper_design(kp=2.0)


@pytest.mark.parametrize("delay,stable", [(0.0, True), (1.0, False)])
def test_paper_design_at_1khz(build, design, delay, stable):
    drive = StrangerDrive(sample_time_s=1e-3, delay_samples=delay, current_lag_s=1e-4)
    z = toolkit_max_pole(design, drive)               # 0.9905 and 1.1303 (measured)
    assert (z < 1.0) == stable
    o = run_all(build(design), KONG, drive, design.torque_limit_Nm, walk=False, sine_s=2.0)
    assert o.oscillates == (not stable)
    if stable:
        # the paper: RMS error below 0.5 % of the RMS desired torque on its sine; here the 1 N m
        # sine at 5 rad/s (RMS 0.707 N m) on the stranger: 0.26 % (0.0018 N m)
        assert o.sine.rms_error_Nm < 0.005 * 0.7071
        assert o.sine.saturated_fraction == 0.0
    else:
        assert o.sine.saturated_fraction > 0.5


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    out = tmp_path_factory.mktemp("kong") / "run"
    assert main(["run", str(ROOT / "studies" / "kong2012_crsea.yaml"), "--out", str(out)]) in (0, None)
    return out / "results.json"


@pytest.mark.slow
def test_shipped_design_on_the_stranger_at_its_drive(build, shipped):
    doc = json.loads(shipped.read_text())
    chk = doc["stages"]["discrete_check"]["result"]
    d = load_design(shipped)
    drive = StrangerDrive(sample_time_s=d.sample_time_s, delay_samples=chk["delay_samples"],
                          current_lag_s=chk["current_lag_s"])
    assert d.sample_time_s == 2.5e-4 and drive.current_lag_s == 5e-5 and drive.delay_samples == 0
    # the toolkit says stable, and so it is
    assert chk["all_stable"] and toolkit_max_pole(d, drive) < 1.0
    o = run_all(build(d, "float"), KONG, drive, d.torque_limit_Nm, walk=True, walk_s=10.0)
    assert not o.oscillates
    assert o.sine.rms_error_Nm < 0.005 * 0.7071               # the paper's 0.5 % of RMS
    assert o.sine.saturated_fraction == 0.0
    assert o.walk.saturated_fraction < 0.05
    assert o.walk.rms_error_Nm < 0.05                         # 0.0116 N m (measured)
    # told two samples of delay (|z| = 1.128; one sample: 1.076, a 0.053 N m cycle at 244 Hz,
    # just above the detector's 0.05 N m), the toolkit's check and the plant agree again
    late = StrangerDrive(sample_time_s=d.sample_time_s, delay_samples=2.0,
                         current_lag_s=drive.current_lag_s)
    z = toolkit_max_pole(d, late)
    o_late = run_all(build(d, "float"), KONG, late, d.torque_limit_Nm, walk=False, sine_s=2.0)
    assert (z >= 1.0) == o_late.oscillates, (z, o_late)
    # and export --verify's loop checks pass it
    rep = verify_design(d, "float")
    assert rep.passed and rep.loop_passed and rep.settle.settles
