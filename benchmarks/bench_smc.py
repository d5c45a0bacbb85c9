"""Speed of the SMC walking simulation and layer optimization (prints a table).

1. one 60 s walking trial at 1 kHz, plant at 10 kHz (the GaitPrint walk's strides repeated),
   compiled with CasADi (``mapaccum``; JIT to C with the trial's flags
   ``rsea_design.smc.simulate.JIT_FLAGS``, with plain ``-O2`` as before them, with
   ``-ffast-math``, and the CasADi VM), against the same loop as a plain per-sample Python
   loop (the independent oracle of ``tests/smc/oracle.py``); the line ``walking trial:``
   gives the compiled trial's real-time factor and its ratio to it (issue 15's targets:
   >= 2,500x real time, >= 100x the Python loop; the second is out of reach for one serial
   trial, see ``docs/guide/smc.md``, "Speed");
2. one ``map`` of >= 200 candidate layers over the study's walk;
3. the whole optimization of ``studies/bae2011_rsea_smc.yaml`` (grid, refinement, dense
   verification grid, sgn run).

Run: ``.venv/bin/python benchmarks/bench_smc.py`` (``--trial`` for part 1 only). Timings on a
shared machine are pessimistic.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import time
from pathlib import Path

import numpy as np

from rsea_design.smc import design_smc, load_smc_config, prepare
from rsea_design.smc import gait as gaitmod
from rsea_design.smc.config import resolve_path
from rsea_design.smc.metrics import trial_metrics
from rsea_design.smc.simulate import JIT_FLAGS, TrialRunner, build_step

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies/bae2011_rsea_smc.yaml"


def _oracle():
    """tests/smc/oracle.py (the plain-Python loop of the plant and the law), by its path."""
    spec = importlib.util.spec_from_file_location("smc_oracle", ROOT / "tests/smc/oracle.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _timed(fn, *args, repeat=3):
    """Best wall time of ``repeat`` calls (the machine is shared) and the last output."""
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(trial_only: bool = False) -> None:
    act, cfg = load_smc_config(STUDY)
    rows = []
    # 1. a 60 s trial
    log60 = gaitmod.repeat_strides(gaitmod.read_gait(resolve_path(cfg.gait.file, STUDY),
                                                     cfg.gait.side), 60.0)
    path60 = Path("/tmp") / "rsea_smc_bench_walk60.csv"
    from rsea_design.io import write_log

    write_log(path60, log60)
    cfg60 = cfg.model_copy(update={"gait": cfg.gait.model_copy(update={"file": str(path60),
                                                                        "duration_s": 60.0})})
    prep = prepare(cfg60, act.params)
    n = prep.inputs.shape[1]
    sim_s = n * prep.setup.sample_time_s
    layer = np.array([[0.5, 1.5, 0.1]])
    t_fast = None
    exact = " ".join(JIT_FLAGS)
    for jit, flags, fast in ((True, None, False), (True, ("-O2",), False), (True, None, True),
                             (False, None, False)):
        t0 = time.perf_counter()
        r = TrialRunner(prep.setup, prep.inputs, prep.x0, "sat", threads=1, jit=jit,
                        fast_math=fast, flags=flags)
        build = time.perf_counter() - t0
        dt, y = _timed(r.run, layer, repeat=7)
        name = ("CasADi VM" if not jit else f"JIT C {' '.join(flags)}" if flags
                else f"JIT C JIT_FLAGS{' -ffast-math' if fast else ''}")
        if jit and flags is None and not fast:
            t_jit, y_jit = dt, y
            note = f"build {build:.2f} s"
        else:
            note = f"build {build:.2f} s, max |diff| {np.max(np.abs(y - y_jit)):.1e}"
        if fast:
            t_fast = dt
        if flags:
            t_o2 = dt
        rows.append((f"60 s trial, {name} (mapaccum)", dt, sim_s / dt, note))
    # the oracle on its first 5 s (best of 3, as the compiled rows take their best)
    n_py = int(5.0 / prep.setup.sample_time_s)
    oracle = _oracle()
    t_py, yp = _timed(oracle.loop_trial, prep.setup, prep.inputs[:, :n_py], prep.x0, layer[0],
                      repeat=3)
    t_py *= n / n_py
    same = float(np.max(np.abs(yp - y_jit[0][:, :n_py])))
    rows.append(("60 s trial, plain Python loop (from 5 s)", t_py, sim_s / t_py,
                 f"max |diff| {same:.1e}"))
    rows.append(("  ratio JIT JIT_FLAGS / Python loop", t_py / t_jit, None, "x faster"))
    rows.append(("  ratio JIT -O2 / Python loop", t_py / t_o2, None, "x faster"))
    rows.append(("  ratio JIT -ffast-math / Python loop", t_py / t_fast, None, "x faster"))
    # the naive way: the compiled step called from Python once per sample
    step = build_step(prep.setup, "sat")
    x = np.asarray(prep.x0, dtype=float)
    n_st = int(2.0 / prep.setup.sample_time_s)
    t0 = time.perf_counter()
    for i in range(n_st):
        x, _ = step(x, prep.inputs[:, i], layer[0])
    t_step = (time.perf_counter() - t0) * n / n_st
    rows.append(("60 s trial, CasADi step called per sample (from 2 s)", t_step, sim_s / t_step, ""))
    rows.append(("  ratio JIT JIT_FLAGS / per-sample step calls", t_step / t_jit, None, "x faster"))
    load = os.getloadavg()[0]
    print(f"JIT_FLAGS: {exact}")
    print(f"walking trial: {sim_s / t_jit:.0f}x real time (JIT C JIT_FLAGS, one thread), "
          f"{t_py / t_jit:.0f}x the plain-Python loop (load {load:.1f} on {os.cpu_count()} cores)")
    if trial_only:
        _print(rows)
        return
    # 2. one map over >= 200 candidates on the study's walk
    prep15 = prepare(cfg, act.params, config_path=STUDY)
    from rsea_design.smc.design import varying_grid

    cands = varying_grid(cfg, 9, 5)[:225]
    s15 = prep15.inputs.shape[1] * prep15.setup.sample_time_s
    for threads in (1, 2):
        r15 = TrialRunner(prep15.setup, prep15.inputs, prep15.x0, "sat", threads=threads)
        r15.run(cands[:2])                           # first call of the map
        t0 = time.perf_counter()
        y = r15.run(cands)
        trial_metrics(y[:, 0], y[:, 1], prep15.tau_d, prep15.walk.stance, prep15.valid,
                      prep15.setup.sample_time_s)
        dt = time.perf_counter() - t0
        how = "thread x2" if threads > 1 else "serial"
        rows.append((f"{len(cands)} candidates x {s15:.0f} s (map {how}) + metrics",
                     dt, len(cands) * s15 / dt, ""))
    # 3. the whole optimization of the study
    t0 = time.perf_counter()
    d = design_smc(cfg, act.params, config_path=STUDY)
    dt = time.perf_counter() - t0
    rows.append((f"design_smc on the study ({d.n_candidates} candidates)", dt,
                 d.n_candidates * d.duration_s / dt, f"cost {d.cost:.4f}"))
    _print(rows)


def _print(rows) -> None:
    print(f"{'case':<58}{'time [s]':>10}{'x real time':>13}  note")
    for name, t, rt, note in rows:
        rts = f"{rt:13.0f}" if rt is not None else f"{'':>13}"
        ts = f"{t:10.3f}" if rt is not None else f"{t:10.0f}"
        print(f"{name:<58}{ts}{rts}  {note}")


if __name__ == "__main__":
    main(trial_only="--trial" in sys.argv[1:])
