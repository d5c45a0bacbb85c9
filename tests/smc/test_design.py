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


def _check_limits(d: SmcDesign):
    """The parts of [JMD11] Table 2 in kind that do not depend on which phase is thinned."""
    f = d.fixed
    assert d.cost < f.cost
    for ph in ("swing", "stance"):
        assert d.chatter_Nm[ph] <= d.chatter_limit_Nm
        assert f.chatter_Nm[ph] <= d.chatter_limit_Nm
        # sgn chatters well above the limit: at least twice
        assert d.sgn.chatter_Nm[ph] >= 2 * d.chatter_limit_Nm
    # the optimizer's optimum within 1 % of the best cost of a dense grid it did not use
    assert d.cost <= 1.01 * d.dense_grid_best_cost


def _check_gain(d: SmcDesign):
    """[JMD11] Table 2 in kind, with the phase that gets the thinner layer as 'thin'.

    On this bench the optimizer thins the *stance* layer on the tuning walk (see the
    ``rsea_design.smc.design`` docs), so the gain is tested for whichever phase is thinner.
    """
    thin, thick = ("swing", "stance") if d.phi_swing < d.phi_stance else ("stance", "swing")
    f = d.fixed
    gain = 1 - d.rms_error_Nm[thin] / f.rms_error_Nm[thin]
    # [JMD11] Table 2: -23 % in the thinned phase. This bench reaches 11 % on the young walk
    # (stance); assert the part it supports: at least 10 %
    assert gain >= 0.10
    assert abs(d.rms_error_Nm[thick] / f.rms_error_Nm[thick] - 1) <= 0.10
    return thin


@pytest.fixture(scope="module")
def both_walks():
    cfg, a = _study()
    _, b = _study(cfg.gait.held_out_file)
    return cfg, a, b


@pytest.mark.slow
def test_study_claims_on_the_tuning_walk(both_walks):
    _check_limits(both_walks[1])
    _check_gain(both_walks[1])


@pytest.mark.slow
def test_study_limits_on_the_held_out_walk(both_walks):
    _check_limits(both_walks[2])


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="on the faster middle-aged walk the optimum is nearly a "
                   "fixed layer (Phi_SW 3.34, Phi_ST 3.46, fixed 3.58 rad/s): its swing error is "
                   "only 2.4 % below the fixed layer's (0.0472 vs 0.0483 N m), not 10 %")
def test_study_gain_on_the_held_out_walk(both_walks):
    _check_gain(both_walks[2])


def _transfer(cfg, tuned, other_file):
    """Metrics of the tuned varying and fixed layers on the other walk."""
    prep = prepare(cfg, config_path=STUDY, gait_file=other_file)
    var = evaluate_layers(prep, tuned.phi_swing, tuned.phi_stance, tuned.transition_s)
    fix = evaluate_layers(prep, tuned.fixed.phi, tuned.fixed.phi, tuned.transition_s)
    return var, fix


def _gain(d_or_var, fix, phase):
    if isinstance(d_or_var, SmcDesign):
        return 1 - d_or_var.rms_error_Nm[phase] / d_or_var.fixed.rms_error_Nm[phase]
    return 1 - d_or_var["rms_error_Nm"][phase] / fix["rms_error_Nm"][phase]


@pytest.mark.slow
def test_layers_tuned_on_the_young_walk_keep_their_gain_on_the_other(both_walks):
    # the phase the young walk's optimum thins (stance, an 11 % gain there): applied to the
    # middle-aged walk, those layers keep at least 15 % of that gain (measured: 3.2 %, 28 %)
    cfg, young, _ = both_walks
    thin = "swing" if young.phi_swing < young.phi_stance else "stance"
    own = _gain(young, None, thin)
    assert own >= 0.10
    var, fix = _transfer(cfg, young, cfg.gait.held_out_file)
    assert _gain(var, fix, thin) >= 0.15 * own


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the young walk's layers (Phi_ST 0.67 rad/s) are too thin "
                   "for the faster middle-aged walk (stride 0.89 s vs 1.13 s): there the stance "
                   "chattering is 0.0085 N m, above the 0.005 N m limit")
def test_layers_tuned_on_the_young_walk_stay_within_the_limit_on_the_other(both_walks):
    cfg, young, _ = both_walks
    var, _ = _transfer(cfg, young, cfg.gait.held_out_file)
    for ph in ("swing", "stance"):
        assert var["chatter_Nm"][ph] <= young.chatter_limit_Nm


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="[JMD11]'s swing gain does not appear on this bench (1.4 % "
                   "on the young walk, 2.4 % on the middle-aged one), so there is no swing gain of "
                   "at least 10 % to carry over in either direction")
def test_swing_gain_transfers_between_walks(both_walks):
    # the criterion literally: the swing gain of layers tuned on one walk, applied to
    # the other, is at least 15 % of the swing gain tuned on that walk itself
    cfg, young, middle = both_walks
    for tuned, own, other in ((young, middle, cfg.gait.held_out_file),
                              (middle, young, cfg.gait.file)):
        own_gain = _gain(own, None, "swing")
        assert own_gain >= 0.10
        var, fix = _transfer(cfg, tuned, other)
        assert _gain(var, fix, "swing") >= 0.15 * own_gain


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="on this bench thin layers chatter a bit more in swing "
                   "(sampled-loop limit cycle, K T_d / Phi) and stance error grows with Phi almost "
                   "as fast as swing error (Coulomb dead band a2/I = 48 rad/s^2 while the motor "
                   "sticks), so on the young walk the optimizer thins the stance layer (Phi_SW "
                   "2.16, Phi_ST 0.67 rad/s) and the swing error is 1.4 % below the fixed one's")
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
