"""``python -m rsea_design`` runs the CLI (as the ``rsea-design`` console script does)."""

import sys

from .console import main

code = main()
# CPython 3.11 records a KeyboardInterrupt raised inside code run from a string (dataclasses
# and namedtuples build their methods with exec) in a flag that ``python -m`` checks on exit:
# though caught (exit 130 above), the process would then kill itself with SIGINT (status -2).
# Running a string resets that flag (Python/pythonrun.c, run_eval_code_obj); the console
# script, run as a file, exits through SystemExit and never checks it.
exec("None")  # noqa: S102 - a constant, not input
sys.exit(code)
