"""``rsea-design findings DIR... --out FILE.json``: the papers' numbers beside ours, collected."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..atomic import atomic_write, check_outputs
from ..errors import OutputError

ORDER = 92

_EPILOG = """\
Each DIR is a study folder written by 'rsea-design run'. The rows are those of each report's
"papers' numbers beside ours" table (and [JMD11] Table 2 for an SMC study), with the same computed
verdicts (reproduced, round trip, other protocol, not reproduced). --rig FILE.json adds the cRSEA
bench's [TMECH12] figures (benchmarks/search_crsea_rig.py --json; their verdicts are computed from
its numbers). --out writes them as JSON (docs/findings.json: the docs' findings page is rendered
from it); --readme FILE rewrites the block between the findings markers in FILE (the README's
results table), --data-page FILE the block between the rig-findings markers (the data page's rig
table); without any, the Markdown table is printed. A quantity given two values or verdicts is
refused. 'make findings' runs this on the demo's studies, so the numbers in the docs are written
by the toolkit, never typed.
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
    p.add_argument("--rig", metavar="FILE.json", help="the cRSEA bench's figures "
                   "(benchmarks/search_crsea_rig.py --json)")
    p.add_argument("--data-page", metavar="FILE", help="rewrite the rig-findings block of this "
                   "Markdown file (needs --rig)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Collect, then write or print."""
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from ..document import results_path
    from ..errors import InputError
    from ..limits import load_json_file
    from ..report.findings import (RIG_BEGIN, RIG_END, collect_findings, findings_markdown,
                                   inconsistencies, replace_block, rig_markdown)

    studies = [results_path(d) for d in args.dirs]
    inputs = [*studies, *([args.rig] if args.rig else [])]
    check_outputs(args.out, [*inputs, args.readme, args.data_page], flag="--out")
    check_outputs(args.readme, [*inputs, args.data_page], flag="--readme")
    check_outputs(args.data_page, inputs, flag="--data-page")
    if args.data_page and not args.rig:
        raise InputError("--data-page: needs --rig FILE.json (the rig table's numbers)")
    rig = None
    if args.rig:
        rig = load_json_file(args.rig, "rig figures (--rig)")
        if not isinstance(rig, dict):
            raise InputError(f"--rig {args.rig}: expected a JSON object (search_crsea_rig.py --json)")
    try:
        doc = collect_findings(args.dirs, rig)
    except ValueError as err:
        raise InputError(f"--rig {args.rig}: {err}") from None
    bad = inconsistencies(doc)
    if bad:
        raise InputError(f"{', '.join(args.dirs)}: the findings contradict themselves: {bad[0]}")
    pages = []                # the new pages first: a refusal writes none
    for flag, name, text_of, marks in (("--readme", args.readme, lambda: findings_markdown(doc, reasons=False), ()),
                                       ("--data-page", args.data_page, lambda: rig_markdown(doc), (RIG_BEGIN, RIG_END))):
        if name:
            path = Path(name)
            try:
                pages.append((name, replace_block(path.read_text(encoding="utf-8"), text_of(), *marks)))
            except (OSError, UnicodeDecodeError, ValueError) as err:
                raise OutputError(f"{flag} {path}: {err}") from None
    if args.out:
        atomic_write(args.out, json.dumps(doc, indent=1, allow_nan=False) + "\n")
    for name, text in pages:
        atomic_write(name, text)
    if not args.out and not pages:
        print(findings_markdown(doc))
    return 0
