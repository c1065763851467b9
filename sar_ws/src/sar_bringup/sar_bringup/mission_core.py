"""The mission without the ROS graph: the same cores the nodes run, driven in lockstep in one
process, for experiments that need hundreds of missions.

`CoreMission` steps, per simulator step t_k (``step_dt``, exact integer nanoseconds):

1. the simulator core (``sar_sim.simulator``) with the velocity commands the explorers sent
   in answer to the poses of step k-1 (the sim node applies a cmd_vel on the next step);
2. the ground station's merge tick at t_k (``merge`` node: it handles /clock(t_k) before the
   step's data), merging the maps the radio delivered during earlier steps, every
   ``merge_period`` s when a map changed (``sar_merge.merger`` pairs,
   ``sar_merge.multi_robot`` placement and eq. 4.49 fusion);
3. the radio relay on the link graph of step k (``sar_sim.radio``): latched maps and
   alignments a destination missed are handed over as soon as the link is up, exactly as
   ``radio_relay_node`` does;
4. per robot, in team order: the SLAM core (``sar_slam.particle_filter``) with the scan of t_k
   and the odometry interpolated at its stamp (``slam_node.OdometryBuffer``), then the
   explorer core (``sar_explore.explorer``) with that pose, the scan, the victim detections
   converted with that pose and the team goals received so far (``explore_node``'s glue);
   the command goes to the simulator for step k+1; a SLAM map due at this scan reaches the
   explorer after its step (the node publishes the map after the pose) and the ground only
   while the robot is linked;
5. merged maps and team goals produced during step k reach the explorers before step k+1.

Every message crossing a node boundary is serialized and deserialized (``rclpy.serialization``,
no ROS graph, no rclpy.init) so each core sees bit-for-bit the values the nodes see (float32
fields such as a scan's angle_min or a map's resolution, quaternion round trips).
Node parameters come from ``sar_bringup.mission.graph.mission_specs``: the node defaults, then the
packages' parameter files, then the launcher overrides -- the same precedence as ``./sar run``.

Two communication modes (``comm``):
* ``"radio"``: dissertation 5.4 / fig. 5.21 -- limited range, per-robot frames, ground-station
  keypoint merging (4.2), everything through the relay's link model;
* ``"unlimited"``: dissertation 5.2 / 5.5 (figs. 5.9, 5.26) -- every robot knows the others'
  start poses, so there is no keypoint merging: every ``merge_period`` s the robots' maps are
  fused with the known relative start poses (eqs. 4.47-4.49, ``sar_merge.fusion``) and every
  robot gets the joint map in its own frame; team goals always arrive.

The mission ends, as the monitor decides it, when a robot's detection says "reached" (success)
or at the first tick at or after ``time_limit`` (timeout). Path lengths are measured on the
simulator's ground truth (``mission_metrics.path_length``).
"""

from __future__ import annotations

import contextlib
import io
import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sar_common.motion import compose, inverse

COMMS = ("radio", "unlimited")


class CoreMissionError(ValueError):
    """Bad mission configuration (one line saying what is wrong)."""


# ----- the wire ------------------------------------------------------------------------------

def _wire(msg):
    """Serialize and deserialize a message: the values a subscriber in another process sees."""
    from rclpy.serialization import deserialize_message, serialize_message

    return deserialize_message(serialize_message(msg), type(msg))


def _stamp(time_ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=int(time_ns // 1_000_000_000), nanosec=int(time_ns % 1_000_000_000))


def _node_parameters(spec, defaults: dict) -> dict:
    """Parameter values a node gets: declared defaults < parameter files < launcher overrides."""
    from sar_common.params import load_parameter_file

    values = dict(defaults)
    for f in spec.parameter_files:
        values.update(load_parameter_file(f, spec.name, spec.namespace))
    values.update(spec.parameters)
    return values


# ----- per-node glue (mirrors of the nodes' callbacks, on deserialized messages) -------------

class _SlamAdapter:
    """slam_node.SlamNode's scan handling: odometry buffer, filter, pose, map every period."""

    def __init__(self, rid: str, params: dict) -> None:
        from sar_slam.particle_filter import ParticleFilterSlam
        from sar_slam.slam_node import OdometryBuffer, config_from_parameters

        self.config = config_from_parameters(params)
        self._rng = np.random.default_rng(int(params["seed"]))
        self._make_filter = lambda start: ParticleFilterSlam(self.config, self._rng,
                                                              initial_pose=start)
        # As the node: the filter is built at the first usable scan, starting at its odometry
        # pose when start_at_odometry is set.
        self.start_at_odometry = bool(params.get("start_at_odometry", False))
        self.filter = None
        self.odom = OdometryBuffer(float(params["odom_buffer"]))
        self.frame = f"{rid}/map"
        self.map_period = float(params["map_publish_period"])
        self.last_map_t = -math.inf
        self.warnings: dict[str, int] = {}

    def on_odom(self, msg) -> None:
        from sar_common.messages import quaternion_to_yaw, time_to_sec

        p = msg.pose.pose
        self.odom.add(time_to_sec(msg.header.stamp),
                      np.array([p.position.x, p.position.y, quaternion_to_yaw(p.orientation)]))

    def on_scan(self, msg):
        """Returns (pose message, map message or None), as the node publishes them."""
        from geometry_msgs.msg import PoseWithCovarianceStamped

        from sar_common.messages import grid_to_msg, scan_to_clean, time_to_sec, yaw_to_quaternion

        t = time_to_sec(msg.header.stamp)
        odom = self.odom.at(t)
        if odom is None:
            odom = np.zeros(3)
        scan = scan_to_clean(msg)
        if self.filter is None:
            self.filter = self._make_filter(odom.copy() if self.start_at_odometry else None)
        try:
            est = self.filter.process(t, odom, scan)
            pose_xyt, updated = est.pose, est.updated
            if est.warning:
                self.warnings[est.warning] = self.warnings.get(est.warning, 0) + 1
        except (ValueError, FloatingPointError):  # the node drops such a scan, as here
            self.warnings["filter_error"] = self.warnings.get("filter_error", 0) + 1
            pose_xyt, updated = self.filter.odometry_estimate(odom)[0], False
        pose = PoseWithCovarianceStamped()
        pose.header.stamp = msg.header.stamp
        pose.header.frame_id = self.frame
        pose.pose.pose.position.x = float(pose_xyt[0])
        pose.pose.pose.position.y = float(pose_xyt[1])
        pose.pose.pose.orientation = yaw_to_quaternion(float(pose_xyt[2]))
        map_msg = None
        if updated and (t - self.last_map_t >= self.map_period
                            or self.last_map_t == -math.inf):
            occ, meta = self.filter.map(self.frame)
            map_msg = grid_to_msg(occ, meta, msg.header.stamp)
            self.last_map_t = t
        return pose, map_msg


class _ExploreAdapter:
    """explore_node.ExploreNode's callbacks around one Explorer (same order, same conversions)."""

    def __init__(self, rid: str, params: dict) -> None:
        from sar_explore.explore_node import config_from_parameters
        from sar_explore.explorer import Explorer

        self.robot_id = params["robot_id"] or rid
        self.map_frame = params["map_frame"] or f"{self.robot_id}/map"
        self.explorer = Explorer(config_from_parameters(params))
        self.scan = None
        self.pending_victims: list[tuple[float, float, bool]] = []
        self.alignments: dict[str, tuple[float, float, float]] = {}
        self.team: dict[str, tuple[float, float, float, float, str]] = {}
        self.decision = None
        self.dropped = 0
        # explore_node's lockstep input gating (always on here: the core is lockstep)
        self.input_lag = float(params.get("input_lag", 0.0))
        self.local_input_lag = float(params.get("local_input_lag", self.input_lag))
        self.scan_lag = float(params.get("scan_lag", 0.0))
        self.late_input_period = float(params.get("late_input_period", 0.0))
        self.released_t: float | None = None
        self.deferred: list = []
        self.scans: list = []
        self.poses: list = []

    def _defer(self, stamp, kind: int, tie: str, apply) -> None:
        from sar_common.messages import time_to_sec
        from sar_explore.explore_node import gate_stamp

        ts, _late = gate_stamp(time_to_sec(stamp), kind, self.released_t, self.input_lag,
                               self.local_input_lag, self.late_input_period)
        self.deferred.append((ts, kind, tie, apply))

    def _release(self, t: float) -> None:
        from sar_explore.explore_node import split_due

        self.released_t = t if self.released_t is None else max(self.released_t, t)
        due, self.deferred = split_due(self.deferred, t, self.input_lag, self.local_input_lag)
        for _s, _k, _tie, apply in due:
            apply()

    def on_map(self, msg) -> None:
        self._defer(msg.header.stamp, 0, "", lambda: self._apply_map(msg))

    def _apply_map(self, msg) -> None:
        from sar_common.messages import msg_to_grid
        from sar_common.validation import GridValidationError
        from sar_explore.explorer import ExplorerError

        try:
            occ, meta = msg_to_grid(msg)
            self.explorer.set_map(occ, meta)
        except (GridValidationError, ExplorerError):
            self.dropped += 1

    def on_global_map(self, msg, now: float) -> None:
        self._defer(msg.header.stamp, 1, "", lambda: self._apply_global_map(msg))

    def _apply_global_map(self, msg) -> None:
        from sar_common.messages import msg_to_grid, time_to_sec
        from sar_common.validation import GridValidationError
        from sar_explore.explorer import ExplorerError

        try:
            occ, meta = msg_to_grid(msg)
            if meta.frame_id and meta.frame_id != self.map_frame:
                raise ExplorerError(f"global map in frame '{meta.frame_id}'")
            self.explorer.set_global_map(occ, meta, time_to_sec(msg.header.stamp))
        except (GridValidationError, ExplorerError):
            self.dropped += 1

    def on_scan(self, msg) -> None:
        from sar_common.messages import scan_to_clean, time_to_sec

        self.scans = self.scans[-20:] + [(time_to_sec(msg.header.stamp), scan_to_clean(msg))]

    def on_victim(self, msg) -> None:
        from sar_common.messages import time_to_sec

        x, y = float(msg.position.x), float(msg.position.y)
        if math.isfinite(x) and math.isfinite(y):
            tv, reached = time_to_sec(msg.header.stamp), bool(msg.reached)
            self._defer(msg.header.stamp, 4, msg.victim_id,
                        lambda: self._apply_victim(tv, x, y, reached))

    def _apply_victim(self, tv: float, bx: float, by: float, reached: bool) -> None:
        pose = None
        for tp, p in self.poses:
            if tp <= tv + 1e-9:
                pose = p
        if pose is None:
            self.pending_victims.append((bx, by, reached))
            return
        c, s = math.cos(pose[2]), math.sin(pose[2])
        self.explorer.report_victim((pose[0] + c * bx - s * by, pose[1] + s * bx + c * by),
                                    reached)

    def on_alignments(self, msg) -> None:
        self._defer(msg.header.stamp, 2, "", lambda: self._apply_alignments(msg))

    def _apply_alignments(self, msg) -> None:
        for a in msg.alignments:
            vals = (float(a.x), float(a.y), float(a.theta))
            if a.accepted and all(math.isfinite(v) for v in vals):
                self.alignments[a.robot_id] = vals
                self.alignments[a.source_frame] = vals

    def on_team_goal(self, msg, now: float) -> None:
        if msg.robot_id == self.robot_id:
            return
        from sar_common.messages import time_to_sec

        x, y, r = float(msg.goal.x), float(msg.goal.y), float(msg.radius)
        if all(math.isfinite(v) for v in (x, y, r)):
            rid, frame, victim = msg.robot_id, msg.header.frame_id, bool(msg.victim)
            ts = time_to_sec(msg.header.stamp) or now
            self._defer(msg.header.stamp, 3, rid,
                        lambda: self.team.__setitem__(rid, (x, y, r, ts, frame, victim)))

    def on_pose(self, msg, now: float):
        """Returns ((v, w) command, team goal message or None)."""
        from geometry_msgs.msg import Point

        from sar_common.messages import quaternion_to_yaw, time_to_sec
        from sar_explore.explore_node import team_goals_in_frame
        from sar_interfaces.msg import TeamGoal

        p = msg.pose.pose
        pose = np.array([p.position.x, p.position.y, quaternion_to_yaw(p.orientation)])
        t = time_to_sec(msg.header.stamp)
        if t <= 0.0:
            t = now
        if np.all(np.isfinite(pose)):
            self.poses = self.poses[-50:] + [(t, pose.copy())]
        self._release(t)
        usable = [sc for ts, sc in self.scans if ts <= t - self.scan_lag + 1e-9]
        self.scan = usable[-1] if usable else None
        if np.all(np.isfinite(pose)):
            c, s = math.cos(pose[2]), math.sin(pose[2])
            for bx, by, reached in self.pending_victims:
                self.explorer.report_victim((pose[0] + c * bx - s * by,
                                             pose[1] + s * bx + c * by), reached)
            self.pending_victims.clear()
        if self.team:
            self.team = {k: v for k, v in self.team.items()
                         if t - v[3] <= self.explorer.cfg.team_goal_timeout}
            rows, victims, _ = team_goals_in_frame(self.team, self.alignments,
                                                   self.map_frame, self.robot_id)
            self.explorer.set_team_goals(rows, t, victims)
        try:
            dec = self.explorer.step(t, pose, self.scan)
        except (ValueError, IndexError):  # as the node: a failed step stops the robot
            self.dropped += 1
            return (0.0, 0.0), None
        self.decision = dec
        team = None
        if dec.announce and dec.status.goal is not None:
            gx, gy = dec.status.goal
            team = TeamGoal()
            team.header.stamp = msg.header.stamp
            team.header.frame_id = self.map_frame
            team.robot_id = self.robot_id
            team.goal = Point(x=float(gx), y=float(gy), z=0.0)
            team.radius = float(self.explorer.cfg.team_goal_radius)
            team.victim = bool(dec.victim_goal)
        return (float(dec.command.v), float(dec.command.w)), team


class _MergeStation:
    """merge_node.MergeNode's message glue around the shared sar_merge.ground_station core
    (without discovery): validated maps in, alignment and global-map messages out."""

    def __init__(self, params: dict, noise: list[float]) -> None:
        from sar_merge.ground_station import GroundStation

        # computed at the tick it starts, handed out merge_latency later: the node's output
        self.core = GroundStation(params, noise, background=False, global_map=False)
        self.p = params
        self.reference = self.core.reference
        self.global_frame = self.core.global_frame
        self.weights = self.core.weights

    @property
    def alignments(self) -> dict:
        return self.core.alignments

    @property
    def merge_seconds(self) -> float:
        return self.core.merge_seconds

    @property
    def maps(self) -> dict:
        """Robot id -> (grid, meta) taken into the station's store."""
        return self.core.maps

    def on_map(self, rid: str, msg) -> None:
        from sar_common.messages import msg_to_grid, time_to_sec
        from sar_common.validation import GridValidationError, validate_grid_values

        try:
            grid, meta = msg_to_grid(msg, int(self.p["max_grid_dim"]),
                                     int(self.p["max_cells"]))
            validate_grid_values(grid)
        except GridValidationError:
            return
        self.core.add_map(rid, time_to_sec(msg.header.stamp), grid, meta)

    def tick(self, now: float):
        """The /clock handler: returns (alignments msg, {rid: global map msg}) or None."""
        from sar_common.messages import grid_to_msg
        from sar_merge.merge_node import alignments_msg

        out = self.core.tick(now)
        if out is None:
            return None
        stamp = _stamp(int(round(out.stamp * 1e9)))
        amsg = alignments_msg(out.alignments, stamp, self.global_frame, out.accepted_count,
                              out.rejected_count)
        globals_ = {rid: grid_to_msg(occ, meta, stamp) for rid, (occ, meta)
                    in out.per_robot.items()}
        return amsg, globals_


@dataclass
class _Route:
    """One relayed source topic (radio_relay_node._Route): last message, fresh destinations."""

    source: str
    src_node: str
    latched: bool
    dests: dict[str, str]                  # destination topic -> destination radio node
    last: object = None
    fresh: set = field(default_factory=set)


class _Relay:
    """radio_relay_node.RadioRelayNode's delivery rules (no latency/bandwidth)."""

    def __init__(self, robots: list[str], params: dict) -> None:
        from sar_sim.radio import GROUND, LossModel

        if float(params.get("latency", 0.0)) > 0 or float(params.get("bandwidth", 0.0)) > 0:
            raise CoreMissionError("the core runner models an immediate radio "
                                   "(latency = bandwidth = 0)")
        self.loss_probability = float(params.get("loss_probability", 0.0))
        self.redeliver = bool(params.get("redeliver_latched", True))
        self.loss = LossModel(int(params.get("seed", 0)))
        self.graph = None
        self.routes: dict[str, _Route] = {}
        self.counters = {"relayed": 0, "dropped": 0, "blocked": 0}
        for k in robots:
            self.routes[f"/{k}/map"] = _Route(f"/{k}/map", k, True, {f"/ground/{k}/map": GROUND})
            self.routes[f"/ground/{k}/global_map"] = _Route(
                f"/ground/{k}/global_map", GROUND, True, {f"/{k}/global_map": k})
            self.routes[f"/{k}/team_goal"] = _Route(
                f"/{k}/team_goal", k, False, {f"/{j}/team_goals": j for j in robots if j != k})
        self.routes["/ground/alignments"] = _Route(
            "/ground/alignments", GROUND, True, {f"/{k}/alignments": k for k in robots})
        self.ground = GROUND

    def _probability(self, route: _Route, dest: str) -> float:
        g = self.graph
        if g is None:
            return 0.0
        dst = route.dests[dest]
        robot = dst if route.src_node == self.ground else route.src_node
        if (route.src_node == self.ground or dst == self.ground) and \
                not g.reaches_ground(robot):
            return 0.0
        return g.delivery_probability(route.src_node, dst, self.loss_probability)

    def _deliver(self, route: _Route, dest: str, out: list) -> None:
        p = self._probability(route, dest)
        if p <= 0.0:
            self.counters["blocked"] += 1
            return
        if not self.loss.delivered(f"{route.source}->{dest}", p):
            self.counters["dropped"] += 1
            return
        out.append((dest, route.last))
        route.fresh.add(dest)
        self.counters["relayed"] += 1

    def on_graph(self, graph) -> list:
        """A new /sim/radio graph; returns the (topic, message) redeliveries it triggers."""
        self.graph = graph
        out: list = []
        if self.redeliver:
            for route in self.routes.values():
                if route.latched and route.last is not None:
                    for dest in route.dests:
                        if dest not in route.fresh and self._probability(route, dest) > 0.0:
                            self._deliver(route, dest, out)
        return out

    def on_message(self, source: str, msg) -> list:
        """A message on a source topic; returns the (topic, message) deliveries."""
        route = self.routes[source]
        route.last = msg
        route.fresh.clear()
        out: list = []
        for dest in route.dests:
            self._deliver(route, dest, out)
        return out


# ----- the mission ---------------------------------------------------------------------------

class CoreMission:
    """One mission through the cores, deterministic for its seed.

    Args:
        scenario_path: scenario YAML (e.g. from ``run_mission.generate_world_files``).
        robot_ids: the team, in scenario order (default: every robot of the scenario).
        strategy: explorer strategy ("percolator", "nearest_frontier", "utility").
        comm: "radio" or "unlimited" (see the module docstring).
        merge: run the ground-station merge (radio) / the joint map (unlimited).
        seed: base seed, as ``MissionConfig.seed`` (sim, radio, merge; SLAM seed*100+i).
        time_limit: sim seconds.
        particles: SLAM particles (None: the parameter file's).
        overrides: extra node parameters {"slam": {...}, "explore": {...}, "merge": {...},
            "sim": {...}, "radio_relay": {...}}, as ``MissionConfig.overrides``.

    Raises:
        CoreMissionError: bad comm, robots not in the scenario, or unsupported settings.
    """

    def __init__(self, scenario_path: str | Path, robot_ids: list[str] | None = None,
                 strategy: str = "percolator", comm: str = "radio", merge: bool = True,
                 seed: int = 0, time_limit: float = 600.0, particles: int | None = None,
                 overrides: dict | None = None) -> None:
        from sar_bringup.mission.graph import MissionConfig, mission_specs
        from sar_explore.explore_node import PARAMETERS as EXPLORE_PARAMETERS
        from sar_merge.merge_node import DEFAULTS as MERGE_DEFAULTS
        from sar_sim import radio
        from sar_sim.scenario import ScenarioError, load_scenario
        from sar_sim.sim_node import DEFAULTS as SIM_DEFAULTS
        from sar_sim.simulator import MultiRobotSimulator
        from sar_slam.slam_node import PARAMETERS as SLAM_PARAMETERS

        if comm not in COMMS:
            raise CoreMissionError(f"comm must be one of {COMMS}, got {comm!r}")
        if not (math.isfinite(time_limit) and time_limit > 0):
            raise CoreMissionError(f"time_limit must be > 0, got {time_limit}")
        try:
            self.scenario = load_scenario(scenario_path)
        except ScenarioError as e:
            raise CoreMissionError(str(e)) from None
        ids = [r.id for r in self.scenario.robots]
        self.robot_ids = list(robot_ids) if robot_ids is not None else ids
        if self.robot_ids != ids[:len(self.robot_ids)] or not self.robot_ids:
            raise CoreMissionError(f"robot_ids {self.robot_ids} must be the scenario's "
                                   f"robots {ids} (or a prefix)")
        self.comm = comm
        self.merge_enabled = bool(merge)
        self.time_limit = float(time_limit)
        cfg = MissionConfig(scenario=str(scenario_path), robot_ids=self.robot_ids,
                            out_dir=tempfile.gettempdir(), lockstep=True, strategy=strategy,
                            merge=self.merge_enabled and comm == "radio", record=False,
                            time_limit=self.time_limit, seed=int(seed), particles=particles,
                            overrides=dict(overrides or {}))
        specs = {(s.namespace, s.name): s for s in mission_specs(cfg)}
        sim_p = _node_parameters(specs[("", "sim")], SIM_DEFAULTS)
        self.step_ns = int(round(float(sim_p["step_dt"]) * 1e9))
        self.cmd_timeout_ns = int(round(float(sim_p["cmd_timeout"]) * 1e9))
        self.radio_every = max(1, int(round(float(sim_p["radio_period"])
                                            / float(sim_p["step_dt"]))))
        sim_seed = int(sim_p["seed"]) if int(sim_p["seed"]) >= 0 else self.scenario.seed
        robots = tuple(self.scenario.robot(r) for r in self.robot_ids)
        self.sim = MultiRobotSimulator(self.scenario, seed=sim_seed, robots=robots,
                                       robots_block_lasers=bool(sim_p["robots_block_lasers"]))
        self.radio_params = radio.RadioParams.from_dict(dict(self.scenario.radio))
        self._occ_world = self.scenario.world.occupancy()
        relay_p = _node_parameters(specs[("", "radio_relay")], {})
        self.relay = _Relay(self.robot_ids, relay_p)
        slam_defaults = {k: v[0] for k, v in SLAM_PARAMETERS.items()}
        explore_defaults = {k: v[0] for k, v in EXPLORE_PARAMETERS.items()}
        self.slam = {r: _SlamAdapter(r, _node_parameters(specs[(f"/{r}", "slam")],
                                                         slam_defaults))
                     for r in self.robot_ids}
        self.explore = {r: _ExploreAdapter(r, _node_parameters(specs[(f"/{r}", "explore")],
                                                               explore_defaults))
                        for r in self.robot_ids}
        merge_spec = specs.get(("", "merge"))
        if merge_spec is None:  # unlimited comm or no merging: the merge node's settings
            from sar_bringup.mission.graph import package_config
            from sar_bringup.mission.launcher import NodeSpec

            f = package_config("sar_merge", "merge.yaml")
            merge_spec = NodeSpec("merge", "sar_merge.merge_node", parameter_files=[f] if f
                                  else [], parameters={"robot_ids": self.robot_ids,
                                                       "seed": int(seed),
                                                       **cfg.overrides.get("merge", {})})
        merge_p = _node_parameters(merge_spec, MERGE_DEFAULTS)
        self.station = _MergeStation(merge_p, [float(v) for v in merge_p.get("robot_noise",
                                                                             [0.0])])
        self.merge_period = float(merge_p["merge_period"])
        starts = {r.id: np.array([r.x, r.y, r.yaw], float) for r in robots}
        self.starts = starts
        ref = self.station.reference if self.station.reference in starts else self.robot_ids[0]
        # True pose of each map frame in the reference's (unlimited mode: the known start poses).
        self.true_rel = {r: compose(inverse(starts[ref]), starts[r]) for r in self.robot_ids}
        self.reference = ref
        self.trace: list | None = None  # set to [] to record (ns, rid, true pose, est xy, cmd)
        self._pending_ground_out: list = []
        self._last_graph_t: float | None = None
        if comm == "unlimited":
            # Known start poses stand in for the ground station's alignments (team goals of
            # the others are converted with them, as the node does with /rK/alignments).
            from sar_interfaces.msg import MapAlignment, MapAlignmentArray

            amsg = MapAlignmentArray()
            for r in self.robot_ids:
                x, y, th = (float(v) for v in self.true_rel[r])
                amsg.alignments.append(MapAlignment(robot_id=r, source_frame=f"{r}/map",
                                                    target_frame="global", x=x, y=y, theta=th,
                                                    accepted=True, method="known_start"))
            for ex in self.explore.values():
                ex.on_alignments(_wire(amsg))
        self.cmds: dict[str, tuple[float, float]] = {}
        self.cmd_time: dict[str, int] = {}
        self.last_maps: dict[str, object] = {}
        self.joint_last_t: float | None = None
        self.joint_changed: set[str] = set()
        self.joint_merges = 0
        self.prev_true = {r: starts[r].copy() for r in self.robot_ids}
        self.path = {r: 0.0 for r in self.robot_ids}
        self.linked_time = {r: 0.0 for r in self.robot_ids}
        self.first_gt: dict[str, np.ndarray] = {}
        self.state = "running"
        self.time_to_victim = math.nan
        self.reached_by = ""
        self.steps = 0
        self.t = 0.0

    # -- helpers --------------------------------------------------------------------------
    def _link_graph(self, result):
        from sar_sim import radio
        from sar_sim.radio_relay_node import link_graph_to_msg, msg_to_link_graph

        graph = radio.compute_link_graph(
            {o.robot_id: (float(o.true_pose[0]), float(o.true_pose[1])) for o in result.robots},
            self.radio_params, self._occ_world, self.scenario.world.meta)
        return msg_to_link_graph(_wire(link_graph_to_msg(graph, _stamp(result.time_ns))))

    def _deliver_to_robot(self, topic: str, msg, now: float) -> None:
        _, rid, kind = topic.split("/", 2)
        ex = self.explore[rid]
        if kind == "global_map":
            ex.on_global_map(msg, now)
        elif kind == "alignments":
            ex.on_alignments(msg)
        elif kind == "team_goals":
            ex.on_team_goal(msg, now)

    def _joint_map(self, now: float) -> list:
        """Unlimited comm: fuse the maps with the known start poses, every merge period."""
        from sar_common.messages import grid_to_msg, msg_to_grid
        from sar_merge.fusion import FusionError
        from sar_merge.multi_robot import Alignment, fused_map

        if not self.joint_changed:
            return []
        if self.joint_last_t is not None and now - self.joint_last_t < self.merge_period - 1e-9:
            return []
        self.joint_last_t = now
        self.joint_changed = set()
        maps = {r: msg_to_grid(m) for r, m in self.last_maps.items()}
        placed = {r: Alignment(r, *map(float, self.true_rel[r]), 1.0, 0, "known_start", True)
                  for r in maps}
        out = []
        try:
            for rid in maps:
                occ, meta = fused_map(maps, placed, rid, self.station.weights or None,
                                      f"{rid}/map", self.station.p["fusion_mode"])
                out.append((f"/{rid}/global_map", _wire(grid_to_msg(occ, meta,
                                                                     _stamp(round(now * 1e9))))))
        except FusionError:
            return []
        self.joint_merges += 1
        return out

    # -- stepping -------------------------------------------------------------------------
    def step(self) -> str:
        """One lockstep step; returns the mission state ("running", "success", "timeout")."""
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import LaserScan

        from sar_common.messages import time_to_sec, yaw_to_quaternion
        from sar_interfaces.msg import VictimDetection

        if self.state != "running":
            return self.state
        cmds = {}
        for rid in self.robot_ids:
            cmd = self.cmds.get(rid, (0.0, 0.0))
            if self.cmd_timeout_ns > 0 and rid in self.cmd_time and \
                    self.sim.time_ns - self.cmd_time[rid] > self.cmd_timeout_ns:
                cmd = (0.0, 0.0)
            cmds[rid] = cmd
        result = self.sim.step(self.step_ns * 1e-9, cmds)
        self.steps = result.step
        stamp = _stamp(result.time_ns)
        now = time_to_sec(stamp)  # as every node reads its clock and stamps
        self.t = now
        if now >= self.time_limit:  # the monitor checks the clock before the step's data
            self.state = "timeout"
            return self.state
        for o in result.robots:
            self.path[o.robot_id] += float(np.hypot(*(o.true_pose[:2]
                                                      - self.prev_true[o.robot_id][:2])))
            self.prev_true[o.robot_id] = o.true_pose.copy()

        # Ground station tick at t_k (before the step's data reaches it).
        late: list = []        # reaches the explorers after their step k
        if self.comm == "radio" and self.merge_enabled:
            out = self.station.tick(now)
            if out is not None:
                amsg, globals_ = out
                late_src = [("/ground/alignments", _wire(amsg))]
                late_src += [(f"/ground/{r}/global_map", _wire(m)) for r, m in globals_.items()]
                self._pending_ground_out = late_src
            else:
                self._pending_ground_out = []
        elif self._pending_ground_out:
            self._pending_ground_out = []
        early: list = []       # reaches the explorers before their step k
        if self.comm == "radio" and (result.step % self.radio_every == 0 or result.step == 1):
            graph = self._link_graph(result)
            for rid in graph.reachable_ground:
                if rid in self.linked_time and self._last_graph_t is not None:
                    self.linked_time[rid] += now - self._last_graph_t
            self._last_graph_t = now
            early = self.relay.on_graph(graph)
        if self.comm == "radio" and self.merge_enabled:
            for source, msg in self._pending_ground_out:
                late += self.relay.on_message(source, msg)
        for topic, msg in early:
            if topic.startswith("/ground/"):
                self.station.on_map(topic.split("/")[2], msg)
            else:
                self._deliver_to_robot(topic, msg, now)

        team_out: list = []
        for i, o in enumerate(result.robots):
            rid = o.robot_id
            spec = self.sim.specs[i]
            odom = Odometry()
            odom.header.stamp = stamp
            odom.header.frame_id = f"{rid}/odom"
            odom.child_frame_id = f"{rid}/base_link"
            odom.pose.pose.position.x = float(o.odom_pose[0])
            odom.pose.pose.position.y = float(o.odom_pose[1])
            odom.pose.pose.orientation = yaw_to_quaternion(float(o.odom_pose[2]))
            self.slam[rid].on_odom(_wire(odom))
            ex = self.explore[rid]
            if o.scan is None:
                continue  # no scan this step: no pose, no decision (as in the graph)
            las = spec.laser
            scan = LaserScan()
            scan.header.stamp = stamp
            scan.header.frame_id = f"{rid}/laser"
            scan.angle_min = float(las.angle_min)
            scan.angle_max = float(las.angle_max)
            scan.angle_increment = float(las.angle_increment)
            scan.scan_time = float(1.0 / las.rate_hz)
            scan.range_min = float(las.range_min)
            scan.range_max = float(las.max_range)
            scan.ranges = o.scan.astype(np.float32).tolist()
            scan = _wire(scan)
            ex.on_scan(scan)
            for v in o.victims:
                det = VictimDetection()
                det.header.stamp = stamp
                det.robot_id, det.victim_id = rid, v.victim_id
                det.position.x, det.position.y = float(v.x), float(v.y)
                det.range, det.bearing, det.reached = float(v.range), float(v.bearing), \
                    v.reached
                ex.on_victim(_wire(det))
            pose_msg, map_msg = self.slam[rid].on_scan(scan)
            (v, w), team = ex.on_pose(_wire(pose_msg), now)
            if self.trace is not None:
                p = pose_msg.pose.pose.position
                self.trace.append((result.time_ns, rid, o.true_pose.tolist(), (p.x, p.y),
                                   (v, w), bool(map_msg is not None)))
            self.cmds[rid] = (v, w)
            self.cmd_time[rid] = self.sim.time_ns
            if map_msg is not None:
                map_msg = _wire(map_msg)
                ex.on_map(map_msg)
                self.last_maps[rid] = map_msg
                self.joint_changed.add(rid)
                if self.comm == "radio":
                    for topic, m in self.relay.on_message(f"/{rid}/map", map_msg):
                        self.station.on_map(topic.split("/")[2], m)
            if team is not None:
                team = _wire(team)
                if self.comm == "radio":
                    team_out += self.relay.on_message(f"/{rid}/team_goal", team)
                else:
                    team_out += [(f"/{j}/team_goals", team) for j in self.robot_ids if j != rid]

        # The monitor ends the mission on the first "reached" detection of this step.
        for o in result.robots:
            if any(v.reached for v in o.victims):
                self.state = "success"
                self.time_to_victim = now
                self.reached_by = o.robot_id
                return self.state
        if self.comm == "unlimited" and self.merge_enabled:
            late += self._joint_map(now)
        for topic, msg in late + team_out:
            self._deliver_to_robot(topic, msg, now)
        return self.state

    def run(self, wall_limit: float | None = None) -> dict:
        """Step until success or the time limit; returns `result()`."""
        t0 = time.monotonic()
        while self.step() == "running":
            if wall_limit is not None and time.monotonic() - t0 > wall_limit:
                self.state = "aborted"
                break
        self.wall_seconds = time.monotonic() - t0
        return self.result()

    # -- results --------------------------------------------------------------------------
    def coverage(self) -> float:
        """Share of the world's free area in the robots' last published maps."""
        from sar_bringup.mission import metrics as mm
        from sar_common.messages import msg_to_grid

        world = self.scenario.world
        occ = world.occupancy()
        masks = []
        for rid, m in self.last_maps.items():
            g, meta = msg_to_grid(m)
            masks.append(mm.map_known_in_world(g, meta, self.starts[rid], world.meta, occ.shape))
        return mm.coverage(occ == 0, masks).coverage

    def merge_errors(self) -> tuple[float, float]:
        """Mean (translation m, rotation deg) error of the accepted non-reference alignments
        against the true relative start poses; NaN when none (or unlimited comm)."""
        errs = []
        for rid, a in self.station.alignments.items():
            if rid == self.reference or not a.accepted or rid not in self.true_rel:
                continue
            truth = self.true_rel[rid]
            errs.append((math.hypot(a.x - truth[0], a.y - truth[1]),
                         abs(math.degrees(math.remainder(a.theta - truth[2], 2 * math.pi)))))
        if not errs:
            return math.nan, math.nan
        e = np.array(errs)
        return float(e[:, 0].mean()), float(e[:, 1].mean())

    def result(self) -> dict:
        per = [self.path[r] for r in self.robot_ids]
        te, re_ = self.merge_errors()
        return {
            "success": self.state == "success",
            "state": self.state,
            "time_to_victim": self.time_to_victim,
            "reached_by": self.reached_by,
            "sim_time": self.t,
            "path_length_total": float(sum(per)),
            "path_length_per_robot": per,
            "path_length_mean": float(np.mean(per)),
            "collisions": int(sum(self.sim.collisions().values())),
            "coverage": self.coverage(),
            "merges_accepted": int(self.station.core.accepted_count),
            "merges_rejected": int(self.station.core.rejected_count),
            "joint_maps": self.joint_merges,
            "merge_translation_error": te,
            "merge_rotation_error_deg": re_,
            "linked_time": [self.linked_time[r] for r in self.robot_ids],
            "steps": self.steps,
            "wall_seconds": float(getattr(self, "wall_seconds", math.nan)),
            "merge_seconds": self.station.merge_seconds,
        }


def _noise_arg(noise) -> str:
    if isinstance(noise, list | tuple):
        return ",".join(f"{float(v):g}" for v in noise)
    return str(noise)


def run_core_mission(config: dict, seed: int) -> dict:
    """The experiment runner's entry: generate the world as `./sar world` does, run the
    mission through the cores, return the result dict.

    Config keys (defaults in brackets): robots [2], strategy ["percolator"], density [0.5],
    size [25.0 m], comm ["unlimited"], merge [True], radio_range [10.0 m], time_limit
    [600.0 s], particles [None: slam.yaml], noise_pct [0: one value, a list or "10,15"],
    overrides [{}] (node parameters), wall_limit [None s].

    Raises:
        CoreMissionError: bad configuration or a world that could not be generated.
    """
    from sar_bringup.mission.run_mission import MissionInputError, generate_world_files

    known = {"robots", "strategy", "density", "size", "comm", "merge", "radio_range",
             "time_limit", "particles", "noise_pct", "overrides", "wall_limit"}
    unknown = set(config) - known
    if unknown:
        raise CoreMissionError(f"unknown mission config keys {sorted(unknown)}")
    n = int(config.get("robots", 2))
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="sar_core_") as tmp:
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # `sar world` reports its files
                path = generate_world_files(
                    Path(tmp) / "world", density=float(config.get("density", 0.5)),
                    seed=int(seed), n_robots=n, size=float(config.get("size", 25.0)),
                    radio_range=float(config.get("radio_range", 10.0)),
                    extra=["--noise-pct", _noise_arg(config.get("noise_pct", 0))])
        except MissionInputError as e:
            raise CoreMissionError(str(e)) from None
        mission = CoreMission(path, strategy=str(config.get("strategy", "percolator")),
                              comm=str(config.get("comm", "unlimited")),
                              merge=bool(config.get("merge", True)), seed=int(seed),
                              time_limit=float(config.get("time_limit", 600.0)),
                              particles=config.get("particles"),
                              overrides=config.get("overrides") or {})
        out = mission.run(wall_limit=config.get("wall_limit"))
        out["density_achieved"] = float(mission.scenario.world_info.get("density_achieved",
                                                                        math.nan))
    out["wall_seconds"] = time.monotonic() - t0
    # Scalars for the CSV: the figures count path length only until the victim is found.
    for rid, length in zip(mission.robot_ids, out["path_length_per_robot"], strict=True):
        out[f"path_length_{rid}"] = length
    out["path_to_victim_total"] = out["path_length_total"] if out["success"] else math.nan
    out["path_to_victim_mean"] = out["path_length_mean"] if out["success"] else math.nan
    return out
