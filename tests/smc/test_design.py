"""The SmcDesign stage: result contract, JSON round trip, CLI; the study's claims (slow)."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from rsea_design.cli import main
from rsea_design.smc import SmcDesign, design_smc, evaluate_layers, prepare
from rsea_design.study.schema import load_study

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "studies/bae2011_rsea_smc.yaml"
PARAMS = "bae2011_rsea"                # the shipped study's actuator.params
KEYS = {"phi_swing", "phi_stance", "transition_s", "rms_error_Nm", "chatter_Nm", "cost",
        "chatter_limit_Nm", "fixed", "sgn", "pareto"}


def _sections(path):
    """The study's actuator and smc sections (validated by the study's loader)."""
    study = load_study(path)
    return study.actuator, study.smc


def _small_config(tmp_path, **smc):
    raw = yaml.safe_load(STUDY.read_text())
    raw["smc"]["gait"]["file"] = str((STUDY.parent / raw["smc"]["gait"]["file"]).resolve())
    raw["smc"]["gait"]["held_out_file"] = None
    for key in ("identify", "report", "export"):     # the smc stage on the shipped set alone
        raw.pop(key)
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
    act, cfg = _sections(p)
    return p, cfg, design_smc(cfg, act.params)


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


def test_fixed_scan_holds_the_best_fixed_layer(small):
    # every fixed layer the search evaluated, sorted by Phi; the best one is among them
    d = small[2]
    sc = d.fixed_scan
    phi = np.asarray(sc["phi_rad_s"])
    assert np.all(np.diff(phi) > 0) and len(phi) >= small[1].optimizer.grid_phi
    i = int(np.argmin(np.abs(phi - d.fixed.phi)))
    assert phi[i] == pytest.approx(d.fixed.phi, rel=1e-12)
    for ph in ("swing", "stance"):
        assert sc[f"rms_error_{ph}_Nm"][i] == d.fixed.rms_error_Nm[ph]
        assert sc[f"chatter_{ph}_Nm"][i] == d.fixed.chatter_Nm[ph]


def test_reported_numbers_are_reproduced_by_a_fresh_simulation(small):
    _, cfg, d = small
    prep = prepare(cfg, PARAMS)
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
    act, cfg = _sections(STUDY)
    return cfg, design_smc(cfg, act.params, gait_file=gait_file)


def _check_limits(d: SmcDesign):
    """The parts of [JMD11] Table 2 in kind that this bench reproduces (see the
    ``rsea_design.smc.design`` docs for the parts it does not)."""
    f = d.fixed
    assert d.cost < f.cost
    for ph in ("swing", "stance"):
        assert d.chatter_Nm[ph] <= d.chatter_limit_Nm
        assert f.chatter_Nm[ph] <= d.chatter_limit_Nm
        # sgn chatters well above the limit: at least twice
        assert d.sgn.chatter_Nm[ph] >= 2 * d.chatter_limit_Nm
    # the optimizer's optimum within 1 % of the best cost of a dense grid it did not use
    assert d.cost <= 1.01 * d.dense_grid_best_cost


@pytest.mark.slow
def test_the_study_chooses_the_layers_it_chose_before_the_search_was_sped_up(both_walks):
    # issue 28 (VM for single trials, short chunks padded to the thread count, a repeated
    # candidate simulated once) changes no candidate's numbers: the tuning walk's optimum as
    # main 00336f1 computed it (whole SmcDesign JSON byte-identical when measured)
    _, a, _ = both_walks
    assert (a.phi_swing, a.phi_stance, a.transition_s) == (0.9043038394024115,
                                                           0.8456499442013656, 0.1325)
    # the costs to 1e-9 relative: the identified friction they rest on moves in its last bits
    # with the sparse solver's rounding (spsolve -> splu gave cost 0.017760277977631453)
    assert a.n_candidates == 594
    assert a.cost == pytest.approx(0.017760277977626512, rel=1e-9)
    assert a.dense_grid_best_cost == pytest.approx(0.02089809717576905, rel=1e-9)


@pytest.fixture(scope="module")
def both_walks():
    cfg, a = _study()
    _, b = _study(cfg.gait.held_out_file)
    return cfg, a, b


@pytest.mark.slow
def test_study_claims_on_the_tuning_walk(both_walks):
    _check_limits(both_walks[1])


@pytest.mark.slow
def test_study_limits_on_the_held_out_walk(both_walks):
    _check_limits(both_walks[2])


@pytest.mark.slow
def test_thin_layers_chatter_no_less_in_swing_than_in_stance(both_walks):
    """Why [JMD11]'s ordering does not appear here: at every fixed layer the swing phase
    chatters at least as much as stance (young walk, Phi 0.1 / 1 / 4 rad/s: 0.0121 / 0.0045 /
    0.0027 against 0.0103 / 0.0032 / 0.0019 N m), so the chattering limit binds in swing
    first; without Coulomb friction the two are equal at thin layers (0.0102 / 0.0102), i.e.
    the motor sticking in stance damps the sampled loop's limit cycle rather than making it
    hunt."""
    cfg = both_walks[0]
    prep = prepare(cfg, PARAMS)
    m = prep.metrics(np.array([[p, p, 0.1] for p in (0.1, 1.0, 4.0)]))
    assert np.all(m["chatter_Nm"]["swing"] >= m["chatter_Nm"]["stance"])


def _with_backlash(cfg, **rig):
    return cfg.model_copy(update={"rig": cfg.rig.model_copy(update=rig)})


@pytest.mark.slow
def test_with_gearhead_backlash_stance_chatters_more_and_the_jmd11_ordering_appears(both_walks):
    """The mechanism that [JMD11]'s ordering needs, shown with the optional backlash plant: a
    0.5 deg play (planetary gearheads: 0.5-1.5 deg) behind which an output shaft of 2e-4 kg m^2
    rattles while the desired torque is zero (65 % of stance in the Fig. 8 profile). Then stance
    chatters more than swing at every layer, and on the young walk the optimizer orders the
    layers as [JMD11]: measured Phi_SW 0.90 < Phi_ST 4.09 rad/s, swing -44.8 %, stance +0.1 %
    against the fixed 3.58 rad/s. Not robust (rsea_design.smc.design docs: 5 of 36 set-ups x
    walks meet every criterion), hence not the shipped study's rig."""
    cfg = _with_backlash(both_walks[0], backlash_rad=float(np.deg2rad(0.5)),
                         output_inertia_kg_m2=2e-4, gear_damping_ratio=0.1)
    prep = prepare(cfg, PARAMS)
    m = prep.metrics(np.array([[p, p, 0.1] for p in (0.1, 1.0, 4.0)]))
    assert np.all(m["chatter_Nm"]["stance"] > m["chatter_Nm"]["swing"])
    d = design_smc(cfg, prepared=prep)
    assert d.phi_swing < d.phi_stance
    assert 1 - d.rms_error_Nm["swing"] / d.fixed.rms_error_Nm["swing"] >= 0.20
    assert abs(d.rms_error_Nm["stance"] / d.fixed.rms_error_Nm["stance"] - 1) <= 0.10
    for ph in ("swing", "stance"):
        assert d.chatter_Nm[ph] <= d.chatter_limit_Nm


def _transfer(cfg, tuned, other_file):
    """Metrics of the tuned varying and fixed layers on the other walk."""
    prep = prepare(cfg, PARAMS, gait_file=other_file)
    var = evaluate_layers(prep, tuned.phi_swing, tuned.phi_stance, tuned.transition_s)
    fix = evaluate_layers(prep, tuned.fixed.phi, tuned.fixed.phi, tuned.transition_s)
    return var, fix


def _gain(d_or_var, fix, phase):
    if isinstance(d_or_var, SmcDesign):
        return 1 - d_or_var.rms_error_Nm[phase] / d_or_var.fixed.rms_error_Nm[phase]
    return 1 - d_or_var["rms_error_Nm"][phase] / fix["rms_error_Nm"][phase]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the young walk's layers (Phi_SW 0.90, Phi_ST 0.85 rad/s) "
                   "are too thin for the faster middle-aged walk (stride 0.89 s vs 1.13 s, its own "
                   "optimum 1.50 / 1.45 rad/s): there they chatter 0.0068 / 0.0062 N m, above the "
                   "0.005 N m limit")
def test_layers_tuned_on_the_young_walk_stay_within_the_limit_on_the_other(both_walks):
    cfg, young, _ = both_walks
    var, _ = _transfer(cfg, young, cfg.gait.held_out_file)
    for ph in ("swing", "stance"):
        assert var["chatter_Nm"][ph] <= young.chatter_limit_Nm


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="no swing gain to carry over: the tuned swing error is "
                   "0.8 % below the fixed layer's on the young walk and 0.1 % on the middle-aged "
                   "one (the issue asks for 20 %)")
def test_swing_gain_transfers_between_walks(both_walks):
    # the criterion literally: the swing gain of layers tuned on one walk, applied to
    # the other, is at least 15 % of the swing gain tuned on that walk itself
    cfg, young, middle = both_walks
    for tuned, own, other in ((young, middle, cfg.gait.held_out_file),
                              (middle, young, cfg.gait.file)):
        own_gain = _gain(own, None, "swing")
        assert own_gain >= 0.20
        var, fix = _transfer(cfg, tuned, other)
        assert _gain(var, fix, "swing") >= 0.15 * own_gain


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the chattering limit binds in swing first (see "
                   "test_thin_layers_chatter_no_less_in_swing_than_in_stance), so the optimum is "
                   "nearly a fixed layer: Phi_SW 0.90, Phi_ST 0.85 rad/s on the young walk "
                   "(swing error -0.8 %, stance -3.9 % against the fixed 0.90 rad/s), 1.50 / 1.45 "
                   "on the middle-aged one (-0.1 %, -3.4 %)")
def test_jmd11_ordering_swing_thinner(both_walks):
    # [JMD11] literally, on both walks: the swing layer thinner, swing error cut by >= 20 %,
    # stance error within +-10 % of the best fixed layer's
    for d in both_walks[1:]:
        assert d.phi_swing < d.phi_stance
        assert 1 - d.rms_error_Nm["swing"] / d.fixed.rms_error_Nm["swing"] >= 0.20
        assert abs(d.rms_error_Nm["stance"] / d.fixed.rms_error_Nm["stance"] - 1) <= 0.10


def test_figures_draw_from_the_result(small):
    from rsea_design.report import figures_smc

    d = small[2]
    for fn in (figures_smc.fig_walking_traces, figures_smc.fig_pareto,
               figures_smc.fig_layer_schedule, figures_smc.fig_table2, figures_smc.fig_phase_curves):
        fig = fn(d)
        assert fig.axes
        import matplotlib.pyplot as plt

        plt.close(fig)


def test_fictitious_gain_desired_torque_runs(tmp_path):
    # [TMECH12] desired torque through the same stage (small grids, short walk)
    p = _small_config(tmp_path, desired={"method": "fictitious_gain"})
    act, cfg = _sections(p)
    d = design_smc(cfg, act.params)
    assert d.desired_method == "fictitious_gain"
    assert np.ptp(d.trace["tau_d_Nm"]) > 0.1 and d.cost <= d.fixed.cost + 1e-15


def test_evaluate_section_reports_given_layers(tmp_path):
    p = _small_config(tmp_path)
    raw = yaml.safe_load(p.read_text())
    raw["smc"]["evaluate"] = {"phi_swing_rad_s": 0.5, "phi_stance_rad_s": 2.0, "transition_s": 0.1}
    p.write_text(yaml.safe_dump(raw))
    act, cfg = _sections(p)
    d = design_smc(cfg, act.params)
    assert SmcDesign.from_json(d.to_json()) == d
    prep = prepare(cfg, PARAMS)
    m = evaluate_layers(prep, 0.5, 2.0, 0.1)
    assert d.evaluated["cost"] == pytest.approx(m["cost"], rel=1e-12)
    assert d.evaluated["rms_error_Nm"] == pytest.approx(m["rms_error_Nm"], rel=1e-12)


def test_a_repeated_candidate_is_simulated_once(small):
    # the layer search records every candidate it is given, but simulates a repeated one
    # (the same three floats) once: a trial is deterministic
    from rsea_design.smc.design import _Search

    path = small[0]
    act, cfg = _sections(path)
    s = _Search(prepare(cfg, act.params))
    a = np.array([[0.5, 1.0, 0.1], [1.0, 1.0, 0.1]])
    j1 = s.eval(a)
    j2 = s.eval(np.vstack([a[1], a[0], a[1]]))
    assert s.n_simulated == 2 and len(s.layers) == 5
    assert list(j2) == [j1[1], j1[0], j1[1]]
    assert s.metrics[3] == s.metrics[0] and s.cost[2] == s.cost[4] == s.cost[1]


def test_a_fixed_layer_is_one_trial_whatever_its_transition(small):
    # the search simulates a fixed layer once for all transitions (the schedule moves phi by
    # (Phi_ST - Phi_SW) w = 0): the claim it rests on, every output bit, and the record
    from rsea_design.smc.design import _Search

    act, cfg = _sections(small[0])
    prep = prepare(cfg, act.params)
    y = prep.simulate(np.array([[0.7, 0.7, 0.02], [0.7, 0.7, 0.2], [0.7, 0.8, 0.2]]))
    np.testing.assert_array_equal(y[0], y[1])
    assert not np.array_equal(y[1], y[2])          # with unequal layers it does move them
    s = _Search(prep)
    j = s.eval(np.array([[0.7, 0.7, 0.02], [0.7, 0.7, 0.2]]))
    assert s.n_simulated == 1 and len(s.layers) == 2 and j[0] == j[1]
    assert list(s.layers[1]) == [0.7, 0.7, 0.2]


def test_design_without_a_parameter_set_is_refused(small):
    # no hidden default set: the caller names the actuator (the study: actuator.params)
    from rsea_design.errors import ConfigError

    with pytest.raises(ConfigError, match=r"design_smc: no parameter set; expected params"):
        design_smc(small[1])
