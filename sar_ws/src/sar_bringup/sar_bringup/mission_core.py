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

The mission is judged, and its figures kept, by the monitor node's component
(``sar_bringup.mission.monitor.MissionMonitor``) fed with the simulator's ground truth, the radio
graphs, the robots' maps and victim detections: it ends when a robot's detection says "reached"
(success) or at the first tick at or after ``time_limit`` (timeout).
"""

from __future__ import annotations

import contextlib
import io
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from sar_bringup.mission.monitor import ABORTED, RUNNING, SUCCESS, Alignment, MissionMonitor

COMMS = ("radio", "unlimited")
# what the runner takes from the explore component's outputs
_EXPLORE_OUTPUTS = frozenset({"cmd_vel", "team_goal"})
_SLAM_OUTPUTS = frozenset({"pose", "map"})


class CoreMissionError(ValueError):
    """Bad mission configuration (one line saying what is wrong)."""


# ----- the wire ------------------------------------------------------------------------------

def _wire(msg):
    """Serialize and deserialize a message: the values a subscriber in another process sees."""
    from rclpy.serialization import deserialize_message, serialize_message

    return deserialize_message(serialize_message(msg), type(msg))


def _raw(msg) -> bytes:
    """A message as a ``raw=True`` subscriber gets it: its serialized bytes (the nodes read
    scans, odometry and poses that way, so the ports here take the same bytes)."""
    from rclpy.serialization import serialize_message

    return serialize_message(msg)


def _raw_topic(topic: str) -> bool:
    """The simulator topics the SLAM and explore nodes subscribe to raw."""
    return topic.endswith("/scan") or topic.endswith("/odom")


def ns_to_time(time_ns: int):
    """sar_common.messages.ns_to_time, imported when a mission runs."""
    from sar_common.messages import ns_to_time as convert

    return convert(time_ns)


def _node_parameters(spec, defaults: dict) -> dict:
    """Parameter values a node gets: declared defaults < parameter files < launcher overrides."""
    from sar_common.params import load_parameter_file

    values = dict(defaults)
    for f in spec.parameter_files:
        values.update(load_parameter_file(f, spec.name, spec.namespace))
    values.update(spec.parameters)
    return values


# ----- per-node glue (mirrors of the nodes' callbacks, on deserialized messages) -------------

class _MergeStation:
    """The merge node's subscriptions and publications around the shared
    sar_merge.ground_station core (without discovery): the node's conversions in and out."""

    def __init__(self, params: dict, noise: list[float], known_starts: list[float]) -> None:
        from sar_merge.ground_station import GroundStation

        # computed at the tick it starts, handed out merge_latency later: the node's output
        self.core = GroundStation(params, noise, background=False, global_map=False,
                                  known_starts=known_starts)
        self.p = params
        self.reference = self.core.reference
        self.global_frame = self.core.global_frame
        self.outputs = 0
        self.published: dict[str, object] = {}   # the last message on each output topic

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
        from sar_common.validation import GridValidationError
        from sar_merge.merge_node import map_input

        try:
            self.core.add_map(rid, *map_input(msg, self.p))
        except GridValidationError:
            return

    def tick(self, now: float) -> list:
        """The /clock handler: the (topic, message) list the node would publish."""
        from sar_merge.merge_node import output_messages

        out = self.core.tick(now)
        if out is None:
            return []
        self.outputs += 1
        msgs = output_messages(out, self.global_frame)
        self.published.update(msgs)
        return msgs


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
        from sar_bringup.nodes.monitor_node import DEFAULTS as MONITOR_DEFAULTS
        from sar_explore.explore_messages import ExplorePort
        from sar_explore.explore_settings import PARAMETERS as EXPLORE_PARAMETERS
        from sar_explore.explore_settings import inputs_from_parameters
        from sar_merge.merge_node import DEFAULTS as MERGE_DEFAULTS
        from sar_sim import radio
        from sar_sim.relay import relay_from_parameters
        from sar_sim.scenario import ScenarioError, load_scenario
        from sar_sim.sim_messages import StepMessages
        from sar_sim.sim_node import DEFAULTS as SIM_DEFAULTS
        from sar_sim.sim_step import SimStepper
        from sar_sim.simulator import MultiRobotSimulator
        from sar_slam.slam_messages import SlamPort
        from sar_slam.slam_node import PARAMETERS as SLAM_PARAMETERS
        from sar_slam.slam_node import inputs_from_parameters as slam_from_parameters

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
                            merge=self.merge_enabled, comm=comm, record=False,
                            time_limit=self.time_limit, seed=int(seed), particles=particles,
                            overrides=dict(overrides or {}))
        specs = {(s.namespace, s.name): s for s in mission_specs(cfg)}
        sim_p = _node_parameters(specs[("", "sim")], SIM_DEFAULTS)
        sim_seed = int(sim_p["seed"]) if int(sim_p["seed"]) >= 0 else self.scenario.seed
        robots = tuple(self.scenario.robot(r) for r in self.robot_ids)
        self.sim = MultiRobotSimulator(self.scenario, seed=sim_seed, robots=robots,
                                       robots_block_lasers=bool(sim_p["robots_block_lasers"]))
        self.radio_params = radio_params = radio.RadioParams.from_dict(dict(self.scenario.radio))
        occ_world = self.scenario.world.occupancy()
        self.stepper = SimStepper(
            self.sim, float(sim_p["step_dt"]), float(sim_p["cmd_timeout"]),
            float(sim_p["radio_period"]),
            lambda xy: radio.compute_link_graph(xy, radio_params, occ_world,
                                                self.scenario.world.meta))
        self.step_messages = StepMessages(self.sim.specs, ground_truth=False)
        relay_p = _node_parameters(specs[("", "radio_relay")], {})
        try:
            self.relay = relay_from_parameters(self.robot_ids, relay_p)
        except ValueError as e:
            raise CoreMissionError(str(e)) from None
        slam_defaults = {k: v[0] for k, v in SLAM_PARAMETERS.items()}
        explore_defaults = {k: v[0] for k, v in EXPLORE_PARAMETERS.items()}
        self.slam = {r: SlamPort(slam_from_parameters(
            _node_parameters(specs[(f"/{r}", "slam")], slam_defaults), f"{r}/map"))
            for r in self.robot_ids}
        self.explore = {r: ExplorePort(inputs_from_parameters(
            _node_parameters(specs[(f"/{r}", "explore")], explore_defaults), f"/{r}"))
            for r in self.robot_ids}
        merge_spec = specs.get(("", "merge"))
        if merge_spec is None:  # no merging: the merge node's settings (for the report)
            from sar_bringup.mission.graph import package_config
            from sar_bringup.mission.launcher import NodeSpec

            f = package_config("sar_merge", "merge.yaml")
            merge_spec = NodeSpec("merge", "sar_merge.merge_node", parameter_files=[f] if f
                                  else [], parameters={"robot_ids": self.robot_ids,
                                                       "seed": int(seed),
                                                       **cfg.overrides.get("merge", {})})
        merge_p = _node_parameters(merge_spec, MERGE_DEFAULTS)
        try:
            self.station = _MergeStation(merge_p, [float(v) for v in merge_p.get(
                "robot_noise", [0.0])], [float(v) for v in merge_p.get("known_starts", [])])
        except ValueError as e:
            raise CoreMissionError(str(e)) from None
        self.merge_period = float(merge_p["merge_period"])
        ref = self.station.reference if self.station.reference in self.robot_ids \
            else self.robot_ids[0]
        self.reference = ref
        # The monitor node's judging and figures; coverage only at the end (no status topic).
        monitor_p = _node_parameters(specs[("", "monitor")], MONITOR_DEFAULTS)
        self.monitor = MissionMonitor(self.robot_ids, ref, self.time_limit,
                                      coverage_period=math.inf,
                                      search_range=float(monitor_p["search_range"]))
        self.monitor.on_world(occ_world, self.scenario.world.meta)
        self.trace: list | None = None  # set to [] to record (ns, rid, true pose, est xy, cmd)
        self.steps = 0
        self.t = 0.0
        self.world_seed: int | None = None  # the generator's seed (`core_mission_from_config`)

    # -- helpers --------------------------------------------------------------------------
    def _relay(self, source: str, msg, now_ns: int) -> list:
        """A message into the relay component; returns its (topic, message) deliveries."""
        from sar_common.messages import time_to_ns

        return [(d.topic, d.payload) for d in self.relay.on_message(
            source, msg, time_to_ns(msg.header.stamp), 0, now_ns)]

    def _deliver_to_robot(self, topic: str, msg, now: float) -> None:
        _, rid, kind = topic.split("/", 2)
        ex = self.explore[rid]
        if kind == "global_map":
            ex.on_global_map(msg, now)
        elif kind == "alignments":
            ex.on_alignments(msg)
        elif kind == "team_goals":
            ex.on_team_goal(msg, now)

    def _decided(self, rid: str, steps: list):
        """The explorer's decisions: the command goes to the simulator's next step; returns
        the last team goal message to relay (or None)."""
        team = None
        for decided in steps:
            for topic, out in self.explore[rid].outputs(decided, _EXPLORE_OUTPUTS):
                if topic == "team_goal":
                    team = out
            self.stepper.on_cmd_vel(rid, decided.v, decided.w)
        return team

    # -- stepping -------------------------------------------------------------------------
    def step(self) -> str:
        """One lockstep step; returns the mission state ("running", "success", "timeout")."""

        from sar_common.messages import msg_to_grid, time_to_sec

        if self.state != RUNNING:
            return self.state
        step = self.stepper.step()
        result = step.result
        self.steps = result.step
        msgs: dict[str, list] = {}   # the sim node's messages of this step, by topic
        for topic, m in self.step_messages.messages(step):
            msgs.setdefault(topic, []).append(_raw(m) if _raw_topic(topic) else _wire(m))
        now = time_to_sec(msgs["/clock"][0].clock)  # as every node reads its clock and stamps
        self.t = now
        if self.monitor.on_clock(now).ended:  # the clock comes before the step's data
            return self.state
        for o in result.robots:
            self.monitor.on_ground_truth(o.robot_id, now, result.time_ns, o.true_pose)

        # Ground station tick at t_k (before the step's data reaches it); what it publishes
        # reaches the explorers after their step k.
        ground_out = [(topic, _wire(m)) for topic, m in self.station.tick(now)] \
            if self.merge_enabled else []
        early: list = []       # reaches the explorers before their step k
        if "/sim/radio" in msgs:
            from sar_sim.radio_relay_node import msg_to_link_graph

            graph = msg_to_link_graph(msgs["/sim/radio"][0])
            self.monitor.on_radio(now, list(graph.reachable_ground))
            released, _ = self.relay.on_graph(result.time_ns, graph, result.time_ns)
            early = [(d.topic, d.payload) for d in released]
        early += [(d.topic, d.payload) for d in self.relay.release_due(result.time_ns)]
        late: list = []
        for source, msg in ground_out:
            if source != "/ground/merged_map":
                late += self._relay(source, msg, result.time_ns)
        for topic, msg in early:
            if topic.startswith("/ground/"):
                self.station.on_map(topic.split("/")[2], msg)
            else:
                self._deliver_to_robot(topic, msg, now)

        team_out: list = []
        for o in result.robots:
            rid = o.robot_id
            self.slam[rid].on_odom(msgs[f"/{rid}/odom"][0])
            ex = self.explore[rid]
            if f"/{rid}/scan" not in msgs:
                continue  # no scan this step: no pose, no decision (as in the graph)
            scan = msgs[f"/{rid}/scan"][0]
            waited = ex.on_scan(scan)   # (a pose never waits here: scans come first)
            for det in msgs.get(f"/{rid}/victim", []):
                ex.on_victim(det)
            slammed = self.slam[rid].on_scan(scan)
            if not slammed:
                continue  # waits for its odometry (never here: odometry comes first)
            outs = dict(self.slam[rid].outputs(slammed[-1], topics=_SLAM_OUTPUTS))
            pose_msg, map_msg = outs["pose"], outs.get("map")
            team = self._decided(rid, waited + ex.on_pose(_raw(pose_msg), now))
            if self.trace is not None:
                p = pose_msg.pose.pose.position
                self.trace.append((result.time_ns, rid, o.true_pose.tolist(), (p.x, p.y),
                                   self.stepper.cmds.get(rid), bool(map_msg is not None)))
            if map_msg is not None:
                map_msg = _wire(map_msg)
                ex.on_map(map_msg)
                self.monitor.on_map(rid, time_to_sec(map_msg.header.stamp),
                                    *msg_to_grid(map_msg))
                for topic, m in self._relay(f"/{rid}/map", map_msg, result.time_ns):
                    self.station.on_map(topic.split("/")[2], m)
            if team is not None:
                team_out += self._relay(f"/{rid}/team_goal", _wire(team), result.time_ns)

        # The monitor ends the mission on the first "reached" detection of this step.
        for o in result.robots:
            for v in o.victims:
                if self.monitor.on_victim(o.robot_id, v.victim_id, v.reached, now):
                    return self.state
        for topic, msg in late + team_out:
            self._deliver_to_robot(topic, msg, now)
        return self.state

    def run(self, wall_limit: float | None = None) -> dict:
        """Step until success or the time limit; returns `result()`."""
        t0 = time.monotonic()
        while self.step() == "running":
            if wall_limit is not None and time.monotonic() - t0 > wall_limit:
                self.monitor.state = ABORTED
                break
        self.wall_seconds = time.monotonic() - t0
        return self.result()

    # -- results --------------------------------------------------------------------------
    @property
    def state(self) -> str:
        """The mission state as the monitor judged it ("running", "success", "timeout",
        "aborted")."""
        return self.monitor.state

    def result(self) -> dict:
        mon = self.monitor
        for rid, n in self.sim.collisions().items():
            mon.on_collisions(rid, n)
        mon.on_alignments(self.station.core.accepted_count, self.station.core.rejected_count,
                          [Alignment(r, a.x, a.y, a.theta, a.method, a.confidence)
                           for r, a in self.station.alignments.items() if a.accepted])
        mon.update_coverage()
        per = mon.path_lengths()
        te, re_ = mon.mean_merge_errors()
        leaves = [int(self.explore[r].inputs.explorer.stats["leaves"]) for r in self.robot_ids]
        region_timeouts = [int(self.explore[r].inputs.explorer.stats["region_timeouts"])
                           for r in self.robot_ids]
        # time each explorer spent heading for a victim it saw (a timeout with time here:
        # the victim was seen and not reached)
        to_victim = [float(self.explore[r].inputs.explorer.stats["time_by_state"].get(
            "to_victim", 0.0)) for r in self.robot_ids]
        status = mon.status()
        return {
            "success": self.state == SUCCESS,
            "state": self.state,
            "time_to_victim": mon.reached_time,
            "reached_by": mon.reached_by,
            "sim_time": self.t,
            "path_length_total": float(sum(per)),
            "path_length_per_robot": per,
            "path_length_mean": float(np.mean(per)),
            "collisions": status.collisions,
            "coverage": mon.cov.coverage,
            "redundant_coverage": mon.cov.redundant,
            **mon.search_figures(),
            "leave_events": int(sum(leaves)),
            "leave_events_per_robot": leaves,
            "region_timeouts": int(sum(region_timeouts)),
            "late_inputs": int(sum(self.explore[r].inputs.late_inputs for r in self.robot_ids)),
            "late_local_inputs": int(sum(self.explore[r].inputs.late_local_inputs
                                         for r in self.robot_ids)),
            "to_victim_time": float(sum(to_victim)),
            "merges_accepted": status.merges_accepted,
            "merges_rejected": status.merges_rejected,
            "joint_maps": self.station.outputs if self.comm == "unlimited" else 0,
            "merge_translation_error": te,
            "merge_rotation_error_deg": re_,
            "linked_time": [mon.robots[r].linked_time for r in self.robot_ids],
            "steps": self.steps,
            "wall_seconds": float(getattr(self, "wall_seconds", math.nan)),
            "merge_seconds": self.station.merge_seconds,
        }


def _noise_arg(noise) -> str:
    if isinstance(noise, list | tuple):
        return ",".join(f"{float(v):g}" for v in noise)
    return str(noise)


def _sensing(scenario_path: Path, sensing: dict) -> None:
    """Give every robot of a scenario file the laser of ``sensing`` (LaserSpec fields, e.g.
    {"beams": 16, "max_range": 40.0} for the dissertation's ring of 16 infrared sensors)."""
    from dataclasses import replace

    from sar_sim.scenario import LaserSpec, ScenarioError, load_scenario, save_scenario

    known = set(LaserSpec.__dataclass_fields__)
    if set(sensing) - known:
        raise CoreMissionError(f"unknown sensing keys {sorted(set(sensing) - known)}; "
                               f"LaserSpec has {sorted(known)}")
    try:
        sc = load_scenario(scenario_path)
        robots = tuple(replace(r, laser=replace(r.laser, **sensing)) for r in sc.robots)
        save_scenario(scenario_path, replace(sc, robots=robots))
        load_scenario(scenario_path)    # the scenario rules (e.g. range_min < max_range)
    except (ScenarioError, TypeError, ValueError) as e:
        raise CoreMissionError(f"sensing {sensing}: {e}") from None


def _radio(scenario_path: Path, radio: dict) -> None:
    """Lay ``radio`` (RadioParams fields, e.g. {"multi_hop": True}) over a scenario file's
    radio section."""
    from dataclasses import replace

    from sar_sim.radio import RadioParams
    from sar_sim.scenario import load_scenario, save_scenario

    if not isinstance(radio, dict):
        raise CoreMissionError(f"radio must be a mapping of radio parameters, got {radio!r}")
    sc = load_scenario(scenario_path)
    merged = {**sc.radio, **radio}
    try:
        RadioParams.from_dict(merged)
    except (TypeError, ValueError) as e:
        raise CoreMissionError(f"radio {radio}: {e}") from None
    save_scenario(scenario_path, replace(sc, radio=merged))


def _swap_start(scenario_path: Path, k: int) -> None:
    """Exchange the start poses of the scenario's first robot and its k-th (1-based)."""
    from dataclasses import replace

    from sar_sim.scenario import load_scenario, save_scenario

    sc = load_scenario(scenario_path)
    if not 1 <= k <= len(sc.robots):
        raise CoreMissionError(f"swap_start must be in 1..{len(sc.robots)} (the scenario's "
                               f"robots), got {k}")
    if k == 1:
        return
    robots = list(sc.robots)
    a, b = robots[0], robots[k - 1]
    robots[0] = replace(a, x=b.x, y=b.y, yaw=b.yaw)
    robots[k - 1] = replace(b, x=a.x, y=a.y, yaw=a.yaw)
    save_scenario(scenario_path, replace(sc, robots=tuple(robots)))


def core_mission_from_config(config: dict, seed: int, folder: Path) -> CoreMission:
    """The mission `run_core_mission` runs for ``config`` and ``seed`` (an experiment's
    runs.jsonl row), its world generated into ``folder`` as `./sar world` does; not started.

    Config keys (defaults in brackets): robots [2], strategy ["percolator"], density [0.5],
    size [25.0 m], buildings [False] (building remnants), from_map [None: a map_server YAML
    used as the world instead of a generated one], world_seed [None: the seed; fixed, every
    run shares one world, start poses and victim and differs only by the noise seeds],
    scenario_robots [None: robots; the world is made for this many robots and the mission
    runs the first ``robots`` of them, so team sizes share starts and victim], swap_start
    [1: robot r1 and robot r<swap_start> exchange start poses, so a lone mission can start
    from any of the team's starts], comm
    ["unlimited"], merge [True], radio_range [10.0 m], radio [{}: RadioParams fields laid over
    the scenario's radio, e.g. {"multi_hop": True}], time_limit [600.0 s], particles [None:
    slam.yaml], noise_pct [0: one value, a list or "10,15"], sensing [{}: LaserSpec fields
    for every robot], overrides [{}] (node parameters), wall_limit [None s; used by
    `run_core_mission`].

    Raises:
        CoreMissionError: bad configuration or a world that could not be generated.
    """
    from sar_bringup.mission.run_mission import MissionInputError, generate_world_files

    known = {"robots", "strategy", "density", "size", "buildings", "from_map", "world_seed",
             "scenario_robots", "swap_start", "comm", "merge", "radio_range", "radio", "time_limit",
             "particles", "noise_pct", "sensing", "overrides", "wall_limit"}
    unknown = set(config) - known
    if unknown:
        raise CoreMissionError(f"unknown mission config keys {sorted(unknown)}")
    n = int(config.get("robots", 2))
    n_world = int(config.get("scenario_robots") or n)
    if not 1 <= n <= n_world:
        raise CoreMissionError(f"robots must be in 1..scenario_robots ({n_world}), got {n}")
    world_seed = config.get("world_seed")
    world_seed = int(seed) if world_seed is None else int(world_seed)
    extra = ["--noise-pct", _noise_arg(config.get("noise_pct", 0))]
    if config.get("buildings"):
        extra.append("--buildings")
    if config.get("from_map"):
        extra += ["--from-map", str(config["from_map"])]
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # `sar world` reports its files
            path = generate_world_files(
                Path(folder) / "world", density=float(config.get("density", 0.5)),
                seed=world_seed, n_robots=n_world, size=float(config.get("size", 25.0)),
                radio_range=float(config.get("radio_range", 10.0)), extra=extra)
    except MissionInputError as e:
        raise CoreMissionError(str(e)) from None
    if config.get("sensing"):
        _sensing(path, dict(config["sensing"]))
    if config.get("radio"):
        _radio(path, config["radio"])
    if "swap_start" in config:
        k = config["swap_start"]
        if isinstance(k, bool) or not isinstance(k, int):
            raise CoreMissionError(f"swap_start must be a whole robot number, got {k!r}")
        _swap_start(path, k)
    mission = CoreMission(path, robot_ids=[f"r{i + 1}" for i in range(n)],
                          strategy=str(config.get("strategy", "percolator")),
                          comm=str(config.get("comm", "unlimited")),
                          merge=bool(config.get("merge", True)), seed=int(seed),
                          time_limit=float(config.get("time_limit", 600.0)),
                          particles=config.get("particles"),
                          overrides=config.get("overrides") or {})
    mission.world_seed = world_seed
    return mission


def run_core_mission(config: dict, seed: int) -> dict:
    """The experiment runner's entry: generate the world as `./sar world` does, run the
    mission through the cores, return the result dict (config keys: see
    `core_mission_from_config`).

    Raises:
        CoreMissionError: bad configuration or a world that could not be generated.
    """
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="sar_core_") as tmp:
        mission = core_mission_from_config(config, seed, Path(tmp))
        out = mission.run(wall_limit=config.get("wall_limit"))
        out["density_achieved"] = float(mission.scenario.world_info.get("density_achieved",
                                                                        math.nan))
        out["world_seed"] = mission.world_seed
    out["wall_seconds"] = time.monotonic() - t0
    # Scalars for the CSV: the figures count path length only until the victim is found.
    for rid, length in zip(mission.robot_ids, out["path_length_per_robot"], strict=True):
        out[f"path_length_{rid}"] = length
    out["path_to_victim_total"] = out["path_length_total"] if out["success"] else math.nan
    out["path_to_victim_mean"] = out["path_length_mean"] if out["success"] else math.nan
    return out
