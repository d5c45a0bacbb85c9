"""One orchestration (issue 14): each stage run by the CLI and by a study gives the same result.

The study and the command build the same section and call the same stage function, so the
numbers are equal to the last bit (compared exactly, on the shipped bench logs)."""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from rsea_design.cli import main
from rsea_design.study.runner import run_study

ROOT = Path(__file__).resolve().parents[2]
LOGS = ROOT / "data" / "logs"
FRFS = [str(p) for p in sorted(LOGS.glob("closed_loop_frf_*Nm.csv"))]


def _cli(capsys, *argv) -> dict:
    assert main(list(argv)) in (0, None)
    return json.loads(capsys.readouterr().out)


def test_identify_and_uncertainty_stages_equal_their_commands(tmp_path, capsys):
    study = {"name": "both-ways", "actuator": {"params": "kong2012_crsea"},
             "identify": {"friction": {"log": str(LOGS / "friction.csv"), "method": "regression",
                                       "use_in_design": False},
                          "inertia": {"log": str(LOGS / "inertia.csv")},
                          "spring": {"log": str(LOGS / "spring.csv")}},
             "uncertainty": {"frfs": FRFS, "order": 2}}
    p = tmp_path / "study.yaml"
    p.write_text(yaml.safe_dump(study), encoding="utf-8")
    run = run_study(p, tmp_path / "out", quiet=True)
    res = run.results

    fr = _cli(capsys, "identify", "friction", str(LOGS / "friction.csv"), "--method",
              "regression", "--json")
    f = res["identify.friction"]
    assert (fr["a1"], fr["a2"], fr["a3"], fr["IE"]) == (f.a1_Nm, f.a2_Nm, f.a3_Nm_s_per_rad,
                                                        f.IE_kg_m2)

    ie = _cli(capsys, "identify", "inertia", str(LOGS / "inertia.csv"), "--json")
    assert (ie["IE"], ie["stderr"]) == (res["identify.inertia"].IE_kg_m2,
                                        res["identify.inertia"].stderr_IE_kg_m2)

    sp = _cli(capsys, "identify", "spring", str(LOGS / "spring.csv"), "--json")
    assert sp["k"] == res["identify.spring"].k_Nm_per_rad

    w = _cli(capsys, "uncertainty", *FRFS, "--order", "2", "--json")
    W = res["uncertainty"]
    assert (w["num"], w["den"]) == (list(W.num), list(W.den))
