"""Executor helpers for nodes and tests."""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rclpy.executors import Executor

EXECUTOR_ENV = "SAR_EXECUTOR"


def make_executor(context=None):
    """The executor every SAR process spins: rclpy's EventsExecutor when it exists (Jazzy's
    rclpy 7.1 ships it as experimental), else the SingleThreadedExecutor.

    The Python SingleThreadedExecutor rebuilds its wait set from every subscription, timer
    and QoS event handler on each callback, which costs ~150 us per message here; the
    EventsExecutor dispatches from C++ (~17 us) and runs ROS-time timers on /clock. That
    difference decides how fast the lockstep mission can run on two cores. Set the
    environment variable SAR_EXECUTOR=single to use the SingleThreadedExecutor anyway.
    """
    from rclpy.executors import SingleThreadedExecutor

    choice = os.environ.get(EXECUTOR_ENV, "events").strip().lower()
    if choice not in ("events", "single"):
        raise ValueError(f"{EXECUTOR_ENV} must be 'events' or 'single', got {choice!r}")
    if choice == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


@contextmanager
def ros_session(args: list[str] | None = None) -> Iterator[threading.Event]:
    """rclpy initialised (with `args`) without its own signal handlers; yields an event that
    SIGINT and SIGTERM set. On exit rclpy is shut down and the previous handlers are back.

    rclpy's handler shuts the context down the moment the signal arrives, so a callback
    running then fails at its next publish ("publisher's context is invalid"), which the
    executor logged as FATAL with a traceback in several nodes at the end of every mission
    (the launcher stops nodes with SIGINT). With the event, `spin_forever` leaves its loop
    between callbacks. Off the main thread (where no handler can be installed) rclpy keeps
    its own and the event is never set.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    stop = threading.Event()
    main = threading.current_thread() is threading.main_thread()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO if main else None)
    previous = ({s: signal.signal(s, lambda *_: stop.set())
                 for s in (signal.SIGINT, signal.SIGTERM)} if main else {})
    try:
        yield stop
    finally:
        rclpy.try_shutdown()
        for s, h in previous.items():
            signal.signal(s, h)


def spin_forever(executor: Executor, stop: threading.Event | None = None) -> None:
    """Spin until the context shuts down (rclpy.shutdown) or `stop` is set (`ros_session`:
    SIGINT / SIGTERM).

    A loop of bounded spin_once calls rather than executor.spin(): the EventsExecutor's
    spin() keeps the GIL while it waits, which starves the process's other threads.
    """
    import rclpy

    context = getattr(executor, "context", None)
    ok = context.ok if context is not None and hasattr(context, "ok") else rclpy.ok
    while ok() and not (stop is not None and stop.is_set()):
        executor.spin_once(timeout_sec=0.1)


def spin_until(executor: Executor, condition: Callable[[], bool], timeout: float,
               step: float = 0.05) -> bool:
    """Spin `executor` until `condition()` is true or `timeout` wall seconds pass.

    Returns:
        Whether the condition became true (bounded wait on a condition, never a fixed sleep).
    """
    deadline = time.monotonic() + timeout
    while not condition():
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        executor.spin_once(timeout_sec=min(step, remaining))
    return True


def declare_parameters_from(node, defaults: dict, descriptions: dict | None = None) -> dict:
    """Declare every (name -> default) with a description and return the values read back.

    Unknown parameters passed to the node (from a parameter file) are refused by rclpy itself
    unless the node allows undeclared parameters, which no SAR node does.
    """
    from rcl_interfaces.msg import ParameterDescriptor

    descriptions = descriptions or {}
    values = {}
    for name, default in defaults.items():
        desc = ParameterDescriptor(description=descriptions.get(name, ""))
        node.declare_parameter(name, default, desc)
        values[name] = node.get_parameter(name).value
    return values


# Parameters every node may receive from the launcher without declaring them itself.
IMPLICIT_PARAMETERS = {"use_sim_time", "start_type_description_service"}


def report_unknown_parameters(node) -> list[str]:
    """Log, once, every parameter given to `node` (parameter file or -p) that it never
    declared -- a typo in a YAML file must not pass silently. Call at the end of __init__.

    Returns:
        The unknown names, sorted.
    """
    given = set(getattr(node, "_parameter_overrides", {}) or {})
    unknown = sorted(n for n in given - IMPLICIT_PARAMETERS if not node.has_parameter(n))
    if unknown:
        node.get_logger().error(
            f"unknown parameter(s) ignored: {', '.join(unknown)} (not declared by "
            f"{node.get_fully_qualified_name()}; check the parameter file)")
    return unknown


class LockstepReady:
    """Announce a lockstep consumer as ready: until the first step arrives, publish a
    StepAck stamped 0 (the "ready" ack) every `period` wall seconds once every topic in
    `inputs` has a publisher, so the simulator does not start before this node can hear its
    first step (a missed first step would cost a lockstep timeout)."""

    def __init__(self, node, ack_pub, inputs: list[str], period: float = 0.2,
                 condition: Callable[[], bool] | None = None):
        """`condition`, when given, must hold too (e.g. the recorder: subscribed to each)."""
        from rclpy.clock import Clock, ClockType

        self._node = node
        self._pub = ack_pub
        self._inputs = list(inputs)
        self._condition = condition
        self._timer = node.create_timer(period, self._tick,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _tick(self) -> None:
        from sar_interfaces.msg import StepAck

        if all(self._node.count_publishers(t) > 0 for t in self._inputs) and (
                self._condition is None or self._condition()):
            self._pub.publish(StepAck(node=self._node.get_fully_qualified_name(), step=0))

    def stop(self) -> None:
        """Call on the first real step: the simulator has started."""
        if self._timer is not None:
            self._timer.cancel()
            self._node.destroy_timer(self._timer)
            self._timer = None


def run_node(factory: Callable, label: str, args=None, bad_input: tuple = (ValueError,),
             at_exit: Callable | None = None) -> int:
    """The `main()` of every SAR node: init, build, spin until Ctrl-C or shutdown, clean up.

    A constructor that raises one of `bad_input` (a parameter out of range, an unreadable
    scenario) prints one line ``label: reason`` and returns 2 instead of a traceback.
    `at_exit(node)` runs once the executor has stopped, before the node is destroyed (the
    monitor writes its report there when the mission was cut short).

    Returns:
        The process exit code.
    """
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException

    with ros_session(args) as stop:
        node = None
        code = 0
        executor = None
        try:
            executor = make_executor()
            node = factory()
            executor.add_node(node)
            spin_forever(executor, stop)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except bad_input as e:
            print(f"{label}: {e}", file=sys.stderr)
            code = 2
        except RuntimeError:
            # rclpy may fail to take a message still pending when the context shut down
            if rclpy.ok():
                raise
        finally:
            if executor is not None:
                executor.shutdown()
            if node is not None:
                if at_exit is not None:
                    at_exit(node)
                node.destroy_node()
    return code


def parse_tool_args(add_arguments: Callable, prog: str, argv: list[str]) -> tuple:
    """For a node that is also a command (recorder, replayer): parse its own options, which
    come before an optional ``--ros-args ...`` tail that is kept for rclpy.init.

    Returns:
        (argparse.Namespace, the ``--ros-args`` tail, possibly empty).
    """
    import argparse

    ros_args: list[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    parser = argparse.ArgumentParser(prog=prog)
    add_arguments(parser)
    return parser.parse_args(argv), ros_args
