"""``rsea-design frf LOG... --out DIR``: FRF files (with coherence) from excitation logs."""

from __future__ import annotations

import argparse
import math
from collections import Counter
from pathlib import Path

from ..atomic import check_outputs, child_path
from ..errors import InputError
from . import print_json

ORDER = 21

_EPILOG = """\
Each LOG gives one FRF file DIR/<log name>_frf.csv (w [rad/s], re, im, coherence;
metadata: method, input, output and, for sine dwells, amplitude_Nm), so a set of
sine-dwell logs at several excitation amplitudes gives one FRF per amplitude. Output
names come from the log's file name only: logs sharing a file name (in different
folders) give <log name>_1_frf.csv, <log name>_2_frf.csv, ... in the order given.
An output that would overwrite one of the LOGs is refused.

The method follows the log:
  - metadata dwell_w_rad_s / dwell_start_s / dwell_end_s (sine dwell, e.g. the bench's
    closed_loop_frf): Fourier coefficients of input and output at each dwell frequency
    over its settled segment; coherence = sinusoid-fit quality;
  - metadata period_samples or --period-samples (periodic multisine): H1 averaged over
    the periods at the excited lines, with coherence across periods; the last period is
    dropped with --drop-last or the log's metadata 'drop_last_period: true' (the FRF's
    metadata then says last_period_dropped: true);
  - otherwise (chirp, noise): Welch H1 with magnitude-squared coherence.
Input and output columns come from the log's 'input'/'output' metadata, else
--input/--output (default tau_m -> theta_m).

--json lists the files written: [{log, frf, method, amplitude_Nm, n_lines, w_min_rad_s,
w_max_rad_s}].
"""


def register(subparsers) -> None:
    """Add the ``frf`` subcommand."""
    p = subparsers.add_parser(
        "frf", help="estimate FRF files (with coherence) from sine-dwell, multisine or chirp logs",
        description="Estimate frequency responses from excitation logs and write them as FRF files.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("logs", nargs="+", metavar="LOG", help="excitation logs")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the FRF files")
    p.add_argument("--input", default=None, help="input column (default from metadata, else tau_m)")
    p.add_argument("--output", default=None, help="output column (default from metadata, else theta_m)")
    p.add_argument("--nperseg", type=int, default=None, help="Welch segment length [samples]")
    p.add_argument("--period-samples", type=int, default=None, help="samples per period (multisine)")
    p.add_argument("--drop-last", action="store_true", help="drop the last period (multisine)")
    p.add_argument("--json", action="store_true", help="list the files written as JSON")
    p.set_defaults(func=run)


def study_of(args) -> dict:
    """The one-section study (a YAML mapping) of the flags: ``identify.frf`` with the logs and a
    key per flag given (``identify.frf.*``); the command runs it and writes an FRF file per log."""
    keys = ("input", "output", "nperseg", "period_samples")
    sec = {"logs": list(args.logs), **{k: getattr(args, k) for k in keys if getattr(args, k) is not None}}
    if args.drop_last:
        sec["drop_last"] = True
    return {"name": "frf", "identify": {"frf": sec}}


def run(args) -> int:
    """Estimate (the study's identify.frf stage on :func:`study_of`) and write one FRF file per log."""
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from ..identify.frf import is_frf_file
    from ..io import write_frf
    from ..study.stages import run_command_study

    out_dir = Path(args.out)
    # output names come from each input's own file name, numbered when two share it; never
    # from the log's content (metadata such as amplitude_Nm is data, not a path)
    targets = [child_path(out_dir, name) for name in output_names(args.logs)]
    check_outputs(targets, args.logs, root=out_dir, flag="--out")
    for path in args.logs:
        if Path(path).is_file() and is_frf_file(path):
            raise InputError(f"{path}: is an FRF file (columns w and re, im or mag_db, phase_deg), "
                             "not a log; expected a time-series log (t and the input and output "
                             "columns) to estimate an FRF from")
        if not Path(path).exists():
            raise InputError(f"{path}: no such file")
    frfs = zip(args.logs, run_command_study(study_of(args), "frf")["identify.frf"].to_frfs())
    written = []
    for (path, frf), target in zip(frfs, targets):
        meta = dict(frf.metadata)
        meta["source_log"] = str(path)
        target = write_frf(target, type(frf)(frf.w_rad_s, frf.response, frf.coherence,
                                             meta, frf.source))
        written.append({"log": str(path), "frf": str(target), "method": frf.metadata.get("method", ""),
                        "amplitude_Nm": _amplitude(frf.metadata.get("amplitude_Nm")),
                        "n_lines": int(len(frf.w_rad_s)), "w_min_rad_s": float(frf.w_rad_s.min()),
                        "w_max_rad_s": float(frf.w_rad_s.max())})
    if args.json:
        print_json(written)
        return 0
    for w in written:
        amp = "" if w["amplitude_Nm"] is None else f", {w['amplitude_Nm']:g} N m"
        print(f"{w['frf']}: {w['method']}{amp}, {w['n_lines']} lines, {w['w_min_rad_s']:.4g} to "
              f"{w['w_max_rad_s']:.4g} rad/s (from {w['log']})")
    return 0


def output_names(logs) -> list[str]:
    """``<stem>_frf.csv`` per log, from the log's own file name; ``<stem>_<k>_frf.csv``
    (k = 1, 2, ... in the order given) for every log whose stem another log shares.

    >>> output_names(["a/run.csv", "b/run.csv", "c/other.csv"])
    ['run_1_frf.csv', 'run_2_frf.csv', 'other_frf.csv']
    """
    stems = [Path(p).stem or "log" for p in logs]
    count = Counter(stems)
    seen: Counter = Counter()
    names = []
    for stem in stems:
        if count[stem] > 1:
            seen[stem] += 1
            names.append(f"{stem}_{seen[stem]}_frf.csv")
        else:
            names.append(f"{stem}_frf.csv")
    taken = Counter(names)
    if len(taken) != len(names):  # e.g. logs 'run_1.csv' and two 'run.csv': refuse, do not guess
        dup = sorted(n for n, c in taken.items() if c > 1)
        raise InputError(f"frf: the logs would give the same output name(s) {', '.join(dup)}; "
                         "expected logs with distinct file names")
    return names


def _amplitude(value) -> float | None:
    """The log's amplitude_Nm as a number (None when absent or not a finite number)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None
