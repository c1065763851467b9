"""`./sar test`: the whole suite (pytest over sar_ws/src/*/test and tests/)."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("pytest_args", nargs=argparse.REMAINDER,
                        help="extra arguments passed to pytest (e.g. -k slam, -x)")


def main(args: argparse.Namespace) -> int:
    root = Path(os.environ.get("SAR_ROOT", Path.cwd()))
    cmd = [sys.executable, "-m", "pytest", *args.pytest_args]
    return subprocess.call(cmd, cwd=root)
