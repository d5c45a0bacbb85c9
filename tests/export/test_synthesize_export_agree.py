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
#: no margin targets (issue 22): these tests are about the stability check both commands make;
#: the paper's PID on the bench's drive has a delay margin of 0.12 samples (tests/drive)
NO_MARGIN_TARGETS = ["--min-delay-margin", "0", "--min-gain-margin", "0", "--min-phase-margin", "0",
                     "--max-peak-sensitivity", "40"]


@pytest.fixture(scope="module")
def weight(tmp_path_factory) -> Path:
    w = tmp_path_factory.mktemp("w") / "W.json"
    assert main(["uncertainty", *FRFS, "--order", "2", "--out", str(w)]) in (0, None)
    return w


def test_identified_plant_travels_to_the_export(tmp_path, capsys, weight):
    out = tmp_path / "s.json"
    assert main(["synthesize", "--uncertainty", str(weight), "--frf", *FRFS, "--inertia-log",
                 str(LOGS / "inertia.csv"), "--out", str(out), "--json", *NO_MARGIN_TARGETS]) in (0, None)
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


# --- one check of the sampled loop: export evaluates the very loop the stage evaluated --------

def _export_check(src: Path):
    from rsea_design.export import check_design, load_design

    d = load_design(src)
    return d, check_design(d, d.plant_mu_range)


@pytest.mark.parametrize("kp", [2.25, 2.4])
def test_export_checks_the_stage_loop_near_the_edge(tmp_path, kp, weight):
    """At T = 1 ms on the plant identified from data/logs/inertia.csv (mu = 0.00028), with the
    PID poles at -10, -10 rad/s: K_P = 2.25 is stable with the bench's current lag (5e-5 s) and
    motor viscous friction (2e-5 N m s/rad), K_P = 2.4 is stable without them (|z| = 0.99088)
    but not with them (|z| = 1.0146): measured with analysis.discrete_loop on
    default_rig('crsea') with and without the non-idealities, K_P scanned in steps of 0.02
    (the edge lies between 2.31 and 2.33). Export must agree with the stage to 1e-12 (the same
    loop, Q(z) as sections instead of one polynomial: 2e-14 measured)."""
    from rsea_design.errors import ExportError

    out = tmp_path / "s.json"
    assert main(["synthesize", "--uncertainty", str(weight), "--frf", *FRFS, "--inertia-log",
                 str(LOGS / "inertia.csv"), "--ts", "0.001", "--kp", str(kp),
                 "--out", str(out), *NO_MARGIN_TARGETS]) in (0, None)
    chk = json.loads(out.read_text())["discrete_check"]
    assert chk["current_lag_s"] > 0 and chk["motor_viscous_Nm_s_per_rad"] > 0
    stage_ok = chk["nominal_stable"] and chk["all_stable"]
    assert stage_ok == (kp == 2.25)
    if stage_ok:
        d, c = _export_check(out)
        assert c.plant_max_pole_modulus == pytest.approx(chk["nominal_max_pole_abs"], abs=1e-12)
        assert c.max_pole_modulus == pytest.approx(
            max(chk["nominal_max_pole_abs"], *chk["max_pole_abs"]), abs=1e-12)
        assert d.plant_mu_range == tuple(chk["mu_grid"])
        assert not any("not recorded" in n for n in c.notes)
    else:
        with pytest.raises(ExportError, match=r"discrete closed loop unstable at nominal plant "
                                              r"\(worm mu = 0\.00028.*\|z\| = (\d\.\d+)") as exc:
            _export_check(out)
        z = float(str(exc.value).split("|z| = ")[1].split(" ")[0])
        assert z == pytest.approx(chk["nominal_max_pole_abs"], abs=1e-6)   # printed to 6 places
        assert main(["export", str(out), "--header", str(tmp_path / "g.h")]) == 2
        assert not (tmp_path / "g.h").exists()
    # a file without the check (an older synthesize --out) keeps the idealized plant, and says so
    old = {k: v for k, v in json.loads(out.read_text()).items() if k != "discrete_check"}
    (tmp_path / "old.json").write_text(json.dumps(old))
    _, c_old = _export_check(tmp_path / "old.json")
    assert c_old.plant_max_pole_modulus < 1.0          # 0.99088 / 0.99092: the disagreement
    assert any("non-idealities (current-loop lag, transport delay, motor viscous friction) were "
               "not recorded" in n for n in c_old.notes)


def _stage(doc: dict, name: str) -> dict:
    return doc["stages"][name]["result"]


@pytest.mark.slow
def test_kong_study_export_checks_the_stage_loop(tmp_path):
    """studies/kong2012_crsea.yaml: export's max |z| on the nominal plant is the discrete_check
    stage's nominal_max_pole_abs to 1e-12, on the stage's own mu grid, and it exports."""
    out = tmp_path / "run"
    assert main(["run", str(ROOT / "studies" / "kong2012_crsea.yaml"), "--out", str(out)]) in (0, None)
    doc = json.loads((out / "results.json").read_text())
    chk = _stage(doc, "discrete_check")
    d, c = _export_check(out / "results.json")
    assert chk["nominal_stable"] and chk["all_stable"]
    assert d.plant_current_lag_s == chk["current_lag_s"] > 0
    assert d.plant_mu_range == tuple(chk["mu_grid"])
    assert c.plant_max_pole_modulus == pytest.approx(chk["nominal_max_pole_abs"], abs=1e-12)
    assert c.max_pole_modulus == pytest.approx(
        max(chk["nominal_max_pole_abs"], *chk["max_pole_abs"]), abs=1e-12)
