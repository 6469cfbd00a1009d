"""`python -m hks_viewer` behaves as the `hks-viewer` command.

The guard matters: spawned eigensolver workers import this module as ``__mp_main__``.
"""

import sys

from hks_viewer.cli import main

if __name__ == "__main__":
    sys.exit(main())
