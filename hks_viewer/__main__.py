"""`python -m hks_viewer` behaves as the `hks-viewer` command."""

import sys

from hks_viewer.cli import main

sys.exit(main())
