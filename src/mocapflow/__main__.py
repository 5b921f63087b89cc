"""``python -m mocapflow``: the same as the ``mocapflow`` console script."""

import sys

from mocapflow.cli import main

sys.exit(main())
