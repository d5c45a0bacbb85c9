"""``export --verify --target cortex-m3`` on the emulated board (skips without Debian's
gcc-arm-none-eabi, libnewlib-arm-none-eabi and qemu-system-arm).

The fast test runs 0.1 s of each built-in trajectory; its instruction counts are checked
against QEMU's own execution log (``-d in_asm,exec,nochain``: the sizes of the translated
blocks executed between the marks), an independent count. The slow test runs the whole 10 s.
"""

from __future__ import annotations

import dataclasses
import re
import subprocess

import numpy as np
import pytest

from rsea_design.controller.step import Trajectory
from rsea_design.export import builtin_trajectories, load_design, render_files
from rsea_design.export import target as tgt

pytestmark = pytest.mark.skipif(not tgt.tools_available(),
                                reason="needs Debian's " + ", ".join(tgt.PACKAGES))


def _short(trajs, n):
    return [dataclasses.replace(t, **{c: getattr(t, c)[:n] for c in ("t_s", *Trajectory.COLUMNS)})
            for t in trajs]


@pytest.fixture(scope="module")
def designs(torque_results, smc_results):
    return {"torque_loop": load_design(torque_results), "smc": load_design(smc_results)}


@pytest.mark.parametrize("kind, precision", [("torque_loop", "float"), ("smc", "double")])
def test_short_run_matches_host_and_python(designs, kind, precision):
    d = designs[kind]
    trajs = _short(builtin_trajectories(d, duration_s=0.3), 100)
    rep = tgt.verify_on_target(d, render_files(d, precision), precision, trajectories=trajs)
    assert rep.verdict == "ok", rep.table()
    for r in rep.trajectories:
        assert r.identical_to_host and r.check.passed
        if precision == "double":
            assert r.check.max_abs_error_Nm == 0.0          # C = Python bit for bit
        assert 100 < r.insn_max < 20000 and r.insn_p99 <= r.insn_max
    assert 0 < rep.share_of_period[0] < rep.share_of_period[1]
    # shares from the counts: instructions x CPI / clock / period (the target's 1.0-1.5, 50 MHz)
    assert rep.share_of_period[1] == pytest.approx(rep.insn_max * 1.5 / 50e6 / d.sample_time_s)
    assert 0 < rep.stack_bytes < 4096 and rep.state_bytes > 0
    assert rep.state_bytes <= rep.ram_bytes < 1024 and 1000 < rep.flash_bytes < 20000
    assert "worst step" in rep.table()
    assert tgt.TargetReport.from_json(rep.to_json()) == rep        # the --json report


def test_counts_agree_with_qemus_execution_log(tmp_path, designs):
    d = designs["torque_loop"]
    tr = _short(builtin_trajectories(d, duration_s=0.1), 20)[0]
    build = tgt.build_target(render_files(d, "float"), tmp_path, "float", tgt.Target())
    plugin = tgt.build_plugin(tmp_path, "cc")
    run = tgt.run_on_target(build, plugin, tr, tmp_path, tgt.Target())
    subprocess.run(["qemu-system-arm", "-M", "lm3s6965evb", "-nographic", "-monitor", "none",
                    "-serial", "none", "-semihosting-config", "enable=on,target=native",
                    "-d", "in_asm,exec,nochain", "-D", "exec.log", "-kernel", str(build["elf"])],
                   cwd=tmp_path, check=True, capture_output=True)
    size, block, execs = {}, None, []
    for line in open(tmp_path / "exec.log", errors="replace"):
        m = re.match(r"^0x([0-9a-f]+):\s", line)
        if m:
            block = int(m.group(1), 16) if block is None else block
            size[block] = size.get(block, 0) + 1
            continue
        if not line.strip() or line.startswith("IN:"):
            block = None
        m = re.search(r"Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/", line)
        if m:
            execs.append(int(m.group(1), 16))
    # instructions from one mark to the next, as the log counts them (the marker's block is
    # one instruction, bx lr, and starts each count)
    counts, acc, n_marks = [], 0, 0
    for pc in execs:
        if pc == build["mark"]:
            if n_marks:
                counts.append(acc)
            n_marks += 1
            acc = 0
        acc += size[pc]
    counts = np.array(counts)
    log_steps = counts[2::2] - counts[0]        # between the marks of each step, less the pair
    assert np.array_equal(log_steps, run["insn"])


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["torque_loop", "smc"])
@pytest.mark.parametrize("precision", ["float", "double"])
def test_whole_verify_trajectories_on_the_target(designs, kind, precision):
    d = designs[kind]
    rep = tgt.verify_on_target(d, render_files(d, precision), precision)
    assert rep.verdict == "ok", rep.table()
    assert all(r.identical_to_host and r.check.passed for r in rep.trajectories)
    if precision == "double":
        assert all(r.check.max_abs_error_Nm == 0.0 for r in rep.trajectories)
