"""The identify and frf commands: contract keys, human text, errors (exit 2, one line)."""

import json
from pathlib import Path

import numpy as np
import pytest

from rsea_design.bench import run_experiment
from rsea_design.cli import main
from rsea_design.io import read_frf, write_log

ROOT = Path(__file__).resolve().parents[2] / "data" / "real" / "friction" / "tro2021"


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_identify_friction_log_json_contract(tmp_path, capsys):
    log = run_experiment("friction", seed=1, level_s=0.6)
    p = write_log(tmp_path / "friction.csv", log)
    out = _json(capsys, ["identify", "friction", str(p), "--json", "--method", "regression"])
    for key in ("a1", "a2", "a3", "IE", "stderr", "rms_residual", "method"):
        assert key in out
    assert set(out["stderr"]) == {"a1", "a2", "a3", "IE"} and out["method"] == "regression"
    truth = float(log.metadata["truth_friction_a2_Nm"])
    assert abs(out["a2"] / truth - 1) < 0.03
    assert main(["identify", "friction", str(p), "--method", "regression"]) == 0
    text = capsys.readouterr().out
    assert "a2 = " in text and "N m" in text and "IE = " in text


def test_identify_friction_map_folder(capsys):
    out = _json(capsys, ["identify", "friction", str(ROOT / "driveNo3" / "steady_state" / "0.096kg"), "--json"])
    assert out["method"] == "steady_state_map" and out["IE"] is None and out["a2"] > 0
    assert out["rms_residual_percent_of_coulomb"] < 10


def test_identify_inertia_and_spring_json(tmp_path, capsys):
    log = run_experiment("inertia", seed=2)
    p = write_log(tmp_path / "inertia.csv", log)
    out = _json(capsys, ["identify", "inertia", str(p), "--json"])
    assert set(("IE", "stderr", "band_rad_s")) <= set(out) and len(out["band_rad_s"]) == 2
    truth = float(log.metadata["truth_extended_inertia_kg_m2"])
    assert abs(out["IE"] / truth - 1) < 0.03 and out["per_unit"] is False
    # the same through `rsea-design frf` and the FRF file it writes
    listed = _json(capsys, ["frf", str(p), "--out", str(tmp_path / "frf"), "--json"])
    assert listed[0]["method"] == "periodic_mean"
    again = _json(capsys, ["identify", "inertia", listed[0]["frf"], "--json"])
    assert again["IE"] == pytest.approx(out["IE"], rel=1e-9)
    sp = run_experiment("spring", seed=2)
    p = write_log(tmp_path / "spring.csv", sp)
    out = _json(capsys, ["identify", "spring", str(p), "--json"])
    assert set(("k", "stderr", "linearity_percent")) <= set(out)
    assert abs(out["k"] / float(sp.metadata["truth_spring_k_Nm_per_rad"]) - 1) < 0.01


def test_frf_command_one_file_per_amplitude(tmp_path, capsys):
    paths = []
    for a in (0.2, 1.0):
        log = run_experiment("closed_loop_frf", seed=1, amplitude_Nm=a)
        paths.append(str(write_log(tmp_path / f"cl_{a}.csv", log)))
    out = _json(capsys, ["frf", *paths, "--out", str(tmp_path / "frf"), "--json"])
    assert [o["amplitude_Nm"] for o in out] == [0.2, 1.0]
    for o in out:
        frf = read_frf(o["frf"])
        assert frf.metadata["method"] == "sine_dwell" and frf.coherence is not None
        # [TMECH12] Fig. 9: the PID loop is near 0 dB at low frequency
        assert abs(20 * np.log10(abs(frf.response[0]))) < 1.0


def test_cli_errors_one_line_exit_2(tmp_path, capsys):
    t = np.arange(2000) * 1e-3
    from rsea_design.io import Log

    one_way = {"t": t, "tau_m": 2 + np.sin(t), "theta_m": 3 * t + 0.1 * np.sin(5 * t)}
    p = write_log(tmp_path / "oneway.csv", Log(one_way))
    assert main(["identify", "friction", str(p), "--method", "regression"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "direction only" in err[0] and "missing excitation" in err[0]
    one = sorted((ROOT / "driveNo3" / "steady_state" / "0.096kg").glob("*.csv"))[0]
    assert main(["identify", "friction", str(one)]) == 2
    assert "one EPOS run is one point of a friction map" in capsys.readouterr().err
