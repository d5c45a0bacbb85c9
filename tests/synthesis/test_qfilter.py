"""Q(s) synthesis under the small-gain margin: verification, bench FRFs, infeasibility."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rsea_design.errors import ConfigError, SynthesisError
from rsea_design.synthesis.qfilter import TorqueController, design_torque_controller, verify_q
from rsea_design.synthesis.qproblem import bandwidth_3db
from rsea_design.synthesis.qsolve import synthesize_q

PAPER_Q = ([2500.0], [1.0, 70.5, 2500.0])


def test_paper_q_on_bench_frfs(bench_frfs):
    # the paper's Q on the bench's FRFs: at least its 15 dB (on the ideal-worm bench 31.5 dB, far
    # above the paper's 15-18 dB: tests/bench/test_experiments.py records that as not reproduced)
    # and a -3 dB bandwidth of 50 rad/s (closed form: 2500/(s^2+70.5s+2500) has -3 dB at 50.15 rad/s)
    v = verify_q(*PAPER_Q, frfs=bench_frfs)
    assert v.margin_frf_db >= 15.0
    assert v.q_bandwidth_rad_s == pytest.approx(50.0, abs=0.5)
    # independent numpy: min over all points of -20 log10(|G_i - 1| |Q|)
    w = np.concatenate([np.asarray(f.w_rad_s) for f in bench_frfs])
    m = np.concatenate([np.abs(np.asarray(f.response) - 1) for f in bench_frfs])
    q = np.abs(2500 / ((1j * w) ** 2 + 70.5j * w + 2500))
    assert v.margin_frf_db == pytest.approx(float(np.min(-20 * np.log10(m * q))), abs=1e-9)


def test_optimized_q_wider_than_paper_on_bench(bench_frfs):
    # done-when: at exactly 15 dB (pointwise on the measured FRFs) wider than the paper's Q at
    # every order, >= 10 % wider at order 3 or 4
    paper_bw = bandwidth_3db(*PAPER_Q)
    bws = {}
    for order in (2, 3, 4):
        c = design_torque_controller(None, bench_frfs, order=order, margin_db=15.0, constrain="frf")
        assert c.margin_db == pytest.approx(15.0, abs=0.01)          # the constraint is active
        assert c.verification.margin_frf_db >= 15.0 - 1e-4           # and met pointwise
        # the peak cap holds to the exchange rounds' stopping rule, a relative excess of 1e-4 in
        # |Q| on the 10x verification grid (qfilter: 20 log10(1 + 1e-4) = 8.7e-4 dB; the
        # nominal bench's order-4 Q is 1.4e-4 dB over)
        assert c.verification.q_peak_db <= 1.0 + 20 * np.log10(1 + 1e-4)
        bws[order] = c.q_bandwidth_rad_s
        assert c.q_bandwidth_rad_s > paper_bw
    assert max(bws[3], bws[4]) >= 1.10 * paper_bw


def test_weight_design_meets_margin_on_dense_grid(synth_weight, synth_frfs):
    # the design is verified on a grid 10x denser than it was optimized on (exchange rounds)
    for order in (2, 3):
        d = synthesize_q(synth_weight, None, order=order, margin_db=15.0)
        v = verify_q(d.num, d.den, synth_weight, synth_frfs, density=10)
        assert v.margin_w_db >= 15.0 - 1e-3
        # W overbounds the measured uncertainty, so the pointwise margin is at least as large
        assert v.margin_frf_db >= v.margin_w_db - 1e-9
        # unit DC gain, strictly proper, stable
        assert d.num[-1] / d.den[-1] == pytest.approx(1.0, rel=1e-12)
        assert len(d.num) < len(d.den)
        assert np.all(np.real(np.roots(d.den)) < 0)



def test_larger_margin_narrower_q(bench_frfs):
    d20 = synthesize_q(None, bench_frfs, order=2, margin_db=20.0)
    d15 = synthesize_q(None, bench_frfs, order=2, margin_db=15.0)
    assert bandwidth_3db(d20.num, d20.den) < bandwidth_3db(d15.num, d15.den)
    assert verify_q(d20.num, d20.den, frfs=bench_frfs).margin_frf_db >= 20.0 - 1e-4


def test_band_objective_keeps_q_near_one_in_band(synth_weight):
    d = synthesize_q(synth_weight, None, order=2, objective="band", margin_db=15.0)
    w = np.logspace(-1, np.log10(30), 50)
    s = 1j * w
    q = np.polyval(d.num, s) / np.polyval(d.den, s)
    qp = 2500 / (s**2 + 70.5 * s + 2500)
    v = verify_q(d.num, d.den, synth_weight)
    assert v.margin_w_db >= 15 - 1e-3
    # the objective is what it says (mean |1 - Q|^2 over 0.1..30 rad/s, 120 log points) and
    # lower than the paper Q's on the same band
    assert d.stats.objective == pytest.approx(np.mean(np.abs(1 - q) ** 2), rel=0.05)
    assert d.stats.objective < np.mean(np.abs(1 - qp) ** 2)


def test_band_objective_on_bench(bench_frfs):
    w = np.logspace(-1, np.log10(30), 120)
    s = 1j * w
    qp = 2500 / (s**2 + 70.5 * s + 2500)
    for order in (2, 3):
        d = synthesize_q(None, bench_frfs, order=order, objective="band")
        q = np.polyval(d.num, s) / np.polyval(d.den, s)
        assert verify_q(d.num, d.den, frfs=bench_frfs).margin_frf_db >= 15 - 1e-4
        assert np.mean(np.abs(1 - q) ** 2) < np.mean(np.abs(1 - qp) ** 2)


def test_infeasible_margin_says_where_and_best_margin():
    # |W(0)| = 0.316 (-10 dB) with a 15 dB margin: no unit-DC-gain Q can do it; best = 10 dB
    w_bad = ([0.01, 0.316 * 100], [1.0, 100.0])
    with pytest.raises(SynthesisError, match=r"-10\.01 dB at 0 rad/s.*best margin any unit-DC-gain "
                                             r"Q can reach is 10\.01 dB"):
        synthesize_q(w_bad, None, order=2, margin_db=15.0)
    # the same from measured data: uncertainty -6 dB at the lowest frequency
    from rsea_design.io import Frf

    w = np.array([1.0, 10.0, 100.0])
    f = Frf(w, np.full(3, 1.5 + 0j), source="flat.csv")
    with pytest.raises(SynthesisError, match=r"lowest measured frequency 1 rad/s.*6\.02 dB"):
        synthesize_q(None, [f], order=2, margin_db=15.0)


def test_bad_inputs():
    w = ([0.005, 0.0], [0.002, 1.0])
    with pytest.raises(ConfigError, match="Q order: found 5"):
        synthesize_q(w, order=5)
    with pytest.raises(ConfigError, match="margin_db: found nan"):
        synthesize_q(w, margin_db=float("nan"))
    with pytest.raises(ConfigError, match="did you mean 'bandwidth'"):
        synthesize_q(w, objective="bandwith")
    with pytest.raises(ConfigError, match="give an uncertainty weight"):
        synthesize_q(None, None)
    with pytest.raises(ConfigError, match="must be stable"):
        synthesize_q(([1.0], [1.0, -1.0]))
    with pytest.raises(ConfigError, match="expected keys 'num' and 'den'"):
        synthesize_q({"nm": [1.0]})
    with pytest.raises(ConfigError, match="constrain='frf' needs measured FRFs"):
        design_torque_controller(w, None, constrain="frf")


def test_torque_controller_json_round_trip_and_cli_keys(synth_weight):
    c = design_torque_controller(synth_weight, None, order=2)
    assert TorqueController.from_json(c.to_json()) == c
    d = c.cli_dict()
    assert set(d) >= {"Q", "pid", "margin_db", "margin_at_rad_s", "q_bandwidth_rad_s",
                      "closed_loop_bandwidth_rad_s", "discrete"}
    assert set(d["Q"]) == {"num", "den"} and set(d["pid"]) == {"KP", "KI", "KD"}
    assert {"ts", "method", "Q_num", "Q_den"} <= set(d["discrete"])
    json.dumps(d, allow_nan=False)
    assert d["margin_frf_db"] is None      # no FRFs given: not a number, not inf


def test_cli_synthesize(tmp_path, capsys, synth_weight):
    from rsea_design.cli import main

    wfile = tmp_path / "W.json"
    wfile.write_text(json.dumps({"num": synth_weight[0], "den": synth_weight[1], "order": 1,
                                 "max_violation_db": 0.0, "mean_excess_db": 1.0,
                                 "max_excess_db": 2.0, "w": [1.0], "envelope": [0.01]}))
    assert main(["synthesize", "--uncertainty", str(wfile), "--paper-q", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["pid"]["KD"] == pytest.approx(0.250833, abs=1e-6)
    assert out["Q"]["den"] == [1.0, 70.5, 2500.0]
    # --ts defaults to the parameter set's (its drive's) sample time: the bench rig's
    from rsea_design.bench import default_rig

    assert out["discrete"]["method"] == "matched" and out["discrete"]["ts"] == default_rig("crsea").sample_time_s
    assert main(["synthesize", "--uncertainty", str(wfile), "--order", "3", "--pid-poles", "12,8",
                 "--kp", "4", "--ts", "0.0005", "--method", "tustin", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["margin_db"] == pytest.approx(15.0, abs=0.01) and len(out["Q"]["den"]) == 4
    assert out["discrete"]["ts"] == 0.0005
    # the plant of the study's plant stage without an inertia log: the parameter set's
    # worm_friction_mu (kong2012_crsea: 0, the ideal worm), as export checks it
    assert out["discrete_closed_loop"]["nominal_mu"] == 0.0
    # the optimized PID path: on the 4 kHz ideal worm it holds K_D at the sampled loop's floor
    # (stability only: with c_I = 1 there no PID reaches the default margin targets, issue 22;
    # --inertia-compensation optimize lowers c_I for them)
    assert main(["synthesize", "--uncertainty", str(wfile), "--pid", "optimize", "--paper-q",
                 "--min-delay-margin", "0", "--min-gain-margin", "0", "--min-phase-margin", "0",
                 "--max-peak-sensitivity", "40", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["pid"]["KD"] > 0 and out["pid"]["KP"] >= 0
    assert out["discrete_closed_loop"]["nominal_stable"]
    # bad input: one line on stderr, exit 2
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    assert main(["synthesize", "--uncertainty", str(bad)]) == 2
    assert "missing key" in capsys.readouterr().err
