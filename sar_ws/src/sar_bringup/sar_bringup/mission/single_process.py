"""`--single-process`: every node of a graph in this process on one MultiThreadedExecutor.

Each node module exposes its rclpy Node subclass (the one class in the module deriving from
Node, or ``NODE_CLASS``); it is constructed with the same ``--ros-args`` the launcher would
pass on a command line, so namespaces, parameter files and remappings behave identically.
"""

from __future__ import annotations

import importlib
import inspect
import threading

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
        try:
            self.executor.spin()
        except Exception:  # noqa: BLE001 - shutdown races end the spin; nothing to report
            pass

    def stop(self) -> None:
        if self.executor is not None:
            self.executor.shutdown(timeout_sec=2.0)
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        for node in self.nodes:
            node.destroy_node()
        self.context.try_shutdown()
