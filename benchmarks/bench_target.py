"""Instructions per controller step on the emulated Cortex-M3 (``export --verify --target``).

    python benchmarks/bench_target.py [RESULTS ...]

RESULTS: study results (e.g. ``rsea-design run studies/kong2012_crsea.yaml --out K`` then
``K``); default the export tests' designs (the [TMECH12] paper's Q at 1 kHz, K_P = 2, and the
[JMD11] SMC of ``rsea_design.export.examples``). For each design and precision it runs the
whole verify trajectories in ``qemu-system-arm -M lm3s6965evb`` and prints the worst step's
instructions (counted in the emulator by the TCG plugin), p99, mean, the share of the sample
period at the LM3S8962's 50 MHz and CPI 1.0-1.5, flash, RAM and stack. ``BEFORE`` are the
same measurements of the two demo studies' designs at commit 00336f1 (before issue 29's
cheaper steps: CasADi's branches as sums of float-conditioned terms, a double Q cascade,
divisions by constants in the SMC step), with this harness.
"""

from __future__ import annotations

import sys
import time

from rsea_design.export import load_design, render_files
from rsea_design.export.examples import paper_smc_results
from rsea_design.export.target import require_tools, verify_on_target

#: worst step [instructions] at 00336f1 (kong2012_crsea: 4 kHz, 2 Q sections; bae2011_rsea_smc)
BEFORE = {("kong2012_crsea", "torque_loop", "float"): 3945,
          ("kong2012_crsea", "torque_loop", "double"): 4543,
          ("bae2011_rsea_smc", "smc", "float"): 6238,
          ("bae2011_rsea_smc", "smc", "double"): 12047}


def _designs(args):
    if args:
        return [(a, load_design(a)) for a in args]
    sys.path.insert(0, "tests/export")
    from conftest import synthesis_results       # the export tests' torque-loop design
    return [("paper torque loop (1 kHz)", load_design(synthesis_results())),
            ("paper SMC (1 kHz)", load_design(paper_smc_results()))]


def main(argv: list[str]) -> int:
    require_tools()
    rows = []
    for name, d in _designs(argv):
        for precision in ("float", "double"):
            t0 = time.perf_counter()
            rep = verify_on_target(d, render_files(d, precision), precision)
            before = next((v for (s, c, p), v in BEFORE.items()
                           if s == (d.study_name or "") and c == d.controller and p == precision), None)
            lo, hi = rep.share_of_period
            rows.append((f"{name}: {d.controller}", precision, before, rep.insn_max, rep.insn_p99,
                         max(r.insn_mean for r in rep.trajectories), f"{100 * lo:.1f}-{100 * hi:.1f}",
                         rep.flash_bytes, rep.ram_bytes, rep.stack_bytes,
                         all(r.identical_to_host for r in rep.trajectories),
                         max(r.check.relative_error for r in rep.trajectories),
                         time.perf_counter() - t0))
    w = max(len(r[0]) for r in rows)
    print(f"{'design':<{w}} {'prec':>6} {'before':>7} {'max':>7} {'p99':>7} {'mean':>7} "
          f"{'% period':>10} {'flash':>6} {'RAM':>5} {'stack':>5} {'=host':>5} {'err/rng':>8} {'s':>5}")
    for r in rows:
        b = f"{r[2]:,d}" if r[2] else "-"
        print(f"{r[0]:<{w}} {r[1]:>6} {b:>7} {r[3]:>7,d} {r[4]:>7,d} {r[5]:>7,.0f} {r[6]:>10} "
              f"{r[7]:>6d} {r[8]:>5d} {r[9]:>5d} {'bits' if r[10] else 'NO':>5} {r[11]:>8.1e} "
              f"{r[12]:>5.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
