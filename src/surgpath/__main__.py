"""``python -m surgpath``."""

import sys

from surgpath.cli import main

sys.exit(main())
