"""Control laws, gain bound, layer schedule and the compiled loop (short walks)."""

from pathlib import Path

import numpy as np
import pytest

from rsea_design.smc import control
from rsea_design.smc.config import SmcConfig
from rsea_design.smc.design import prepare
from rsea_design.smc.metrics import highpass
from rsea_design.jit import available as jit_available
from rsea_design.smc.simulate import LoopSetup, TrialRunner

ROOT = Path(__file__).resolve().parents[2]
YOUNG = str(ROOT / "data/real/gait/gaitprint/healthy_young.csv")
MODEL = (1.509, 0.9572, 0.1414, 0.02, 5.0)   # bae2011_rsea


def test_gain_bound_closed_forms():
    one = np.ones(1)
    z = np.zeros(1)
    # only a1 uncertain by +-0.3 N m: F = 0.3/I, beta = 1 -> K = F + eta (Slotine & Li 7.1.3)
    lo, hi = np.array(MODEL), np.array(MODEL)
    lo[0], hi[0] = MODEL[0] - 0.3, MODEL[0] + 0.3
    K = control.gain_bound(z, one, z, z, z, 50.0, 10.0, MODEL, lo, hi)
    assert K[0] == pytest.approx(0.3 / 0.02 + 10.0, rel=1e-12)
    # only the inertia uncertain, I in [I/1.2, 1.2 I]: b_max/b_min = 1.44, beta = 1.2;
    # f = g/I - dd + lam de with g = k(th_h - th_m) - tau_res; F = max |g/I' - g/I|
    lo, hi = np.array(MODEL), np.array(MODEL)
    lo[3], hi[3] = 0.02 / 1.2, 0.02 * 1.2
    K = control.gain_bound(z, one, z, z, z, 50.0, 10.0, MODEL, lo, hi)
    g = -(1.509 + 0.9572 + 0.1414)
    F = abs(g / lo[3] - g / 0.02)
    assert K[0] == pytest.approx(1.2 * (F + 10.0) + 0.2 * abs(g / 0.02), rel=1e-12)


def test_layer_schedule_moves_smoothly_between_phases():
    # the law's ramp state: after a swing -> stance change Phi moves from Phi_SW to Phi_ST over
    # the transition time (0.1 s = 100 samples), monotone, with the smoothstep's peak slope
    # 1.5 (Phi_ST - Phi_SW) / 100 per sample (closed form of d/dr r^2 (3 - 2 r) at r = 1/2)
    from rsea_design.controller import smc_law

    f = smc_law.law_function()
    p = smc_law.parameters(sample_time_s=1e-3, phi_swing_rad_s=0.5, phi_stance_rad_s=2.0,
                           phi_transition_s=0.1, shape="smoothstep", lambda_per_s=50.0,
                           gain_rad_s2=100.0, model=MODEL, inertia_hat_kg_m2=0.02,
                           speed_filter_a=0.7, accel_filter_a=0.9, sign_width_rad_s=0.3,
                           grf_threshold_N=32.5, torque_limit_Nm=15.0)
    x = list(smc_law.INITIAL_STATE)
    phi = []
    for i in range(300):
        contact = 0 if i < 50 else 1
        x, _, _, ph = f(x, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, contact], p)
        phi.append(float(ph))
    phi = np.array(phi)
    assert np.all(phi[:50] == 0.5) and phi[50] == 0.5 and phi[150] == 2.0 and phi[-1] == 2.0
    assert np.all(np.diff(phi) >= -1e-15)               # monotone
    assert np.max(np.diff(phi)) == pytest.approx(1.5 * 1.5 / 100, rel=1e-3)
    with pytest.raises(ValueError, match="unknown transition shape 'step'"):
        smc_law.transition_shape(0.5, "step")
    # the same phases from the ground force (contact -1): stance above the threshold
    x = list(smc_law.INITIAL_STATE)
    x, _, _, ph = f(x, [0.0] * 5 + [10.0, -1], p)
    assert float(ph) == 0.5 and float(x[7]) == 0.0
    x, _, _, ph = f(x, [0.0] * 5 + [40.0, -1], p)
    assert float(ph) == 0.5 and float(x[7]) == 1.0 and float(x[8]) == 0.01


def _prep(duration=4.0, **rig):
    d = {"gait": {"file": YOUNG, "duration_s": duration, "skip_s": 1.0},
         "rig": {"plant_scale": {"inertia": 1.15}, **rig}}
    return prepare(SmcConfig.model_validate(d), "bae2011_rsea")   # MODEL's set


def test_boundary_layer_is_attractive_under_the_bound():
    # ideal sensors, no delay or lag, plant at a corner of the uncertainty box (inertia +15 %
    # within +-20 %): with K from the bound, S enters the layer and stays near it
    # (Slotine & Li 7.2: the layer is invariant up to the sampling effect)
    prep = _prep(angle_noise_std_rad=0.0, delay_samples=0, current_lag_s=0.0,
                 encoder_counts_per_rev=2.0 ** 24, output_encoder_counts_per_rev=2.0 ** 24)
    phi = 2.0
    y = prep.simulate(np.array([[phi, phi, 0.1]]))[0]
    s = y[3][prep.valid]
    assert np.max(np.abs(s)) < 1.5 * phi
    # the sign law keeps S closer to zero, within the discrete switching band of a few
    # K T (K [rad/s^2] times the sample time: the change of S in one sample)
    ys = prep.simulate(np.array([[phi, phi, 0.1]]), law="sgn")[0]
    s_sgn = ys[3][prep.valid]
    assert np.sqrt(np.mean(s_sgn ** 2)) < np.sqrt(np.mean(s ** 2))
    assert np.max(np.abs(s_sgn)) < 3 * prep.gain * prep.setup.sample_time_s


def test_chattering_appears_with_sgn_and_thin_layers():
    prep = _prep()
    m = prep.metrics(np.array([[0.1, 0.1, 0.1], [3.0, 3.0, 0.1]]))
    ms = prep.metrics(np.array([[1.0, 1.0, 0.1]]), law="sgn")
    for ph in ("swing", "stance"):
        # thin layer and sgn chatter at least twice as much as a thick layer (output torque
        # above 20 Hz), and the motor command at least three times as much
        assert m["chatter_Nm"][ph][0] > 2 * m["chatter_Nm"][ph][1]
        assert ms["chatter_Nm"][ph][0] > 2 * m["chatter_Nm"][ph][1]
        assert ms["input_chatter_Nm"][ph][0] > 3 * m["input_chatter_Nm"][ph][1]
        # and the thick layer pays in tracking error
        assert m["rms_error_Nm"][ph][1] > m["rms_error_Nm"][ph][0]


def test_feedback_linearization_tracks_with_exact_model():
    prep = _prep(plant_scale={}, angle_noise_std_rad=0.0, delay_samples=0, current_lag_s=0.0,
                 encoder_counts_per_rev=2.0 ** 24, output_encoder_counts_per_rev=2.0 ** 24)
    m = prep.metrics(np.array([[1.0, 1.0, 0.1]]), law="fl")
    # exact model, ideal sensors: what is left is the lag of the estimated derivatives,
    # sampling and stick-slip; under 10 % of the RMS desired torque ([TMECH12] reached
    # 5.5 % on walking with its own controller)
    rms_d = np.sqrt(np.mean(prep.tau_d[prep.valid] ** 2))
    assert m["rms_error_total_Nm"][0] < 0.1 * rms_d


def test_jit_and_vm_agree():
    prep = _prep(duration=3.0)
    vm = TrialRunner(prep.setup, prep.inputs, prep.x0, "sat", threads=1, jit=False)
    jt = TrialRunner(prep.setup, prep.inputs, prep.x0, "sat", threads=2, jit=True)
    layers = np.array([[0.3, 1.0, 0.05], [1.0, 0.5, 0.15]])
    np.testing.assert_allclose(jt.run(layers), vm.run(layers), rtol=0, atol=1e-9)


def test_compile_flags_change_no_bit():
    # JIT_FLAGS (-O2 and jit.EXACT_FLAGS) only let gcc inline CasADi's helpers and forbid
    # FMA contraction: the compiled trial's outputs are the CasADi VM's (which evaluates the
    # same operations in order) to the last bit, on rigs with every block active (delay 2,
    # static friction above Coulomb; gearhead backlash), serial and in the threaded map
    from rsea_design.smc.simulate import JIT_FLAGS

    if not jit_available():
        pytest.skip("no C compiler for CasADi's JIT: nothing is compiled")
    layers = np.array([[0.3, 1.0, 0.05], [1.0, 0.5, 0.15]])
    for law, rig in (("sat", {"delay_samples": 2, "static_friction_ratio": 1.3}),
                     ("sgn", {"backlash_rad": 0.0088, "output_inertia_kg_m2": 2e-4})):
        prep = _prep(duration=3.0, **rig)
        vm = TrialRunner(prep.setup, prep.inputs, prep.x0, law, threads=1, jit=False)
        jt = TrialRunner(prep.setup, prep.inputs, prep.x0, law, threads=2, chunk=2,
                         flags=JIT_FLAGS)
        assert jt.jit
        np.testing.assert_array_equal(jt.run(layers), vm.run(layers))
        np.testing.assert_array_equal(jt.run(layers[1]), vm.run(layers[1]))


def test_a_trial_is_built_once_per_setup_law_and_length():
    # trial_function's cache: a second runner of the same loop reuses the Function; a change
    # of set-up, law or walk length builds another (and gives other numbers)
    import dataclasses

    prep = _prep(duration=3.0)
    layer = np.array([[0.4, 1.5, 0.08]])

    def runner(setup=prep.setup, law="sat", n=None, **kw):
        return TrialRunner(setup, prep.inputs[:, :n], prep.x0, law, jit=False, **kw)

    a = runner()
    assert runner(threads=1, chunk=4).trial is a.trial
    other = (runner(law="sgn"), runner(n=-1),
             runner(dataclasses.replace(prep.setup, lam_per_s=40.0)))
    assert all(r.trial is not a.trial for r in other)
    ya = a.run(layer)[0]
    assert not np.array_equal(other[0].run(layer)[0], ya)
    assert other[1].run(layer)[0].shape[1] == ya.shape[1] - 1
    assert not np.array_equal(other[2].run(layer)[0], ya)


def test_highpass_definition():
    # 1 Hz sine passes as ~0; 100 Hz ripple of amplitude 0.1 keeps its RMS 0.1/sqrt(2)
    t = np.arange(0, 4, 1e-3)
    y = highpass(np.sin(2 * np.pi * t) + 0.1 * np.sin(2 * np.pi * 100 * t), 20.0, 1e-3)
    assert np.sqrt(np.mean(y[1000:-1000] ** 2)) == pytest.approx(0.1 / np.sqrt(2), rel=1e-3)


def test_loopsetup_rejects_unknown_law():
    setup = LoopSetup(model=MODEL, plant=MODEL, lam_per_s=50, gain_rad_s2=100,
                      inertia_hat_kg_m2=0.02)
    with pytest.raises(ValueError, match="unknown control law 'pid'"):
        TrialRunner(setup, np.zeros((8, 10)), np.zeros(15), "pid")


@pytest.mark.parametrize("law,rig", [
    ("sat", {}),
    ("sgn", {}),
    ("sat", {"plant_substeps": 4, "delay_samples": 2, "static_friction_ratio": 1.3,
             "plant_scale": {"inertia": 0.9, "a2": 1.2, "k": 1.05}}),
])
def test_compiled_trial_equals_the_independent_oracle(law, rig):
    # the compiled trial (the law's Function composed with the sensor and plant blocks) and
    # the plain-Python oracle of tests/smc/oracle.py, on the default rig: angle noise 2e-4 rad
    # then 4096-count encoders, one sample of delay, a plant unlike the model (inertia +15 %;
    # or -10 %, Coulomb +20 %, k +5 %, static friction 30 % above Coulomb); same numbers to
    # rounding (1e-8: a rounding difference that moved an encoder count would show as 1.5e-3)
    from .oracle import loop_trial

    prep = _prep(duration=3.0, **rig)
    assert prep.setup.plant != prep.setup.model and np.ptp(prep.inputs[6]) > 1e-3
    layer = (0.4, 1.5, 0.08)
    y = prep.simulate(np.array([layer]), law=law)[0]
    yp = loop_trial(prep.setup, prep.inputs, prep.x0, layer, law)
    assert np.ptp(y[1]) > 1.0
    np.testing.assert_allclose(y, yp, rtol=0, atol=1e-8)


def test_compiled_trial_equals_the_independent_oracle_with_backlash():
    from .oracle import loop_trial

    prep = _prep(duration=3.0, backlash_rad=0.0088, output_inertia_kg_m2=2e-4)
    layer = (0.4, 1.5, 0.08)
    y = prep.simulate(np.array([layer]))[0]
    yp = loop_trial(prep.setup, prep.inputs, prep.x0, layer)
    assert np.ptp(y[0]) > 1.0
    np.testing.assert_allclose(y, yp, rtol=0, atol=1e-8)


def test_backlash_output_shaft_rings_on_the_spring_inside_the_play():
    # motor side held by friction, output shaft released 2 mrad off centre inside a 10 mrad
    # play: it oscillates on the spring alone, period 2 pi sqrt(J_O / k) (closed form), 1e-3
    from rsea_design.models.rsea import backlash_step

    k, j_o, h = 5.0, 5e-4, 1e-5
    p = [0.0, 50.0, 0.0, 0.02, k]                    # a2 = 50 N m: the motor never moves
    x = np.array([0.0, 0.0, 0.002, 0.0])
    th_o = []
    for _ in range(int(0.3 / h)):
        x = backlash_step(x, 0.0, 0.0, p, h, 0.01, j_o, 2000.0, 0.2)
        th_o.append(x[2])
    th_o = np.array(th_o)
    up = np.flatnonzero((th_o[:-1] < 0) & (th_o[1:] >= 0)) * h
    assert x[0] == 0.0 and np.max(np.abs(th_o)) <= 0.002 * (1 + 1e-3)   # never reaches the mesh
    assert np.mean(np.diff(up)) == pytest.approx(2 * np.pi * np.sqrt(j_o / k), rel=1e-3)


def test_backlash_plant_tends_to_the_rigid_one():
    # with a play of 1 urad, a stiff mesh and an output shaft of 1 % of I_M, the spring torque
    # under a 1 Hz motor torque follows the rigid plant's (stick_slip_step) within 1 % of its range
    from rsea_design.models.rsea import backlash_step, step_function

    p, h = list(MODEL), 2e-5
    rigid = step_function(h)
    xr, xb = np.zeros(2), np.zeros(4)
    tr, tb = [], []
    for i in range(int(1.0 / h)):
        u = 4.0 * np.sin(2 * np.pi * i * h)
        xr = np.asarray(rigid(xr, u, 0.0, p)).ravel()
        xb = backlash_step(xb, u, 0.0, p, h, 1e-6, 2e-4, 5e4, 0.5)
        tr.append(p[4] * xr[0])
        tb.append(p[4] * xb[2])
    tr, tb = np.array(tr), np.array(tb)
    assert np.ptp(tr) > 1.0
    assert np.max(np.abs(tb - tr)) <= 0.01 * np.ptp(tr)


def test_backlash_with_too_stiff_a_mesh_is_a_config_error():
    # checked when the config is read (a^2 + 4 zeta a < 2 with a = sqrt(k_c / J_O) h), and by
    # LoopSetup itself for direct API use
    from rsea_design.errors import ConfigError
    from rsea_design.study.schema import validate_study

    raw = {"smc": {"gait": {"file": YOUNG},
                   "rig": {"backlash_rad": 0.01, "output_inertia_kg_m2": 1e-6}}}
    with pytest.raises(ConfigError, match=r"smc\.rig: gear mesh .* too stiff .* raise plant_substeps"):
        validate_study(raw, "cfg.yaml")
    raw["smc"]["rig"] = {"backlash_rad": 0.01, "static_friction_ratio": 1.4}
    with pytest.raises(ConfigError, match=r"smc\.rig: static_friction_ratio: found 1\.4 with "
                                          r"backlash_rad = 0\.01; expected 1"):
        validate_study(raw, "cfg.yaml")
    with pytest.raises(ValueError, match=r"gear mesh .* a\^2 \+ 4 zeta a = .* expected < 2"):
        LoopSetup(model=MODEL, plant=MODEL, lam_per_s=50, gain_rad_s2=100, inertia_hat_kg_m2=0.02,
                  backlash_rad=0.01, output_inertia_kg_m2=2e-4, gear_damping_ratio=5.0)


def test_single_trials_compile_nothing_and_uneven_batches_keep_every_bit(tmp_path, monkeypatch):
    # issue 28: a runner asked for one candidate runs it on the CasADi VM (the compiled
    # trial's bits, test_compile_flags_change_no_bit) and compiles only for a batch, or loads
    # the compiled library when the JIT's cache has it; batches split into uneven blocks over
    # two threads give each candidate the same bits
    from rsea_design.smc.simulate import JIT_FLAGS, clear_trials, has_trial

    if not jit_available():
        pytest.skip("no C compiler for CasADi's JIT: nothing is compiled")
    monkeypatch.setenv("RSEA_DESIGN_JIT_CACHE", str(tmp_path))        # an empty cache
    prep = _prep(duration=3.0)
    clear_trials()
    r = TrialRunner(prep.setup, prep.inputs, prep.x0, "sat", threads=2, chunk=4)
    layers = np.array([[0.3, 1.0, 0.05], [1.0, 0.5, 0.15], [0.6, 0.6, 0.1], [2.0, 0.4, 0.02],
                       [0.2, 3.0, 0.2]])
    one = [r.run(layers[i])[0] for i in range(len(layers))]
    assert not has_trial(prep.setup, "sat", r.n_samples, JIT_FLAGS)   # nothing compiled yet
    for n in (2, 3, 5):                                   # blocks of 2, 3, 3 + 2
        y = r.run(layers[:n])
        assert has_trial(prep.setup, "sat", r.n_samples, JIT_FLAGS)
        for i in range(n):
            np.testing.assert_array_equal(y[i], one[i])
    np.testing.assert_array_equal(r.run(layers[4])[0], one[4])     # now the compiled trial
    clear_trials()                  # another process: one candidate loads the cached library
    np.testing.assert_array_equal(r.run(layers[3])[0], one[3])
    assert has_trial(prep.setup, "sat", r.n_samples, JIT_FLAGS)
    # the metrics reduced block by block on the threads are those of the whole batch's outputs
    # (no block of one: numpy sums a single row's masked samples in another order)
    for n in (3, 5):
        got, whole = prep.metrics(layers[:n]), prep.metrics_of(np.stack(one[:n]))
        for key, v in whole.items():
            for a, b in ((got[key][p], v[p]) for p in v) if isinstance(v, dict) else [(got[key], v)]:
                np.testing.assert_array_equal(a, b)
