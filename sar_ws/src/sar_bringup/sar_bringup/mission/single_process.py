"""`--single-process`: every node of a graph in this process on one MultiThreadedExecutor.

Each node module exposes its rclpy Node subclass (the one class in the module deriving from
Node, or ``NODE_CLASS``); it is constructed with the same ``--ros-args`` the launcher would
pass on a command line, so namespaces, parameter files and remappings behave identically.
"""

from __future__ import annotations

import importlib
import inspect
import threading
import traceback

import rclpy
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node

from sar_bringup.mission.launcher import NodeSpec


def node_class(module_name: str) -> type[Node]:
    """The Node subclass a node module defines."""
    module = importlib.import_module(module_name)
    cls = getattr(module, "NODE_CLASS", None)
    if cls is not None:
        return cls
    found = [obj for obj in vars(module).values()
             if inspect.isclass(obj) and issubclass(obj, Node) and obj is not Node
             and obj.__module__ == module.__name__]
    if len(found) != 1:
        raise LookupError(f"{module_name}: expected one Node subclass, found "
                          f"{[c.__name__ for c in found]}")
    return found[0]


class InProcessGraph:
    """Builds and spins the nodes of `specs` in this process until stop()."""

    def __init__(self, specs: list[NodeSpec], threads: int | None = None):
        self.specs = specs
        self.context = rclpy.Context()
        self.nodes: list[Node] = []
        self.executor: MultiThreadedExecutor | None = None
        self._threads = threads
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    def start(self) -> None:
        rclpy.init(context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=self._threads, context=self.context)
        for spec in self.specs:
            cls = node_class(spec.module)
            node = cls(context=self.context, cli_args=spec.ros_args(),
                       use_global_arguments=False)
            self.nodes.append(node)
            self.executor.add_node(node)
        self._thread = threading.Thread(target=self._spin, name="in-process-graph", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception:  # noqa: BLE001 - a callback raised: say which, keep the graph up
                if self._stop.is_set() or not self.context.ok():
                    return
                traceback.print_exc()

    def stop(self) -> None:
        """Stops spinning, lets the callbacks already handed to the executor's thread pool
        finish while every handle is alive, then destroys the nodes.

        rclpy's MultiThreadedExecutor.shutdown (this version; fixed upstream by
        ros2/rclpy#1309, jazzy #1670) neither waits for that pool nor closes it, and destroys
        its guard condition at once: a queued callback then fails on that guard ("The following
        exception was never retrieved: cannot use Destroyable" at exit). The pool is drained
        only after the spin thread has returned, so nothing is submitted to a closed pool
        (ros2/rclpy#1724).
        """
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self.executor is not None:
            pool = getattr(self.executor, "_executor", None)
            if pool is not None and (self._thread is None or not self._thread.is_alive()):
                pool.shutdown(wait=True)
            self.executor.shutdown(timeout_sec=2.0)
        for node in self.nodes:
            node.destroy_node()
        self.context.try_shutdown()
