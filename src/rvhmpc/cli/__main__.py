"""``python -m rvhmpc.cli``: the ``rvhmpc`` command."""

import sys

from rvhmpc.cli import main

sys.exit(main())
