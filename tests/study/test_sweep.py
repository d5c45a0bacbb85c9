"""Sweeps: grid expansion, and a small sweep run on local processes equals the same sweep on a
dask LocalCluster (same results, same order)."""

import pytest
import yaml

from rsea_design.errors import ConfigError
from rsea_design.study.runner import run_study
from rsea_design.study.schema import load_study
from rsea_design.study.sweep import apply_point, expand, point_stages

from .conftest import synthetic_frfs


def test_expand_and_apply():
    pts = expand({"synthesis.q_filter.margin_db": [10, 15], "bench.worm_mu_true": [0.0, 0.1, 0.2]})
    assert len(pts) == 6 and pts[1] == {"synthesis.q_filter.margin_db": 10, "bench.worm_mu_true": 0.1}
    raw, bench = apply_point({"synthesis": {"pid": {"kp": 5}}, "sweep": {}}, pts[5])
    # a bench value pins the Monte Carlo's range of that quantity to the point's value
    assert raw == {"synthesis": {"pid": {"kp": 5}, "q_filter": {"margin_db": 15}},
                   "analysis": {"monte_carlo": {"worm_friction_mu": [0.2, 0.2]}}}
    assert bench == {"worm_mu_true": 0.2}
    present = {"uncertainty", "synthesis", "analysis"}
    assert point_stages({"synthesis.q_filter.order": 3}, present) == ["synthesis", "analysis"]
    assert point_stages({"uncertainty.order": 3}, present) == ["uncertainty", "synthesis", "analysis"]
    assert point_stages({"bench.worm_mu_true": 0.1}, {"synthesis"}) == ["synthesis"]


def _study(d, executor):
    synthetic_frfs(d)
    p = d / "sweep.yaml"
    p.write_text(yaml.safe_dump({
        "name": "sweep-test", "actuator": {"params": "kong2012_crsea"},
        "uncertainty": {"frfs": ["g0.csv", "g1.csv"], "order": 2},
        # the paper's Q is verified, not optimized: each point is quick
        "synthesis": {"q_filter": {"source": "paper"}, "compare_paper_q": False},
        "sweep": {"parameters": {"synthesis.pid.kp": [3.0, 8.0],
                                 "synthesis.discretization.method": ["matched", "tustin"]}},
        "executor": executor}, sort_keys=False), encoding="utf-8")
    return p


def test_sweep_local_equals_dask(tmp_path):
    pytest.importorskip("dask.distributed")
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    ra = run_study(_study(a, {"kind": "local", "max_workers": 2}), a / "out", quiet=True)
    rb = run_study(_study(b, {"kind": "dask", "max_workers": 2, "processes": False}), b / "out",
                   quiet=True)
    sa, sb = ra.results["sweep"], rb.results["sweep"]
    assert [p.values for p in sa.points] == [p.values for p in sb.points] == expand(
        {"synthesis.pid.kp": [3.0, 8.0], "synthesis.discretization.method": ["matched", "tustin"]})
    assert sa.points == sb.points  # bitwise-equal results, same order
    assert all(p.ok for p in sa.points)
    # each point used its own K_P (pole placement from K_P, [TMECH12] K_D = (K_P + 1/60)/20)
    for p in sa.points:
        pid = p.results["synthesis"]["result"]["pid"]
        assert pid["KP"] == p.values["synthesis.pid.kp"]
        assert abs(pid["KD"] - (pid["KP"] + 1 / 60) / 20) < 1e-12
        assert p.results["synthesis"]["result"]["discrete"]["method"] == \
            p.values["synthesis.discretization.method"]
    assert sa.executor == "local" and sb.executor == "dask"


def test_sweep_key_errors(tmp_path):
    p = _study(tmp_path, {"kind": "local"})
    data = yaml.safe_load(p.read_text())
    data["sweep"]["parameters"] = {"bench.worm_mu_true": [0.1]}
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"sweep\.parameters\.bench\.worm_mu_true: a bench setting "
                                          r"only changes the Monte Carlo.*'analysis' section"):
        load_study(p)
    data["sweep"]["parameters"] = {"synthesis.q_filter.order": []}
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"sweep\.parameters: .*expected a non-empty list"):
        load_study(p)
