"""The stage graph is read from the stage functions' signatures (rsea_design.study.graph)."""

import typing
from pathlib import Path

import pytest

from rsea_design.errors import ConfigError
from rsea_design.results import Result
from rsea_design.study.graph import Registry, StageEnv
from rsea_design.study.runner import run_study
from rsea_design.study.schema import load_study, validate_study
from rsea_design.study.stages import REGISTRY

from .conftest import synthetic_frfs

ROOT = Path(__file__).resolve().parents[2]


def _classes(hint) -> set[type]:
    args = [a for a in typing.get_args(hint) if a is not type(None)] or [hint]
    return {a for a in args if isinstance(a, type)}


def test_each_upstream_parameter_is_typed_as_what_that_stage_returns():
    for s in REGISTRY:
        hints = typing.get_type_hints(s.fn)
        assert s.return_types() and all(issubclass(t, Result) for t in s.return_types()), s.name
        for param, up, _ in s.upstream:
            want = _classes(hints[param])
            got = set(REGISTRY[up].return_types())
            # every class the parameter accepts is one the upstream stage may return (a stage may
            # take fewer: the plant takes a compact RSEA's parameter set, which its `when` ensures)
            assert want and all(any(issubclass(g, w) for g in got) for w in want), \
                (s.name, param, got, want)


def test_a_parameter_that_is_neither_config_nor_an_earlier_stage_is_refused():
    reg = Registry()

    @reg.stage("a", section="a", config={"sec": "a"})
    def a(sec) -> Result: ...

    with pytest.raises(TypeError, match="parameter 'b' is neither a config key nor an earlier stage"):
        @reg.stage("c", section="c")
        def c(b) -> Result: ...
    assert [s.name for s in reg] == ["a"]


def test_the_schemas_dependency_check_comes_from_the_signatures(tmp_path):
    raw = {"name": "x", "actuator": {"params": "kong2012_crsea"},
           "identify": {"spring": {"log": str(ROOT / "data/logs/spring.csv")}}}
    assert [s.name for s in REGISTRY.active(validate_study(raw, tmp_path / "x.yaml"))] == \
        ["actuator", "identify.spring"]
    # identify.spring takes the actuator's result when there is one (an optional parameter:
    # `identify spring LOG --n-worm --n-spur` is a study without it)
    del raw["actuator"]
    assert [s.name for s in REGISTRY.active(validate_study(raw, tmp_path / "x.yaml"))] == \
        ["identify.spring"]
    # analysis takes the synthesized controller's result (a required parameter)
    raw = {"name": "x", "actuator": {"params": "kong2012_crsea"}, "analysis": {}}
    with pytest.raises(ConfigError, match=r"analysis: needs the 'synthesis' section, which "
                                          r"the study leaves out"):
        validate_study(raw, tmp_path / "x.yaml")
    # the SMC designs on the study's parameter set, which it requires: a study without an
    # actuator section is refused, not designed on a default set
    import yaml

    raw = yaml.safe_load((ROOT / "studies" / "bae2011_rsea_smc.yaml").read_text())
    for key in ("actuator", "identify", "export"):
        raw.pop(key, None)
    with pytest.raises(ConfigError, match=r"smc: needs the 'actuator' section, which the study "
                                          r"leaves out"):
        validate_study(raw, ROOT / "studies" / "x.yaml")


def test_a_stage_without_a_section_runs_when_what_it_requires_runs():
    cfg = load_study(ROOT / "studies" / "kong2012_crsea.yaml")
    names = [s.name for s in REGISTRY.active(cfg)]
    assert "discrete_check" in names and "plant" in names
    assert REGISTRY["discrete_check"].requires == ("actuator", "plant", "synthesis")
    # an RSEA study has no verification plant, hence no discrete check of a torque loop
    bae = load_study(ROOT / "studies" / "bae2011_rsea_smc.yaml")
    assert {"plant", "discrete_check"}.isdisjoint(s.name for s in REGISTRY.active(bae))


def test_a_required_result_missing_at_call_names_the_stage():
    cfg = load_study(ROOT / "studies" / "kong2012_crsea.yaml")
    with pytest.raises(ConfigError, match="stage 'discrete_check' needs the result of 'actuator'"):
        REGISTRY["discrete_check"].call(cfg, {}, StageEnv(ROOT / "studies" / "kong2012_crsea.yaml"))


def test_a_config_value_no_stage_reads_reruns_nothing(tmp_path):
    # the cache key of a stage holds the config values its signature names, no others: a new
    # report title (read by the report only) leaves every stage cached; a new Q margin re-runs
    # the stages downstream of the synthesis, not the identification or W
    synthetic_frfs(tmp_path)
    raw = {"name": "g", "actuator": {"params": "kong2012_crsea"},
           "uncertainty": {"frfs": [str(tmp_path / "g0.csv"), str(tmp_path / "g1.csv")], "order": 2},
           "synthesis": {"q_filter": {"source": "paper"}, "compare_paper_q": False},
           "report": {"title": "one", "figures": False}}
    import yaml

    p = tmp_path / "g.yaml"
    p.write_text(yaml.safe_dump(raw), encoding="utf-8")
    first = run_study(p, tmp_path / "out", quiet=True)
    assert first.ran == ["actuator", "uncertainty", "plant", "synthesis", "discrete_check"]
    raw["report"]["title"] = "two"
    p.write_text(yaml.safe_dump(raw), encoding="utf-8")
    assert run_study(p, tmp_path / "out", quiet=True).ran == []
    raw["synthesis"]["q_filter"]["margin_db"] = 12.0
    p.write_text(yaml.safe_dump(raw), encoding="utf-8")
    assert run_study(p, tmp_path / "out", quiet=True).ran == ["synthesis", "discrete_check"]
