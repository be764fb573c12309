"""``python -m planner.cli``: the ``antlink`` command."""

import sys

from planner.cli.main import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
