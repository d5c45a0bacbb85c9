"""``rsea-design bench``: run the virtual test bench and write its logs."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

from ..atomic import check_outputs
from ..bench import EXPERIMENTS     # the package is light: its modules load on first use
from ..errors import ConfigError
from . import print_json

ORDER = 20


def register(subparsers) -> None:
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
    p.add_argument("--params", metavar="NAME|FILE", default=None,
                   help="the actuator's parameter set (a shipped name or a YAML file, e.g. one "
                        "written by 'rsea-design init'); default: the shipped set of each "
                        "experiment's actuator (an RSEA set runs only 'friction', a cRSEA set "
                        "the others)")
    p.add_argument("--rig", metavar="NAME", default=None,
                   help="the bench (rsea_design.bench.rig.RIG_NAMES); default: the actuator's")
    p.add_argument("--worm-mu", type=float, default=None, metavar="MU",
                   help="cRSEA: the rig's true worm friction mu (default: the rig's, 0.2)")
    p.add_argument("--check", action="store_true",
                   help="do not write; verify that DIR holds the logs the seed regenerates (numbers "
                        "within one unit in the 7th significant digit)")
    p.set_defaults(func=run)


def run(args) -> int:
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from ..bench.logs import check_logs, log_files, write_bench_logs

    names = None if args.experiment == "all" else [args.experiment]
    if args.check and (args.params or args.rig or args.worm_mu is not None):
        raise ConfigError("--check compares with the shipped logs; drop --params, --rig and "
                          "--worm-mu")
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
    check_outputs([Path(args.out) / f[0] for f in log_files(names)], args.params,
                  root=args.out, flag="--out")
    if args.params is None and args.rig is None and args.worm_mu is None:
        paths = write_bench_logs(args.out, names, seed=args.seed)
    else:
        paths = _write_custom(args, names)
    print_json({"written": [str(p) for p in paths], "seed": args.seed})
    return 0


def _write_custom(args, names) -> list:
    """The logs of a user's actuator (--params) on a named rig (--rig, --worm-mu)."""
    from ..bench.experiments import _ACTUATOR, run_experiment
    from ..bench.logs import DIGITS, log_files
    from ..bench.rig import default_rig, drive_rig
    from ..io import write_log
    from ..params import load_params
    params = load_params(args.params) if args.params else None
    kind = None if params is None else {"rsea_params": "rsea", "crsea_params": "crsea"}[params.kind]
    files = log_files(names)
    if kind is not None:
        if names is None:           # 'all': the experiments of this actuator
            files = [f for f in files if _ACTUATOR[f[1]] == kind]
        bad = [f[1] for f in files if _ACTUATOR[f[1]] != kind]
        if bad:
            raise ConfigError(f"--params {args.params}: a {kind} parameter set; experiment "
                              f"'{bad[0]}' runs the {_ACTUATOR[bad[0]]} actuator")
    if args.worm_mu is not None and not (math.isfinite(args.worm_mu) and 0 <= args.worm_mu <= 1):
        raise ConfigError(f"--worm-mu: found {args.worm_mu:g}, expected a friction coefficient "
                          "in [0, 1]")
    out = []
    for fname, exp, opts in files:
        # a user's actuator runs on its own drive (sample time, delay, current loop, encoders,
        # limit, filters: the parameter set's drive), on the shipped bench's other settings;
        # --rig names a bench whose drive is its own
        rig = default_rig(args.rig) if args.rig else default_rig(_ACTUATOR[exp])
        if params is not None and not args.rig:
            rig = drive_rig(rig, params.drive, keep_step=True)
        if rig.actuator != _ACTUATOR[exp]:
            raise ConfigError(f"--rig {args.rig}: a {rig.actuator} rig; experiment '{exp}' runs "
                              f"the {_ACTUATOR[exp]} actuator")
        if args.worm_mu is not None:
            if rig.actuator != "crsea":
                raise ConfigError("--worm-mu: the worm friction of a cRSEA rig; experiment "
                                  f"'{exp}' runs the RSEA")
            rig = dataclasses.replace(rig, worm_mu_true=float(args.worm_mu))
        log = run_experiment(exp, params=params, rig=rig, seed=args.seed, **opts)
        out.append(write_log(Path(args.out) / fname, log, digits=DIGITS))
    return out
