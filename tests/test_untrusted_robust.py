"""Untrusted input, third pass (issue 23): each case that gave a traceback, ignored an interrupt
or accepted what it should refuse now exits 2 with one line naming the file, key or flag (or
130 on an interrupt), in the CLI run in-process or as a process. Peers on 127.0.0.1 only."""

from __future__ import annotations

import http.server
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from rsea_design.cli import main
from rsea_design.errors import ConfigError, InputError, RseaError
from rsea_design.executor import run_jobs
from rsea_design.io import Frf, Log, read_log, write_frf, write_log

ROOT = Path(__file__).resolve().parents[1]


def _one_line_error(capsys, command: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"rsea-design {command}: error: "), err
    return err


def synthetic_frfs(d: Path, n: int = 12, w_max_exp: float = 2.5) -> None:
    """g0.csv, g1.csv: the [TMECH12] closed-loop FRFs at 0.2 and 1.0 N m (synthetic model), as
    tests/study/conftest.py writes them."""
    from rsea_design.uncertainty.synthetic import tmech12_closed_loop_frfs

    for i, f in enumerate(tmech12_closed_loop_frfs(np.logspace(0, w_max_exp, n),
                                                   amplitudes_Nm=(0.2, 1.0))):
        write_frf(d / f"g{i}.csv", f)


def _cli(*argv, **kw) -> subprocess.CompletedProcess:
    """``python -m rsea_design ARGV`` in a process (its own session: signals reach it alone)."""
    kw.setdefault("stdout", subprocess.PIPE)
    return subprocess.run([sys.executable, "-m", "rsea_design", *argv], stderr=subprocess.PIPE,
                          text=True, timeout=300, **kw)


# ----------------------------------------------------------------------------- dask peers

class _Quiet(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args):
        pass


class _QuietServer(http.server.ThreadingHTTPServer):
    def handle_error(self, request, client_address):
        # the probe reads the status line and hangs up while the server still writes its
        # error page: the server's thread then gets a reset connection, and socketserver
        # printed that traceback to this process's stderr, where a test reading the CLI's one
        # line of error found it (once in a CI run: a race of the two threads, not the CLI's)
        pass


@pytest.fixture
def http_peer():
    """An HTTP server on 127.0.0.1 (as a dask dashboard's port answers)."""
    srv = _QuietServer(("127.0.0.1", 0), _Quiet)
    th = threading.Thread(target=srv.serve_forever, daemon=True)
    th.start()
    yield f"tcp://127.0.0.1:{srv.server_address[1]}"
    srv.shutdown()
    srv.server_close()


def test_dask_address_of_an_http_server_is_one_config_error(http_peer):
    # before: distributed read b"HTTP/1.0" as a frame size and raised _ArrayMemoryError
    # ("Unable to allocate 3.07 EiB"), a traceback in the CLI
    with pytest.raises(ConfigError) as info:
        run_jobs(abs, [-1, 2], executor="dask", address=http_peer)
    msg = str(info.value)
    assert msg.startswith("executor.address: ") and "\n" not in msg
    assert "HTTP server answered" in msg and "expected a running dask scheduler" in msg


def test_dask_address_of_an_http_server_in_a_study_exits_2(tmp_path, http_peer, capsys):
    synthetic_frfs(tmp_path, n=12, w_max_exp=2.5)
    study = {"name": "peer", "actuator": {"params": "kong2012_crsea"},
             "uncertainty": {"frfs": ["g0.csv", "g1.csv"], "order": 1},
             "synthesis": {"compare_paper_q": False,
                           "q_filter": {"order": 2, "margin_db": 6.0, "starts": 1}},
             "sweep": {"parameters": {"synthesis.q_filter.margin_db": [5.0, 6.0]}},
             "executor": {"kind": "dask", "address": http_peer}}
    p = tmp_path / "study.yaml"
    p.write_text(yaml.safe_dump(study), encoding="utf-8")
    assert main(["run", str(p), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = _one_line_error(capsys, "run")
    assert "executor.address" in err and "HTTP" in err


# ----------------------------------------------------------------------------- OSError

def test_init_under_a_file_is_one_line(capsys):
    # before: NotADirectoryError traceback
    assert main(["init", "rsea", "/dev/null/x"]) == 2
    err = _one_line_error(capsys, "init")
    assert "/dev/null/x" in err and "Not a directory" in err


def test_init_under_an_immutable_parent_is_one_line(tmp_path, capsys):
    # before: PermissionError traceback (root writes through chmod; chattr +i stops it too)
    parent = tmp_path / "immutable"
    parent.mkdir()
    chattr = shutil.which("chattr")
    if chattr is None or subprocess.run([chattr, "+i", str(parent)],
                                        capture_output=True).returncode != 0:
        os.chmod(parent, 0o555)
        if os.access(parent, os.W_OK):
            pytest.skip("neither chattr +i nor chmod makes a folder unwritable here")
    try:
        assert main(["init", "rsea", str(parent / "sub")]) == 2
    finally:
        if chattr is not None:
            subprocess.run([chattr, "-i", str(parent)], capture_output=True)
        os.chmod(parent, 0o755)
    err = _one_line_error(capsys, "init")
    assert str(parent / "sub") in err and ("not permitted" in err or "denied" in err)


def test_schema_to_a_full_device_is_one_line():
    # before: OSError ENOSPC traceback, exit 1
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        proc = _cli("schema", "study", stdout=full)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "No space left on device" in proc.stderr


def _frf_pair(d: Path) -> list[str]:
    w = np.logspace(0, 2.5, 12)
    out = []
    for i, g in enumerate((1.0, 1.3)):
        p = d / f"g{i}.csv"
        write_frf(p, Frf(w, g / (1 + 1j * w / 200)))
        out.append(str(p))
    return out


def test_uncertainty_margin_beyond_its_bound_is_one_line(tmp_path, capsys):
    # before: OverflowError (10 ** (1e9 / 20)) traceback
    assert main(["uncertainty", *_frf_pair(tmp_path), "--order", "1", "--margin-db", "1e9"]) == 2
    err = _one_line_error(capsys, "uncertainty")
    # the command is a one-section study: the flag is checked as its study key (the schema's bound)
    assert "uncertainty.margin_db: found 1000000000.0, expected less than or equal to 20" in err


def test_export_with_a_folder_as_parameter_set_is_one_line(tmp_path, capsys):
    # before: IsADirectoryError traceback
    import json

    from rsea_design.export.examples import paper_controller, results_doc

    tc = paper_controller(2.0, ts=1e-3)
    doc = results_doc("x", "0123abcd", actuator=tc.params, synthesis=tc)
    doc["config"] = {"actuator": {"params": "pset"}}
    (tmp_path / "pset").mkdir()
    res = tmp_path / "results.json"
    res.write_text(json.dumps(doc), encoding="utf-8")
    assert main(["export", str(res), "--header", str(tmp_path / "x.h")]) == 2
    err = _one_line_error(capsys, "export")
    assert "config.actuator.params" in err and "is a directory" in err


# ----------------------------------------------------------------------------- interrupts

def _study_file(tmp_path: Path, starts: int = 2, samples: int = 0) -> Path:
    synthetic_frfs(tmp_path, n=12, w_max_exp=2.5)
    study = {"name": "sigint", "actuator": {"params": "kong2012_crsea"},
             "uncertainty": {"frfs": ["g0.csv", "g1.csv"], "order": 1},
             "synthesis": {"compare_paper_q": False,
                           "q_filter": {"order": 2, "margin_db": 6.0, "starts": starts}}}
    if samples:
        study["analysis"] = {"monte_carlo": {"samples": samples, "seed": 0, "sine_s": 0.5,
                                             "walking_s": 0.5}}
        study["executor"] = {"kind": "local", "max_workers": 2}
    p = tmp_path / "study.yaml"
    p.write_text(yaml.safe_dump(study), encoding="utf-8")
    return p


def interrupt_at(argv: list[str], delay_s: float, marker: str = "numpy",
                 command: list[str] | None = None,
                 ignored: bool = False) -> tuple[int | None, str, float]:
    """Start the CLI in its own session, wait until its import of the command line has
    begun (``-X importtime`` prints ``marker`` when numpy, loaded under the console's
    guard, is in: ``import time: self | cumulative | numpy``), wait ``delay_s``, SIGINT the whole group; (exit code or None when it
    had already ended, stderr, seconds from the signal to the exit)."""
    cmd = command or [sys.executable, "-X", "importtime", "-m", "rsea_design"]
    # ignored: started with SIGINT ignored, as a non-interactive shell starts `cmd &`
    pre = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignored else None
    proc = subprocess.Popen([*cmd, *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, preexec_fn=pre)
    lines: list[str] = []
    begun = threading.Event()

    def drain():                 # read stderr all along, so that the child never blocks on it
        for line in proc.stderr:
            lines.append(line)
            if line.split("|")[-1].strip() == marker:
                begun.set()
        begun.set()

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        begun.wait(120)
        time.sleep(delay_s)
        if proc.poll() is not None:
            reader.join(60)
            return None, "".join(lines), 0.0
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(120)
        stop_s = time.monotonic() - t0
        reader.join(60)
        return proc.returncode, "".join(lines), stop_s
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _stderr_without_importtime(err: str) -> str:
    return "".join(line for line in err.splitlines(True) if not line.startswith("import time:"))


@pytest.mark.parametrize("delay_s", [0.0, 0.05, 0.3])
def test_ctrl_c_while_the_command_line_imports_exits_130(tmp_path, delay_s):
    # before: a KeyboardInterrupt traceback from inside an import, exit -2
    study = _study_file(tmp_path)
    code, err, _ = interrupt_at(["run", str(study), "--out", str(tmp_path / "out"), "--quiet"],
                                delay_s)
    assert code == 130, err[-2000:]
    err = _stderr_without_importtime(err)
    assert "Traceback" not in err and err.strip().endswith("rsea-design: interrupted"), err


def test_sigint_stops_a_run_started_with_sigint_ignored(tmp_path):
    # issue 23's probe: SIGINT to the process group of a run started by a script (`cmd &`,
    # SIGINT ignored) was ignored and the run went on for 122 s
    study = _study_file(tmp_path)
    code, err, _ = interrupt_at(["run", str(study), "--out", str(tmp_path / "out"), "--quiet"],
                                0.3, ignored=True)
    assert code == 130, err[-2000:]
    assert "Traceback" not in _stderr_without_importtime(err)


def test_ctrl_c_at_the_console_script_exits_130(tmp_path):
    """The installed ``rsea-design`` script (the console entry point), not ``python -m``."""
    script = Path(sys.executable).with_name("rsea-design")
    if not script.exists():
        pytest.skip("no rsea-design console script beside this interpreter")
    study = _study_file(tmp_path)
    code, err, _ = interrupt_at(["run", str(study), "--out", str(tmp_path / "out"), "--quiet"],
                                0.1, command=[sys.executable, "-X", "importtime", str(script)])
    assert code == 130, err[-2000:]
    assert "Traceback" not in _stderr_without_importtime(err)


@pytest.mark.slow
def test_ctrl_c_at_seeded_random_times_of_a_study_exits_130(tmp_path):
    """SIGINT to the process group at seeded random times of a short study (imports, the
    uncertainty fit, IPOPT, the Monte Carlo on two worker processes): exit 130, no
    traceback from the process or its workers, stopped well within 30 s (a generous bound
    on a loaded 2-core machine; measured: 0.2 to 2.6 s)."""
    study = _study_file(tmp_path, starts=3, samples=6)
    rng = np.random.default_rng(23)
    hits = 0
    for k, delay in enumerate(rng.uniform(0.0, 25.0, size=5)):
        out = tmp_path / f"out{k}"
        code, err, stop_s = interrupt_at(["run", str(study), "--out", str(out), "--progress"],
                                         float(delay))
        err = _stderr_without_importtime(err)
        print(f"SIGINT {delay:.2f} s after the imports began: exit {code}, {stop_s:.2f} s")
        if code is None:                 # the study had ended before the signal
            assert "Traceback" not in err
            continue
        hits += 1
        assert code == 130, err[-3000:]
        assert "Traceback" not in err, err[-3000:]
        assert stop_s < 30.0
    assert hits >= 2


def _sleep(x):
    time.sleep(x)
    return x


def test_pool_workers_start_with_sigint_blocked():
    """A Ctrl-C reaches the parent only (it stops the workers): the workers inherit SIGINT
    blocked, so none prints a KeyboardInterrupt traceback; the parent's mask is restored."""
    before = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    masks = run_jobs(_blocked_in_worker, [0, 1, 2], max_workers=2)
    assert masks == [True, True, True]
    assert signal.pthread_sigmask(signal.SIG_BLOCK, set()) == before


def _blocked_in_worker(_):
    return signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, set())


# ----------------------------------------------------------------------------- refusals

def _sweep_study(tmp_path: Path, values) -> Path:
    synthetic_frfs(tmp_path, n=12, w_max_exp=2.5)
    study = {"name": "sw", "actuator": {"params": "kong2012_crsea"},
             "uncertainty": {"frfs": ["g0.csv", "g1.csv"], "order": 1},
             "synthesis": {"compare_paper_q": False,
                           "q_filter": {"order": 2, "margin_db": 6.0, "starts": 1}},
             "sweep": {"parameters": {"synthesis.q_filter.margin_db": values}}}
    p = tmp_path / "study.yaml"
    p.write_text(yaml.safe_dump(study), encoding="utf-8")
    return p


@pytest.mark.parametrize("bad, found", [
    ("abc", "'abc'"), (float("nan"), "nan"), ("/etc/passwd", "'/etc/passwd'"), (-5.0, "-5"),
])
def test_bad_sweep_values_are_refused_before_the_first_point(tmp_path, capsys, bad, found):
    # before: the sweep ran, every point failed, exit 0
    p = _sweep_study(tmp_path, [5.0, bad])
    out = tmp_path / "out"
    assert main(["run", str(p), "--out", str(out), "--quiet"]) == 2
    err = _one_line_error(capsys, "run")
    assert f"sweep.parameters.synthesis.q_filter.margin_db: value {found}" in err
    assert str(p) in err
    assert not out.exists()              # nothing ran


DUPLICATE = "name: a\nactuator: {params: kong2012_crsea}\nname: b\n"


def test_duplicate_key_in_a_study_is_refused(tmp_path, capsys):
    # before: the last 'name' won silently
    p = tmp_path / "dup.yaml"
    p.write_text(DUPLICATE, encoding="utf-8")
    assert main(["run", str(p), "--out", str(tmp_path / "out")]) == 2
    err = _one_line_error(capsys, "run")
    assert "line 3, column 1: found duplicate key 'name' (first at line 1)" in err


def test_duplicate_key_in_an_smc_config_is_refused(tmp_path):
    from rsea_design.study.schema import load_study

    p = tmp_path / "smc.yaml"
    p.write_text("smc:\n  gait: {file: g.csv}\n  gait: {file: h.csv}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="found duplicate key 'gait' .first at line 2."):
        load_study(p)


def test_duplicate_key_in_a_parameter_set_is_refused(tmp_path):
    from rsea_design.params import PARAMS_DIR, load_params

    text = (PARAMS_DIR / "bae2011_rsea.yaml").read_text(encoding="utf-8")
    p = tmp_path / "mine.yaml"
    p.write_text(text + "\nmodel: crsea\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="found duplicate key 'model'"):
        load_params(p)


def test_merge_keys_may_still_be_overridden():
    from rsea_design.limits import bounded_yaml

    assert bounded_yaml("base: &b {x: 1, y: 2}\nuse: {<<: *b, y: 3}\n", "m.yaml")["use"] == \
        {"x": 1, "y": 3}


@pytest.mark.parametrize("rig, gait, match", [
    ({"plant_scale": {"inertia": -1}}, {}, r"plant_scale.inertia: found -1.0, expected a factor > 0"),
    ({"plant_scale": {"k": 0}}, {}, r"plant_scale.k: found 0.0"),
    ({"plant_scale": {"a1": float("nan")}}, {}, r"plant_scale.a1: found nan"),
    ({}, {"skip_s": 5.0, "duration_s": 2.0}, r"skip_s: found 5 s, expected less than duration_s"),
])
def test_smc_config_refuses_impossible_plants_and_windows(tmp_path, rig, gait, match):
    # before: accepted
    from rsea_design.study.schema import load_study

    g = ROOT / "data" / "real" / "gait" / "gaitprint" / "healthy_young.csv"
    cfg = {"smc": {"gait": {"file": str(g), **gait}, "rig": rig}}
    p = tmp_path / "smc.yaml"
    p.write_text(yaml.safe_dump(cfg), encoding="utf-8")
    with pytest.raises(ConfigError, match=match):
        load_study(p)


def test_plant_scale_zero_friction_is_allowed(tmp_path):
    from rsea_design.study.schema import load_study

    g = ROOT / "data" / "real" / "gait" / "gaitprint" / "healthy_young.csv"
    p = tmp_path / "smc.yaml"
    p.write_text(yaml.safe_dump({"actuator": {"params": "bae2011_rsea"},
                                 "smc": {"gait": {"file": str(g)},
                                         "rig": {"plant_scale": {"a1": 0.0}}}}), encoding="utf-8")
    cfg = load_study(p).smc
    assert cfg.rig.plant_scale == {"a1": 0.0}


@pytest.mark.parametrize("column", ["t", "tau_m"])
def test_complex_mat_column_is_refused_by_name(tmp_path, column):
    # before: cast to real with a raw ComplexWarning (then accepted)
    import scipy.io

    cols = {"t": np.arange(200) * 1e-3, "tau_m": np.zeros(200)}
    cols[column] = cols[column] + 0.5j
    p = tmp_path / "c.mat"
    scipy.io.savemat(p, cols)
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # in the test only: no ComplexWarning may be raised
        with pytest.raises(InputError) as info:
            read_log(p)
    assert str(info.value) == (f"{p}: sample 1, column '{column}': found complex values "
                               f"(0.5j), expected real numbers")


def _drop_column(src: Path, dst: Path, name: str, sep: str) -> Path:
    lines = src.read_text(encoding="utf-8").splitlines()
    i = lines[0].split(sep).index(name)
    dst.write_text("\n".join(sep.join(c for k, c in enumerate(ln.split(sep)) if k != i)
                             for ln in lines) + "\n", encoding="utf-8")
    return dst


@pytest.mark.parametrize("kind, src, column, sep", [
    ("fukuchi", "data/real/gait/fukuchi2018/WBDS04walkT05grf.txt", "Fx1", "\t"),
    ("fukuchi", "data/real/gait/fukuchi2018/WBDS04walkT05grf.txt", "Ty2", "\t"),
    ("motorbench", "data/real/frf/motorbench_flexible_coupling/MultisineTypeA_timeseries.csv",
     "iq_ref_A", ","),
    ("gaitprint", "data/real/gait/gaitprint/healthy_young.csv", "knee_flexion_rt_deg", ","),
])
def test_importer_refuses_a_file_without_a_documented_column(tmp_path, capsys, kind, src, column, sep):
    # before (fukuchi Fx1/Ty2, motorbench iq_ref_A): a log written without them
    f = _drop_column(ROOT / src, tmp_path / f"in{Path(src).suffix}", column, sep)
    out = tmp_path / "out.csv"
    assert main(["import", kind, str(f), "--out", str(out)]) == 2
    err = _one_line_error(capsys, "import")
    assert f"missing column(s) {column}" in err and str(f) in err
    assert not out.exists()


# ----------------------------------------------------------------------------- no warnings filter

def test_log_reader_leaves_the_warnings_filters_alone(tmp_path):
    """Reading a log (a header and no rows, and a normal one) neither adds a warnings filter
    nor raises a warning (before: simplefilter("error") inside the reader, a process-wide
    change that made another thread's DesignWarning an exception)."""
    empty = tmp_path / "empty.csv"
    empty.write_text("t,tau_m\n", encoding="utf-8")
    good = tmp_path / "good.csv"
    write_log(good, Log({"t": np.arange(200) * 1e-3, "tau_m": np.zeros(200)}))
    seen = []

    def spy(*args, **kwargs):
        seen.append(args)

    filters = list(warnings.filters)
    real = warnings.simplefilter
    warnings.simplefilter = spy
    try:
        with pytest.raises(InputError):
            read_log(empty)
        assert read_log(good).n_samples == 200
    finally:
        warnings.simplefilter = real
    assert seen == [] and warnings.filters == filters


def test_log_reader_under_threads_does_not_turn_warnings_into_errors(tmp_path):
    """While threads read logs, a warning in another thread stays a warning."""
    good = tmp_path / "good.csv"
    write_log(good, Log({"t": np.arange(2000) * 1e-3, "tau_m": np.zeros(2000)}))
    stop = threading.Event()

    def reader():
        while not stop.is_set():
            read_log(good)

    threads = [threading.Thread(target=reader) for _ in range(2)]
    for t in threads:
        t.start()
    try:
        for _ in range(200):
            with warnings.catch_warnings(record=True) as caught:  # the test's own record
                warnings.simplefilter("always")
                warnings.warn("a stage's warning", UserWarning)
            assert len(caught) == 1
    finally:
        stop.set()
        for t in threads:
            t.join()


_JIT_DRIVER = """
import sys
import casadi as ca
from rsea_design import jit
x = ca.SX.sym("x", 50)
e = x
for i in range(200):
    e = ca.sin(e) * x + ca.cos(e)
print("ready", flush=True)
try:
    for k in range(1000):
        jit.function(f"f{k}", [x], [e])
except KeyboardInterrupt:
    print("KeyboardInterrupt", flush=True)
    sys.exit(130)
print("compiled on", flush=True)
"""


def test_ctrl_c_during_a_jit_compile_is_a_keyboard_interrupt():
    """CasADi compiles through system(), which ignores SIGINT in the caller: a Ctrl-C killed
    only gcc, the failed compile was taken for a missing compiler (identify/friction.py fell
    back to CasADi's VM) and the run went on. Now the compile raises KeyboardInterrupt."""
    from rsea_design import jit

    if not jit.available():
        pytest.skip("no C compiler for CasADi's JIT")
    proc = subprocess.Popen([sys.executable, "-c", _JIT_DRIVER], stdout=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        assert proc.stdout.readline().startswith("ready")
        time.sleep(1.0)                   # inside one of the compiles (each takes about 1 s)
        os.killpg(proc.pid, signal.SIGINT)
        out = proc.communicate(timeout=120)[0]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130 and "KeyboardInterrupt" in out, (proc.returncode, out)


def test_duplicate_key_in_an_import_mapping_is_refused(tmp_path):
    from rsea_design.io.importers import import_file

    mapping = tmp_path / "map.yaml"
    mapping.write_text("format: rsea-design-import-mapping/1\nexperiment: friction\n"
                       "time: {column: t, unit: s}\ncolumns:\n  tau_m: {column: u, unit: N m}\n"
                       "experiment: inertia\n", encoding="utf-8")
    data = tmp_path / "lab.csv"
    data.write_text("t,u\n" + "".join(f"{k * 1e-3!r},0\n" for k in range(200)), encoding="utf-8")
    with pytest.raises(RseaError, match=r"line 6, column 1: found duplicate key 'experiment' "
                                        r"\(first at line 2\)"):
        import_file("csv", data, mapping=mapping)


def test_an_import_broken_by_the_interrupt_is_an_interrupt(monkeypatch, capsys):
    # CI saw SIGINT land while scipy's pybind11 extension initialized: ImportError
    # ("initialization failed") from the KeyboardInterrupt, and a traceback
    import rsea_design.console as console

    def broken(argv):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ki:
            raise ImportError("initialization failed") from ki

    monkeypatch.setattr(console, "_cli_main", broken)
    assert console.main([]) == 130
    assert capsys.readouterr().err.strip() == "rsea-design: interrupted"
    monkeypatch.setattr(console, "_cli_main", lambda argv: (_ for _ in ()).throw(ImportError("x")))
    with pytest.raises(ImportError):
        console.main([])
