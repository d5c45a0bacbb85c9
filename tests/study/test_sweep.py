"""Sweeps: grid expansion, and a small sweep run on local processes equals the same sweep on a
dask LocalCluster (same results, same order)."""

import json
from pathlib import Path

import pytest
import yaml

from rsea_design.errors import ConfigError
from rsea_design.study.runner import run_study
from rsea_design.study.schema import load_study
from rsea_design.study.stages import point_stages, sweep_key_config
from rsea_design.study.sweep import apply_point, expand

from .conftest import synthetic_frfs


def test_expand_and_apply():
    pts = expand({"synthesis.q_filter.margin_db": [10, 15], "bench.worm_mu_true": [0.0, 0.1, 0.2]})
    assert len(pts) == 6 and pts[1] == {"synthesis.q_filter.margin_db": 10, "bench.worm_mu_true": 0.1}
    raw, bench = apply_point({"synthesis": {"pid": {"kp": 5}}, "sweep": {}}, pts[5])
    # a bench value pins the Monte Carlo's range of that quantity to the point's value
    assert raw == {"synthesis": {"pid": {"kp": 5}, "q_filter": {"margin_db": 15}},
                   "analysis": {"monte_carlo": {"worm_friction_mu": [0.2, 0.2]}}}
    assert bench == {"worm_mu_true": 0.2}


def test_a_point_reruns_what_its_keys_reach_in_the_stage_graph():
    # read from the stage signatures (rsea_design.study.graph): the stages whose config a point
    # sets, and every stage downstream of them, in the study's order; the kong study has
    # compare_paper_q, a plant (compact RSEA), a Monte Carlo and a walking test
    cfg = load_study(Path(__file__).resolve().parents[2] / "studies" / "kong2012_crsea.yaml")
    loop = ["synthesis", "synthesis.paper_q", "discrete_check", "analysis", "analysis.walking_test"]
    assert point_stages({"synthesis.q_filter.order": 3}, cfg) == loop
    assert point_stages({"uncertainty.order": 3}, cfg) == ["uncertainty"] + loop
    # the bench's worm friction pins the Monte Carlo's range, which the plant carries
    assert point_stages({"bench.worm_mu_true": 0.1}, cfg) == ["plant"] + loop
    assert point_stages({"analysis.monte_carlo.samples": 3}, cfg) == ["analysis"]
    assert point_stages({"analysis.walking_test.duration_s": 20.0}, cfg) == ["analysis.walking_test"]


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
    assert sa.points == sb.points  # bitwise-equal results and warnings, same order
    # what the points warned is collected in their worker, process or thread, and recorded
    # as the sweep stage's own warnings: the same under both executors
    assert any(p.warnings for p in sa.points)
    wa, wb = (json.loads((d / "out" / "results.json").read_text())["stages"]["sweep"]["warnings"]
              for d in (a, b))
    assert wa == wb and len(wa) >= sum(len(p.warnings) for p in sa.points) > 0
    assert all(p.ok for p in sa.points)
    # each point used its own K_P (pole placement from K_P, [TMECH12] K_D = (K_P + 1/60)/20)
    for p in sa.points:
        pid = p.results["synthesis"]["result"]["pid"]
        assert pid["KP"] == p.values["synthesis.pid.kp"]
        assert abs(pid["KD"] - (pid["KP"] + 1 / 60) / 20) < 1e-12
        assert p.results["synthesis"]["result"]["discrete"]["method"] == \
            p.values["synthesis.discretization.method"]
    assert sa.executor == "local" and sb.executor == "dask"


def _refused(p, data, parameters, pattern):
    """Write the study with these sweep parameters; loading it must fail with ``pattern``."""
    data["sweep"]["parameters"] = parameters
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=pattern):
        load_study(p)


def test_sweep_key_errors(tmp_path):
    p = _study(tmp_path, {"kind": "local"})
    data = yaml.safe_load(p.read_text())
    _refused(p, data, {"bench.worm_mu_true": [0.1]},
             r"sweep\.parameters\.bench\.worm_mu_true: a bench setting only changes the Monte "
             r"Carlo.*'analysis' section")
    _refused(p, data, {"synthesis.q_filter.order": []},
             r"sweep\.parameters: .*expected a non-empty list")


def _smc_sweep(d, **extra):
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    young = str(root / "data/real/gait/gaitprint/healthy_young.csv")
    middle = str(root / "data/real/gait/gaitprint/healthy_middle.csv")
    data = {
        "name": "smc-sweep", "actuator": {"type": "rsea", "params": "bae2011_rsea"},
        "smc": {"gait": {"file": young, "duration_s": 3.0, "skip_s": 0.5},
                "cost": {"form": "constrained", "chatter_limit_Nm": 0.005},
                # a tiny search: this test is about the sweep's wiring, not about the optimum
                "optimizer": {"grid_phi": 2, "grid_transition": 1, "max_evaluations": 2,
                              "verify_grid_phi": 2, "verify_grid_transition": 1,
                              "pareto_points": 2, "threads": 1}},
        "sweep": {"parameters": {"smc.rig.backlash_rad": [0.0, 0.0087],
                                 "smc.gait.file": [young, middle]}},
        "executor": {"kind": "local", "max_workers": 2}, "report": {"formats": ["png"]}}
    data.update(extra)
    p = d / "sweep.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return p


def test_smc_sweep_runs_one_design_per_point(tmp_path):
    # each point is the SMC stage on its own rig and walk: the same numbers as designing that
    # config directly, and the backlash-free young point equals the study's own SMC result
    import json

    from rsea_design.smc import design_smc
    from rsea_design.smc.config import SmcConfig

    assert point_stages({"smc.rig.backlash_rad": 0.01}, load_study(_smc_sweep(tmp_path))) == \
        ["smc", "smc.evaluation"]
    r = run_study(_smc_sweep(tmp_path), tmp_path / "out", quiet=True)
    sw = r.results["sweep"]
    assert [p.ok for p in sw.points] == [True] * 4 and sw.stages == ("smc", "smc.evaluation")
    base = r.results["smc"]
    assert sw.points[0].results["smc"]["result"]["cost"] == base.cost
    raw = yaml.safe_load((tmp_path / "sweep.yaml").read_text())
    for p in sw.points:
        cfg = dict(raw["smc"])
        cfg["rig"] = {"backlash_rad": p.values["smc.rig.backlash_rad"]}
        cfg["gait"] = dict(cfg["gait"], file=p.values["smc.gait.file"])
        d = design_smc(SmcConfig.model_validate(cfg, context={"base_dir": str(tmp_path)}), "bae2011_rsea")
        assert p.results["smc"]["result"]["cost"] == d.cost
        m = p.metrics
        assert m["swing_error_change"] == d.rms_error_Nm["swing"] / d.fixed.rms_error_Nm["swing"] - 1
        assert m["within_chatter_limit"] == float(max(d.chatter_Nm.values()) <= d.chatter_limit_Nm)
    # a play changes the result; the walk is a cache input of the sweep
    assert sw.points[0].metrics["smc_cost"] != sw.points[2].metrics["smc_cost"]
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    assert any(k.endswith("healthy_middle.csv") for k in doc["provenance"]["inputs"])
    assert (tmp_path / "out" / "figures" / "sweep-smc_layer_gains.png").is_file()
    assert not (tmp_path / "out" / "figures" / "sweep-bandwidth_and_error.png").exists()


def test_smc_sweep_key_errors(tmp_path):
    p = _smc_sweep(tmp_path)
    data = yaml.safe_load(p.read_text())
    _refused(p, data, {"smc.rig.backlash_deg": [0.5]},
             r"sweep\.parameters\.smc\.rig\.backlash_deg: unknown key 'backlash_deg' "
             r"\(did you mean 'backlash_rad'\?\)")
    _refused(p, data, {"synthesis.q_filter.order": [2]},
             r"sweep\.parameters\.synthesis\.q_filter\.order: varies the 'synthesis' section, "
             r"which the study leaves out")


def test_smc_sweep_points_are_validated_at_load(tmp_path):
    p = _smc_sweep(tmp_path)
    data = yaml.safe_load(p.read_text())
    _refused(p, data, {"smc.rig.backlash_rad": [0.0087, -0.1]},
             r"sweep point \(smc\.rig\.backlash_rad = -0\.1\): smc\.rig\.backlash_rad: "
             r".*greater than or equal to 0")
    _refused(p, data, {"smc.gait.file": ["nope.csv"]},
             r"sweep point \(smc\.gait\.file = nope\.csv\): smc\.gait\.file: file not found")
    # a key inside a mapping is checked per point: valid here
    data["sweep"]["parameters"] = {"smc.rig.plant_scale.inertia": [1.0, 1.15]}
    p.write_text(yaml.safe_dump(data))
    assert load_study(p).sweep.parameters == {"smc.rig.plant_scale.inertia": [1.0, 1.15]}
    # a mesh too stiff for the plant step (with its damping) is found at load time too
    data["smc"]["rig"] = {"backlash_rad": 0.0087, "output_inertia_kg_m2": 2e-4}
    _refused(p, data, {"smc.rig.gear_damping_ratio": [0.1, 5.0]},
             r"gear_damping_ratio = 5\.0\): smc\.rig: gear mesh .* too stiff .*expected < 2")


def test_smc_only_sweep_key_leaves_out_the_torque_loop_sections(tmp_path):
    cfg = load_study(_smc_sweep(tmp_path))
    assert set(sweep_key_config(cfg)) == {"smc", "smc.evaluation"}
