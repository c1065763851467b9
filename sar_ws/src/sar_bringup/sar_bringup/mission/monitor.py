"""The mission monitor's rules (no rclpy): judge the mission against ground truth and keep its
figures. `nodes/monitor_node.py` feeds it the graph's messages; `mission_core.CoreMission`
feeds it the simulator's step results. Evaluation only: no robot sees any of this.

The judging: the first "reached" victim detection ends the mission as a success at that
detection's stamp (its step counts); the first clock tick at or past the time limit ends it as
a timeout (that step's data does not count). Ground truth and maps stamped after the end are
not counted, so the figures do not depend on how late the last messages arrive.

Figures: path length per robot from ground truth, time linked to the ground station (from
the radio graphs), coverage and redundant coverage of the world's free area by the robots'
maps (`metrics.coverage`), the same for the victim sensor's sweep along the true paths
(`metrics.search_sweep`: what was searched, not only mapped), trajectory error of the SLAM
poses, merge errors of the accepted alignments against the true relative start poses,
collisions, victims found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sar_bringup.mission import metrics as mm
from sar_common.grid import GridMeta

RUNNING, SUCCESS, TIMEOUT, ABORTED = "running", "success", "timeout", "aborted"


@dataclass(frozen=True)
class Alignment:
    """An accepted map alignment: robot K's map frame in the reference's, (x, y, theta)."""

    robot_id: str
    x: float
    y: float
    theta: float
    method: str = ""
    confidence: float = math.nan


@dataclass(frozen=True)
class ClockTick:
    """What a clock tick brought: the mission ended (timeout), and whether the periodic
    status is due."""

    ended: bool
    status_due: bool


@dataclass(frozen=True)
class MissionStatusData:
    """The figures of sar_interfaces/MissionStatus."""

    state: str
    elapsed: float
    time_limit: float
    victims_found: list[str]
    reached_by: str
    coverage: float
    redundant_coverage: float
    total_path_length: float
    collisions: int
    merges_accepted: int
    merges_rejected: int


@dataclass
class RobotRecord:
    """What the monitor knows of one robot."""

    start: np.ndarray | None = None
    last_gt: np.ndarray | None = None
    path_length: float = 0.0
    trajectory: list[np.ndarray] = field(default_factory=list)
    last_sample_t: float = -math.inf
    gt_by_stamp: dict[int, np.ndarray] = field(default_factory=dict)
    est: list[tuple[int, np.ndarray]] = field(default_factory=list)
    map: tuple[np.ndarray, GridMeta] | None = None
    explorer_state: str | None = None
    p_find: float = math.nan
    leave_events: int = 0     # the explorer's P_find firings so far (ExplorerStatus)
    late_inputs: int = 0      # lockstep inputs the explorer got after the pose due to use them
    late_local_inputs: int = 0   # of them own maps / victims: the run may not repeat
    stale_maps: int = 0       # maps the explorer ignored as re-delivered or overtaken
    linked_time: float = 0.0
    found: set[str] = field(default_factory=set)
    collisions: int = 0
    after_end: bool = False   # ground truth of the end step (or later) has arrived


class MissionMonitor:
    """Judge one mission and keep its figures.

    Args:
        robot_ids: the team.
        reference: the robot whose map frame is the merged frame (merge errors).
        time_limit: s of sim time.
        coverage_period: how often coverage is recomputed on the clock (s).
        trajectory_period: sampling period of the report's ground-truth path (s).
        search_range: the victim sensor's range (m), for the search sweep's figures.
    """

    def __init__(self, robot_ids: list[str], reference: str, time_limit: float,
                 coverage_period: float = 2.0, trajectory_period: float = 0.5,
                 search_range: float = 3.0) -> None:
        self.robot_ids = list(robot_ids)
        self.reference = reference
        self.time_limit = float(time_limit)
        self.coverage_period = float(coverage_period)
        self.trajectory_period = float(trajectory_period)
        self.search_range = float(search_range)
        self.robots = {rid: RobotRecord() for rid in self.robot_ids}
        self.world: tuple[np.ndarray, GridMeta] | None = None
        self.merged: np.ndarray | None = None
        self.alignments: dict[str, Alignment] = {}
        self.merges = (0, 0)
        self.state = RUNNING
        self.reached_by = ""
        self.reached_time = math.nan
        self.now = 0.0
        self.end_t: float | None = None        # stamp of the step the mission ended at
        self.end_inclusive = False
        self.cov = mm.Coverage(0.0, 0.0, np.zeros((0, 0), np.int16))
        self._last_radio_t: float | None = None
        self._next_status_t = 0.0
        self._next_coverage_t = 0.0

    # ----- inputs ---------------------------------------------------------------------------
    def on_clock(self, t: float) -> ClockTick:
        """The sim clock at t (s): a running mission at or past the time limit ends as a
        timeout; coverage is recomputed every `coverage_period`."""
        self.now = float(t)
        ended = False
        if self.state == RUNNING and self.now >= self.time_limit:
            self.finish(TIMEOUT)
            ended = True
        if self.now >= self._next_coverage_t:
            self._next_coverage_t = self.now + self.coverage_period
            self.update_coverage()
        status_due = self.now >= self._next_status_t
        if status_due:
            self._next_status_t = math.floor(self.now) + 1.0
        return ClockTick(ended, status_due)

    def on_world(self, occ: np.ndarray, meta: GridMeta) -> None:
        """The true world grid (coverage is measured on its free cells)."""
        self.world = (np.asarray(occ), meta)

    def on_merged(self, occ: np.ndarray) -> None:
        self.merged = np.asarray(occ)

    def on_alignments(self, accepted: int, rejected: int, alignments: list[Alignment]) -> None:
        """The ground station's merge counts and its accepted alignments."""
        self.merges = (int(accepted), int(rejected))
        for a in alignments:
            self.alignments[a.robot_id] = a

    def on_radio(self, t: float, reachable_ground: list[str]) -> None:
        """A radio graph at t (s): the robots that reach the ground station were linked since
        the previous graph."""
        if self._last_radio_t is not None and t > self._last_radio_t:
            for rid in reachable_ground:
                if rid in self.robots:
                    self.robots[rid].linked_time += t - self._last_radio_t
        self._last_radio_t = t

    def on_collisions(self, rid: str, count: int) -> None:
        """The simulator's collision count of `rid` so far."""
        if rid in self.robots:
            self.robots[rid].collisions = int(count)

    def on_ground_truth(self, rid: str, t: float, stamp_ns: int, pose: np.ndarray) -> None:
        """`rid`'s true pose (x, y, yaw in world) stamped t (s) = stamp_ns."""
        rec = self.robots[rid]
        pose = np.asarray(pose, dtype=float)
        if self.end_t is not None and (t > self.end_t + 1e-9 or (
                not self.end_inclusive and t >= self.end_t - 1e-9)):
            rec.after_end = True   # the simulator steps on until it is stopped
            return
        if rec.start is None:
            rec.start = pose.copy()
        if rec.last_gt is not None:
            rec.path_length += float(np.hypot(*(pose[:2] - rec.last_gt[:2])))
        rec.last_gt = pose
        rec.gt_by_stamp[int(stamp_ns)] = pose
        if t - rec.last_sample_t >= self.trajectory_period:
            rec.trajectory.append(pose)
            rec.last_sample_t = t
        if self.end_t is not None and t >= self.end_t - 1e-9:
            rec.after_end = True

    def on_pose(self, rid: str, stamp_ns: int, pose: np.ndarray) -> None:
        """`rid`'s SLAM pose estimate (in its map frame) stamped stamp_ns."""
        self.robots[rid].est.append((int(stamp_ns), np.asarray(pose, dtype=float)))

    def on_victim(self, rid: str, victim_id: str, reached: bool, t: float) -> bool:
        """A victim detection of `rid` stamped t (s); True when it ended the mission (the
        first "reached" detection: a success at t, its step counted)."""
        self.robots[rid].found.add(victim_id)
        if reached and self.state == RUNNING:
            self.reached_by = rid
            self.reached_time = float(t)
            self.finish(SUCCESS, self.reached_time)
            return True
        return False

    def on_map(self, rid: str, t: float, occ: np.ndarray, meta: GridMeta) -> None:
        """`rid`'s own map stamped t (s); a map made after the mission's end is ignored."""
        if self.end_t is not None and t > self.end_t + 1e-9:
            return
        self.robots[rid].map = (occ, meta)

    def on_explorer_status(self, rid: str, state: str, p_find: float,
                           leave_events: int = 0, late_inputs: int = 0,
                           late_local_inputs: int = 0, stale_maps: int = 0) -> None:
        rec = self.robots[rid]
        rec.explorer_state, rec.p_find = state, float(p_find)
        rec.leave_events = int(leave_events)
        rec.late_inputs, rec.late_local_inputs = int(late_inputs), int(late_local_inputs)
        rec.stale_maps = int(stale_maps)

    # ----- the end --------------------------------------------------------------------------
    def finish(self, state: str, end_t: float | None = None) -> None:
        """End the mission at the step stamped `end_t` (default: now, the clock tick of a
        timeout, which ends the mission before that step's data)."""
        self.state = state
        self.end_inclusive = end_t is not None   # a victim reached: its step counts
        self.end_t = self.now if end_t is None else float(end_t)

    def end_step_missing(self) -> list[str]:
        """Robots whose ground truth of the end step has not arrived yet."""
        return [r for r, rec in self.robots.items() if not rec.after_end]

    # ----- figures --------------------------------------------------------------------------
    def update_coverage(self) -> None:
        if self.world is None:
            return
        occ, meta = self.world
        masks = []
        for rec in self.robots.values():
            if rec.map is not None and rec.start is not None:
                masks.append(mm.map_known_in_world(rec.map[0], rec.map[1], rec.start, meta,
                                                   occ.shape))
        self.cov = mm.coverage(occ == 0, masks)

    def search_coverage(self) -> mm.Coverage:
        """The victim sensor's sweep along the robots' sampled true paths (`metrics.
        search_sweep`): the share of the world's free area searched, and the share of the
        searched cells more than one robot searched (redundant search). Computed on demand
        (the report and the runner's result), from the report's trajectory samples."""
        if self.world is None:
            return mm.Coverage(0.0, 0.0, np.zeros((0, 0), np.int16))
        occ, meta = self.world
        masks = [mm.search_sweep(occ, meta, path, self.search_range)
                 for path in self.trajectories().values()]
        return mm.coverage(occ == 0, masks)

    def path_lengths(self) -> list[float]:
        """Ground-truth path length (m) per robot, in team order."""
        return [self.robots[r].path_length for r in self.robot_ids]

    def ate(self, rid: str) -> float:
        """RMSE (m) of `rid`'s SLAM poses against ground truth of the same stamps."""
        rec = self.robots[rid]
        if rec.start is None:
            return math.nan
        pairs = [(p, rec.gt_by_stamp[ns]) for ns, p in rec.est if ns in rec.gt_by_stamp]
        if not pairs:
            return math.nan
        est = np.array([p for p, _ in pairs])
        gt = mm.in_start_frame(np.array([g for _, g in pairs]), rec.start)
        return mm.absolute_trajectory_error(est, gt)

    def merge_errors(self) -> dict:
        """Per aligned robot: translation (m) and rotation (deg) error of its accepted
        alignment against the true relative start pose, with the method and confidence."""
        out = {}
        ref = self.robots.get(self.reference)
        for rid, a in self.alignments.items():
            rec = self.robots.get(rid)
            if rec is None or rec.start is None or ref is None or ref.start is None:
                continue
            truth = mm.true_relative_pose(ref.start, rec.start)
            dt, dth = mm.transform_error((a.x, a.y, a.theta), truth)
            out[rid] = {"translation_error_m": dt, "rotation_error_deg": math.degrees(dth),
                        "method": a.method, "confidence": a.confidence}
        return out

    def mean_merge_errors(self) -> tuple[float, float]:
        """Mean (translation m, rotation deg) merge error over the non-reference robots;
        NaN when none is aligned."""
        errs = [(e["translation_error_m"], e["rotation_error_deg"])
                for rid, e in self.merge_errors().items() if rid != self.reference]
        if not errs:
            return math.nan, math.nan
        e = np.array(errs)
        return float(e[:, 0].mean()), float(e[:, 1].mean())

    def status(self) -> MissionStatusData:
        return MissionStatusData(
            state=self.state, elapsed=float(self.now), time_limit=self.time_limit,
            victims_found=sorted(set().union(*(r.found for r in self.robots.values()))),
            reached_by=self.reached_by, coverage=float(self.cov.coverage),
            redundant_coverage=float(self.cov.redundant),
            total_path_length=float(sum(r.path_length for r in self.robots.values())),
            collisions=int(sum(r.collisions for r in self.robots.values())),
            merges_accepted=self.merges[0], merges_rejected=self.merges[1])

    def report(self) -> dict:
        """report.json's figures."""
        robots = {}
        for rid, rec in self.robots.items():
            robots[rid] = {
                "path_length_m": rec.path_length,
                "ate_rmse_m": self.ate(rid),
                "collisions": rec.collisions,
                "linked_time_s": rec.linked_time,
                "victims_found": sorted(rec.found),
                "explorer_state": rec.explorer_state or "",
                "p_find": rec.p_find if rec.explorer_state is not None else math.nan,
                "leave_events": rec.leave_events,
                "late_inputs": rec.late_inputs,
                "late_local_inputs": rec.late_local_inputs,
                "stale_maps": rec.stale_maps,
            }
        return {
            "state": self.state,
            "sim_time_s": self.end_t if self.end_t is not None else self.now,
            "time_limit_s": self.time_limit,
            "time_to_victim_s": self.reached_time,
            "reached_by": self.reached_by,
            "total_path_length_m": sum(r.path_length for r in self.robots.values()),
            "coverage": self.cov.coverage,
            "redundant_coverage": self.cov.redundant,
            **self.search_figures(),
            "collisions": sum(r.collisions for r in self.robots.values()),
            "merges_accepted": self.merges[0],
            "merges_rejected": self.merges[1],
            "merge_errors": self.merge_errors(),
            "leave_events": sum(r.leave_events for r in self.robots.values()),
            # lockstep inputs that reached an explorer after their pose: relayed state a link
            # handed over (used at its hand-over step), and own maps / victims, which make a
            # run that may not repeat (late_local_inputs)
            "late_inputs": sum(r.late_inputs for r in self.robots.values()),
            "late_local_inputs": sum(r.late_local_inputs for r in self.robots.values()),
            "robots": robots,
        }

    def search_figures(self) -> dict:
        """`search_coverage`'s figures as the report (and the runner's result) give them."""
        sweep = self.search_coverage()
        return {"search_coverage": sweep.coverage, "search_redundant": sweep.redundant}

    def trajectories(self) -> dict[str, np.ndarray]:
        """Sampled ground-truth path per robot (with its last pose), for the report image."""
        return {rid: np.array(r.trajectory + ([r.last_gt] if r.last_gt is not None else []))
                for rid, r in self.robots.items() if r.trajectory}
