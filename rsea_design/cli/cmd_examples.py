"""``rsea-design examples``: copy the shipped studies and their data to a folder you own."""

from __future__ import annotations

from pathlib import Path

from ..resources import EXAMPLE_PATHS, copy_examples
from . import print_json

ORDER = 95


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "examples", help="copy the shipped studies and their data to a folder",
        description="Copy the shipped studies (studies/*.yaml) and the data they read (data/logs, "
                    "data/real/..., with their source and licence notes) into DIR, so that "
                    "`rsea-design run DIR/studies/kong2012_crsea.yaml --out DIR/reports/kong` works "
                    "from an installed wheel. DIR must be new or empty (the copy is atomic); "
                    "--force replaces the example files in a non-empty DIR and keeps the others. "
                    "Prints JSON {\"examples\", \"studies\", \"files\"}.")
    p.add_argument("dir", metavar="DIR", help="the folder to create")
    p.add_argument("--force", action="store_true",
                   help="write into a non-empty DIR (example files replaced, others kept)")
    p.set_defaults(func=run)


def run(args) -> int:
    studies = copy_examples(args.dir, force=args.force)
    root = Path(args.dir)
    n = sum(1 for rel in EXAMPLE_PATHS for f in ([root / rel] if (root / rel).is_file()
                                                 else (root / rel).rglob("*")) if f.is_file())
    print_json({"examples": str(root), "studies": [str(s) for s in studies], "files": n})
    return 0
