"""Diagnostics as data (rsea_design.diagnostics): what a stage warns is collected in its own
thread, never through the process-global warnings filters (issue 24: a DesignWarning raised as
an exception in one dask thread while another thread's reader held the filter at "error")."""

import threading
import warnings

import pytest

from rsea_design.diagnostics import Diagnostic, collect, warn


def test_outside_a_collector_it_is_a_python_warning_at_the_callers_line():
    with pytest.warns(UserWarning, match="short of its target") as rec:
        warn("short of its target", UserWarning)
    assert rec[0].filename == __file__


def test_collectors_nest_and_the_innermost_takes_the_warning():
    with collect() as outer:
        warn("a", RuntimeWarning)
        with collect() as inner:
            warn("b")
    assert outer == [Diagnostic("RuntimeWarning", "a")] and inner == [Diagnostic("UserWarning", "b")]


def test_threads_collect_only_their_own_warnings():
    # 8 threads x 200 warnings each, interleaved; a process-global catch_warnings would mix
    # them (or lose them); each collector must hold exactly its thread's, in order
    n_threads, n_each = 8, 200
    got: dict[int, list] = {}
    start = threading.Barrier(n_threads)

    def work(k: int) -> None:
        start.wait()
        with collect() as notes:
            for i in range(n_each):
                warn(f"thread {k} note {i}")
        got[k] = notes

    threads = [threading.Thread(target=work, args=(k,)) for k in range(n_threads)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(n_threads):
        assert [d.message for d in got[k]] == [f"thread {k} note {i}" for i in range(n_each)]


def test_a_collector_in_another_thread_does_not_swallow_this_threads_warning():
    inside, release = threading.Event(), threading.Event()

    def holder():
        with collect():
            inside.set()
            release.wait(10)

    t = threading.Thread(target=holder)
    t.start()
    inside.wait(10)
    try:
        with warnings.catch_warnings(record=True) as rec:   # the test's own filter, not library code
            warnings.simplefilter("always")
            warn("mine")
    finally:
        release.set()
        t.join()
    assert [str(r.message) for r in rec] == ["mine"]


def test_no_library_module_touches_the_warnings_filters():
    import pathlib
    import rsea_design
    root = pathlib.Path(rsea_design.__file__).parent
    bad = [f"{p.relative_to(root)}:{i}" for p in root.rglob("*.py")
           for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
           if any(s in line for s in ("catch_warnings", "simplefilter", "filterwarnings",
                                      "warnings.warn(", "warn_explicit"))
           and p.name != "diagnostics.py" and not line.lstrip().startswith("#")]
    assert bad == []
