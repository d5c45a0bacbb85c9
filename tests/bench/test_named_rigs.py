"""Named rigs of `default_rig` and the closed forms of `benchmarks/search_crsea_rig.py`."""

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from rsea_design.analysis.discrete import discrete_loop
from rsea_design.bench import RIG_NAMES, default_rig
from rsea_design.errors import ConfigError
from rsea_design.params import load_params

ROOT = Path(__file__).resolve().parents[2]
PAPER_PID = (5.0, 25.1, 0.251)


def _search_module():
    spec = importlib.util.spec_from_file_location("search_crsea_rig", ROOT / "benchmarks" / "search_crsea_rig.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _max_pole(rig, mu, g=1.0):
    sys_ = discrete_loop(load_params("kong2012_crsea"), rig, tuple(g * x for x in PAPER_PID), mu=mu)
    return float(np.max(np.abs(np.linalg.eigvals(sys_.A))))


def test_crsea_nominal_is_the_shipped_crsea_rig():
    # issue 16: the nominal rig is the cRSEA default; the 1 kHz rig stays reproducible by name
    assert default_rig("crsea_nominal") == default_rig("crsea")
    assert default_rig("crsea_1khz") != default_rig("crsea")
    assert default_rig("crsea_1khz").sample_time_s == 1e-3 and default_rig("crsea_1khz").worm_mu_true == 0.2
    assert set(RIG_NAMES) >= {"rsea", "crsea", "crsea_1khz"}
    with pytest.raises(ConfigError, match="found .crsea_2khz., expected one of rsea, crsea, crsea_1khz, crsea_nominal"):
        default_rig("crsea_2khz")


def test_crsea_1khz_keeps_its_findings():
    # data/logs/README.md: at 1 kHz the paper's PID on the ideal worm (mu = 0, J = I_E) has a
    # linear sampled-loop pole at |z| = 1.18 (2 digits); the rig's true mu = 0.2 stabilizes it
    rig = default_rig("crsea_1khz")
    assert _max_pole(rig, 0.0) == pytest.approx(1.18, abs=0.01)
    assert _max_pole(rig, 0.2) < 1.0


def test_pole_bound_closed_form():
    # K_D N_S k T / (N_W J) with the paper's K_D = 0.251, N_S = 6, N_W = 10, J = I_E = 4.255e-4
    # and the assumed k = 12 N m/rad: 0.251 * 72 * 1e-3 / 4.255e-3 = 4.2472 at 1 ms
    mod = _search_module()
    p = load_params("kong2012_crsea")
    assert mod.pole_bound(p, 1e-3) == pytest.approx(0.251 * 72 * 1e-3 / 4.255e-3, rel=1e-12)
    # the bound of 1.6 asks for T below 0.377 ms (data/logs/README.md: "about 0.4 ms")
    t_max = 1.6 / mod.pole_bound(p, 1.0)
    assert t_max == pytest.approx(0.3768e-3, rel=1e-3)


def test_gain_margin_bisection_brackets_the_stability_limit():
    # the returned factor is stable and 1.01 x it is not (the bisection's 10 halvings of
    # log2(8) leave a bracket under 0.3 %); on the 1 kHz rig at its true mu = 0.2
    mod = _search_module()
    rig = default_rig("crsea_1khz")
    p = load_params("kong2012_crsea")
    g = mod.gain_margin(p, rig, mu=0.2)
    assert 1.0 < g < 8.0
    assert mod.max_pole(p, rig, g, mu=0.2) < 1.0
    assert mod.max_pole(p, rig, 1.01 * g, mu=0.2) >= 1.0
    assert mod.gain_margin(p, rig, mu=0.0) == 0.0      # unstable at g = 1 on the ideal worm


def test_lowpass_is_the_exact_first_order_step_response():
    # closed form of a first-order low-pass under ZOH: 1 - exp(-wc k T) after k samples
    mod = _search_module()
    y = mod.lowpass(np.ones(50), 8.0, 1e-3)
    assert y[-1] == pytest.approx(1 - math.exp(-8.0 * 50e-3), rel=1e-12)


def test_crsea_nominal_runs_the_paper_pid_on_the_ideal_worm():
    # benchmarks/search_crsea_rig.py's k = 12 choice: stable on the nominal plant (mu = 0) with a
    # linear gain margin of at least 2 (6 dB; measured x2.27), and its pruning bound below 1.6
    mod = _search_module()
    rig = default_rig("crsea_nominal")
    p = load_params("kong2012_crsea")
    assert rig.worm_mu_true == 0.0
    assert mod.pole_bound(p, rig.sample_time_s) < 1.6
    assert _max_pole(rig, 0.0) < 1.0
    assert _max_pole(rig, 0.0, g=2.0) < 1.0


def test_crsea_nominal_open_loop_test_identifies_the_papers_inertia():
    # [TMECH12] Fig. 8: I_E = 4.255e-4 kg m^2; the rig's ideal worm makes the effective inertia
    # I_E itself, so the multisine fit (numpy FFT, lines 30-200 rad/s) is within 2 standard errors
    mod = _search_module()
    f = mod.inertia_figures(load_params("kong2012_crsea"), default_rig("crsea_nominal"))
    assert abs(f["ie"] - 4.255e-4) <= 2 * f["ie_se"]
    assert f["ie_se"] < 0.02 * 4.255e-4


def test_docs_figure_table_is_of_the_shipped_rig():
    # docs/_partials/tmech12_bench.json is written by the search script (--rig crsea --json);
    # its header names the rig it was computed on: it must be today's default_rig("crsea"), and
    # docs/findings.json (the data page's table) must carry the same head and every figure
    mod = _search_module()
    bench = json.loads((ROOT / "docs" / "_partials" / "tmech12_bench.json").read_text(encoding="utf-8"))
    rig = default_rig("crsea")
    head = f"rig `crsea`: {mod.describe(rig, load_params('kong2012_crsea'))}, true worm mu {rig.worm_mu_true:g}"
    assert bench["head"] == head
    doc = json.loads((ROOT / "docs" / "findings.json").read_text(encoding="utf-8"))
    assert doc["rig"]["head"] == head
    labels = " ".join(r["label"] for r in doc["rig"]["rows"])
    for figure in ("paper's PID stable", "saturation onset at 1 N m", "paper's Q pointwise margin",
                   "torque-loop bandwidth, PID alone", "torque-loop bandwidth with the paper's Q",
                   "walking RMS error", "open-loop test identifies I_E", "optimized Q of order 3"):
        assert figure in labels, figure
