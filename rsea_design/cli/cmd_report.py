"""``rsea-design report DIR``: rebuild figures and report.html from DIR/results.json."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError
from . import add_progress_flags, print_json

ORDER = 81

_EPILOG = """\
Reads DIR/results.json (written by `rsea-design run`) and rebuilds DIR/figures/
(PNG and SVG) and DIR/report.html from it alone: nothing is recomputed, so the
report of a study can be regenerated (e.g. after a figure style change) in seconds.
Figures that fail to draw are named in the report and on stderr; exit status 0.
"""


def register(subparsers) -> None:
    """Add the ``report`` subcommand."""
    p = subparsers.add_parser(
        "report", help="rebuild figures and report.html from a study's results.json",
        description="Rebuild DIR/figures and DIR/report.html from DIR/results.json, "
                    "without recomputing anything.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir", metavar="DIR",
                   help="a folder written by `rsea-design run` (or its results.json)")
    p.add_argument("--json", action="store_true",
                   help='print {"report", "figures", "figure_errors"} as JSON')
    add_progress_flags(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Rebuild the report and print where it is."""
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from ..report import build_report

    out = Path(args.dir)
    if out.is_file():
        if out.name != "results.json":
            raise InputError(f"{out}: is a file; expected a folder written by `rsea-design run` "
                             "(holding results.json), or its results.json")
        out = out.parent  # DIR/results.json: the report goes to DIR, as for DIR
    rep = build_report(out)
    for e in rep.figure_errors:
        print(f"rsea-design report: figure failed: {e}", file=sys.stderr)
    if args.json:
        print_json({"report": str(rep.html_path), "figures": [str(p) for p in rep.figures],
                    "figure_errors": rep.figure_errors})
        return 0
    print(f"report:  {rep.html_path} ({len(rep.figures)} figure files)")
    return 0
