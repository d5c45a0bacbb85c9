"""``python -m rsea_design`` runs the CLI (as the ``rsea-design`` console script does)."""

import sys

from .console import main

sys.exit(main())
