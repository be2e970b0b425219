"""``python -m app``: the same as ``teleop-demo``."""

import sys

from app.cli import main

sys.exit(main())
