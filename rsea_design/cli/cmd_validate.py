"""``rsea-design validate FILE...``: check logs and FRF files against the formats."""

from __future__ import annotations

import argparse
import sys

from . import print_json

ORDER = 10

_EPILOG = """\
Each FILE is a time-series log or a frequency-response file (CSV or MATLAB .mat);
the kind is detected from the columns (a 'w' column: FRF file).

Time-series log: optional leading metadata lines '# key: value', one header row,
SI columns t [s] (required, strictly increasing, uniform within 1 %), tau_m, theta_m,
theta_h, tau_d, tau_o, omega_m, i_m, grf, contact (0/1), theta_hip; at least 100 rows.
Columns with other names are allowed unless they look like a misspelt or unit-suffixed
standard column (tau_mm, theta_M, tau_m_mNm); declare deliberate ones in
'# extra_columns: name1, name2'.
FRF file: w [rad/s] (positive, increasing) and re,im or mag_db,phase_deg; optional
coherence in [0, 1].
JSON (.json), recognised by their keys and checked by their loaders: an uncertainty
weight W(s) (num, den: 'rsea-design uncertainty --json' or --out), a steady-state
friction map (speed_rad_s, torque_Nm: 'rsea-design import epos --steady-state'), a
torque controller ('rsea-design synthesize --out', or its --json summary).
Only regular files are read (not folders, FIFOs or devices), at most 2 GiB (JSON 64 MiB).

Exit status: 0 when every file is valid (one summary line per file: kind, columns,
samples, rate, duration); 2 when any is not (one line per problem, on stderr, and
the summary of the valid files on stdout). --json prints the reports instead:
a list of {path, kind, columns, samples, rate_hz, duration_s, problems,
w_min_rad_s, w_max_rad_s, description}.
"""


def register(subparsers) -> None:
    """Add the ``validate`` subcommand."""
    p = subparsers.add_parser(
        "validate", help="check log / FRF files against the formats, listing every problem",
        description="Check time-series logs and FRF files (CSV or .mat) against the "
                    "project's formats and list every problem found.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files", nargs="+", metavar="FILE", help="log or FRF files (.csv, .mat) or JSON files (.json)")
    p.add_argument("--json", action="store_true", help="print the reports as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    """Validate every file; print summaries or problems; 0 if all valid, else 2."""
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from ..validate import validate_files

    reports = validate_files(args.files)
    bad = [r for r in reports if r.problems]
    if args.json:
        print_json(reports)
        return 2 if bad else 0
    for r in reports:
        if r.problems:
            for p in r.problems:
                print(p, file=sys.stderr)
        else:
            print(r.summary())
    if bad:
        n = sum(len(r.problems) for r in bad)
        print(f"rsea-design validate: {n} problem{'s' if n != 1 else ''} in {len(bad)} of "
              f"{len(reports)} file{'s' if len(reports) != 1 else ''}", file=sys.stderr)
    return 2 if bad else 0
