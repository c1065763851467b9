"""The simulator node's step rules as a plain component (no rclpy, no messages): which command
each robot drives with (the latest one, zeroed ``cmd_timeout`` after it arrived), and on
which steps a radio link graph is computed (every ``radio_period``, and the first step).
``sim_node.SimNode`` and the experiments' in-process runner step through it, and build their
messages with `sim_messages`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from sar_sim.radio import LinkGraph
from sar_sim.simulator import MultiRobotSimulator, StepResult


@dataclass(frozen=True)
class SimStep:
    """One simulator step and, on radio steps, its link graph."""

    result: StepResult
    graph: LinkGraph | None


class SimStepper:
    """Steps a `MultiRobotSimulator` with the node's command and radio rules.

    Args:
        sim: the simulator core.
        step_dt: s per step.
        cmd_timeout: s after the last command at which a robot is stopped (0 = never).
        radio_period: s between link graphs.
        link_graph: positions {robot: (x, y)} -> LinkGraph, or None (no radio model).
    """

    def __init__(self, sim: MultiRobotSimulator, step_dt: float, cmd_timeout: float,
                 radio_period: float,
                 link_graph: Callable[[dict], LinkGraph] | None = None) -> None:
        self.sim = sim
        self.step_ns = int(round(step_dt * 1e9))
        self.cmd_timeout_ns = int(round(cmd_timeout * 1e9))
        self.radio_every = max(1, int(round(radio_period / step_dt)))
        self.link_graph = link_graph
        self.cmds: dict[str, tuple[float, float]] = {}
        self.cmd_time: dict[str, int] = {}

    def on_cmd_vel(self, rid: str, v: float, w: float) -> None:
        """A velocity command; it drives the robot from the next step on."""
        self.cmds[rid] = (float(v), float(w))
        self.cmd_time[rid] = self.sim.time_ns

    def commands(self) -> dict[str, tuple[float, float]]:
        out = {}
        for rid in self.sim.robot_ids:
            cmd = self.cmds.get(rid, (0.0, 0.0))
            if self.cmd_timeout_ns > 0 and rid in self.cmd_time and \
                    self.sim.time_ns - self.cmd_time[rid] > self.cmd_timeout_ns:
                cmd = (0.0, 0.0)
            out[rid] = cmd
        return out

    def step(self) -> SimStep:
        result = self.sim.step(self.step_ns * 1e-9, self.commands())
        graph = None
        if self.link_graph is not None and (result.step % self.radio_every == 0
                                            or result.step == 1):
            graph = self.link_graph({o.robot_id: (float(o.true_pose[0]), float(o.true_pose[1]))
                                     for o in result.robots})
        return SimStep(result, graph)
