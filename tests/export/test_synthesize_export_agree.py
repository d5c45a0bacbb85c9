"""`synthesize` and `export` check the same sampled loop (issue 14, failure 4): the plant of the
study's plant stage (the parameter set's worm friction, or the one identified from
--inertia-log), recorded in synthesize's --out / --json so that export checks it again."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rsea_design.cli import main

ROOT = Path(__file__).resolve().parents[2]
LOGS = ROOT / "data" / "logs"
FRFS = [str(p) for p in sorted(LOGS.glob("closed_loop_frf_*Nm.csv"))]


@pytest.fixture(scope="module")
def weight(tmp_path_factory) -> Path:
    w = tmp_path_factory.mktemp("w") / "W.json"
    assert main(["uncertainty", *FRFS, "--order", "2", "--out", str(w)]) in (0, None)
    return w


def test_identified_plant_travels_to_the_export(tmp_path, capsys, weight):
    out = tmp_path / "s.json"
    assert main(["synthesize", "--uncertainty", str(weight), "--frf", *FRFS, "--inertia-log",
                 str(LOGS / "inertia.csv"), "--out", str(out), "--json"]) in (0, None)
    summary = json.loads(capsys.readouterr().out)
    chk = summary["discrete_closed_loop"]
    # the bench rig's true worm friction (default_rig('crsea').worm_mu_true), identified within
    # 0.01 from the shipped inertia log
    from rsea_design.bench import default_rig

    assert chk["nominal_mu"] == pytest.approx(default_rig("crsea").worm_mu_true, abs=0.01)
    assert chk["nominal_stable"]
    assert summary["plant"]["identified"] is True
    # export re-checks the loop on that plant and writes the header (both files)
    for src in (out, tmp_path / "summary.json"):
        if src.name == "summary.json":
            src.write_text(json.dumps(summary))
        hdr = tmp_path / src.stem / "g.h"
        assert main(["export", str(src), "--header", str(hdr)]) in (0, None)
        assert hdr.is_file()
        assert f"plant mu {chk['nominal_mu']:g}" in capsys.readouterr().out


def test_nominal_plant_is_refused_by_both(tmp_path, capsys, weight):
    # kong2012_crsea's worm_friction_mu = 0 (the ideal worm): the paper's PID is unstable at
    # 1 kHz there ([TMECH12] prints no sample time; docs/data.md: |z| = 1.14 to 1.18); both
    # commands check the design's own 1 ms loop
    out = tmp_path / "s.json"
    assert main(["synthesize", "--uncertainty", str(weight), "--ts", "0.001", "--out", str(out),
                 "--json"]) in (0, None)
    chk = json.loads(capsys.readouterr().out)["discrete_closed_loop"]
    assert chk["nominal_mu"] == 0.0 and not chk["nominal_stable"]
    assert main(["export", str(out), "--header", str(tmp_path / "g.h")]) == 2
    assert "unstable at nominal plant (worm mu = 0" in capsys.readouterr().err
    assert not (tmp_path / "g.h").exists()


def test_params_must_be_a_crsea_set(tmp_path, capsys, weight):
    assert main(["synthesize", "--uncertainty", str(weight), "--params", "bae2011_rsea"]) == 2
    assert "--params bae2011_rsea: a rsea_params set" in capsys.readouterr().err
