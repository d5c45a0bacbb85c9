"""``rsea-design frf LOG... --out DIR``: FRF files (with coherence) from excitation logs."""

from __future__ import annotations

import argparse
from pathlib import Path

ORDER = 21

_EPILOG = """\
Each LOG gives one FRF file DIR/<log name>_frf.csv (w [rad/s], re, im, coherence;
metadata: method, input, output and, for sine dwells, amplitude_Nm), so a set of
sine-dwell logs at several excitation amplitudes gives one FRF per amplitude.

The method follows the log:
  - metadata dwell_w_rad_s / dwell_start_s / dwell_end_s (sine dwell, e.g. the bench's
    closed_loop_frf): Fourier coefficients of input and output at each dwell frequency
    over its settled segment; coherence = sinusoid-fit quality;
  - metadata period_samples or --period-samples (periodic multisine): H1 averaged over
    the periods at the excited lines, with coherence across periods;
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


def run(args) -> int:
    """Estimate and write one FRF file per log."""
    from ..errors import InputError
    from ..identify.frf import frf_from_file_or_log, is_frf_file
    from ..io import read_log, write_frf
    from . import print_json

    out_dir = Path(args.out)
    written = []
    frfs = []
    for path in args.logs:
        if Path(path).is_file() and is_frf_file(path):
            raise InputError(f"{path}: is an FRF file (columns w and re, im or mag_db, phase_deg), "
                             "not a log; expected a time-series log (t and the input and output "
                             "columns) to estimate an FRF from")
        log = read_log(path)
        frf = frf_from_file_or_log(log, input=args.input, output=args.output, nperseg=args.nperseg,
                                   period_samples=args.period_samples, drop_last=args.drop_last)
        frfs.append((path, frf))
    names = [Path(p).stem for p, _ in frfs]
    for (path, frf), stem in zip(frfs, names):
        if names.count(stem) > 1 and "amplitude_Nm" in frf.metadata:
            stem = f"{stem}_{frf.metadata['amplitude_Nm']}Nm"
        meta = dict(frf.metadata)
        meta["source_log"] = str(path)
        target = write_frf(out_dir / f"{stem}_frf.csv", type(frf)(frf.w_rad_s, frf.response, frf.coherence,
                                                                  meta, frf.source))
        amp = frf.metadata.get("amplitude_Nm")
        written.append({"log": str(path), "frf": str(target), "method": frf.metadata.get("method", ""),
                        "amplitude_Nm": float(amp) if amp is not None else None,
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
