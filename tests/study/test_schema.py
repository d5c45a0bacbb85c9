"""Bad study configs: one test per kind; the message names file, key path, expectation,
and nothing is written to the output folder."""

from pathlib import Path

import pytest
import yaml

from rsea_design.cli import main
from rsea_design.errors import ConfigError
from rsea_design.study.runner import run_study
from rsea_design.study.schema import load_study

GOOD = {"name": "mini", "actuator": {"params": "kong2012_crsea"},
        "identify": {"frf": {"logs": ["dwell.csv"]}},
        "uncertainty": {"order": 2},
        "synthesis": {"q_filter": {"order": 2, "margin_db": 15}},
        "analysis": {"monte_carlo": {"samples": 10}}}


def _write(d, data, name="study.yaml"):
    p = d / name
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def _deep(data, dotted, value):
    import copy

    out = copy.deepcopy(data)
    cur = out
    *head, last = dotted.split(".")
    for h in head:
        cur = cur.setdefault(h, {})
    if value is _DELETE:
        del cur[last]
    else:
        cur[last] = value
    return out


_DELETE = object()

BAD = [
    # (case, change, message regex)
    ("unknown key", ("synthesis.q_filter.colour", "red"), r"study\.yaml: synthesis\.q_filter\.colour: "
                                                            r"unknown key; expected one of source, order, margin_db"),
    ("misspelt key", ("synthesis.q_filter.margn_db", 15), r"synthesis\.q_filter\.margn_db: unknown key "
                                                          r"\(did you mean 'margin_db'\?\)"),
    ("misspelt section", ("uncertainity", {}), r"uncertainity: unknown key \(did you mean 'uncertainty'\?\)"),
    ("missing file", ("identify.frf.logs", ["dwell.csv", "nope.csv"]),
     r"identify\.frf\.logs\[1\]: file not found: nope\.csv .*relative to the study file"),
    ("wrong type", ("synthesis.q_filter.margin_db", "fifteen"),
     r"synthesis\.q_filter\.margin_db: found 'fifteen', expected a valid number"),
    ("out of range", ("synthesis.q_filter.margin_db", -3.0),
     r"synthesis\.q_filter\.margin_db: found -3\.0, expected greater than or equal to 0"),
    ("order out of range", ("synthesis.q_filter.order", 7),
     r"synthesis\.q_filter\.order: found 7, expected less than or equal to 4"),
    ("bad band", ("synthesis.q_filter.band_rad_s", [30, 0.1]),
     r"synthesis\.q_filter\.band_rad_s: expected \[low, high\] with 0 < low < high"),
    ("unknown parameter set", ("actuator.params", "kong2012_crse"),
     r"actuator\.params: unknown parameter set 'kong2012_crse' \(did you mean 'kong2012_crsea'\?\)"),
    ("stage needs a left-out stage", ("uncertainty", _DELETE),
     r"synthesis: needs the uncertainty weight W\(s\).*leaves out"),
    ("needs the FRFs", ("identify", _DELETE),
     r"uncertainty: needs closed-loop FRFs.*leaves out"),
    ("analysis without synthesis", ("synthesis", _DELETE),
     r"analysis: needs the 'synthesis' section, which the study leaves out"),
    ("Monte Carlo range", ("analysis.monte_carlo.worm_friction_mu", [0.3, 0.2]),
     r"analysis\.monte_carlo\.worm_friction_mu: expected \[low, high\] with 0 <= low <= high <= 1"),
    ("missing required", ("actuator.params", _DELETE), r"study\.yaml: actuator\.params: missing \(required\)"),
    ("model mismatch", ("actuator.type", "rsea"),
     r"actuator: type: found 'rsea', but the parameter set 'kong2012_crsea' is of model 'crsea'"),
    ("executor", ("executor", {"kind": "dusk"}), r"executor\.kind: found 'dusk', expected 'local' or 'dask'"),
]


@pytest.mark.parametrize("case,change,pattern", BAD, ids=[b[0] for b in BAD])
def test_bad_config_message_and_nothing_written(study_dir, case, change, pattern):
    path = _write(study_dir, _deep(GOOD, *change))
    out = study_dir / "out"
    with pytest.raises(ConfigError, match=pattern):
        run_study(path, out, quiet=True)
    assert not out.exists(), f"{case}: the output folder was created"


def test_good_config_validates_and_resolves_paths(study_dir):
    cfg = load_study(_write(study_dir, GOOD))
    assert cfg.identify.frf.logs == [str((study_dir / "dwell.csv").resolve())]
    assert cfg.synthesis.q_filter.margin_db == 15.0
    assert cfg.smc is None and cfg.executor.kind == "local"


def test_sweep_key_checked(study_dir):
    bad = dict(GOOD, sweep={"parameters": {"synthesis.q_filter.margn_db": [10, 15]}})
    with pytest.raises(ConfigError, match=r"sweep\.parameters\.synthesis\.q_filter\.margn_db: "
                                          r"unknown key 'margn_db' \(did you mean 'margin_db'\?\)"):
        load_study(_write(study_dir, bad))
    bad = dict(GOOD, sweep={"parameters": {"bench.worm_mu": [0.1]}})
    with pytest.raises(ConfigError, match=r"did you mean 'worm_mu_true'"):
        load_study(_write(study_dir, bad))


def test_not_yaml_and_not_mapping(study_dir):
    p = study_dir / "x.yaml"
    p.write_text("name: [unclosed\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"x\.yaml: not valid YAML"):
        load_study(p)
    p.write_text("- a\n- b\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"x\.yaml: expected a mapping of sections"):
        load_study(p)
    with pytest.raises(ConfigError, match=r"nothere\.yaml: study file not found"):
        load_study(study_dir / "nothere.yaml")


def test_cli_bad_config_one_line_exit_2(study_dir, capsys):
    path = _write(study_dir, _deep(GOOD, "synthesis.q_filter.margn_db", 15))
    out = study_dir / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "did you mean 'margin_db'" in err
    assert not out.exists()


@pytest.mark.parametrize("name", sorted(p.name for p in (Path(__file__).resolve().parents[2]
                                                          / "studies").glob("*.yaml")))
def test_every_shipped_study_validates(name):
    cfg = load_study(Path(__file__).resolve().parents[2] / "studies" / name)
    assert cfg.name == Path(name).stem
