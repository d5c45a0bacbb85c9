"""``validate`` recognises every documented JSON format and says what it is (issue 17, item 8)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rsea_design.cli import main
from rsea_design.validate import validate_file

ROOT = Path(__file__).resolve().parents[2]
EPOS = ROOT / "data" / "real" / "friction" / "tro2021" / "driveNo1" / "steady_state" / "0.096kg"


DATA = Path(__file__).resolve().parent / "data"  # written by the toolkit (see its README.md)


@pytest.fixture(scope="module")
def weight_and_controller():
    """W(s) of the shipped closed-loop FRFs and the controller synthesized on it."""
    from rsea_design.synthesis.qfilter import TorqueController
    from rsea_design.uncertainty import load_weight

    ctl = TorqueController.from_dict(json.loads((DATA / "controller.json").read_text("utf-8")))
    return DATA, load_weight(DATA / "W.json"), ctl


def test_weight_json(weight_and_controller, capsys):
    d, weight, _ = weight_and_controller
    rep = validate_file(d / "W.json")
    assert rep.ok and rep.kind == "weight" and rep.samples == len(weight.w)
    assert rep.description.startswith(f"uncertainty weight W(s) of order {weight.order}, "
                                      f"{len(weight.w)} frequencies, max violation")
    assert main(["validate", str(d / "W.json")]) == 0
    out = capsys.readouterr()
    assert out.err == "" and out.out.startswith(f"{d / 'W.json'}: weight: uncertainty weight")
    assert "not a known format" not in out.out


def test_hand_written_weight(tmp_path):
    f = tmp_path / "w.json"
    f.write_text('{"num": [0.1, 1], "den": [0.01, 1]}', encoding="utf-8")
    rep = validate_file(f)
    assert rep.ok and rep.kind == "weight" and "no fit statistics" in rep.description


def test_controller_json_both_forms(weight_and_controller):
    d, _, ctl = weight_and_controller
    for name, what in (("controller.json", "TorqueController"),
                       ("controller_cli.json", "synthesize --json")):
        rep = validate_file(d / name)
        assert rep.ok and rep.kind == "torque_controller", rep.problems
        assert rep.description.startswith(f"{what}")
        assert f"Q(s) of order {len(ctl.q_den) - 1}" in rep.description
        assert f"K_P = {ctl.pid.KP:.6g}" in rep.description


def test_friction_map_json(tmp_path, capsys):
    files = sorted(EPOS.glob("*.csv"))[:4] + sorted(EPOS.glob("n*.csv"))[:2]
    out = tmp_path / "map.json"
    assert main(["import", "epos", *map(str, files), "--steady-state", "--out", str(out)]) == 0
    capsys.readouterr()
    rep = validate_file(out)
    assert rep.ok and rep.kind == "friction_map" and rep.samples == len(files)
    assert "6 runs (4 at positive, 2 at negative speed)" in rep.description


@pytest.mark.parametrize("doc, needle", [
    ({"num": [1], "den": "x"}, "malformed weight"),
    ({"num": [], "den": [1]}, "nonempty"),
    ({"speed_rad_s": [1, 2], "torque_Nm": [1]}, "steady-state map"),
    ({"Q": {"num": [1], "den": [1, "a"]}, "pid": {"KP": 1, "KI": 1, "KD": 1}, "discrete": {}},
     "key 'Q.den'"),
    ({"Q": {"num": [1], "den": [1, 1]}, "pid": {"KP": None}, "discrete": {}}, "key 'pid.KP'"),
    ({"q_num": [1], "q_den": [1, 1], "pid": 3, "discrete": {}}, "not a valid TorqueController"),
    ({"hello": 1}, "a JSON file of no known format (found hello)"),
    ([1, 2], "no known format (found a JSON list)"),
])
def test_bad_json_is_one_problem_naming_it(tmp_path, doc, needle):
    f = tmp_path / "x.json"
    f.write_text(json.dumps(doc), encoding="utf-8")
    rep = validate_file(f)
    assert len(rep.problems) == 1 and needle in rep.problems[0] and str(f) in rep.problems[0]
