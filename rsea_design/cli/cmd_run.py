"""``rsea-design run STUDY.yaml``: run a design study into a folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from . import add_progress_flags, print_json

ORDER = 80

_EPILOG = """\
The study file is validated first (unknown keys, missing files, types, ranges,
stages that need a left-out stage): on any problem, one line naming the file, the
key path and what was expected, exit 2, and nothing written.

Then the stages run in order (actuator, identify.*, uncertainty, synthesis, smc,
analysis, sweep), each cached in DIR/.cache by the hash of its inputs (config
section, upstream results, input files, toolkit version): a re-run recomputes
only the stages whose inputs changed and those after them.

Writes:
  DIR/results.json   every stage's result, with provenance (toolkit version,
                     config hash, input file hashes)
  DIR/figures/       one PNG and one SVG per figure
  DIR/report.html    self-contained report (figures embedded)
  DIR/<header>.h     firmware header, when the study has an export section
Progress goes to stderr on a terminal only: tqdm bars when tqdm is installed, plain
lines without it; nothing when stderr is not a terminal (a CI log, a pipe) unless
--progress asks for plain lines; --quiet silences it. --json prints
{"results", "report", "figures", "exported", "ran", "cached", "verdict", "reasons"}
on stdout. The last line is the verdict: "ready to flash", "flash with care" or "do
not flash", with the checks that set it (results.json's "verdict", report.html's
first line).

A cache entry whose result no longer hashes to its recorded hash (edited by hand,
corrupt) is refused with a warning and its stage re-runs. Ctrl-C stops the run,
also inside a solver: exit 130, nothing cached from the interrupted stage.
Size limits (YAML size and aliases, sweep points, grids, samples): rsea_design/limits.py.
"""


def register(subparsers) -> None:
    """Add the ``run`` subcommand."""
    p = subparsers.add_parser(
        "run", help="run a design study (YAML) and write results, figures, report, header",
        description="Run a design study: validate STUDY.yaml, run its stages (cached), and "
                    "write results.json, figures, report.html and the firmware header.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", metavar="STUDY.yaml", help="the study file")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output folder (default: reports/out/<study file name>)")
    p.add_argument("--force", action="store_true", help="recompute every stage (ignore the cache)")
    add_progress_flags(p)
    p.add_argument("--json", action="store_true", help="print what was written as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the study and print where the outputs are."""
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from ..study.runner import run_study

    out = args.out or str(Path("reports") / "out" / Path(args.study).stem)
    res = run_study(args.study, out, force=args.force, quiet=args.quiet,
                    progress=True if args.progress else None)
    info = {"results": str(res.results_path),
            "report": str(res.report_path) if res.report_path else None,
            "figures": [str(p) for p in res.figures],
            "exported": [str(p) for p in res.exported],
            "ran": res.ran, "cached": res.cached, "verdict": res.verdict,
            "reasons": list(res.reasons)}
    if args.json:
        print_json(info)
        return 0
    print(f"results: {info['results']}")
    if info["report"]:
        print(f"report:  {info['report']}")
    for p in info["exported"]:
        label = "header:" if p.endswith(".h") else "source:" if p.endswith(".c") else "file:"
        print(f"{label:8} {p}")
    print(f"stages run: {', '.join(res.ran) or 'none'}; from cache: {', '.join(res.cached) or 'none'}")
    print("verdict: " + res.verdict + (": " + "; ".join(res.reasons) if res.reasons else ""))
    return 0
