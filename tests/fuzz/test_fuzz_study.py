"""Fuzz: study YAMLs, SMC configs, results.json files and cache entries (issue 12).

Whatever the bytes, a loader either returns a valid result or raises the toolkit's one-line
error (``RseaError``; the CLI exits 2 with it); never another exception, a traceback or a hang.
The injection cases of issue 12 are regression tests at the end.
"""

import json
import warnings

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rsea_design.cli import main
from rsea_design.errors import RseaError
from rsea_design.study.cache import CacheEntryWarning, ResultCache, make_record
from rsea_design.study.runner import RESULTS_FORMAT, load_results
from rsea_design.study.schema import StudyConfig, load_study, validate_study

FUZZ = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

SECTIONS = ["name", "description", "actuator", "identify", "uncertainty", "synthesis", "smc",
            "analysis", "report", "export", "sweep", "executor"]
KEYS = SECTIONS + ["params", "type", "frfs", "order", "margin_db", "q_filter", "pid", "kp",
                   "discretization", "sample_time_s", "monte_carlo", "samples", "parameters",
                   "gait", "file", "rig", "plant_substeps", "optimizer", "grid_phi", "header",
                   "kind", "max_workers", "logs", "frf", "log", "synthesis.q_filter.margin_db"]

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=20),
                    st.sampled_from(["kong2012_crsea", "bae2011_rsea", "crsea", "auto", "1",
                                     "/dev/zero", "/", "..", "x.h", "data/real/gait/gaitprint/"
                                     "healthy_young.csv", "\x00", "*/", "\u202e"]))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4),
    st.dictionaries(st.one_of(st.sampled_from(KEYS), st.text(max_size=8)), inner, max_size=4)),
    max_leaves=20)
studies = st.dictionaries(st.sampled_from(SECTIONS), values, max_size=5)


def _one_line(err: Exception) -> None:
    assert isinstance(err, RseaError), repr(err)
    text = str(err)
    assert text and len(text) < 4000


def _yaml(data) -> str:
    try:
        return yaml.safe_dump(data, allow_unicode=True)
    except yaml.YAMLError:
        return "name: x\n"


@FUZZ
@given(data=studies)
def test_fuzz_study_mappings(tmp_path_factory, data):
    d = tmp_path_factory.mktemp("s")
    p = d / "s.yaml"
    p.write_text(_yaml(data), encoding="utf-8")
    try:
        cfg = load_study(p)
    except RseaError as err:
        _one_line(err)
        return
    assert isinstance(cfg, StudyConfig)


yaml_chars = st.text(alphabet=st.sampled_from(list("ab: -[]{},&*!|>'\"#\n\t%@`?0.1e") +
                                              ["\x00", "\ufeff", "\u202e", "\xe9"]), max_size=120)


@FUZZ
@given(text=yaml_chars, raw=st.binary(max_size=60))
def test_fuzz_study_bytes(tmp_path_factory, text, raw):
    d = tmp_path_factory.mktemp("b")
    for content in (text.encode("utf-8", "surrogatepass"), raw, b"name: x\n" + raw):
        p = d / "s.yaml"
        p.write_bytes(content)
        try:
            load_study(p)
        except RseaError as err:
            _one_line(err)


smc_sections = st.fixed_dictionaries(
    {"gait": st.one_of(values, st.fixed_dictionaries(
        {"file": st.just("data/real/gait/gaitprint/healthy_young.csv")},
        optional={"duration_s": scalars, "skip_s": scalars}))},
    optional={"rig": values, "optimizer": values, "controller": values, "layers": values,
              "cost": values, "evaluate": values, "desired": values})


@FUZZ
@given(smc=st.one_of(values, smc_sections), actuator=values)
def test_fuzz_smc_config(smc, actuator):
    try:
        validate_study({"actuator": actuator, "smc": smc}, "study.yaml")
    except RseaError as err:
        _one_line(err)


def _records():
    from rsea_design.bench import default_rig
    from rsea_design.params import load_params
    from rsea_design.synthesis.closed_loop import PidGains

    return {"actuator": make_record("actuator", "k0", load_params("kong2012_crsea")),
            "pid": make_record("pid", "k1", PidGains(KP=5.0, KI=2.0, KD=0.1)),
            "rig": make_record("rig", "k2", default_rig("crsea"))}


def _mutate(doc, path, value):
    """``doc`` with the value at the index path ``path`` (modulo each level's size) replaced."""
    doc = json.loads(json.dumps(doc))
    cur = doc
    for i in path:
        kids = list(cur.keys()) if isinstance(cur, dict) else list(range(len(cur))) \
            if isinstance(cur, list) else []
        if not kids:
            break
        k = kids[i % len(kids)]
        if not isinstance(cur[k], (dict, list)) or not cur[k]:
            cur[k] = value
            return doc
        cur = cur[k]
    if isinstance(cur, dict) and cur:
        cur[next(iter(cur))] = value
    elif isinstance(cur, list) and cur:
        cur[0] = value
    return doc


json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False),
              st.text(max_size=10), st.sampled_from(["nan", "inf", "this:X", "os:system"])),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=10)


@FUZZ
@given(path=st.lists(st.integers(0, 50), max_size=6), value=json_values)
def test_fuzz_results_json(tmp_path_factory, path, value):
    try:
        recs = _records()
    except ImportError:
        pytest.skip("a stage package is missing")
    doc = {"format": RESULTS_FORMAT, "study": "f", "stages": recs}
    bad = _mutate(doc, path, value)
    d = tmp_path_factory.mktemp("r")
    (d / "results.json").write_text(json.dumps(bad), encoding="utf-8")
    try:
        got, res = load_results(d)
    except RseaError as err:
        _one_line(err)
        return
    assert set(res) == set(got["stages"])


@FUZZ
@given(path=st.lists(st.integers(0, 50), max_size=6), value=json_values)
def test_fuzz_cache_entries(tmp_path_factory, path, value):
    recs = _records()
    d = tmp_path_factory.mktemp("c")
    cache = ResultCache(d)
    for name, rec in recs.items():
        f = cache._path(name, rec["key"])
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(json.dumps(_mutate(rec, path, value)), encoding="utf-8")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CacheEntryWarning)
            got = cache.get(name, rec["key"])
        if got is not None:      # served only when it still hashes to its record's hash
            assert got.record["hash"] == rec["hash"] and got.record["result"] == rec["result"]


# --------------------------------------------------------------------------- issue 12 cases


def _run(tmp_path, text: bytes, capsys) -> tuple[int, str]:
    p = tmp_path / "study.yaml"
    p.write_bytes(text)
    code = main(["run", str(p), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    return code, err


def test_injection_alias_bomb_exits_2_one_line(tmp_path, capsys):
    lines = ["name: bomb", "l0: &l0 [" + ", ".join(["x"] * 10) + "]"]
    lines += [f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 10) + "]" for i in range(1, 9)]
    lines.append("sweep: {parameters: {synthesis.q_filter.margin_db: *l8}}")
    code, err = _run(tmp_path, "\n".join(lines).encode(), capsys)
    assert code == 2 and err.count("\n") == 1 and "aliases expand to more than" in err
    assert not (tmp_path / "out").exists()


def test_injection_deep_recursion_and_non_utf8_exit_2_one_line(tmp_path, capsys):
    code, err = _run(tmp_path, b"name: " + b"[" * 20000 + b"]" * 20000, capsys)
    assert code == 2 and err.count("\n") == 1 and "nested" in err
    code, err = _run(tmp_path, b"name: \xff\xfe\n", capsys)
    assert code == 2 and err.count("\n") == 1 and "not UTF-8" in err
    code, err = _run(tmp_path, b"name: &a [*a]\n", capsys)
    assert code == 2 and err.count("\n") == 1 and "recursive alias" in err


def test_injection_import_of_type_from_results_json(tmp_path, capsys):
    import sys

    sys.modules.pop("this", None)
    rec = _records()["pid"]
    rec["type"] = "this:Zen"
    (tmp_path / "results.json").write_text(json.dumps(
        {"format": RESULTS_FORMAT, "study": "x", "stages": {"synthesis": rec}}), encoding="utf-8")
    code = main(["report", str(tmp_path)])
    err = capsys.readouterr()
    assert code == 2 and "unknown result type 'this:Zen'" in err.err
    assert err.err.count("\n") == 1 and "Zen of Python" not in err.out + err.err
    assert "this" not in sys.modules


def test_injection_input_path_to_a_device_is_refused(tmp_path, capsys):
    code, err = _run(tmp_path, b"name: dev\nactuator: {params: kong2012_crsea}\n"
                               b"synthesis: {uncertainty: /dev/zero}\n", capsys)
    assert code == 2 and "/dev/zero: is a character device" in err and "a regular file" in err
    assert err.count("\n") == 1
