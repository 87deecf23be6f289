"""``python -m multisph``: the same as the ``multisph`` command."""

import sys

from multisph.cli import run_main

sys.exit(run_main())
