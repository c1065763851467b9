"""`--single-process`: stopping the in-process graph leaves no callback failing behind it."""

from __future__ import annotations

import gc
import time

from rclpy.node import Node

from sar_bringup.mission.launcher import NodeSpec
from sar_bringup.mission.single_process import InProcessGraph


class BusyTimer(Node):
    """A 1 kHz timer whose callback takes about a millisecond: the executor's thread pool
    always holds queued callbacks, so a stop that does not drain it is caught at once."""

    def __init__(self, **kwargs):
        super().__init__("busy", **kwargs)
        self.calls = 0
        self.create_timer(0.001, self._tick)

    def _tick(self) -> None:
        deadline = time.perf_counter() + 0.001
        while time.perf_counter() < deadline:
            pass
        self.calls += 1


def test_stop_drains_queued_callbacks_before_destroying_handles(ros_domain, capfd):
    for _ in range(8):
        graph = InProcessGraph([NodeSpec(name="busy", module=__name__)], threads=2)
        graph.start()
        node = graph.nodes[0]
        deadline = time.monotonic() + 30.0
        while node.calls < 200 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert node.calls >= 200, "the busy timer never ran"
        graph.stop()
        # Every callback handed to the pool (rclpy keeps their Futures in `_futures` until it
        # retrieves them) has finished, and none failed; an unretrieved failure would print
        # "The following exception was never retrieved" when freed.
        handed_over = list(graph.executor._futures)
        assert all(f.done() for f in handed_over)
        assert [f.exception() for f in handed_over if f.exception() is not None] == []
        del graph, node, handed_over
        gc.collect()
    out, err = capfd.readouterr()
    assert "never retrieved" not in out + err
    assert "Traceback" not in out + err
