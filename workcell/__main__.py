"""``python -m workcell``: the ``safeconfirm`` command line."""
import sys

from workcell.cli import main

sys.exit(main())
