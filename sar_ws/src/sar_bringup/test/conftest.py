"""sar_bringup tests: make the bag tools' shared test helpers (bag_tool_helpers) importable."""

import sys
from pathlib import Path

HERE = str(Path(__file__).resolve().parent)
if HERE not in sys.path:
    sys.path.insert(0, HERE)
