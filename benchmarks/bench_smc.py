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
   verification grid, sgn run) in a fresh process: its time, the candidates it records and
   the trials it simulated (a repeated candidate is simulated once);
4. the whole study, uncached (``rsea-design run --force`` in a fresh process): its wall time
   and each stage's.

Run: ``.venv/bin/python benchmarks/bench_smc.py`` (``--trial`` for part 1 only; ``--design``
for parts 3 and 4 only, ``--repeat N`` runs of each, ``--vs DIR`` the same in another checkout
of the code beside, e.g. ``git archive main | tar -x -C DIR``: before and after a change in one
run). Parts 3 and 4 run in fresh processes and give their CPU time (the JIT's compiler
included): on a shared machine the wall times are pessimistic, the CPU times much less.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import time
from pathlib import Path

import numpy as np

from rsea_design.smc import gait as gaitmod
from rsea_design.smc import prepare
from rsea_design.smc.metrics import trial_metrics
from rsea_design.smc.simulate import JIT_FLAGS, TrialRunner, build_step
from rsea_design.study.schema import load_study

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies/bae2011_rsea_smc.yaml"


def _oracle():
    """tests/smc/oracle.py (the plain-Python loop of the plant and the law), by its path."""
    spec = importlib.util.spec_from_file_location("smc_oracle", ROOT / "tests/smc/oracle.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _cpu_timed(fn, *args, repeat=3):
    """Best CPU time of the calling thread over ``repeat`` calls, best wall time, last output.

    A one-thread computation's CPU time does not count the time other processes hold the
    core, so a short compiled run and a long Python loop are measured alike on a loaded
    machine (their best wall times are not: the short one finds a quiet moment, the long
    one rarely does).
    """
    cpu = wall = np.inf
    out = None
    for _ in range(repeat):
        c0, t0 = time.thread_time(), time.perf_counter()
        out = fn(*args)
        cpu, wall = min(cpu, time.thread_time() - c0), min(wall, time.perf_counter() - t0)
    return cpu, wall, out


#: the plant's serial recurrence alone, as
#: :func:`rsea_design.models.friction.stick_slip_velocity_step` writes it (the stick and
#: zero-crossing selects, the law, the sensors and all I/O left out):
#: per substep theta_M -> net -> (w + h (net - a2 sgn w) / I) / (1 + h a3 / I) -> theta_M,
#: two dependent divisions; no compiled trial of this plant can beat this time
_FLOOR_C = r"""
#include <stdio.h>
#include <time.h>
static double sgn(double x) { return x < 0 ? -1.0 : x > 0 ? 1.0 : x; }
int main(void) {
  const double h = %(h)r, a1 = %(a1)r, a2 = %(a2)r, a3 = %(a3)r, inertia = %(inertia)r, k = %(k)r;
  double th = 0.0, w = 0.1, th_h = 0.01, u = 1.6, best = 1e9;
  for (int rep = 0; rep < 15; ++rep) {
    struct timespec t0, t1;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t0);
    for (long i = 0; i < %(n)dL; ++i) {
      double net = u + k * (th_h - th) - a1;
      w = (w + h * (net - a2 * sgn(w)) / inertia) / (1 + h * a3 / inertia);
      th = th + h * w;
    }
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t1);
    double dt = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
    if (dt < best) best = dt;
  }
  printf("%%.9f %%g\n", best, th + w);
  return 0;
}
"""


def _plant_floor(setup, n_samples: int) -> float | None:
    """Best CPU time [s] of the plant recurrence alone over ``n_samples`` samples (gcc
    ``JIT_FLAGS``), or None without a compiler."""
    import shutil
    import subprocess
    import tempfile

    if shutil.which("gcc") is None:
        return None
    a1, a2, a3, inertia, k = setup.plant
    src = _FLOOR_C % dict(h=setup.sample_time_s / setup.substeps, a1=a1, a2=a2, a3=a3,
                          inertia=inertia, k=k, n=n_samples * int(setup.substeps))
    with tempfile.TemporaryDirectory() as d:
        Path(d, "floor.c").write_text(src)
        subprocess.run(["gcc", *JIT_FLAGS, "floor.c", "-o", "floor"], cwd=d, check=True)
        out = subprocess.run([str(Path(d, "floor"))], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[0])


def main(trial_only: bool = False) -> None:
    study = load_study(STUDY)
    act, cfg = study.actuator, study.smc
    rows = []
    # 1. a 60 s trial
    log60 = gaitmod.repeat_strides(gaitmod.read_gait(cfg.gait.file,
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
    exact = " ".join(JIT_FLAGS)
    t = {}
    o3 = ("-O3", *JIT_FLAGS[1:])
    for key, jit, flags, fast in (("jit", True, None, False), ("-O2", True, ("-O2",), False),
                                  ("-O3", True, o3, False), ("fast", True, None, True),
                                  ("vm", False, None, False)):
        t0 = time.perf_counter()
        r = TrialRunner(prep.setup, prep.inputs, prep.x0, "sat", threads=1, jit=jit,
                        fast_math=fast, flags=flags)
        r.trial                  # compiled now: a single candidate then runs the compiled trial
        build = time.perf_counter() - t0
        t[key], wall, y = _cpu_timed(r.run, layer, repeat=7 if jit else 3)
        name = ("CasADi VM" if not jit else "JIT C -O3 + EXACT_FLAGS" if flags == o3
                else f"JIT C {' '.join(flags)}" if flags
                else f"JIT C JIT_FLAGS{' -ffast-math' if fast else ''}")
        note = f"wall {wall:.3f} s, build {build:.2f} s"
        if key == "jit":
            y_jit = y
        else:
            note += f", max |diff| {np.max(np.abs(y - y_jit)):.1e}"
        rows.append((f"60 s trial, {name} (mapaccum)", t[key], sim_s / t[key], note))
    # the oracle on its first 5 s, best of 3 as the compiled rows take their best
    n_py = int(5.0 / prep.setup.sample_time_s)
    oracle = _oracle()
    t_py, wall, yp = _cpu_timed(oracle.loop_trial, prep.setup, prep.inputs[:, :n_py], prep.x0,
                                layer[0], repeat=3)
    t_py, wall = t_py * n / n_py, wall * n / n_py
    same = float(np.max(np.abs(yp - y_jit[0][:, :n_py])))
    rows.append(("60 s trial, plain Python loop (from 5 s)", t_py, sim_s / t_py,
                 f"wall {wall:.3f} s, max |diff| {same:.1e}"))
    for key, name in (("jit", "JIT_FLAGS"), ("-O2", "-O2"), ("fast", "-ffast-math")):
        rows.append((f"  ratio JIT {name} / Python loop", t_py / t[key], None, "x faster"))
    t_floor = _plant_floor(prep.setup, n)
    if t_floor is not None:
        rows.append(("60 s trial, the plant's recurrence alone (C, a floor)", t_floor,
                     sim_s / t_floor, f"{t_py / t_floor:.0f}x the Python loop at most"))
    # the naive way: the compiled step called from Python once per sample
    step = build_step(prep.setup, "sat")
    x = np.asarray(prep.x0, dtype=float)
    n_st = int(2.0 / prep.setup.sample_time_s)
    c0 = time.thread_time()
    for i in range(n_st):
        x, _ = step(x, prep.inputs[:, i], layer[0])
    t_step = (time.thread_time() - c0) * n / n_st
    rows.append(("60 s trial, CasADi step called per sample (from 2 s)", t_step, sim_s / t_step,
                 ""))
    rows.append(("  ratio JIT JIT_FLAGS / per-sample step calls", t_step / t["jit"], None,
                 "x faster"))
    print(f"JIT_FLAGS: {exact}; 60 s trial rows: CPU time of the one thread, best of 7 "
          f"(load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    print(f"walking trial: {sim_s / t['jit']:.0f}x real time (JIT C JIT_FLAGS, one thread), "
          f"{t_py / t['jit']:.0f}x the plain-Python loop")
    if trial_only:
        _print(rows)
        return
    # 2. one map over >= 200 candidates on the study's walk
    prep15 = prepare(cfg, act.params)
    from rsea_design.smc.design import varying_grid

    cands = varying_grid(cfg, 9, 5)[:225]
    s15 = prep15.inputs.shape[1] * prep15.setup.sample_time_s
    for threads in (1, 2):
        r15 = TrialRunner(prep15.setup, prep15.inputs, prep15.x0, "sat", threads=threads)
        r15.run(cands[:r15.chunk])                   # first call of the map
        t0 = time.perf_counter()
        y = r15.run(cands)
        trial_metrics(y[:, 0], y[:, 1], prep15.tau_d, prep15.walk.stance, prep15.valid,
                      prep15.setup.sample_time_s)
        dt = time.perf_counter() - t0
        how = "thread x2" if threads > 1 else "serial"
        rows.append((f"{len(cands)} candidates x {s15:.0f} s (map {how}) + metrics",
                     dt, len(cands) * s15 / dt, f"{len(cands) / dt:.0f} candidates/s"))
    _print(rows)
    design_rows(int(_arg("--repeat", 1)), _arg("--vs", None))


#: a fresh process: the study's design_smc (its CPU with the JIT's compiler, a child process)
_DESIGN = """
import json, resource, sys, time
from rsea_design.smc import design, design_smc
searches = []
real_init = design._Search.__init__
def counted(self, *a, **k):
    real_init(self, *a, **k)
    searches.append(self)
design._Search.__init__ = counted
try:        # a tree (--vs) from before the smc section was the study's own (issue 24)
    from rsea_design.smc import load_smc_config
    act, cfg = load_smc_config(sys.argv[1])
    where = {"config_path": sys.argv[1]}
except ImportError:
    from rsea_design.study.schema import load_study
    study = load_study(sys.argv[1])
    act, cfg, where = study.actuator, study.smc, {}
def cpu():
    return sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF),
                                                  resource.getrusage(resource.RUSAGE_CHILDREN)))
c0, t0 = cpu(), time.perf_counter()
d = design_smc(cfg, act.params, **where)
print(json.dumps({"wall": time.perf_counter() - t0, "cpu": cpu() - c0, "n": d.n_candidates,
                  "simulated": searches[0].n_simulated, "cost": d.cost,
                  "layers": [d.phi_swing, d.phi_stance, d.transition_s],
                  "dense": d.dense_grid_best_cost}))
"""

#: a fresh process: the whole study, uncached (``rsea-design run --force``'s run_study)
_STUDY = """
import json, resource, sys, tempfile, time
t0 = time.perf_counter()
from rsea_design.study import run_study
t1 = time.perf_counter()
with tempfile.TemporaryDirectory() as tmp:
    r = run_study(sys.argv[1], tmp, force=True, quiet=True)
cpu = sum(x.ru_utime + x.ru_stime for x in (resource.getrusage(resource.RUSAGE_SELF),
                                             resource.getrusage(resource.RUSAGE_CHILDREN)))
print(json.dumps({"wall": time.perf_counter() - t0, "run_study": time.perf_counter() - t1,
                  "cpu": cpu, "stages": r.seconds}))
"""


def _fresh(code: str, tree: str | None) -> dict:
    """Run ``code`` on the study in a fresh process, of this checkout or of ``tree`` (another
    checkout's root, first on the import path: the figures before a change, same venv)."""
    import json
    import subprocess

    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(Path(tree).resolve()),
                                             *filter(None, [env.get("PYTHONPATH")])])
    out = subprocess.run([sys.executable, "-c", code, str(STUDY)], capture_output=True,
                         text=True, check=True, env=env, cwd=str(tree or ROOT))
    got = json.loads(out.stdout.strip().splitlines()[-1])
    got["load"] = os.getloadavg()[0]
    return got


def design_rows(repeat: int = 1, vs: str | None = None) -> None:
    """3. design_smc on the study and 4. the whole study uncached, each in fresh processes
    (compiling as a fresh process does), ``repeat`` times; with ``vs`` (another checkout, e.g.
    ``git archive main``'s files) its figures beside, run in turn (A B A B: the load drifts).
    CPU includes the JIT's C compiler (a child process): on a loaded machine it is the
    steadier figure; wall times there are the share of the cores each run got."""
    import statistics as st

    trees = [("now", None)] + ([("before", vs)] if vs else [])
    for title, code in (("design_smc on the study", _DESIGN),
                        ("the whole study, uncached (run_study --force, fresh process)", _STUDY)):
        got = {name: [] for name, _ in trees}
        for _ in range(repeat):
            for name, tree in trees:
                got[name].append(_fresh(code, tree))
        print(f"{title}: median of {repeat}")
        for name, runs in got.items():
            wall = st.median(r["wall"] for r in runs)
            cpu = st.median(r["cpu"] for r in runs)
            load = st.median(r["load"] for r in runs)
            r = runs[-1]
            if "cost" in r:
                what = (f"{r['n']} candidates, {r['simulated']} simulated, cost {r['cost']:.6f}, "
                        f"layers {' / '.join(f'{v:.4f}' for v in r['layers'])}, dense grid "
                        f"{r['dense']:.6f}")
            else:
                what = (f"run_study {st.median(x['run_study'] for x in runs):.1f} s: "
                        + ", ".join(f"{k} {v:.1f}" for k, v in r["stages"].items()))
            print(f"  {name:<7} wall {wall:6.2f} s (range {min(x['wall'] for x in runs):.2f}-"
                  f"{max(x['wall'] for x in runs):.2f})  CPU {cpu:6.2f} s  load {load:4.1f}  {what}")


def _arg(name: str, default):
    return sys.argv[sys.argv.index(name) + 1] if name in sys.argv else default


def _print(rows) -> None:
    print(f"{'case':<58}{'time [s]':>10}{'x real time':>13}  note")
    for name, t, rt, note in rows:
        rts = f"{rt:13.0f}" if rt is not None else f"{'':>13}"
        ts = f"{t:10.4f}" if rt is not None else f"{t:10.0f}"
        print(f"{name:<58}{ts}{rts}  {note}")


if __name__ == "__main__":
    if "--design" in sys.argv[1:]:
        design_rows(int(_arg("--repeat", 1)), _arg("--vs", None))
    else:
        main(trial_only="--trial" in sys.argv[1:])
