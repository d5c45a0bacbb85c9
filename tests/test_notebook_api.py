"""The notebook API of issue 18: one-import entry points, LTI objects out, control.FRD in,
short reprs, no backend switching at import."""

from __future__ import annotations

import dataclasses
import importlib
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest

import rsea_design
from rsea_design.errors import InputError
from rsea_design.io import Frf, as_frf, read_log
from rsea_design.results import REPR_MAX_CHARS, RESULT_MODULES, Result

LOGS = Path(__file__).resolve().parents[1] / "data" / "logs"
PAPER_W = ([0.01, 0.0], [0.002, 1.0])


@pytest.fixture(scope="module")
def frfs():
    from rsea_design.identify import sine_dwell_frf

    return [sine_dwell_frf(read_log(p)) for p in sorted(LOGS.glob("closed_loop_frf_*Nm.csv"))[:3]]


@pytest.fixture(scope="module")
def paper_tc():
    from rsea_design.synthesis import design_torque_controller

    return design_torque_controller(PAPER_W, use_paper_q=True, ts=1e-3)


# ------------------------------------------------------------------------------- one import

@pytest.mark.parametrize("sub, names", [
    ("io", ["read_log", "read_frf", "Frf", "as_frfs"]),
    ("identify", ["identify_friction", "identify_inertia", "identify_spring", "sine_dwell_frf"]),
    ("uncertainty", ["fit_weight", "uncertainty_envelope"]),
    ("synthesis", ["design_torque_controller", "synthesize_q", "verify_q", "TorqueController"]),
    ("smc", ["design_smc", "prepare", "evaluate_layers"]),
    ("analysis", ["monte_carlo", "discrete_check", "discrete_loop"]),
    ("study", ["run_study", "load_study", "run_jobs"]),
    ("report", ["build_report", "collect_figures"]),
    ("export", ["export_results", "export_design", "load_design"]),
])
def test_each_stage_in_one_import(sub, names):
    mod = importlib.import_module(f"rsea_design.{sub}")
    for n in names:
        assert callable(getattr(mod, n)), f"rsea_design.{sub}.{n}"


def test_top_level_entry_points_are_the_stage_functions():
    from rsea_design.synthesis import design_torque_controller

    assert rsea_design.design_torque_controller is design_torque_controller
    for name, sub in rsea_design.ENTRY_POINTS.items():
        assert getattr(rsea_design, name) is getattr(importlib.import_module(f"rsea_design.{sub}"), name)
        assert name in dir(rsea_design) and name in rsea_design.__all__
    with pytest.raises(AttributeError, match="has no attribute 'design_everything'"):
        rsea_design.design_everything  # noqa: B018


def test_import_rsea_design_stays_light():
    code = "import sys, rsea_design; print('casadi' in sys.modules, 'matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


# ------------------------------------------------------------------------------- LTI objects

def test_q_tf_q_z_pid_tf(paper_tc):
    q = paper_tc.q_tf()
    assert q.num[0][0].tolist() == [2500.0] and q.den[0][0].tolist() == [1.0, 70.5, 2500.0]
    assert q.isctime() and q.input_labels == ["e"] and q.output_labels == ["q"]
    qz = paper_tc.q_z()
    assert qz.dt == 1e-3 and qz.isdtime(strict=True)
    # matched pole-zero: the poles of Q(z) are exp(p T) of Q(s)'s (MATLAB c2d 'matched')
    np.testing.assert_allclose(np.sort_complex(qz.poles()), np.sort_complex(np.exp(q.poles() * 1e-3)),
                               rtol=1e-12)
    assert float(qz.dcgain()) == pytest.approx(1.0, abs=1e-12)
    c = paper_tc.pid_tf()
    w = 7.0
    p = paper_tc.pid
    assert complex(c(1j * w)) == pytest.approx(p.KP + p.KI / (1j * w) + p.KD * 1j * w, rel=1e-12)
    cz = paper_tc.pid_tf(discrete=True)
    assert cz.dt == 1e-3
    # at low frequency the firmware PID is the continuous one (backward Euler, filtered D)
    zw = np.exp(1j * 0.5 * 1e-3)
    assert complex(cz(zw)) == pytest.approx(complex(c(0.5j)), rel=1e-3)


def test_loop_is_named_and_matches_the_closed_forms(paper_tc):
    from rsea_design.params import load_params

    p = load_params("kong2012_crsea")
    g = paper_tc.loop(p)          # mu None: A = N_W, for which G_RO = 1 [TMECH12]
    assert g.input_labels == ["tau_d", "tau_h"] and g.output_labels == ["tau_o"]
    assert g.name == "torque_loop"
    s = 1j * np.logspace(-1, 3, 9)
    q = 2500.0 / (s**2 + 70.5 * s + 2500.0)
    pid = paper_tc.pid
    a, ns = p.n_worm, p.n_spur
    gho = (s / (ns * a)) / (pid.KD * s**2 + (pid.KP + 1 / (ns * a)) * s + pid.KI)
    resp = np.array([g(si) for si in s])          # (n, 1, 2)
    # G*_DO = 1 with G_RO = 1; G*_HO = (1 - Q) G_HO / (A N_S) (closed forms of [TMECH12])
    np.testing.assert_allclose(resp[:, 0, 0], 1.0, rtol=1e-9)
    np.testing.assert_allclose(resp[:, 0, 1], (1 - q) * gho / (a * ns), rtol=1e-9)
    g2 = paper_tc.loop("kong2012_crsea", mu=0.2)     # the bench's worm: A(84 deg, 0.2) = 3.5
    assert abs(complex(g2(0.0)[0][0])) == pytest.approx(1.0, abs=1e-9)
    assert abs(complex(g2(1j * 100.0)[0][0]) - 1.0) > 1e-6
    sub = g2[0, 0]
    assert isinstance(sub, control.TransferFunction) and sub.ninputs == 1


def test_loop_bad_input(paper_tc):
    from rsea_design.errors import ConfigError

    with pytest.raises(ConfigError, match="loop: mu found -0.1, expected a friction coefficient >= 0"):
        paper_tc.loop("kong2012_crsea", mu=-0.1)
    with pytest.raises(ConfigError, match="'bae2011_rsea' is not a compact-RSEA parameter set"):
        paper_tc.loop("bae2011_rsea")


# ------------------------------------------------------------------------------- FRD in

def test_frf_frd_round_trip(frfs):
    f = frfs[0]
    d = f.to_frd()
    assert isinstance(d, control.FRD)
    np.testing.assert_array_equal(d.omega, f.w_rad_s)
    back = Frf.from_frd(d, source="x")
    np.testing.assert_array_equal(back.response, f.response)
    np.testing.assert_array_equal(back.w_rad_s, f.w_rad_s)
    assert back.source == "x" and as_frf(f) is f


def test_frd_bad_input():
    mimo = control.frd(np.ones((2, 1, 3), dtype=complex), [1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="a 2x1 FRD; expected SISO"):
        Frf.from_frd(mimo)
    with pytest.raises(InputError, match="found str, expected an Frf or a control.FRD"):
        as_frf("g0.csv")


def test_fit_weight_takes_frds(frfs):
    from rsea_design.uncertainty import fit_weight

    a = fit_weight(frfs, order=2)
    b = fit_weight([f.to_frd() for f in frfs], order=2)
    np.testing.assert_allclose(b.num, a.num, rtol=1e-9)
    np.testing.assert_allclose(b.den, a.den, rtol=1e-9)
    assert b.max_violation_db <= 1e-9


def test_design_and_verify_take_frds(frfs):
    from rsea_design.synthesis import design_torque_controller, verify_q

    frds = [f.to_frd() for f in frfs]
    a = design_torque_controller(PAPER_W, frfs, use_paper_q=True)
    b = design_torque_controller(PAPER_W, frds, use_paper_q=True)   # was an AttributeError
    assert b.verification == a.verification
    v = verify_q([2500.0], [1.0, 70.5, 2500.0], PAPER_W, frds[0])   # one FRD, not in a list
    assert v.margin_frf_db == verify_q([2500.0], [1.0, 70.5, 2500.0], PAPER_W, [frfs[0]]).margin_frf_db


def test_synthesize_q_takes_frds(frfs):
    from rsea_design.synthesis import synthesize_q

    a = synthesize_q(PAPER_W, [f.to_frd() for f in frfs], order=2, n_starts=1)
    b = synthesize_q(PAPER_W, frfs, order=2, n_starts=1)
    np.testing.assert_allclose(a.den, b.den, rtol=1e-9)


# ------------------------------------------------------------------------------- reprs

def _all_result_classes():
    for m in RESULT_MODULES:
        importlib.import_module(m)
    seen, todo = set(), [Result]
    while todo:
        c = todo.pop()
        for s in c.__subclasses__():
            if s not in seen:
                seen.add(s)
                todo.append(s)
    return seen


def test_every_result_class_has_the_short_repr():
    own = [c.__qualname__ for c in _all_result_classes() if c.__repr__ is not Result.__repr__]
    assert own == []


def test_repr_of_a_large_result_is_short_and_equality_and_json_survive():
    @dataclasses.dataclass(frozen=True)
    class Big(Result):
        k_Nm_per_rad: float
        fit_speed_rad_s: tuple[float, ...]
        table: tuple[tuple[float, ...], ...]
        notes: dict
        source: str

    big = Big(12.0, tuple(np.linspace(-20, 20, 100_000)), ((1.0, 2.0),) * 5000,
              {f"k{i}": float(i) for i in range(50)}, "x" * 5000)
    r = repr(big)
    # the dataclass repr of this is over 2 million characters
    assert len(r) <= REPR_MAX_CHARS and "fit_speed_rad_s=<100000 values, -20.0 to 20.0>" in r
    assert "k_Nm_per_rad=12.0" in r and "<dict of 50: k0, k1, k2, k3, ...>" in r
    html = big._repr_html_()
    # the notebook table: one row a field, long sequences and big dicts summarized
    assert html.startswith("<table>") and "100000 values, -20 to 20" in html and len(html) < 3000
    assert "50 entries" in html and "5000 rows of values" in html
    assert Big.from_json(big.to_json()) == big


def test_repr_of_real_results_under_the_cap(paper_tc):
    from rsea_design.identify import friction_regression

    fit = friction_regression(read_log(LOGS / "friction.csv"))   # 81,315 characters before
    for res in (fit, paper_tc):
        r = repr(res)
        assert len(r) <= REPR_MAX_CHARS, type(res).__name__
        assert type(res).from_json(res.to_json()).to_dict() == res.to_dict()   # NaN != NaN
    assert "fit_speed_rad_s=<2000 values" in repr(fit)
    assert "pid=PidGains(KP=5.0, KI=25.0833, KD=0.250833)" in repr(paper_tc)
    # nested results by dotted name in the tables, with the unit the field name states
    assert "| pid.KI | 25.08 | 1/s |" in paper_tc._repr_markdown_()
    assert repr(paper_tc.pid) == "PidGains(KP=5.0, KI=25.0833, KD=0.250833)"


# ------------------------------------------------------------------------------- backends

def test_no_backend_switching_anywhere_in_the_package():
    import ast

    root = Path(rsea_design.__file__).parent
    found = []
    for f in root.rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                    and node.func.attr in ("use", "switch_backend") \
                    and getattr(node.func.value, "id", "") in ("matplotlib", "mpl", "plt", "pyplot"):
                found.append(f"{f.relative_to(root)}:{node.lineno}")
    assert found == []


def test_importing_every_module_keeps_the_backend():
    code = ("import matplotlib, pkgutil, importlib, rsea_design\n"
            "matplotlib.use('svg')\n"
            "for m in pkgutil.walk_packages(rsea_design.__path__, 'rsea_design.'):\n"
            "    if not m.name.endswith('__main__'):\n"
            "        importlib.import_module(m.name)\n"
            "print(matplotlib.get_backend())\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "svg"


# ------------------------------------------------------------------------------- issue 27: a notebook

def _unit_rows(md: str) -> dict[str, tuple[str, str]]:
    """``field -> (value, unit)`` of a result's Markdown table."""
    out = {}
    for line in md.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and line.startswith("| ") and cells[0] not in ("field", "---"):
            out[cells[0]] = (cells[1], cells[2])
    return out


def test_tables_show_value_standard_error_and_unit():
    from rsea_design.identify import friction_regression, identify_spring

    fit = friction_regression(read_log(LOGS / "friction.csv"))
    rows = _unit_rows(fit._repr_markdown_())
    # every identified parameter with its standard error (the fit's own stderr) and its unit
    for name, unit in (("a1_Nm", "N m"), ("a2_Nm", "N m"), ("a3_Nm_s_per_rad", "N m s/rad"),
                       ("IE_kg_m2", "kg m^2")):
        value, u = rows[name]
        assert u == unit and " ± " in value, (name, rows[name])
        assert float(value.split(" ± ")[1]) == pytest.approx(fit.stderr[name], rel=1e-3)
    assert "stderr.a1_Nm" not in rows            # the errors are beside their values
    spring = identify_spring(read_log(LOGS / "spring.csv"), model="rsea")
    value, unit = _unit_rows(spring._repr_markdown_())["k_Nm_per_rad"]
    assert unit == "N m/rad" and " ± " in value
    html = spring._repr_html_()
    assert "<th style='text-align:left'>unit</th>" in html and "N m/rad" in html and "±" in html


def test_tables_write_transfer_functions_out(paper_tc):
    md = paper_tc._repr_markdown_()
    # [TMECH12]'s Q(s) = 2500/(s^2 + 70.5 s + 2500), and the assumed W = 0.01 s/(0.002 s + 1)
    assert "`Q(s) = (2500) / (s^2 + 70.5 s + 2500)` (q_num)" in md
    assert "`W(s) = (0.01 s) / (0.002 s + 1)` (weight_num)" in md
    assert "`Q(z) = (" in md and "(discrete.q_num)" in md     # the firmware's, in z
    assert "| q_num |" not in md and "| q_den |" not in md
    assert "Q(s) = (2500) / (s^2 + 70.5 s + 2500)" in paper_tc._repr_html_()


def test_a_result_with_a_verdict_shows_it():
    from rsea_design.analysis.discrete import DiscreteCheck

    c = DiscreteCheck(ts_s=1e-3, with_q=True, nominal_mu=0.2, nominal_max_pole_abs=1.2,
                      nominal_stable=False, mu_grid=(0.2, 0.3), max_pole_abs=(1.2, 0.99),
                      all_stable=False, stable_mu_min=0.3, stable_mu_max=0.3, ie_scale=1.0)
    assert "verdict: **all stable: NO**" in c._repr_markdown_()
    assert "verdict: all stable: NO" in c._repr_html_()


def test_frf_and_log_reprs(frfs):
    log = read_log(LOGS / "friction.csv")
    r = repr(log)
    # one line, no numpy: was 1.4k characters of arrays
    assert len(r) < 200 and "\n" not in r and "array" not in r and "samples at 1000 Hz" in r
    html = frfs[0]._repr_html_()
    assert html.startswith("<table>") and "|G| [dB]" in html and "coherence [1]" in html
    assert html.count("<tr>") == 12                 # header, 5 first, "... more", 5 last


def test_plot_returns_a_figure_drawn_by_the_report(paper_tc, frfs):
    from matplotlib.figure import Figure

    from rsea_design.identify import friction_regression
    from rsea_design.uncertainty import fit_weight

    fit = friction_regression(read_log(LOGS / "friction.csv"))
    w = fit_weight(frfs, order=2)
    for fig in (fit.plot(), w.plot(), paper_tc.plot(frfs=frfs)):
        assert isinstance(fig, Figure) and fig.axes
    own = Figure()
    axes = own.subplots(2, 1)
    assert paper_tc.plot(ax=axes) is own             # into the axes given
    with pytest.raises(ValueError, match="PidGains.plot: the report draws no figure"):
        paper_tc.pid.plot()


def test_every_result_the_report_draws_has_plot():
    """Each result type a report figure takes (annotated first parameter) has its .plot figure,
    and every .plot figure is one of the report's, taking ``ax``."""
    import inspect
    import typing

    from rsea_design.notebook import PLOTS, figure_function
    from rsea_design.report import figure_functions
    from rsea_design.results import result_class, type_name

    report_fns = {fn for _, fn in figure_functions()}
    drawn = set()
    for _, fn in figure_functions():
        first = next(iter(inspect.signature(fn).parameters))
        tp = typing.get_type_hints(fn).get(first)
        drawn |= {type_name(c) for c in (typing.get_args(tp) or (tp,))
                  if isinstance(c, type) and issubclass(c, Result)}
    assert drawn and drawn <= set(PLOTS), sorted(drawn - set(PLOTS))
    for name in PLOTS:
        fn = figure_function(object.__new__(result_class(name)))
        assert fn in report_fns and "ax" in inspect.signature(fn).parameters, name


def test_q_sos_runs_in_scipy_sosfilt(paper_tc):
    import scipy.signal

    sos = paper_tc.discrete.q_sos
    assert np.shape(sos) == (1, 6) and sos[0][3] == 1.0
    x = np.r_[1.0, np.zeros(199)]
    # the sections are Q(z) itself, its delay kept: the impulse response of num/den (descending
    # powers of z; lfilter takes powers of z^-1, so the numerator is padded to the denominator)
    num, den = paper_tc.discrete.q_num, paper_tc.discrete.q_den
    b = np.r_[np.zeros(len(den) - len(num)), num]
    np.testing.assert_allclose(scipy.signal.sosfilt(sos, x), scipy.signal.lfilter(b, den, x),
                               rtol=0, atol=1e-12)
    # a result written before (the firmware's five numbers a section) reads into SciPy's layout
    from rsea_design.synthesis.qfilter import DiscreteController

    old = paper_tc.discrete.to_dict()
    old["q_sos"] = [[*s[:3], *s[4:]] for s in old["q_sos"]]
    assert DiscreteController.from_dict(old) == paper_tc.discrete


def test_bode_plot_shows_named_systems(paper_tc, frfs):
    import matplotlib

    from rsea_design.uncertainty import fit_weight

    w = fit_weight(frfs, order=2)
    assert (paper_tc.q_tf().name, w.tf().name, paper_tc.pid.tf().name) == ("Q", "W", "PID")
    assert paper_tc.pid_tf().name == "PID" and paper_tc.pid_tf(discrete=True).name == "PID_z"
    with matplotlib.rc_context({"backend": "agg"}):
        import matplotlib.pyplot as plt

        cp = control.bode_plot([paper_tc.q_tf(), w.tf(), paper_tc.pid.tf()])
        labels = [t.get_text() for t in cp.legend.flat[0].get_texts()]
        plt.close(cp.figure)
    assert labels == ["Q", "W", "PID"]


def test_fit_weight_warns_at_the_callers_line(frfs):
    import warnings

    from rsea_design.uncertainty import fit_weight

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fit_weight(frfs[:1], order=1)            # one FRF: no spread between experiments
    hits = [w for w in caught if "a single FRF" in str(w.message)]
    assert hits and all(w.filename == __file__ for w in hits)
