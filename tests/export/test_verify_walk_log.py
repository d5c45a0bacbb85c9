"""`export --verify --log` with an imported walk (issue 14, failure 7): a walk has a knee angle
and a contact flag or a force, not the closed-loop columns of a bench log; the reference step
closes the loop on the design's own plant over it, and C is compared with Python (tolerances of
export.verify.TOLERANCE: 1e-5 of the command's range in double, 1e-3 in float)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rsea_design.cli import main
from rsea_design.errors import InputError
from rsea_design.export import load_design, trajectory_from_log
from rsea_design.io import Log, read_log

from .conftest import synthesis_results

ROOT = Path(__file__).resolve().parents[2]
RAW_WALK = ROOT / "data" / "real" / "gait" / "gaitprint" / "healthy_middle.csv"


@pytest.fixture(scope="module")
def walk(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("walk")
    out = d / "walk.csv"
    assert main(["import", "gaitprint", str(RAW_WALK), "--out", str(out)]) in (0, None)
    return out


@pytest.mark.parametrize("kind", ["smc", "torque_loop"])
def test_export_verify_runs_an_imported_walk_from_another_folder(tmp_path, monkeypatch, capsys,
                                                                 walk, smc_results, gcc, kind):
    doc = smc_results if kind == "smc" else synthesis_results()
    res = tmp_path / "design" / "results.json"
    res.parent.mkdir()
    res.write_text(json.dumps(doc))
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    code = main(["export", str(res), "--verify", "--log", str(walk), "--header",
                 str(tmp_path / "fw" / "g.h"), "--json"])
    assert code in (0, None)
    rep = json.loads(capsys.readouterr().out)
    (check,) = rep["verify"]["trajectories"]
    assert check["name"] == str(walk) and check["passed"]
    # 10 s of the walk at the design's sample time (the built-in walk's length)
    assert check["n_samples"] == int(round(10.0 / load_design(doc).sample_time_s)) + 1
    assert check["max_abs_error_Nm"] <= 1e-3 * check["range_Nm"] and check["range_Nm"] > 0
    assert (tmp_path / "fw" / "g.h").is_file() and not list(cwd.iterdir())


def test_the_walk_trajectory_follows_the_walk(walk, smc_results):
    import numpy as np

    d = load_design(smc_results)
    log = read_log(walk)
    tr = trajectory_from_log(log, d, "walk")
    # the knee angle is the log's, resampled linearly, as the knee encoder reads it (4096
    # counts per revolution in closed_loop_trajectory: within half a count, 2 pi/4096/2)
    th = np.interp(tr.t_s, log["t"] - log["t"][0], log["theta_h"])
    assert np.abs(tr.knee_angle_rad - th).max() <= np.pi / 4096 + 1e-12
    # stance from the contact flag (held between the 200 Hz samples): the step sees it as the
    # force of the design's body weight; as many heel strikes as the flag has in those 10 s
    idx = np.clip(np.searchsorted(log["t"] - log["t"][0], tr.t_s, side="right") - 1, 0, None)
    stance = log["contact"][idx] > 0.5
    assert np.array_equal(tr.ground_force_N > 0, stance)
    strikes = np.count_nonzero(np.diff(stance.astype(int)) == 1)
    assert strikes >= 5           # a walk at about 1 stride/s over 10 s
    # the desired torque of [JMD11] Fig. 8 on every whole stride (heel strike to heel strike;
    # the partial strides at the ends get none): non-zero in each stance
    on = np.flatnonzero(np.diff(stance.astype(int)) == 1) + 1
    off = np.flatnonzero(np.diff(stance.astype(int)) == -1) + 1
    for i, nxt in zip(on[:-1], on[1:]):
        j = off[(off > i) & (off < nxt)][0]
        assert np.abs(tr.desired_torque_Nm[i:j]).max() > 0


def test_a_log_that_is_neither_kind_is_refused_naming_the_columns(smc_results):
    import numpy as np

    t = np.arange(200) * 1e-3
    log = Log({"t": t, "theta_h": np.zeros_like(t)}, {})
    with pytest.raises(InputError, match=r"x.csv: columns t, theta_h; expected a closed-loop log "
                                         r"\(theta_m, theta_h, tau_d; missing theta_m, tau_d\) or "
                                         r"a walk \(theta_h with contact or grf"):
        trajectory_from_log(log, load_design(smc_results), "x.csv")


def test_the_raw_gait_file_names_the_import(capsys, tmp_path, smc_results):
    res = tmp_path / "r.json"
    res.write_text(json.dumps(smc_results))
    assert main(["export", str(res), "--verify", "--log", str(RAW_WALK), "--header",
                 str(tmp_path / "g.h")]) == 2
    assert "import gaitprint" in capsys.readouterr().err
    assert not (tmp_path / "g.h").exists()
