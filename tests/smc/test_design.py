"""The SmcDesign stage: result contract, JSON round trip, CLI; the study's claims (slow)."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from rsea_design.cli import main
from rsea_design.smc import SmcDesign, design_smc, evaluate_layers, load_smc_config, prepare

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "studies/bae2011_rsea_smc.yaml"
KEYS = {"phi_swing", "phi_stance", "transition_s", "rms_error_Nm", "chatter_Nm", "cost",
        "chatter_limit_Nm", "fixed", "sgn", "pareto"}


def _small_config(tmp_path, **smc):
    raw = yaml.safe_load(STUDY.read_text())
    raw["smc"]["gait"]["file"] = str(ROOT / raw["smc"]["gait"]["file"])
    raw["smc"]["gait"]["held_out_file"] = None
    raw["smc"]["gait"]["duration_s"] = 4.0
    raw["smc"]["optimizer"].update({"grid_phi": 3, "grid_transition": 1, "max_evaluations": 6,
                                    "verify_grid_phi": 3, "verify_grid_transition": 1})
    for k, v in smc.items():
        raw["smc"][k].update(v)
    p = tmp_path / "small.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    p = _small_config(tmp_path_factory.mktemp("smc"))
    act, cfg = load_smc_config(p)
    return p, cfg, design_smc(cfg, act.params, config_path=p)


def test_result_round_trip_and_contract(small):
    _, cfg, d = small
    assert SmcDesign.from_json(d.to_json()) == d
    assert KEYS <= set(d.to_dict())
    assert set(d.rms_error_Nm) == set(d.chatter_Nm) == {"swing", "stance"}
    assert d.K_rad_s2 > d.eta_rad_s2 > 0 and d.stance_grf_fraction == 0.05
    # the optimizer's layers respect the bounds
    L = cfg.layers
    for phi in (d.phi_swing, d.phi_stance, d.fixed.phi):
        assert L.phi_min_rad_s * (1 - 1e-9) <= phi <= L.phi_max_rad_s * (1 + 1e-9)
    # a fixed layer is one schedule among all: the varying optimum is never worse
    assert d.cost <= d.fixed.cost + 1e-15


def test_reported_numbers_are_reproduced_by_a_fresh_simulation(small):
    _, cfg, d = small
    prep = prepare(cfg, config_path=small[0])
    m = evaluate_layers(prep, d.phi_swing, d.phi_stance, d.transition_s)
    assert m["rms_error_Nm"] == pytest.approx(d.rms_error_Nm, rel=1e-9)
    assert m["chatter_Nm"] == pytest.approx(d.chatter_Nm, rel=1e-9)
    assert m["cost"] == pytest.approx(d.cost, rel=1e-9)


def test_pareto_fronts_are_non_dominated(small):
    d = small[2]
    for kind in ("fixed", "varying"):
        pts = [(p.rms_error_Nm, p.chatter_Nm) for p in d.pareto if p.layer == kind]
        assert pts
        for i, a in enumerate(pts):
            for j, b in enumerate(pts):
                if i != j:
                    assert not (b[0] <= a[0] and b[1] <= a[1])


def test_cli_json_and_table(small, capsys):
    p = small[0]
    assert main(["smc", str(p), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert KEYS <= set(out)
    assert set(out["fixed"]) >= {"phi", "rms_error_Nm", "chatter_Nm", "cost"}
    assert set(out["sgn"]) >= {"rms_error_Nm", "chatter_Nm"}
    assert out["cost"] == pytest.approx(small[2].cost, rel=1e-12)   # seeded: same numbers
    assert main(["smc", str(p)]) == 0
    assert "fixed" in capsys.readouterr().out


def test_cli_bad_config_exits_2(tmp_path, capsys):
    p = _small_config(tmp_path, layers={"phi_min_rad_s": 0.0})
    assert main(["smc", str(p)]) == 2
    err = capsys.readouterr().err
    assert "smc.layers: phi_min_rad_s: found 0.0, expected Phi > 0" in err


# ---------------------------------------------------------------- the study's claims (slow)

def _study(gait_file=None):
    act, cfg = load_smc_config(STUDY)
    return cfg, design_smc(cfg, act.params, config_path=STUDY, gait_file=gait_file)


def _check_claims(d: SmcDesign):
    """[JMD11] Table 2 in kind, with the phase that gets the thinner layer as 'thin'.

    On this bench the swing phase is the one that chatters more (see the smc docs), so the
    optimizer makes the *stance* layer thinner; the claims are tested for that ordering.
    """
    thin, thick = ("swing", "stance") if d.phi_swing < d.phi_stance else ("stance", "swing")
    f = d.fixed
    assert d.cost < f.cost
    gain = 1 - d.rms_error_Nm[thin] / f.rms_error_Nm[thin]
    # [JMD11] Table 2: -23 % in the thinned phase. This bench reaches 12-20 % (young /
    # middle-aged walk, see the smc docs); assert the part it supports: at least 10 %
    assert gain >= 0.10
    assert abs(d.rms_error_Nm[thick] / f.rms_error_Nm[thick] - 1) <= 0.10
    for ph in ("swing", "stance"):
        assert d.chatter_Nm[ph] <= d.chatter_limit_Nm
        assert f.chatter_Nm[ph] <= d.chatter_limit_Nm
        # sgn chatters well above the limit: at least twice
        assert d.sgn.chatter_Nm[ph] >= 2 * d.chatter_limit_Nm
    # the optimizer's optimum within 1 % of the best cost of a dense grid it did not use
    assert d.cost <= 1.01 * d.dense_grid_best_cost
    return thin


@pytest.fixture(scope="module")
def both_walks():
    cfg, a = _study()
    _, b = _study(cfg.gait.held_out_file)
    return cfg, a, b


@pytest.mark.slow
def test_study_claims_on_the_tuning_walk(both_walks):
    _check_claims(both_walks[1])


@pytest.mark.slow
def test_study_claims_on_the_held_out_walk(both_walks):
    _check_claims(both_walks[2])


def _transfer_gain(cfg, tuned, own, other_file):
    thin = "swing" if tuned.phi_swing < tuned.phi_stance else "stance"
    prep = prepare(cfg, config_path=STUDY, gait_file=other_file)
    var = evaluate_layers(prep, tuned.phi_swing, tuned.phi_stance, tuned.transition_s)
    fix = evaluate_layers(prep, tuned.fixed.phi, tuned.fixed.phi, tuned.transition_s)
    own_gain = 1 - own.rms_error_Nm[thin] / own.fixed.rms_error_Nm[thin]
    return 1 - var["rms_error_Nm"][thin] / fix["rms_error_Nm"][thin], own_gain


@pytest.mark.slow
def test_layers_tuned_on_the_faster_walk_transfer_to_the_slower(both_walks):
    cfg, young, middle = both_walks
    gain, own_gain = _transfer_gain(cfg, middle, young, cfg.gait.file)
    # the transferred layers keep at least 15 % of the gain tuned on that walk itself
    assert gain >= 0.15 * own_gain


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="layers tuned on the slow young walk (stride 1.13 s) are "
                   "too thin for the faster middle-aged walk (0.89 s): there they chatter above "
                   "the limit and the thinned stance layer is 9 % worse than the fixed one")
def test_layers_tuned_on_the_slower_walk_transfer_to_the_faster(both_walks):
    cfg, young, middle = both_walks
    gain, own_gain = _transfer_gain(cfg, young, middle, cfg.gait.held_out_file)
    assert gain >= 0.15 * own_gain


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="on this bench thin layers chatter a bit more in swing and "
                   "stance error grows with Phi as fast as swing error (stick-slip dead band), so "
                   "the optimizer thins the stance layer, not the swing layer as [JMD11]")
def test_jmd11_ordering_swing_thinner(both_walks):
    # [JMD11] literally: the swing layer thinner, swing error cut by >= 20 %
    for d in both_walks[1:]:
        assert d.phi_swing < d.phi_stance
        assert 1 - d.rms_error_Nm["swing"] / d.fixed.rms_error_Nm["swing"] >= 0.20


def test_figures_draw_from_the_result(small):
    from rsea_design.report import figures_smc

    d = small[2]
    for fn in (figures_smc.fig_walking_traces, figures_smc.fig_pareto,
               figures_smc.fig_layer_schedule, figures_smc.fig_table2):
        fig = fn(d)
        assert fig.axes
        import matplotlib.pyplot as plt

        plt.close(fig)


def test_fictitious_gain_desired_torque_runs(tmp_path):
    # [TMECH12] desired torque through the same stage (small grids, short walk)
    p = _small_config(tmp_path, desired={"method": "fictitious_gain"})
    act, cfg = load_smc_config(p)
    d = design_smc(cfg, act.params, config_path=p)
    assert d.desired_method == "fictitious_gain"
    assert np.ptp(d.trace["tau_d_Nm"]) > 0.1 and d.cost <= d.fixed.cost + 1e-15


def test_evaluate_section_reports_given_layers(tmp_path):
    p = _small_config(tmp_path)
    raw = yaml.safe_load(p.read_text())
    raw["smc"]["evaluate"] = {"phi_swing_rad_s": 0.5, "phi_stance_rad_s": 2.0, "transition_s": 0.1}
    p.write_text(yaml.safe_dump(raw))
    act, cfg = load_smc_config(p)
    d = design_smc(cfg, act.params, config_path=p)
    assert SmcDesign.from_json(d.to_json()) == d
    prep = prepare(cfg, config_path=p)
    m = evaluate_layers(prep, 0.5, 2.0, 0.1)
    assert d.evaluated["cost"] == pytest.approx(m["cost"], rel=1e-12)
    assert d.evaluated["rms_error_Nm"] == pytest.approx(m["rms_error_Nm"], rel=1e-12)
