"""Issue 12: studies, results.json and cache entries from someone else: bounded, never imported,
re-checked against their hash, deterministic."""

import dataclasses
import json
import math
import shutil

import pytest
import yaml

from rsea_design import limits
from rsea_design.errors import ConfigError, InputError
from rsea_design.results import (RESULT_MODULES, Result, merge_timings, result_class,
                                 split_timings, timing_field)
from rsea_design.study.cache import CacheEntryWarning, ResultCache, make_record, rebuild
from rsea_design.study.runner import load_results, run_study
from rsea_design.study.schema import load_study

from .conftest import synthetic_frfs

# --------------------------------------------------------------------------- bounded YAML


def _bomb(levels=9, width=10):
    """The "billion laughs": each level an anchor of ``width`` aliases of the one before."""
    lines = ["name: bomb", "actuator: {params: kong2012_crsea}", "synthesis: {}",
             "l0: &l0 [" + ", ".join(["x"] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * width) + "]")
    lines.append(f"sweep: {{parameters: {{synthesis.q_filter.margin_db: *l{levels - 1}}}}}")
    return "\n".join(lines) + "\n"


def test_alias_bomb_in_sweep_parameters_is_refused_before_it_expands(tmp_path, monkeypatch):
    p = tmp_path / "bomb.yaml"
    p.write_text(_bomb(), encoding="utf-8")
    assert p.stat().st_size < 1024          # the 1 KB bomb (10^9 values expanded)
    def no_objects(self, node):
        raise AssertionError("Python objects were built")

    # refused from the composed node graph, before any Python object is built
    monkeypatch.setattr(yaml.SafeLoader, "construct_document", no_objects)
    with pytest.raises(ConfigError, match=r"bomb\.yaml: its aliases expand to more than "
                                          r"100000 values"):
        load_study(p)


def test_recursive_alias_deep_nesting_large_file_and_non_utf8(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("name: &a [*a]\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"s\.yaml: .*(recursive alias|nested)"):
        load_study(p)
    p.write_text("name: " + "[" * 5000 + "]" * 5000 + "\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"s\.yaml: nested deeper than 64 levels"):
        load_study(p)
    p.write_text("name: x\n" + "#" * (limits.MAX_YAML_BYTES + 1) + "\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"s\.yaml: 1 MiB, larger than the 1 MiB read at most; "
                                          r"expected a study file"):
        load_study(p)
    p.write_bytes(b"name: caf\xe9\n")
    with pytest.raises(ConfigError, match=r"s\.yaml: byte 9 \(0xe9\) is not UTF-8 text; expected a study file"):
        load_study(p)
    d = tmp_path / "dir.yaml"
    d.mkdir()
    with pytest.raises(ConfigError, match=r"dir\.yaml: is a directory, expected a study file"):
        load_study(d)


def test_sweep_points_are_bounded_from_the_value_counts(tmp_path, monkeypatch):
    # 4 keys x 40 values = 2.56 million points: refused at once, without building the grid
    values = [0.1 + 0.01 * i for i in range(40)]
    study = {"name": "big", "actuator": {"params": "bae2011_rsea"},
             "smc": {"gait": {"file": "data/real/gait/gaitprint/healthy_young.csv"}},
             "sweep": {"parameters": {f"smc.controller.{k}": values for k in
                                      ("lambda_per_s", "eta_rad_s2", "speed_filter_hz",
                                       "sign_width_rad_s")}}}
    p = tmp_path / "big.yaml"
    p.write_text(yaml.safe_dump(study), encoding="utf-8")
    (tmp_path / "data").symlink_to(_repo() / "data")
    import rsea_design.study.schema as schema

    def no_grid(params):
        raise AssertionError("the grid was built")

    monkeypatch.setattr(schema, "expand", no_grid)   # the schema's checks build the grid
    with pytest.raises(ConfigError, match=r"big\.yaml: sweep\.parameters: 40 x 40 x 40 x 40 = "
                                          r"2560000 points, more than the limit of 1000"):
        load_study(p)


def _repo():
    from pathlib import Path

    return Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("key, value, match", [
    ("optimizer.grid_phi", 100000, r"smc\.optimizer\.grid_phi: .*less than or equal to 100"),
    ("optimizer.verify_grid_phi", 100, r"verify_grid_phi\^2 x verify_grid_transition = 30000"),
    ("rig.plant_substeps", 10 ** 9, r"smc\.rig\.plant_substeps: .*less than or equal to 1000"),
    ("rig.sample_time_s", 1e-12, r"smc\.rig\.sample_time_s: .*greater than or equal to 0.00001"),
    ("optimizer.max_evaluations", 10 ** 8, r"smc\.optimizer\.max_evaluations: .*10000"),
])
def test_smc_size_knobs_are_bounded(tmp_path, key, value, match):
    section, name = key.split(".")
    smc = {"gait": {"file": "data/real/gait/gaitprint/healthy_young.csv"}, section: {name: value}}
    if key == "optimizer.verify_grid_phi":
        smc[section]["verify_grid_transition"] = 3
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump({"name": "s", "actuator": {"params": "bae2011_rsea"}, "smc": smc}),
                 encoding="utf-8")
    (tmp_path / "data").symlink_to(_repo() / "data")
    with pytest.raises(ConfigError, match=match):
        load_study(p)


def test_monte_carlo_samples_and_sample_time_are_bounded(tmp_path):
    base = {"name": "s", "actuator": {"params": "kong2012_crsea"},
            "synthesis": {"uncertainty": "W.json"}}
    (tmp_path / "W.json").write_text("{}", encoding="utf-8")
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump({**base, "analysis": {"monte_carlo": {"samples": 10 ** 7}}}))
    with pytest.raises(ConfigError, match=r"analysis\.monte_carlo\.samples: .*100000"):
        load_study(p)
    p.write_text(yaml.safe_dump({**base, "synthesis": {
        "uncertainty": "W.json", "discretization": {"sample_time_s": 1e-300}}}))
    with pytest.raises(ConfigError, match=r"synthesis\.discretization\.sample_time_s: .*greater than or equal to 0.00001"):
        load_study(p)


# --------------------------------------------------------------------------- the registry


def test_every_result_class_of_the_toolkit_is_in_the_registry_modules():
    import importlib
    import pkgutil

    import rsea_design

    for m in pkgutil.walk_packages(rsea_design.__path__, "rsea_design."):
        if ".cli" in m.name or m.name.endswith("__main__"):
            continue
        try:
            importlib.import_module(m.name)
        except ImportError:
            continue

    def subclasses(c):
        for s in c.__subclasses__():
            yield s
            yield from subclasses(s)

    mods = {c.__module__ for c in subclasses(Result) if c.__module__.startswith("rsea_design.")
            and "<locals>" not in c.__qualname__ and c.__module__ != "rsea_design.results"}
    assert mods and mods <= set(RESULT_MODULES), sorted(mods - set(RESULT_MODULES))


def test_a_type_from_the_file_is_looked_up_never_imported(tmp_path):
    import sys

    sys.modules.pop("this", None)
    rec = {"stage": "x", "key": "k", "type": "this:Nothing", "kind": "result", "result": {}}
    with pytest.raises(LookupError, match="unknown result type 'this:Nothing'"):
        rebuild(rec)
    assert "this" not in sys.modules          # `import this` did not run
    for bad in ("os:system", "rsea_design.params:os", "rsea_design.params:load_params",
                "builtins:object", None, 3, ["a"]):
        with pytest.raises(LookupError):
            result_class(bad)
    doc = {"format": "rsea-design-results/1", "stages": {"x": rec}}
    (tmp_path / "results.json").write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(InputError, match=r"results\.json: stages\.x: cannot rebuild 'this:Nothing' "
                                         r"\(unknown result type"):
        load_results(tmp_path)
    assert "this" not in sys.modules


def test_a_record_of_the_current_format_decodes_by_type_or_kind():
    from rsea_design.synthesis.closed_loop import PidGains

    g = PidGains(KP=5.0, KI=2.0, KD=0.1)
    rec = make_record("pid", "k", g)
    assert rec["type"] == "rsea_design.synthesis.closed_loop:PidGains" and rec["kind"] == "pid_gains"
    assert rebuild(rec) == g
    assert rebuild({k: v for k, v in rec.items() if k != "type"}) == g       # by kind alone
    with pytest.raises(LookupError, match="is of kind 'pid_gains', but the record says 'smc'"):
        rebuild({**rec, "kind": "smc"})


# --------------------------------------------------------------------------- cache entries


def test_a_hand_edited_cache_entry_is_refused_and_the_stage_reruns(tmp_path):
    from rsea_design.synthesis.closed_loop import PidGains

    c = ResultCache(tmp_path)
    c.put("synthesis", "k1", PidGains(KP=5.0, KI=2.0, KD=0.1))
    assert c.get("synthesis", "k1").result.KI == 2.0
    f = next(tmp_path.glob("synthesis-*.json"))
    rec = json.loads(f.read_text())
    rec["result"]["KI"] = 20.0                        # the edited K_I
    f.write_text(json.dumps(rec))
    with pytest.warns(CacheEntryWarning, match=r"synthesis-k1\.json: cache entry refused, the stage "
                                               r"re-runs: 'hash': found .* but the result hashes"):
        assert c.get("synthesis", "k1") is None
    for text in ("{", "[]", json.dumps({**rec, "type": "this:X"}), "\ufeff" * 3):
        f.write_text(text)
        with pytest.warns(CacheEntryWarning):
            assert c.get("synthesis", "k1") is None


def test_runner_reruns_an_edited_entry_and_says_so(tmp_path, capsys):
    d = tmp_path / "a"
    d.mkdir()
    synthetic_frfs(d, n=20, w_max_exp=2.5)
    study = _small_study(d)
    out = d / "out"
    run_study(study, out, quiet=False)
    f = next((out / ".cache").glob("uncertainty-*.json"))
    rec = json.loads(f.read_text())
    rec["result"]["margin_db"] = 7.0
    f.write_text(json.dumps(rec))
    capsys.readouterr()
    again = run_study(study, out, quiet=False)
    assert again.ran == ["uncertainty"] and again.cached == ["actuator"]
    err = capsys.readouterr().err
    assert "warning: CacheEntryWarning:" in err and "uncertainty-" in err and "'hash'" in err
    doc = json.loads((out / "results.json").read_text())
    assert doc["stages"]["uncertainty"]["result"]["margin_db"] == 0.0
    assert any("cache entry refused" in w for w in doc["stages"]["uncertainty"]["warnings"])


# --------------------------------------------------------------------------- timings


def test_timing_fields_leave_the_hash_and_come_back():
    @dataclasses.dataclass(frozen=True)
    class Inner(Result):
        x: float
        solve_time_s: float = timing_field()

    @dataclasses.dataclass(frozen=True)
    class Outer(Result):
        a: Inner
        many: tuple[Inner, ...]
        wall_time_s: float = timing_field()

    o = Outer(Inner(1.0, 0.5), (Inner(2.0, 0.25),), 3.0)
    data, t = split_timings(Outer, o.to_dict())
    assert data == {"a": {"x": 1.0}, "many": [{"x": 2.0}]}
    assert t == {"a.solve_time_s": 0.5, "many[0].solve_time_s": 0.25, "wall_time_s": 3.0}
    assert Outer.from_dict(merge_timings(Outer, data, t)) == o
    back = Outer.from_dict(merge_timings(Outer, data, None))   # no timings: NaN
    assert back.a.x == 1.0 and math.isnan(back.wall_time_s) and math.isnan(back.a.solve_time_s)


def test_order_scan_fit_times_are_a_timing_column():
    from rsea_design.uncertainty.weight import UncertaintyWeight

    w = UncertaintyWeight((1.0,), (1.0, 1.0), 1, 0.0, 1.0, 2.0, (1.0,), (0.5,), fit_time_s=0.7,
                          order_scan=((1.0, 1.0, 2.0, 0.1), (2.0, 0.5, 1.0, 0.2)))
    rec = make_record("uncertainty", "k", w)
    assert "fit_time_s" not in rec["result"]
    assert rec["result"]["order_scan"] == [[1.0, 1.0, 2.0, None], [2.0, 0.5, 1.0, None]]   # NaN is null
    assert rec["timings"]["fit_time_s"] == 0.7 and rec["timings"]["order_scan[*][3]"] == [0.1, 0.2]
    assert rebuild(rec) == w


def _small_study(d, name="det"):
    data = {"name": name, "actuator": {"params": "kong2012_crsea"},
            "uncertainty": {"frfs": ["g0.csv", "g1.csv"], "order": 1}}
    p = d / "study.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def _strip(doc):
    doc = json.loads(json.dumps(doc))
    for rec in doc["stages"].values():
        rec.pop("timings", None)
    return doc


def test_two_runs_give_identical_results_and_keys_and_a_moved_study_the_same_hash(tmp_path):
    a = tmp_path / "a"
    a.mkdir()
    synthetic_frfs(a, n=20, w_max_exp=2.5)
    s = _small_study(a)
    run_study(s, a / "out1", quiet=True)
    run_study(s, a / "out2", quiet=True)
    d1 = json.loads((a / "out1" / "results.json").read_text())
    d2 = json.loads((a / "out2" / "results.json").read_text())
    assert _strip(d1) == _strip(d2)
    assert "fit_time_s" in d1["stages"]["uncertainty"]["timings"]
    assert sorted(p.name for p in (a / "out1" / ".cache").glob("*.json")) == \
        sorted(p.name for p in (a / "out2" / ".cache").glob("*.json"))
    # the same study in another folder: same config hash, same keys, config paths relative
    b = tmp_path / "elsewhere" / "b"
    shutil.copytree(a, b, ignore=shutil.ignore_patterns("out*"))
    run_study(b / "study.yaml", b / "out", quiet=True)
    d3 = json.loads((b / "out" / "results.json").read_text())
    assert d3["provenance"]["config_hash"] == d1["provenance"]["config_hash"]
    assert {n: r["key"] for n, r in d3["stages"].items()} == \
        {n: r["key"] for n, r in d1["stages"].items()}
    # the one path rule: results.json's paths are relative to its own folder (out/)
    assert d3["config"]["uncertainty"]["frfs"] == ["../g0.csv", "../g1.csv"]
    assert str(tmp_path) not in json.dumps(d3["config"])


def test_sweep_point_timings_are_outside_the_sweep_hash():
    from rsea_design.study.sweep import SweepPoint, SweepResult

    def sweep(t):
        p = SweepPoint(values={"a": 1}, ok=True, error="", metrics={}, results={"s": {"x": 1}},
                       timings={"s": {"fit_time_s": t}})
        return SweepResult(parameters=("a",), grid={"a": (1,)}, points=(p,), executor="local",
                           stages=("s",))

    r1, r2 = make_record("sweep", "k", sweep(0.3)), make_record("sweep", "k", sweep(0.9))
    assert r1["hash"] == r2["hash"] and r1["result"] == r2["result"]
    assert r1["timings"] == {"points[0].timings": {"s": {"fit_time_s": 0.3}}}
    assert rebuild(r1) == sweep(0.3)
