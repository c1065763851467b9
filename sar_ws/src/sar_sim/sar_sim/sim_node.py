"""The simulator node ("sim"): runs MultiRobotSimulator and is the graph's clock source.

Publishes /clock, per robot /rK/scan, /rK/odom, /rK/ground_truth, /rK/victim, and
/sim/world_map (transient local), /sim/radio (sar_sim.radio link graph), /sim/status
(diagnostic_msgs/DiagnosticStatus: collisions, bad commands, real-time factor, missing
consumers). Subscribes /rK/cmd_vel and /sim/step_ack.

Lockstep protocol (lockstep:=true): after step k the node publishes per robot odom and scan
(stamp t_k), then /clock(t_k), then per robot ground truth and victim detections
(`sim_messages.StepMessages.messages`); it advances to k+1 when
every consumer named in `lockstep_consumers` has acknowledged stamp t_k on /sim/step_ack, or
after `lockstep_timeout` wall seconds, when it warns naming the missing consumers and stops
waiting for them until they acknowledge a current step again. Before the first step it waits
(up to `startup_timeout`) until every consumer is discovered (it publishes /sim/step_ack and
subscribes /clock or a robot's scan). Stamps are t_k = k * step_dt exactly (integer
nanoseconds), k = 1, 2, ...

Free-running (lockstep:=false): steps are paced by wall time at `real_time_factor`
(0 = as fast as possible), scans go out with sensor-data QoS.

The loop runs on steady-clock (wall) timers: the node never follows sim time itself.
"""

from __future__ import annotations

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import LaserScan

from sar_common.messages import MessageReadError, grid_to_msg, ns_to_time, step_ack_of
from sar_common.qos import ACK_QOS, CLOCK_QOS, MAP_QOS, RELIABLE_QOS, SCAN_QOS, sensor_qos
from sar_common.ros_utils import declare_parameters_from, run_node
from sar_interfaces.msg import RadioGraph, StepAck, VictimDetection
from sar_sim.scenario import ScenarioError, load_scenario
from sar_sim.sim_messages import StepMessages
from sar_sim.sim_step import SimStep, SimStepper
from sar_sim.simulator import MultiRobotSimulator, StepResult

DEFAULTS = {
    "scenario": "",
    "lockstep": True,
    "real_time_factor": 1.0,
    "step_dt": 0.1,
    "lockstep_timeout": 5.0,
    "startup_timeout": 30.0,
    "require_ready": False,
    "command_settle": 0.0,
    "cmd_timeout": 1.0,
    "publish_ground_truth": True,
    "robots_block_lasers": True,
    "radio_period": 0.5,
    "status_period": 1.0,
    "seed": -1,
    "max_steps": 0,
}
DESCRIPTIONS = {
    "scenario": "scenario YAML (world map, robots, victims, radio, seed); required",
    "lockstep": "advance only when every lockstep consumer acknowledged the last step",
    "real_time_factor": "free-running pace: sim seconds per wall second; 0 = as fast as "
                        "possible (ignored in lockstep)",
    "step_dt": "simulation step (s), > 0; stamps are exact multiples of it",
    "lockstep_consumers": "fully qualified node names that must ack each step, e.g. "
                          "['/r1/slam', '/r1/explore', '/merge']",
    "ready_consumers": "lockstep: fully qualified node names whose 'ready' ack (StepAck stamped "
                       "0) step 1 also waits for (within startup_timeout), but which ack no "
                       "step, e.g. ['/recorder'] so that the bag holds the mission from its "
                       "first step",
    "lockstep_radio_consumers": "fully qualified node names that ack only the steps that "
                                "carry a /sim/radio graph (the radio relay), e.g. "
                                "['/radio_relay']",
    "lockstep_timeout": "wall seconds to wait for the acks of one step before advancing "
                        "without the missing consumers (> 0)",
    "startup_timeout": "wall seconds to wait for every lockstep consumer to be discovered "
                       "before the first step",
    "require_ready": "lockstep: also wait, before step 1, for a 'ready' ack (StepAck stamped "
                     "0) from every consumer, sent once its own inputs are connected",
    "command_settle": "wall seconds between the last ack and the step (lockstep only); 0 = "
                      "step at once (a step already waits for the cmd_vel of every robot "
                      "whose explorer acked)",
    "cmd_timeout": "sim seconds after the last cmd_vel at which a robot is stopped; 0 = never",
    "publish_ground_truth": "publish /rK/ground_truth (evaluation only)",
    "robots_block_lasers": "other robots appear in laser scans as discs",
    "radio_period": "sim seconds between /sim/radio link graphs (how often links are "
                    "re-evaluated: the relay passes or holds messages by the latest graph); "
                    "0 = every step",
    "status_period": "sim seconds between /sim/status messages",
    "seed": "noise seed; -1 takes the scenario's seed",
    "max_steps": "stop stepping after this many steps; 0 = no limit",
}


class SimNode(Node):
    """The simulator as a ROS node; see the module docstring for the protocol."""

    def __init__(self, **kwargs) -> None:
        super().__init__("sim", **kwargs)
        p = declare_parameters_from(self, DEFAULTS, DESCRIPTIONS)
        consumers = self._node_names("lockstep_consumers")
        radio_consumers = self._node_names("lockstep_radio_consumers")
        self.ready_consumers = self._node_names("ready_consumers")
        self.lockstep = bool(p["lockstep"])
        self.step_dt = float(p["step_dt"])
        self.rtf = float(p["real_time_factor"])
        self.timeout = float(p["lockstep_timeout"])
        self.startup_timeout = float(p["startup_timeout"])
        self.settle = float(p["command_settle"])
        self.publish_gt = bool(p["publish_ground_truth"])
        self.max_steps = int(p["max_steps"])
        for name, ok in (("step_dt", math.isfinite(self.step_dt) and self.step_dt > 0),
                         ("real_time_factor", math.isfinite(self.rtf) and self.rtf >= 0),
                         ("lockstep_timeout", math.isfinite(self.timeout) and self.timeout > 0),
                         ("scenario", bool(p["scenario"]))):
            if not ok:
                raise ValueError(f"parameter '{name}' has a bad value {p[name]!r}")
        self.step_ns = int(round(self.step_dt * 1e9))
        scenario = load_scenario(p["scenario"])  # ScenarioError: one line, file and field
        seed = int(p["seed"]) if int(p["seed"]) >= 0 else scenario.seed
        self.sim = MultiRobotSimulator(scenario, seed=seed,
                                       robots_block_lasers=bool(p["robots_block_lasers"]))
        self.scenario = scenario
        self.consumers = consumers
        # The relay acks the graphs it routes by, so a step with a graph also waits for it:
        # what it forwards then reaches the robots within radio_period < input_lag.
        self.radio_consumers = set(radio_consumers)
        self.consumers += [c for c in radio_consumers if c not in self.consumers]
        self._graph_step = False
        self._status_every = max(1, int(round(float(p["status_period"]) / self.step_dt)))
        self.stepper = SimStepper(self.sim, self.step_dt, float(p["cmd_timeout"]),
                                  float(p["radio_period"]), self._make_radio())
        self.step_messages = StepMessages(self.sim.specs, self.publish_gt)

        # Publishers.
        sqos = sensor_qos(self.lockstep)
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", CLOCK_QOS)
        self.map_pub = self.create_publisher(OccupancyGrid, "/sim/world_map", MAP_QOS)
        self.radio_pub = self.create_publisher(RadioGraph, "/sim/radio", RELIABLE_QOS)
        self.status_pub = self.create_publisher(DiagnosticStatus, "/sim/status", RELIABLE_QOS)
        self.pubs: dict[str, object] = {"/clock": self.clock_pub, "/sim/radio": self.radio_pub}
        self._bad_logged: set[str] = set()
        cmd_qos = RELIABLE_QOS if self.lockstep else SCAN_QOS  # best effort matches both
        for spec in self.sim.specs:
            rid = spec.id
            self.pubs[f"/{rid}/scan"] = self.create_publisher(LaserScan, f"/{rid}/scan", sqos)
            self.pubs[f"/{rid}/odom"] = self.create_publisher(Odometry, f"/{rid}/odom", sqos)
            self.pubs[f"/{rid}/ground_truth"] = self.create_publisher(
                Odometry, f"/{rid}/ground_truth", RELIABLE_QOS if self.lockstep else SCAN_QOS)
            self.pubs[f"/{rid}/victim"] = self.create_publisher(
                VictimDetection, f"/{rid}/victim", RELIABLE_QOS)
            self.create_subscription(Twist, f"/{rid}/cmd_vel",
                                     lambda msg, rid=rid: self._on_cmd_vel(rid, msg), cmd_qos)
        # Created after cmd_vel: when both are ready at once the executor takes cmd_vel first.
        # (raw: one per consumer and step, read without building the message)
        self.create_subscription(StepAck, "/sim/step_ack", self._on_ack, ACK_QOS, raw=True)

        # Lockstep state.
        self.alive = {c: True for c in self.consumers}
        self.require_ready = bool(p["require_ready"])
        self.cmd_seen: set[str] = set()
        # robot id -> its explorer's consumer name, when that explorer is a lockstep consumer
        self.explorers = {rid: f"/{rid}/explore" for rid in self.sim.robot_ids
                          if f"/{rid}/explore" in self.consumers}
        self.ready: set[str] = set()
        self.acked: set[str] = set()
        self.waiting_since = 0.0
        self.started = False
        self.finished = False
        self.created_at = time.monotonic()
        self.last_result: StepResult | None = None
        self.missing_total = 0
        self._rtf_mark = (time.monotonic(), 0)
        self.measured_rtf = 0.0

        msg = grid_to_msg(scenario.world.occupancy(), scenario.world.meta, ns_to_time(0))
        msg.header.frame_id = "world"
        self.map_pub.publish(msg)

        wall = Clock(clock_type=ClockType.STEADY_TIME)
        if self.lockstep:
            self.poll_timer = self.create_timer(0.02, self._on_poll, clock=wall)
            self.settle_timer = self.create_timer(max(self.settle, 1e-4), self._on_settle,
                                                  clock=wall, autostart=False)
        else:
            period = 0.0 if self.rtf == 0 else min(self.step_dt / self.rtf, 0.02)
            self.run_timer = self.create_timer(period, self._on_free_run, clock=wall)
            self._free_start: float | None = None
        self.get_logger().info(
            f"sim: {len(self.sim.specs)} robots, world {scenario.world.shape[1]} x "
            f"{scenario.world.shape[0]} cells, "
            + (f"lockstep with consumers {self.consumers}" if self.lockstep else
               f"free-running at real-time factor {self.rtf or 'max'}"))

    def _node_names(self, name: str) -> list[str]:
        """A list-of-node-names parameter, fully qualified, empty entries dropped."""
        # Dynamically typed: an empty list (from YAML or an override) has no element type.
        self.declare_parameter(name, [], ParameterDescriptor(description=DESCRIPTIONS[name],
                                                             dynamic_typing=True))
        names = self.get_parameter(name).value or []
        if isinstance(names, str) or not all(isinstance(c, str) for c in names):
            raise ValueError(f"parameter '{name}' must be a list of node names, got {names!r}")
        return [c if c.startswith("/") else "/" + c for c in names if c]

    # --- radio --------------------------------------------------------------------------

    def _make_radio(self):
        """The radio engineer's link model, if its module and a radio section exist."""
        try:
            from sar_sim import radio
        except ImportError:
            self.get_logger().warning("sar_sim.radio is not available: no /sim/radio")
            return None
        try:
            params = radio.RadioParams.from_dict(dict(self.scenario.radio))
        except (ValueError, TypeError) as e:
            self.get_logger().error(f"{self.scenario.world_yaml}: radio: {e}; no /sim/radio")
            return None
        occ = self.scenario.world.occupancy()
        return lambda positions: radio.compute_link_graph(positions, params, occ,
                                                          self.scenario.world.meta)

    # --- callbacks ----------------------------------------------------------------------

    def _on_cmd_vel(self, rid: str, msg: Twist) -> None:
        # Non-finite commands go to the core, which ignores them (robot stops) and warns.
        self.stepper.on_cmd_vel(rid, float(msg.linear.x), float(msg.angular.z))
        self.cmd_seen.add(rid)
        if self.lockstep and self.started and self._all_acked():
            # the command came after its explorer's ack: the step can go now
            if self.settle > 0:
                self.settle_timer.reset()
            else:
                self._advance()

    def _on_ack(self, msg: StepAck | bytes) -> None:
        """A StepAck, or its serialized bytes (the node's raw subscription)."""
        try:
            node, stamp_ns = step_ack_of(msg)
        except MessageReadError as e:
            self.get_logger().warning(f"step ack dropped: {e}", throttle_duration_sec=5.0)
            return
        name = node if node.startswith("/") else "/" + node
        if name not in self.alive:
            if self.last_result is None and stamp_ns == 0 and name in self.ready_consumers:
                self.ready.add(name)  # a ready-only consumer (the recorder) before step 1
            return
        if self.last_result is None:
            if stamp_ns == 0:
                self.ready.add(name)  # a "ready" ack before step 1
            return
        if not self.alive[name]:
            # Any ack from a consumer given up on: wait for it again from the next step.
            self.alive[name] = True
            self.get_logger().info(f"lockstep consumer {name} is back")
        if stamp_ns != self.last_result.time_ns:
            return  # an old (or future) step: not what we wait for
        self.acked.add(name)
        if self._all_acked():
            if self.settle > 0:
                self.settle_timer.reset()
            else:
                self._advance()

    def _expected(self) -> list[str]:
        """Live consumers that must ack the current step (radio consumers only on steps
        that published a graph)."""
        return [c for c, up in self.alive.items()
                if up and (self._graph_step or c not in self.radio_consumers)]

    def _all_acked(self) -> bool:
        """Every live consumer acked the step, and every robot whose explorer acked has had
        its command for the step arrive (cmd_vel goes out before the ack, but on another
        topic, so it may arrive after it)."""
        if not all(c in self.acked for c in self._expected()):
            return False
        return all(rid in self.cmd_seen for rid, c in self.explorers.items()
                   if self.alive.get(c) and c in self.acked)

    def _consumers_discovered(self) -> list[str]:
        """Consumers not yet seen as /sim/step_ack publishers and as subscribers of the
        simulator's step: /clock, or a robot's scan (SLAM reads no clock)."""
        def names(topic: str) -> set[str]:
            return {(i.node_namespace.rstrip("/") + "/" + i.node_name)
                    for i in self.get_subscriptions_info_by_topic(topic)}

        ack_pubs = {(i.node_namespace.rstrip("/") + "/" + i.node_name)
                    for i in self.get_publishers_info_by_topic("/sim/step_ack")}
        step_subs = names("/clock")
        for rid in self.sim.robot_ids:
            step_subs |= names(f"/{rid}/scan")
        return [c for c in self.consumers if c not in ack_pubs or c not in step_subs]

    def _on_poll(self) -> None:
        """Lockstep: start once consumers are discovered; enforce the per-step timeout."""
        if self.finished:
            return
        now = time.monotonic()
        if not self.started:
            missing = self._consumers_discovered()
            if self.require_ready:
                missing += [c for c in self.consumers if c not in self.ready and c not in missing]
            missing += [c for c in self.ready_consumers if c not in self.ready and c not in missing]
            if missing and now - self.created_at < self.startup_timeout:
                return
            if missing:
                self.get_logger().warning(
                    f"starting without discovering lockstep consumers {missing} "
                    f"after {self.startup_timeout} s")
            self.started = True
            self._advance()
            return
        if self._all_acked() or now - self.waiting_since < self.timeout:
            return
        missing = [c for c in self._expected() if c not in self.acked]
        self.missing_total += len(missing)
        self.get_logger().warning(
            f"lockstep: no ack for step {self.last_result.step} (t={self.last_result.time:.3f} "
            f"s) from {missing} within {self.timeout} s; advancing without them until they "
            f"ack again")
        for c in missing:
            self.alive[c] = False
        self._advance()

    def _on_settle(self) -> None:
        self.settle_timer.cancel()
        if self._all_acked():
            self._advance()

    def _on_free_run(self) -> None:
        if self.finished:
            return
        now = time.monotonic()
        if self._free_start is None:
            self._free_start = now
        if self.rtf == 0:
            self._step()
            return
        due = int((now - self._free_start) * self.rtf / self.step_dt) + 1
        for _ in range(min(due - self.sim.step_index, 10)):  # catch up at most 10 steps
            self._step()

    # --- stepping -----------------------------------------------------------------------

    def _advance(self) -> None:
        if self.finished:
            return
        self.acked = set()
        self.cmd_seen = set()
        self._step()
        self.waiting_since = time.monotonic()
        if not self.finished and self._all_acked():
            # Nobody (alive) to wait for: step again as soon as the executor is free.
            self.settle_timer.reset()

    def _step(self) -> None:
        if self.max_steps and self.sim.step_index >= self.max_steps:
            self.finished = True
            self.get_logger().info(f"reached max_steps={self.max_steps}; stopped")
            return
        step = self.stepper.step()
        result = step.result
        for w in result.warnings:
            rid = w.split(":", 1)[0]
            if rid not in self._bad_logged:  # log once per robot, count in /sim/status
                self._bad_logged.add(rid)
                self.get_logger().warning(w + " (further bad commands are only counted)")
        self.last_result = result
        self._publish(step)

    def _publish(self, step: SimStep) -> None:
        for topic, msg in self.step_messages.messages(step):
            self.pubs[topic].publish(msg)
        self._graph_step = step.graph is not None
        if step.result.step % self._status_every == 0:
            self._publish_status(step.result)

    def _publish_status(self, result: StepResult) -> None:
        now = time.monotonic()
        t0, s0 = self._rtf_mark
        if now > t0:
            self.measured_rtf = (result.step - s0) * self.step_dt / (now - t0)
        self._rtf_mark = (now, result.step)
        st = DiagnosticStatus()
        st.name = "sim"
        st.hardware_id = "sar_sim"
        missing = [c for c, up in self.alive.items() if not up]
        st.level = DiagnosticStatus.WARN if missing else DiagnosticStatus.OK
        st.message = f"missing consumers {missing}" if missing else "ok"
        values = {"step": str(result.step), "sim_time": f"{result.time:.3f}",
                  "real_time_factor": f"{self.measured_rtf:.2f}",
                  "mode": "lockstep" if self.lockstep else "free",
                  "lockstep_timeouts": str(self.missing_total)}
        for rid, n in self.sim.collisions().items():
            values[f"collisions_{rid}"] = str(n)
        for rid, n in self.sim.bad_commands().items():
            values[f"bad_commands_{rid}"] = str(n)
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        self.status_pub.publish(st)


def main(args=None) -> int:
    return run_node(SimNode, "sim", args, bad_input=(ValueError, ScenarioError))


if __name__ == "__main__":
    sys.exit(main())
