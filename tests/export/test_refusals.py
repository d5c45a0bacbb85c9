"""Every refusal of the export: clear error, exit 2 from the CLI, nothing written."""

from __future__ import annotations

import copy
import json

import pytest

from rsea_design.cli import main
from rsea_design.errors import ExportError, InputError
from rsea_design.export import export_results, load_design
from rsea_design.export import verify as verify_mod

from .conftest import plant_record, synthesis_results


def _write(tmp_path, results) -> str:
    p = tmp_path / "results.json"
    p.write_text(json.dumps(results))
    return str(p)


def _assert_nothing_written(out):
    assert not out.exists() or not any(out.iterdir()), list(out.iterdir())


def _syn(results):
    return results["stages"]["synthesis"]["result"]


def test_nan_in_q_is_refused(tmp_path):
    r = synthesis_results()
    _syn(r)["discrete"]["q_num"][0] = "nan"
    out = tmp_path / "fw"
    with pytest.raises(ExportError, match=r"non-finite numbers: q_num\[0\] = nan"):
        export_results(r, out / "rsea_gains.h", out / "rsea_controller.c")
    _assert_nothing_written(out)


def test_inf_gain_is_refused_by_the_cli(tmp_path, capsys):
    r = synthesis_results()
    _syn(r)["discrete"]["pid"]["KD_over_Ts"] = "inf"
    _syn(r)["discrete"]["pid"]["d_b"] = "inf"
    _syn(r)["pid"]["KD"] = "inf"
    path = _write(tmp_path, r)
    out = tmp_path / "fw"
    assert main(["export", path, "--header", str(out / "g.h")]) == 2
    assert "non-finite numbers: pid_kd_s = inf, pid_d_b = inf" in capsys.readouterr().err
    _assert_nothing_written(out)


def test_paper_pid_is_unstable_in_discrete_time_and_refused(tmp_path):
    # [TMECH12] K_P = 5, K_D = 0.251, K_I = 25.1 at 1 ms: the loop gain crosses over near
    # K_D N_S k / (N_W I_E) = 4.2e3 rad/s, above the Nyquist frequency (3.1e3 rad/s), so the
    # sampled loop has a pole outside the unit circle (|z| = 1.136 with the bench's filters)
    r = synthesis_results(kp=None)
    out = tmp_path / "fw"
    with pytest.raises(ExportError, match=r"discrete closed loop unstable at nominal.*\|z\| = 1\.1"
                                          r".*crosses over near .* = 4247 rad/s, above the "
                                          r"Nyquist frequency pi/T = 3142 rad/s"):
        export_results(r, out / "rsea_gains.h")
    _assert_nothing_written(out)


def test_worm_friction_range_of_the_study_is_checked(tmp_path):
    # the study's Monte Carlo range of mu ([TMECH12]: A falls as mu grows) is checked too
    r = _with_plant(synthesis_results(), 0.0, (0.02, 0.12))
    rep = export_results(r, tmp_path / "g.h")
    assert rep.check.mu_checked == (0.02, 0.12)
    assert rep.check.max_pole_modulus < 1.0
    # the paper's gains fail at every mu; the error names the first case that fails
    r = _with_plant(synthesis_results(kp=None), 0.0, (0.02, 0.12))
    with pytest.raises(ExportError, match=r"unstable at nominal plant \(worm mu = 0: the ideal worm"):
        export_results(r, tmp_path / "h.h")


def _with_plant(r, mu, mu_range):
    """A results dict with a study's plant stage (the identified worm friction and its range)."""
    r["stages"]["plant"] = plant_record(mu, mu_range)
    return r


def test_paper_pid_exports_on_the_identified_plant_with_the_ideal_worm_as_diagnostic(tmp_path):
    # the paper's K_P = 5 loop: |z| = 1.136 at A = N_W (mu = 0), but stable at the rig's
    # identified mu ~ 0.2 (A = 3.5 raises I_eff and lowers the loop gain k/(N_W A) term's
    # crossover); linearized firmware loop, |z| computed here, not hard-coded beyond < 1 / > 1
    r = _with_plant(synthesis_results(kp=None), 0.195, (0.195, 0.295))
    rep = export_results(r, tmp_path / "g.h", precision="double")
    chk = rep.check
    assert chk.plant_worm_mu == 0.195 and chk.mu_checked == (0.195, 0.295)
    assert chk.plant_max_pole_modulus < 1.0 and chk.max_pole_modulus < 1.0
    assert not chk.ideal_worm_stable and chk.ideal_worm_max_pole_modulus > 1.1
    # these results hold no discrete_check record: the idealized plant, said in a note first
    assert len(chk.notes) == 2
    assert "plant non-idealities (current-loop lag, transport delay, motor viscous friction) " \
        "were not recorded" in chk.notes[0]
    assert "with an ideal worm (mu = 0, A = N_W) this design is unstable at 1000 Hz: |z| = 1.13" \
        in chk.notes[1] and "mu = 0.195" in chk.notes[1]


def test_unstable_at_the_identified_plant_is_refused(tmp_path):
    # K_P = 10 by the paper's pole placement (K_D = 0.50): unstable even at mu = 0.2
    # (|z| ~ 1.07 > 1), so the rig's friction does not save it
    r = _with_plant(synthesis_results(kp=10.0), 0.2, (0.2, 0.3))
    out = tmp_path / "fw"
    with pytest.raises(ExportError, match=r"unstable at nominal plant \(worm mu = 0\.2, A = 3\.5"
                                          r".*\(identified: from"):
        export_results(r, out / "g.h")
    _assert_nothing_written(out)


def test_unstable_inside_the_range_is_refused(tmp_path):
    # stable at the identified mu, but the range reaches the ideal worm (mu = 0): refused there
    r = _with_plant(synthesis_results(kp=None), 0.2, (0.0, 0.3))
    out = tmp_path / "fw"
    with pytest.raises(ExportError, match=r"unstable at worm friction mu = 0 \(A = 10\.000\)"):
        export_results(r, out / "g.h")
    _assert_nothing_written(out)


def test_margin_below_requirement_is_refused(tmp_path, capsys):
    r = synthesis_results(margin_db=12.5)     # the study asks for 15 dB (config)
    path = _write(tmp_path, r)
    out = tmp_path / "fw"
    assert main(["export", path, "--header", str(out / "g.h")]) == 2
    err = capsys.readouterr().err
    assert "verified robust-stability margin 12.500 dB is below the required 15.000 dB" in err
    _assert_nothing_written(out)
    # a lower requirement, given explicitly, lets it through
    assert main(["export", path, "--header", str(out / "g.h"), "--min-margin-db", "12"]) == 0
    assert (out / "g.h").is_file()


def test_sos_that_drop_the_delay_are_refused():
    # what scipy.signal.tf2sos returns for a matched Q(z) = k (z + 1)/(z^2 + a1 z + a2):
    # [k, k, 0, a1, a2], i.e. z Q(z), a filter one sample early
    r = synthesis_results()
    disc = _syn(r)["discrete"]
    k = disc["q_num"][-1]
    disc["q_sos"] = [[k, k, 0.0, disc["q_den"][1], disc["q_den"][2]]]
    with pytest.raises(ExportError, match=r"q_sos: Q\(z\): the second-order sections do not multiply"):
        load_design(r)


@pytest.mark.parametrize("key,value,match", [
    # the bounds of export/bounds.py: (low, high] for the layers and lambda
    ("phi_swing", 0.0, r"phi_swing_rad_s: found 0, expected \(0, 10000\]"),
    ("phi_stance", -1.0, r"phi_stance_rad_s: found -1, expected \(0, 10000\]"),
    ("lambda_per_s", 0.0, r"smc_lambda_per_s: found 0, expected \(0, 10000\]"),
    # an SmcDesign of an older toolkit (the config offers only the law's shapes now)
    ("shape", "cosine", r"phi_shape: found 'cosine', expected one of smoothstep, linear"),
    ("K_rad_s2", 7000.0, r"sliding layer too thin for the sample time: K T / Phi = 2.33"),
])
def test_smc_refusals(tmp_path, smc_results, key, value, match):
    r = copy.deepcopy(smc_results)
    r["stages"]["smc"]["result"][key] = value
    out = tmp_path / "fw"
    with pytest.raises(ExportError, match=match):
        export_results(r, out / "rsea_gains.h", out / "rsea_controller.c")
    _assert_nothing_written(out)


def test_verify_above_tolerance_exits_2_and_writes_nothing(tmp_path, monkeypatch, capsys):
    # a tolerance no float arithmetic can meet: the float C step differs from Python by ~1e-6
    monkeypatch.setitem(verify_mod.TOLERANCE, "float", 1e-12)
    path = _write(tmp_path, synthesis_results())
    out = tmp_path / "fw"
    rc = main(["export", path, "--header", str(out / "g.h"), "--source", str(out / "c.c"),
               "--verify"])
    assert rc == 2
    cap = capsys.readouterr()
    assert "--verify: the C step differs from the Python reference" in cap.err
    assert "FAIL" in cap.out and "max |err|" in cap.out
    _assert_nothing_written(out)


def test_file_errors(tmp_path):
    with pytest.raises(InputError, match=r"no such file; expected a study results.json"):
        load_design(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InputError, match=r"bad.json: not JSON \(line 1, column 2"):
        load_design(bad)
    empty = tmp_path / "empty.json"
    empty.write_text(json.dumps({"study": "x"}))
    with pytest.raises(InputError, match=r"holds no design to export.*found top-level keys: study"):
        load_design(empty)
    empty.write_text(json.dumps({"format": "rsea-design-results/1", "stages": {}}))
    with pytest.raises(InputError, match=r"holds no design to export"):
        load_design(empty)
    r = synthesis_results()
    del _syn(r)["discrete"]["q_den"]
    with pytest.raises(InputError, match=r"stages.synthesis.result: not a TorqueController .*q_den"):
        load_design(r)
    with pytest.raises(ExportError, match=r"controller 'smc' asked for, but the file holds no SMC"):
        load_design(synthesis_results(), controller="smc")


def test_margin_at_the_requirement_within_solver_tolerance_passes(tmp_path):
    # the synthesis optimizes to the constraint: its verified margin is the requirement to
    # ~1e-8 dB (seen: 14.999999974671145 for 15 dB); 1e-3 dB below still passes, 2e-3 does not
    from rsea_design.export.checks import MARGIN_TOL_DB

    assert MARGIN_TOL_DB == 1e-3
    export_results(synthesis_results(margin_db=14.999999974671145), tmp_path / "a.h")
    with pytest.raises(ExportError, match=r"margin 14.998 dB is below the required 15.000 dB"):
        export_results(synthesis_results(margin_db=14.998), tmp_path / "b.h")
