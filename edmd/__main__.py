"""``python -m edmd``: the ``granular-demon`` command line."""
import sys

from .cli import main

sys.exit(main())
