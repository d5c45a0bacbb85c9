"""``rsea-design import KIND FILE... --out LOG.csv``: convert foreign data to the log format."""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from ..atomic import atomic_write, check_outputs
from ..errors import InputError, OutputError
from . import print_json

ORDER = 11

_EPILOG = """\
kinds (one FILE each, except epos --steady-state):
  epos        Maxon EPOS Studio recorder export (';'-separated; ms, rpm, %)
              -> t, omega_m [rad/s] = sign*rpm*pi/30, tau_m [N m] = sign*%/100*nominal
              (sign -1 and nominal 9.84e-3 N m by default, as the TRO 2021 authors convert).
              With --steady-state, several constant-speed runs give a speed/torque map
              written as JSON to --out (mean speed and torque per run, outliers dropped by
              a median/MAD rule on torque; SteadyStateMap keys: speed_rad_s, torque_Nm,
              torque_std_Nm, n_samples, n_dropped, source_files, outlier, metadata).
  gaitprint   NONAN GaitPrint CSV -> t, theta_h [rad] (knee flexion), theta_hip [rad],
              contact (0/1 from 0/1000); --side rt|lt.
  fukuchi     Fukuchi 2018 treadmill force text (tab-separated, Time = frame at 300 Hz)
              -> t, grf [N] (vertical Fy of the side's belt: lt = belt 1, rt = belt 2;
              --belts sum adds both). Swing-phase offsets are measured, not removed.
  motorbench  motor-bench multisine CSV -> t, i_m [A] (measured current), theta_m [rad]
              (--output motor: motor encoder; load: minus the load encoder).
  csv         any lab logger's delimited text, with --mapping MAP.yaml saying which
              column is which log column, in which unit (s, ms, N m, mN m, rad, deg,
              counts with counts_per_rev, rpm, A, N, ...), with scale, sign and offset,
              and which experiment the log is (docs/guide/your-actuator.md;
              `rsea-design init` writes a commented template, import_mapping.yaml).

Every log carries metadata lines saying where the data came from (source_file, dataset,
citation, license from a SOURCE.md beside the file) and the conversions applied.
The output is written atomically. --json prints the summary: {out, kind, sources,
columns, samples, rate_hz, duration_s, metadata} (for --steady-state: {out, kind,
sources, runs, speed_min_rad_s, speed_max_rad_s, metadata}).
"""


def register(subparsers) -> None:
    """Add the ``import`` subcommand."""
    p = subparsers.add_parser(
        "import", help="convert measured data in foreign formats to the log format",
        description="Convert EPOS, GaitPrint, Fukuchi force-plate and motor-bench files "
                    "to the project's time-series log format (SI units, metadata).",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", metavar="KIND", help="epos, gaitprint, fukuchi, motorbench or csv")
    p.add_argument("files", nargs="+", metavar="FILE", help="input file(s)")
    p.add_argument("--out", required=True, metavar="LOG.csv",
                   help="output log (CSV; JSON for epos --steady-state)")
    p.add_argument("--side", metavar="{rt,lt}", help="gaitprint, fukuchi: leg, rt (default) or lt")
    p.add_argument("--belts", metavar="{side,sum}",
                   help="fukuchi: 'side' (default: the side's belt) or 'sum'")
    p.add_argument("--rate-hz", type=float, help="fukuchi: frame rate (default 300)")
    p.add_argument("--output", dest="output_angle", metavar="{motor,load}",
                   help="motorbench: angle that becomes theta_m, 'motor' (default) or 'load'")
    p.add_argument("--sign", type=float, help="epos: sign of speed and torque (default -1)")
    p.add_argument("--nominal-torque-Nm", type=float, dest="nominal_torque_Nm",
                   help="epos: the motor's nominal torque, 100 %% (default 9.84e-3)")
    p.add_argument("--steady-state", action="store_true",
                   help="epos: combine constant-speed runs into a speed/torque map (JSON)")
    p.add_argument("--outlier", type=float,
                   help="epos --steady-state: outlier threshold in robust std (default 8)")
    p.add_argument("--mapping", metavar="MAP.yaml",
                   help="csv: the mapping file (columns, units, signs, experiment)")
    p.add_argument("--digits", type=int, help="significant digits in the CSV (default: full)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


_OPTION_FLAGS = {"side": "--side", "belts": "--belts", "rate_hz": "--rate-hz",
                 "output": "--output", "sign": "--sign",
                 "nominal_torque_Nm": "--nominal-torque-Nm", "mapping": "--mapping"}


def run(args) -> int:
    """Convert, write atomically, print a one-line (or JSON) summary."""
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    import numpy as np
    from ..io.importers import KINDS, import_file, steady_state_map

    check_outputs(args.out, [*args.files, args.mapping], flag="--out")

    given = {"side": args.side, "belts": args.belts, "rate_hz": args.rate_hz,
             "output": args.output_angle, "sign": args.sign,
             "nominal_torque_Nm": args.nominal_torque_Nm, "mapping": args.mapping}
    options = {k: v for k, v in given.items() if v is not None}
    kind = args.kind.lower()
    if kind in KINDS:
        bad = [k for k in options if k not in KINDS[kind].OPTIONS]
        if bad:
            raise InputError(f"{_OPTION_FLAGS[bad[0]]} does not apply to {kind}; its options: "
                             f"{', '.join(_OPTION_FLAGS[o] for o in KINDS[kind].OPTIONS)}")
    if args.steady_state or args.outlier is not None:
        if kind != "epos" or not args.steady_state:
            raise InputError("--steady-state/--outlier apply to 'epos' only, together")
        if args.outlier is not None:
            options["outlier"] = args.outlier
        if not args.out.lower().endswith(".json"):
            raise InputError(f"--out {args.out}: a steady-state map is written as JSON; "
                             "expected a file name ending in .json")
        smap = steady_state_map(args.files, **options)
        out = atomic_write(args.out, smap.to_json() + "\n")
        summary = {"out": str(out), "kind": "epos-steady-state", "sources": list(args.files),
                   "runs": len(smap.speed_rad_s), "speed_min_rad_s": min(smap.speed_rad_s),
                   "speed_max_rad_s": max(smap.speed_rad_s), "metadata": smap.metadata}
        if args.json:
            print_json(summary)
        else:
            print(f"wrote {out}: steady-state map of {summary['runs']} runs, speed "
                  f"{summary['speed_min_rad_s']:.4g}..{summary['speed_max_rad_s']:.4g} rad/s, "
                  f"outliers dropped: {smap.metadata['outliers_dropped']}")
        return 0
    if not args.out.lower().endswith(".csv"):
        raise InputError(f"--out {args.out}: logs are written as CSV; expected a file name "
                         "ending in .csv")
    if args.digits is not None and not 1 <= args.digits <= 17:
        raise InputError(f"--digits: found {args.digits}, expected 1 to 17 significant digits")
    log = import_file(kind, args.files, **options)
    if args.digits is not None:
        _check_digits(log, args.digits, np)
    out = _write_valid_log(args.out, log, args.digits, kind, args.files)
    t = np.asarray(log["t"])
    rate = float(1.0 / np.median(np.diff(t))) if len(t) > 1 else None
    dur = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    summary = {"out": str(out), "kind": kind, "sources": list(args.files),
               "columns": list(log.columns), "samples": log.n_samples, "rate_hz": rate,
               "duration_s": dur, "metadata": dict(log.metadata)}
    if args.json:
        print_json(summary)
    else:
        rate_s = f"{rate:.6g} Hz" if rate else "rate unknown"
        print(f"wrote {out}: {kind} from {', '.join(args.files)}, columns "
              f"{','.join(log.columns)}, {log.n_samples} samples, {rate_s}, {dur:.6g} s")
    return 0


def _check_digits(log, digits: int, np) -> None:
    """Refuse a ``--digits`` that would make the written time column not strictly increasing."""
    t = np.asarray(log["t"], dtype=float)

    def rounded(d: int) -> np.ndarray:
        return np.array([float(f"{x:.{d}g}") for x in t])

    if t.size < 2 or np.all(np.diff(rounded(digits)) > 0):
        return
    need = next((d for d in range(digits + 1, 18) if np.all(np.diff(rounded(d)) > 0)), 17)
    k = int(np.argmax(np.diff(rounded(digits)) <= 0))
    raise InputError(f"--digits {digits}: column 't' would not stay strictly increasing (data rows "
                     f"{k + 1} and {k + 2} both written as {rounded(digits)[k]:g} s); expected "
                     f"--digits {need} or more for this log")


def _write_valid_log(out, log, digits, kind: str, sources):
    """Write the log only if the file as written passes ``rsea-design validate``.

    The CSV is written to a temporary file beside ``out``, validated there (the same
    check as ``validate``), then renamed onto ``out``: a refused log leaves ``out`` as
    it was.
    """
    from ..io import write_log
    from ..io.validate import validate_table
    out = Path(out)
    check_outputs([out], sources, flag="--out")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmpdir = tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent)
    except OSError as err:
        raise OutputError(f"--out {out}: cannot write ({err.strerror or err}); expected a path "
                          "in a writable folder") from err
    tmp = Path(tmpdir) / out.name
    try:
        write_log(tmp, log, digits=digits)
        problems = validate_table(tmp).problems
        if problems:
            first = problems[0].replace(str(tmp), str(out))
            more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
            raise InputError(f"import {kind}: the log converted from {', '.join(map(str, sources))} "
                             f"would not pass 'rsea-design validate', not written: {first}{more}")
        try:
            os.replace(tmp, out)
        except OSError as err:
            raise OutputError(f"--out {out}: cannot write ({err.strerror or err}); expected a "
                              "writable file path") from err
    finally:
        if tmp.exists():
            tmp.unlink()
        os.rmdir(tmpdir)
    return out
