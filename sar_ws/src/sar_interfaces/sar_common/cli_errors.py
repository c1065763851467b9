"""One argument parser for every `sar` command: usage errors are one line and exit 2."""

from __future__ import annotations

import argparse


class OneLineParser(argparse.ArgumentParser):
    """Usage errors as one line on stderr and exit 2 (``--help`` still prints the usage).

    Sub-parsers made with ``add_subparsers`` inherit the class, so ``./sar bench NAME`` and
    ``./sar bag ACTION`` answer the same way.
    """

    def error(self, message: str):
        self.exit(2, f"{self.prog}: {message} (try --help)\n")
