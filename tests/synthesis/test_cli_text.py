"""`rsea-design synthesize` text output without --frf: no 'inf dB' pointwise margin."""

from __future__ import annotations

import json

from rsea_design.cli import main


def test_paper_q_without_frfs_says_no_frfs(tmp_path, capsys):
    # W(s) = 0.05 (s/10 + 1)/(s/1000 + 1): -26 dB at DC rising to 0 dB; only the format matters
    w = tmp_path / "W.json"
    w.write_text(json.dumps({"num": [0.005, 0.05], "den": [0.001, 1.0]}), encoding="utf-8")
    assert main(["synthesize", "--uncertainty", str(w), "--paper-q"]) == 0
    out = capsys.readouterr().out
    assert "FRFs pointwise: no FRFs given" in out
    assert "inf dB" not in out


def test_sampled_loop_stable_for_no_mu_is_said_so(tmp_path, capsys):
    # K_D = 0.5 s at 1 ms: the derivative crossover K_D N_S k/(N_W I_E) ~ 8460 rad/s (README,
    # export) is far above pi/T = 3142 rad/s: unstable for every mu of the plant's range
    # (kong2012_crsea's worm_friction_mu = 0, up by 0.1: analysis.plant.DEFAULT_MU_SPAN)
    w = tmp_path / "W.json"
    w.write_text(json.dumps({"num": [0.005, 0.05], "den": [0.001, 1.0]}), encoding="utf-8")
    assert main(["synthesize", "--uncertainty", str(w), "--paper-q", "--ts", "0.001", "--kd", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "(UNSTABLE); stable for no mu of [0, 0.1]" in out
    assert "nan" not in out


def test_frf_of_another_transfer_is_refused(tmp_path, capsys):
    # an open-loop tau_m -> theta_m log is not the closed torque loop G_RO = tau_o/tau_d whose
    # |G - 1| the pointwise check bounds: refused, naming the transfer found
    import numpy as np

    from rsea_design.io import Log, write_log

    rng = np.random.default_rng(0)
    t = np.arange(2000) * 1e-3
    tau = rng.standard_normal(t.size)
    log = write_log(tmp_path / "ol.csv", Log({"t": t, "tau_m": tau,
                                              "theta_m": np.cumsum(np.cumsum(tau)) * 1e-6}, {}, ""))
    w = tmp_path / "W.json"
    w.write_text(json.dumps({"num": [0.005, 0.05], "den": [0.001, 1.0]}), encoding="utf-8")
    assert main(["synthesize", "--uncertainty", str(w), "--paper-q", "--frf", str(log)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "an FRF of tau_m -> theta_m; expected the closed torque loop tau_d -> tau_o" in err


def test_warnings_are_one_clean_line_each_on_stderr(tmp_path, capsys, monkeypatch):
    # a QBoundWarning (raised by the synthesis and also kept in the result's diagnostics) and a
    # second diagnostic: each printed once as 'warning: ...', no Python warning format
    import dataclasses

    import rsea_design.study.stages as stages
    import rsea_design.synthesis.qfilter as qf
    from rsea_design.synthesis.qsolve import QBoundWarning
    from rsea_design.diagnostics import warn

    real = qf.design_torque_controller
    bound = "order 2: bound(s) active at the optimum: the peak cap on |Q| is active"

    def warning_design(*args, **kwargs):
        warn(bound, QBoundWarning)            # as the library warns (diagnostics.warn)
        ctl = real(*args, **kwargs)
        return dataclasses.replace(ctl, diagnostics=(bound, "another\ndiagnostic"))

    # the command runs the study's synthesis stage, which designs through this name
    monkeypatch.setattr(stages, "design_torque_controller", warning_design)
    w = tmp_path / "W.json"
    w.write_text(json.dumps({"num": [0.005, 0.05], "den": [0.001, 1.0]}), encoding="utf-8")
    for extra in ([], ["--json"]):
        assert main(["synthesize", "--uncertainty", str(w), "--paper-q", *extra]) == 0
        err = capsys.readouterr().err
        # then the drive's assumed values and the margins short of their targets (issue 22),
        # each one line too
        lines = err.splitlines()
        assert lines[:2] == [f"warning: {bound}", "warning: another diagnostic"], err
        assert all(line.startswith("warning: ") for line in lines) and len(set(lines)) == len(lines)
        assert any("drive of 'kong2012_crsea': assumed" in line for line in lines[2:])
