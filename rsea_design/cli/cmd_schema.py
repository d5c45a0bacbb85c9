"""``rsea-design schema [study|smc]``: print the JSON Schema of a YAML file the toolkit reads."""

from __future__ import annotations

import argparse
import json

from ..study.json_schema import SCHEMAS

ORDER = 95

_EPILOG = """\
Prints a JSON Schema (draft 2020-12) generated from the same pydantic models that validate the
files, so it cannot drift from what the toolkit accepts. 'study' (the default) is a study file
for 'rsea-design run', its 'smc' section included; 'smc' is an SMC config for 'rsea-design smc'.
Point a YAML editor at it, e.g. with a first line
  # yaml-language-server: $schema=rsea-study.schema.json
after 'rsea-design schema > rsea-study.schema.json'.
"""


def register(subparsers) -> None:
    """Add the ``schema`` subcommand."""
    p = subparsers.add_parser(
        "schema", help="print the JSON Schema of a study file or an SMC config",
        description="Print the JSON Schema of a study file or an SMC config (for YAML editors).",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", nargs="?", choices=sorted(SCHEMAS), default="study",
                   help="which file's schema (default: study)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Print the schema."""
    print(json.dumps(SCHEMAS[args.kind](), indent=2, sort_keys=False))
    return 0
