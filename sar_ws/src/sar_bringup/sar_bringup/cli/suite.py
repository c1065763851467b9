"""`./sar test`: the whole suite (pytest over sar_ws/src/*/test and tests/)."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

PASSTHROUGH = True  # every argument goes to pytest (e.g. ./sar test -k slam -x)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("pytest_args", nargs="*", help="arguments passed to pytest")


def main(args: argparse.Namespace) -> int:
    root = Path(os.environ.get("SAR_ROOT", Path.cwd()))
    cmd = [sys.executable, "-m", "pytest", *args.passthrough]
    return subprocess.call(cmd, cwd=root)
