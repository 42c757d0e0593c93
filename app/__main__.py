"""``python -m app``: the same as the ``latte`` command."""

import sys

from app.cli import main

sys.exit(main())
