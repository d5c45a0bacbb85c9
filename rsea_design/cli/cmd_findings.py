"""``rsea-design findings DIR... --out FILE.json``: the papers' numbers beside ours, collected."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..atomic import atomic_write, check_outputs
from ..document import results_path
from ..errors import OutputError

ORDER = 92

_EPILOG = """\
Each DIR is a study folder written by 'rsea-design run'. The rows are those of each report's
"papers' numbers beside ours" table (and [JMD11] Table 2 for an SMC study), with the same computed
verdicts. --out writes them as JSON (docs/findings.json: the docs' findings page is rendered from
it); --readme FILE rewrites the block between the findings markers in FILE (the README's results
table); without either, the Markdown table is printed. 'make findings' runs this on the demo's
studies, so the numbers in the docs are written by the toolkit, never typed.
"""


def register(subparsers) -> None:
    """Add the ``findings`` subcommand."""
    p = subparsers.add_parser(
        "findings", help="collect the papers' numbers beside ours from study folders",
        description="Collect the papers' numbers beside ours, with verdicts, from study folders.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dirs", nargs="+", metavar="DIR", help="study folders (rsea-design run --out)")
    p.add_argument("--out", metavar="FILE.json", help="write the findings as JSON")
    p.add_argument("--readme", metavar="FILE", help="rewrite the findings block of this Markdown file")
    p.set_defaults(func=run)


def run(args) -> int:
    """Collect, then write or print."""
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from ..report.findings import collect_findings, findings_markdown, replace_block

    studies = [results_path(d) for d in args.dirs]
    check_outputs(args.out, [*studies, args.readme], flag="--out")
    check_outputs(args.readme, studies, flag="--readme")
    doc = collect_findings(args.dirs)
    new = None
    if args.readme:          # the new README first: a refusal writes neither file
        path = Path(args.readme)
        try:
            text = path.read_text(encoding="utf-8")
            new = replace_block(text, findings_markdown(doc, reasons=False))
        except (OSError, UnicodeDecodeError, ValueError) as err:
            raise OutputError(f"--readme {path}: {err}") from None
    if args.out:
        atomic_write(args.out, json.dumps(doc, indent=1, allow_nan=False) + "\n")
    if new is not None:
        atomic_write(args.readme, new)
    if not args.out and not args.readme:
        print(findings_markdown(doc))
    return 0
