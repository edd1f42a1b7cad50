"""``python -m thomas.cli``: the ``thomas`` command."""

import sys

from thomas.cli import app

sys.exit(app())
