"""``rsea-design bench``: run the virtual test bench and write its logs."""

from __future__ import annotations

import argparse

ORDER = 20


def register(subparsers) -> None:
    from ..bench.experiments import EXPERIMENTS

    p = subparsers.add_parser(
        "bench", help="run virtual bench experiments and write their logs (CSV)",
        description="Run experiments on the virtual test bench (sampled nonlinear rig: ZOH, encoder "
                    "quantization, noise, torque saturation, current-loop lag, stick-slip, true worm "
                    "friction) and write one CSV log per experiment (closed_loop_frf: one per "
                    "amplitude 0.2 ... 1.0 N m). With --check, regenerate into a temporary folder "
                    "and compare with the files in --out: text metadata exactly, numeric "
                    "metadata and columns within one unit in the 7th significant digit (the "
                    "precision the logs are written with); one line per file on stderr with "
                    "its largest difference, the column and row; exit 2 on any difference "
                    "beyond it. On the machine that wrote them the logs are byte-identical.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("experiment", choices=[*EXPERIMENTS, "all"], metavar="EXPERIMENT",
                   help=f"one of {', '.join(EXPERIMENTS)}, or all")
    p.add_argument("--out", required=True, metavar="DIR", help="folder of the logs")
    p.add_argument("--seed", type=int, default=0, help="seed of every random sequence")
    p.add_argument("--check", action="store_true",
                   help="do not write; verify that DIR holds the logs the seed regenerates (numbers "
                        "within one unit in the 7th significant digit)")
    p.set_defaults(func=run)


def run(args) -> int:
    import sys

    from ..bench.logs import check_logs, write_bench_logs
    from . import print_json

    names = None if args.experiment == "all" else [args.experiment]
    if args.check:
        checks = check_logs(args.out, names, seed=args.seed)
        for c in checks:
            print(f"rsea-design bench: {c.summary()}", file=sys.stderr)
            for p in c.problems:
                print(f"rsea-design bench: {c.path}: {p}", file=sys.stderr)
        if any(not c.ok for c in checks):
            return 2
        print_json({"check": "ok", "out": args.out, "seed": args.seed,
                    "files": [c.to_dict() for c in checks]})
        return 0
    paths = write_bench_logs(args.out, names, seed=args.seed)
    print_json({"written": [str(p) for p in paths], "seed": args.seed})
    return 0
