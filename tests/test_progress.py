"""The progress hook (rsea_design.progress): modes, plain lines, tqdm bars, jobs, the CLI flags."""

from __future__ import annotations

import io
import sys
import types

import pytest

from rsea_design import progress
from rsea_design.errors import ConfigError


def _lines(fn, mode="lines", delay_s=0.0):
    out = io.StringIO()
    with progress.using(mode, stream=out, delay_s=delay_s):
        fn()
    return out.getvalue().splitlines()


def test_lines_at_each_tenth_and_none_repeated():
    def work():
        with progress.task("fit", total=20, unit="start") as t:
            for _ in range(20):
                t.update()
    lines = _lines(work)
    # 20 updates: one line per tenth (2, 4, ..., 20 starts), the last not repeated on close
    assert [ln.split(" (")[0] for ln in lines] == [f"rsea-design: fit: {k}/20 starts" for k in range(2, 21, 2)]


def test_quick_step_is_silent_and_off_is_silent():
    def work():
        for _ in progress.iterate(range(5), "quick"):
            pass
    assert _lines(work, delay_s=60.0) == []      # finished before the delay: nothing
    assert _lines(work, mode="off") == []
    assert len(_lines(work)) == 5


def test_unknown_total_gives_a_final_count():
    def work():
        with progress.task("SMC", unit="candidate") as t:
            t.update(125)
            t.update(30)
    (last,) = _lines(work)        # no time passed: only the closing line
    assert last.startswith("rsea-design: SMC: 155 candidates (") and last.endswith(" done")


def test_jobs_callback_counts_finished_jobs():
    from rsea_design.executor import run_jobs

    def work():
        with progress.task("Monte Carlo", total=4, unit="sample") as t:
            assert run_jobs(abs, [-1, -2, 3, -4], max_workers=1, progress=t.jobs_callback()) == [1, 2, 3, 4]
    lines = _lines(work)
    assert lines[-1].startswith("rsea-design: Monte Carlo: 4/4 samples (100 %")


def _mode_in_job(_job):
    return progress.mode()


def test_jobs_run_with_progress_off():
    from rsea_design.executor import run_jobs

    with progress.using("lines"):
        assert run_jobs(_mode_in_job, [0, 1], max_workers=1) == ["off", "off"]


def test_mode_from_environment_and_session(monkeypatch):
    monkeypatch.setenv(progress.ENV, "off")
    assert progress.mode() == "off"
    monkeypatch.setenv(progress.ENV, "bogus")
    assert progress.mode() == "auto"
    progress.set_mode("lines")
    try:
        assert progress.mode() == "lines"
        with progress.using("off"):
            assert progress.mode() == "off"
    finally:
        progress.set_mode(None)
    with pytest.raises(ConfigError, match="progress mode: found 'loud', expected one of auto, bar"):
        progress.set_mode("loud")


class _FakeTqdm:
    """Records what the hook asks of tqdm (the real one is optional, not in the lock)."""

    made: list = []
    written: list = []

    def __init__(self, **kw):
        self.kw, self.n, self.closed = kw, 0, False
        _FakeTqdm.made.append(self)

    def update(self, n):
        self.n += n

    def refresh(self):
        pass

    def close(self):
        self.closed = True

    @classmethod
    def write(cls, text, file=None):
        cls.written.append(text)


class _Tty(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture
def fake_tqdm(monkeypatch):
    mod = types.ModuleType("tqdm.auto")
    mod.tqdm = _FakeTqdm
    pkg = types.ModuleType("tqdm")
    pkg.auto = mod
    monkeypatch.setitem(sys.modules, "tqdm", pkg)
    monkeypatch.setitem(sys.modules, "tqdm.auto", mod)
    _FakeTqdm.made.clear()
    _FakeTqdm.written.clear()
    return _FakeTqdm


def test_auto_uses_a_tqdm_bar_on_a_terminal(fake_tqdm):
    tty = _Tty()
    with progress.using("auto", stream=tty):
        with progress.task("Monte Carlo", total=3, unit="sample") as t:
            t.update(3)
        progress.line("stage line")
    (bar,) = fake_tqdm.made
    assert bar.kw["total"] == 3 and bar.kw["desc"] == "Monte Carlo" and bar.kw["file"] is tty
    assert bar.n == 3 and bar.closed and tty.getvalue() == ""
    assert fake_tqdm.written == ["stage line"]      # lines go above the bars


def test_auto_shows_nothing_when_not_a_terminal_and_lines_asks_for_them(fake_tqdm):
    # docs/guide/studies.md: progress goes to stderr on a terminal only (a pipe or a CI log
    # gets nothing unless --progress, the "lines" mode, asks)
    out = io.StringIO()
    with progress.using("auto", stream=out, delay_s=0):
        with progress.task("Monte Carlo", total=1, unit="sample") as t:
            t.update()
        progress.line("a stage line")
    assert fake_tqdm.made == [] and out.getvalue() == ""
    with progress.using("lines", stream=out, delay_s=0):
        with progress.task("Monte Carlo", total=1, unit="sample") as t:
            t.update()
    assert "1/1 samples" in out.getvalue()


def test_auto_gives_lines_without_tqdm(monkeypatch):
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)     # import fails
    tty = _Tty()
    with progress.using("auto", stream=tty, delay_s=0):
        with progress.task("x", total=1) as t:
            t.update()
    assert "x: 1/1 steps" in tty.getvalue()


def test_cli_quiet_and_progress_flags(capsys, monkeypatch):
    from rsea_design.cli import _progress_mode, build_parser, main

    parser = build_parser()
    for cmd in (["run", "x.yaml"], ["synthesize", "--uncertainty", "w.json"], ["smc", "c.yaml"], ["report", "d"],
                ["identify", "friction", "f.csv"]):
        assert _progress_mode(parser.parse_args([*cmd, "--quiet"])) == "off"
        assert _progress_mode(parser.parse_args([*cmd, "--progress"])) == "lines"
        with progress.using("bar"):
            assert _progress_mode(parser.parse_args(cmd)) == "bar"
    with pytest.raises(SystemExit):
        parser.parse_args(["run", "x.yaml", "--quiet", "--progress"])
    assert "not allowed with argument" in capsys.readouterr().err
    # main() runs the command in that mode
    import rsea_design.cli.cmd_report as cr

    seen = []
    monkeypatch.setattr(cr, "run", lambda args: seen.append(progress.mode()) or 0)
    monkeypatch.setattr("rsea_design.cli.build_parser", lambda: _with_func(build_parser(), cr))
    assert main(["report", "d", "--quiet"]) == 0 and main(["report", "d", "--progress"]) == 0
    assert seen == ["off", "lines"]


def _with_func(parser, mod):
    """The parser with the report command's func replaced by ``mod.run`` (patched)."""
    parse = parser.parse_args

    def parse_args(argv=None):
        args = parse(argv)
        args.func = mod.run
        return args
    parser.parse_args = parse_args
    return parser
