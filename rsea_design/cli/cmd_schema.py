"""``rsea-design schema [study|smc]``: print the JSON Schema of a YAML file the toolkit reads."""

from __future__ import annotations

import argparse
import json

ORDER = 95

#: the keys of :data:`rsea_design.study.json_schema.SCHEMAS` (written here so that building the
#: parser does not import the schemas' models; tests/test_import_order.py checks they agree)
KINDS = ("smc", "study")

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
    p.add_argument("kind", nargs="?", choices=KINDS, default="study",
                   help="which file's schema (default: study)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Print the schema."""
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from ..study.json_schema import SCHEMAS

    print(json.dumps(SCHEMAS[args.kind](), indent=2, sort_keys=False))
    return 0
