"""`python -m hand_bringup` is the `hand` command."""

import sys

from hand_bringup.cli import main

sys.exit(main())
