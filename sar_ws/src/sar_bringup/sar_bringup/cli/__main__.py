"""`python -m sar_bringup.cli`: the `sar` command (what ./sar runs)."""

import sys

from sar_bringup.cli import main

sys.exit(main())
