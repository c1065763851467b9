"""What the bag commands (`./sar record`, `./sar replay`, `./sar bag`) share: the one-line
bad-input exit, their own options before an optional ``--ros-args`` tail, and an rclpy session
whose SIGINT / SIGTERM set a stop event (so the tool can finish its bag cleanly)."""

from __future__ import annotations

import argparse
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager


def bad_input(tool: str, text: str) -> int:
    """Say what was wrong in one line on stderr; the exit status for bad input (2)."""
    print(f"sar {tool}: {text}", file=sys.stderr)
    return 2


def tool_args(args: argparse.Namespace | None, add_arguments: Callable, prog: str
              ) -> tuple[argparse.Namespace, list[str]]:
    """The tool's options and its ``--ros-args`` tail: `args` as given by ``./sar`` (no ROS
    arguments), or parsed from sys.argv when run as a console script / ``python -m``."""
    if args is not None:
        return args, []
    from sar_common.ros_utils import parse_tool_args

    return parse_tool_args(add_arguments, prog, sys.argv[1:])


@contextmanager
def ros_tool_session(ros_args: list[str]) -> Iterator[threading.Event]:
    """rclpy initialised with the ``--ros-args`` tail; yields an event SIGINT / SIGTERM set.
    On exit rclpy is shut down and the previous signal handlers are back."""
    from sar_common.ros_utils import ros_session

    with ros_session(["--ros-args", *ros_args[1:]] if ros_args else None) as stop:
        yield stop
