"""The explore node's input rules as a plain component: what arrives when, what is applied at
which pose, and what one pose's decision puts out. No rclpy, no messages.

`ExploreInputs` owns one `Explorer` and everything the node used to keep beside it: the own
and merged maps, victim detections (body frame -> map frame with the pose of their step), map
alignments, team mates' goals (converted into this robot's frame with the alignments, expired
after ``team_goal_timeout``) and the safety scan. ``explore_node.ExploreNode`` converts its
messages with ``explore_messages`` and calls it; the experiments' in-process runner
(``sar_bringup.mission_core``) calls the same component with the same conversions, so both
decide the same at every pose.

Lockstep gating (``lockstep=True``): an input stamped s is applied at the first pose stamped
>= s + lag, in (stamp, kind, tie) order -- ``local_input_lag`` for the robot's own map and
victim detections, ``input_lag`` for what the radio relay carries. An input that arrives after
the pose due to use it is gated by its hand-over step (`gate_stamp`). The pose at t uses the
newest scan stamped <= t - ``scan_lag`` and waits for that scan if it is due by the laser's
rate but has not arrived yet (scans and poses travel on different topics). A map stamped at or
before the last applied one of its kind (a re-delivery, or overtaken) is ignored, since applying
it would force a re-plan at a pose that depends on when it arrived. Free-running, every input
is applied when it arrives.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from sar_common.grid import GridMeta
from sar_common.validation import CleanScan
from sar_explore.coordination import Teammate
from sar_explore.explorer import Decision, Explorer, ExplorerConfig, ExplorerError


class InputKind(IntEnum):
    """Kinds of gated inputs; the value orders inputs of one stamp."""

    OWN_MAP = 0
    MERGED_MAP = 1
    ALIGNMENTS = 2
    TEAM_GOAL = 3
    VICTIM = 4


# straight from SLAM and the simulator; the others come over the radio relay
LOCAL_INPUTS = (InputKind.OWN_MAP, InputKind.VICTIM)


@dataclass(frozen=True)
class GridInput:
    """An occupancy grid (own or merged map) stamped `stamp` (s; gates it in lockstep);
    `time` is its age reference: the stamp, or the receiver's clock if unstamped."""

    stamp: float
    time: float
    occ: np.ndarray
    meta: GridMeta


@dataclass(frozen=True)
class VictimInput:
    """A victim detection in the body frame of the robot at `stamp` (s)."""

    stamp: float
    victim_id: str
    x: float
    y: float
    reached: bool


@dataclass(frozen=True)
class FrameAlignment:
    """Pose (x, y, theta) of a robot's map frame in the global frame."""

    robot_id: str
    source_frame: str
    x: float
    y: float
    theta: float
    accepted: bool


@dataclass(frozen=True)
class TeamGoalInput:
    """A team mate's announced goal in its own map frame `frame`; `stamp` gates it, `time`
    (the stamp, or the receiver's clock if unstamped) ages it."""

    stamp: float
    time: float
    robot_id: str
    frame: str
    x: float
    y: float
    radius: float
    victim: bool
    px: float = math.nan            # the sender's position (m, `frame`); NaN = not sent
    py: float = math.nan
    crowded_x: float = 0.0          # its last crowded region (m, `frame`); radius 0 = none
    crowded_y: float = 0.0
    crowded_radius: float = 0.0


@dataclass(frozen=True)
class TeamEntry:
    """A team mate's goal as remembered: announced at `time` (s) in `frame`; its position
    (px, py; NaN when not sent) and the crowded regions it reported, (x, y, radius, time)
    rows in `frame`."""

    x: float
    y: float
    radius: float
    time: float
    frame: str
    victim: bool
    px: float = math.nan
    py: float = math.nan
    crowded: tuple[tuple[float, float, float, float], ...] = ()


@dataclass(frozen=True)
class PoseInput:
    """A SLAM pose in `frame` stamped `stamp_ns` (integer ns) = `t` (s, as the node reads
    stamps: sec + nanosec * 1e-9)."""

    stamp_ns: int
    t: float
    frame: str
    pose: np.ndarray


class StampedScan(NamedTuple):
    """A clean scan kept for the safety-scan choice (lockstep), by its stamp (s)."""

    stamp: float
    scan: CleanScan


class StampedPose(NamedTuple):
    """A pose kept to place victims detected at an earlier stamp (s)."""

    t: float
    pose: np.ndarray


@dataclass(frozen=True)
class PendingInput:
    """A lockstep input waiting for its pose: applied in (stamp, kind, tie) order."""

    stamp: float
    kind: InputKind
    tie: str
    payload: object

    @property
    def order(self) -> tuple[float, int, str]:
        return self.stamp, int(self.kind), self.tie


@dataclass(frozen=True)
class TeamGoalOutput:
    """This robot's goal to announce (in its own map frame)."""

    x: float
    y: float
    radius: float
    victim: bool
    px: float = math.nan            # this robot's position (m)
    py: float = math.nan
    crowded_x: float = 0.0          # its last crowded region (m); radius 0 = none
    crowded_y: float = 0.0
    crowded_radius: float = 0.0


@dataclass(frozen=True)
class ExploreStep:
    """What the node publishes for one pose: the command (zero when the step failed), the
    decision (None then), a team goal to announce, whether the markers and the status are
    due."""

    stamp_ns: int
    t: float
    v: float
    w: float
    decision: Decision | None
    team_goal: TeamGoalOutput | None
    markers_due: bool
    status_due: bool = True


def split_due(pending: list[PendingInput], t: float, input_lag: float, local_input_lag: float
              ) -> tuple[list[PendingInput], list[PendingInput]]:
    """The pending inputs old enough to use at time t (own map and victims after
    local_input_lag, the rest after input_lag), in (stamp, kind, tie) order, and the rest."""
    def is_due(e: PendingInput) -> bool:
        lag = local_input_lag if e.kind in LOCAL_INPUTS else input_lag
        return e.stamp <= t - lag + 1e-9

    due = sorted((e for e in pending if is_due(e)), key=lambda e: e.order)
    return due, [e for e in pending if not is_due(e)]


def gate_stamp(ts: float, kind: int, released_t: float | None, input_lag: float,
               local_input_lag: float, late_period: float) -> tuple[float, bool]:
    """The stamp a lockstep input is gated by (see `split_due`), and whether it came late.

    An input stamped `ts` that arrives when the pose it was due at (ts + lag) has already been
    handled -- the radio relay hands a latched map or alignment over when a link comes back,
    long after its stamp -- is gated as if stamped at the next multiple of `late_period` (the
    simulator's radio_period, when the relay hands such state over) at or after the last
    released pose `released_t` (the own map and victims, which do not pass the relay, are used
    at the next pose). Whether it arrived just before or just after the pose of that
    graph step, it is then used at the same pose."""
    lag = local_input_lag if kind in LOCAL_INPUTS else input_lag
    if released_t is None or ts > released_t - lag + 1e-9:
        return ts, False
    if kind in LOCAL_INPUTS:   # not over the relay: used at the next pose
        return ts, True
    if late_period <= 0:
        return released_t, True
    return math.ceil(released_t / late_period - 1e-6) * late_period, True


def transform_point(x: float, y: float, tx: float, ty: float, theta: float
                    ) -> tuple[float, float]:
    """p' = R(theta) p + t."""
    c, s = math.cos(theta), math.sin(theta)
    return c * x - s * y + tx, s * x + c * y + ty


def goal_into_frame(x: float, y: float, src: tuple[float, float, float],
                    dst: tuple[float, float, float]) -> tuple[float, float]:
    """A point in a source map frame into a destination map frame, both given by their
    transforms (x, y, theta) to the common global frame (MapAlignment convention)."""
    gx, gy = transform_point(x, y, *src)
    dx, dy = gx - dst[0], gy - dst[1]
    c, s = math.cos(-dst[2]), math.sin(-dst[2])
    return c * dx - s * dy, s * dx + c * dy


def team_goals_in_frame(team: dict[str, TeamEntry], alignments: dict, map_frame: str,
                        robot_id: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Team mates' goals in this robot's map frame.

    Args:
        team: robot id -> TeamEntry as announced.
        alignments: frame or robot id -> (x, y, theta) of that map frame in the global frame.

    Returns:
        (M, 3) rows (x, y, radius), (M,) victim flags, and the ids whose goal could not be
        converted yet (no alignment for its frame or this robot's).
    """
    rows, flags, skipped = [], [], []
    for rid, e in team.items():
        if e.frame == map_frame:
            rows.append((e.x, e.y, e.radius))
            flags.append(e.victim)
            continue
        src = alignments.get(e.frame) or alignments.get(rid)
        dst = alignments.get(map_frame) or alignments.get(robot_id)
        if src is None or dst is None:
            skipped.append(rid)
            continue
        rows.append((*goal_into_frame(e.x, e.y, src, dst), e.radius))
        flags.append(e.victim)
    return (np.array(rows, dtype=float).reshape(-1, 3), np.array(flags, dtype=bool),
            skipped)


def teammates_in_frame(team: dict[str, TeamEntry], alignments: dict, map_frame: str,
                       robot_id: str, t: float
                       ) -> tuple[list[Teammate], np.ndarray, list[str]]:
    """Team mates as `coordination.Teammate` (position, goal, age at time t) and the crowded
    regions they reported, (R, 4) rows (x, y, radius, time), in this robot's map frame; the
    ids that could not be converted yet (see `team_goals_in_frame`)."""
    mates, regions, skipped = [], [], []
    for rid, e in team.items():
        if e.frame == map_frame:
            def conv(x: float, y: float) -> tuple[float, float]:
                return x, y
        else:
            src = alignments.get(e.frame) or alignments.get(rid)
            dst = alignments.get(map_frame) or alignments.get(robot_id)
            if src is None or dst is None:
                skipped.append(rid)
                continue

            def conv(x: float, y: float, src=src, dst=dst) -> tuple[float, float]:
                return goal_into_frame(x, y, src, dst)
        pos = conv(e.px, e.py) if math.isfinite(e.px) and math.isfinite(e.py) else None
        goal = (*conv(e.x, e.y), e.radius) if e.radius > 0 else None
        mates.append(Teammate(rid, pos, goal, max(0.0, t - e.time), e.victim))
        regions += [(*conv(cx, cy), cr, ct) for cx, cy, cr, ct in e.crowded]
    return mates, np.array(regions, dtype=float).reshape(-1, 4), skipped


def body_to_map(pose: np.ndarray, bx: float, by: float) -> tuple[float, float]:
    """A point in the body frame of the robot at `pose` (x, y, yaw) into the map frame."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return pose[0] + c * bx - s * by, pose[1] + s * bx + c * by


def _no_log(_text: str) -> None:
    pass


class ExploreInputs:
    """The explorer of one robot with the node's input rules (see the module docstring).

    Args:
        cfg: the explorer's settings (``explore_settings.config_from_parameters``).
        robot_id, map_frame: this robot and its SLAM frame.
        lockstep: gate inputs by their stamps (see the module docstring).
        input_lag, local_input_lag, scan_lag, late_input_period, marker_period,
            status_period: seconds, as the node's parameters of the same names.
        warn, info: log sinks; a warning is passed on once per kind.
    """

    def __init__(self, cfg: ExplorerConfig, robot_id: str, map_frame: str, lockstep: bool,
                 input_lag: float = 1.0, local_input_lag: float = 0.3, scan_lag: float = 0.1,
                 late_input_period: float = 0.5, marker_period: float = 1.0,
                 status_period: float = 1.0,
                 warn: Callable[[str], None] = _no_log,
                 info: Callable[[str], None] = _no_log) -> None:
        self.explorer = Explorer(cfg)
        self.robot_id = robot_id
        self.map_frame = map_frame
        self.lockstep = bool(lockstep)
        self.input_lag = float(input_lag)
        self.local_input_lag = float(local_input_lag)
        self.scan_lag = float(scan_lag)
        self.late_input_period = float(late_input_period)
        self.marker_period = float(marker_period)
        self.status_period = float(status_period)
        self._warn_sink, self._info = warn, info
        self._warned: set[str] = set()
        self._pending: list[PendingInput] = []
        self._released_t: float | None = None   # stamp of the last pose inputs were released at
        self.late_inputs = 0   # lockstep inputs that arrived after the pose due to use them
        self.late_local_inputs = 0   # of them own maps / victims: the run may not repeat
        self.scan_waits = 0    # poses that waited for their safety scan
        self._pose_waiting: PoseInput | None = None
        self._scan_period: float | None = None
        self._scans: list[StampedScan] = []
        self._scan: CleanScan | None = None     # free-running: the latest scan
        self._poses: list[StampedPose] = []
        self._body_victims: list[VictimInput] = []   # waiting for a pose
        self.alignments: dict[str, tuple[float, float, float]] = {}
        self.team: dict[str, TeamEntry] = {}
        self._map_shape: tuple[int, int] | None = None
        self._map_stamps: dict[InputKind, float] = {}   # last own / merged map applied
        self.stale_maps = 0    # maps ignored as re-delivered or overtaken (`_stale`)
        self._last_marker_t = -math.inf
        self._last_status: tuple | None = None   # what the last published status said
        self._last_status_t = -math.inf
        self._last_announce_t = -math.inf
        self.decision: Decision | None = None

    # ----- bookkeeping ----------------------------------------------------------------------
    def warn(self, key: str, text: str) -> None:
        """Pass a warning on, once per key."""
        if key not in self._warned:
            self._warned.add(key)
            self._warn_sink(text)

    @property
    def pending_inputs(self) -> int:
        """Lockstep inputs received and not applied yet."""
        return len(self._pending)

    @property
    def released_at(self) -> float | None:
        """Stamp (s) of the last pose inputs were released at."""
        return self._released_t

    @property
    def pose_waiting(self) -> bool:
        """A pose waits for its safety scan."""
        return self._pose_waiting is not None

    @property
    def latest_scan_stamp(self) -> float | None:
        """Lockstep: stamp (s) of the newest scan received."""
        return self._scans[-1].stamp if self._scans else None

    @property
    def safety_scan(self) -> CleanScan | None:
        """The scan the last decision's safety check used."""
        return self._scan

    def team_goals_here(self, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Team mates' remembered goals in this robot's frame: (M, 3) rows (x, y, radius) and
        (M,) victim flags; goals with no alignment to convert them yet are left out, and at
        time `t` (if given) those announced longer than team_goal_timeout ago."""
        team = self.team if t is None else {
            k: e for k, e in self.team.items()
            if t - e.time <= self.explorer.cfg.team_goal_timeout}
        rows, victims, skipped = team_goals_in_frame(team, self.alignments,
                                                     self.map_frame, self.robot_id)
        for rid in skipped:
            self.warn(f"team:{rid}", f"goal of {rid} in '{self.team[rid].frame}' ignored: "
                      "no alignment to convert it yet")
        return rows, victims

    def _receive(self, stamp: float, kind: InputKind, tie: str, payload: object) -> None:
        if not self.lockstep:
            self._apply(kind, payload)
            return
        ts, late = gate_stamp(stamp, kind, self._released_t, self.input_lag,
                              self.local_input_lag, self.late_input_period)
        if late:
            self.late_inputs += 1
            if kind in LOCAL_INPUTS:   # used at the next pose: the run may not repeat
                self.late_local_inputs += 1
                self.warn(f"late:{int(kind)}", f"lockstep: an input of kind {kind.name} stamped "
                          f"{stamp:.2f} s arrived after the pose at {self._released_t:.2f} s "
                          f"that was due to use it (local_input_lag {self.local_input_lag} s)")
        self._pending.append(PendingInput(ts, kind, tie, payload))

    def _release(self, t: float) -> None:
        self._released_t = t if self._released_t is None else max(self._released_t, t)
        due, self._pending = split_due(self._pending, t, self.input_lag, self.local_input_lag)
        for e in due:
            self._apply(e.kind, e.payload)

    def _apply(self, kind: InputKind, payload) -> None:
        if kind == InputKind.OWN_MAP:
            self._apply_map(payload)
        elif kind == InputKind.MERGED_MAP:
            self._apply_merged_map(payload)
        elif kind == InputKind.ALIGNMENTS:
            for a in payload:
                vals = (a.x, a.y, a.theta)
                if a.accepted and all(math.isfinite(v) for v in vals):
                    self.alignments[a.robot_id] = vals
                    self.alignments[a.source_frame] = vals
        elif kind == InputKind.TEAM_GOAL:
            g: TeamGoalInput = payload
            memory = self.explorer.cfg.crowded_memory
            crowded = tuple(z for z in (self.team[g.robot_id].crowded
                                        if g.robot_id in self.team else ())
                            if g.time - z[3] <= memory)
            if g.crowded_radius > 0 and all(
                    math.isfinite(v) for v in (g.crowded_x, g.crowded_y, g.crowded_radius)):
                if not crowded or math.hypot(crowded[-1][0] - g.crowded_x,
                                             crowded[-1][1] - g.crowded_y) > 1e-6:
                    crowded = crowded + ((g.crowded_x, g.crowded_y, g.crowded_radius, g.time),)
            self.team[g.robot_id] = TeamEntry(g.x, g.y, g.radius, g.time, g.frame, g.victim,
                                              g.px, g.py, crowded)
        elif kind == InputKind.VICTIM:
            v: VictimInput = payload
            pose = self._pose_at(v.stamp)
            if pose is None:
                self._body_victims.append(v)
            else:
                self.explorer.report_victim(body_to_map(pose, v.x, v.y), v.reached)

    def _stale(self, kind: InputKind, g: GridInput) -> bool:
        """A map stamped at or before the last one of its kind applied: a re-delivery
        (transient-local state handed over again, a relay's repeat) or overtaken. Applying it
        would change nothing but force a re-plan at a pose that depends on when it arrived."""
        if g.stamp <= 0.0:    # unstamped: nothing to tell repeats by
            return False
        last = self._map_stamps.get(kind)
        if last is not None and g.stamp <= last + 1e-9:
            self.stale_maps += 1
            self.warn(f"stale:{int(kind)}", f"a {kind.name.lower()} stamped {g.stamp:.2f} s "
                      f"arrived after the one stamped {last:.2f} s: ignored")
            return True
        self._map_stamps[kind] = g.stamp
        return False

    def _apply_map(self, g: GridInput) -> None:
        if self._stale(InputKind.OWN_MAP, g):
            return
        try:
            self.explorer.set_map(g.occ, g.meta)
        except ExplorerError as exc:
            self.warn(f"map:{type(exc).__name__}", f"map dropped: {exc}")
            return
        if self._map_shape is not None and self._map_shape != g.occ.shape:
            self._info(f"map size changed {self._map_shape} -> {g.occ.shape}")
        self._map_shape = g.occ.shape

    def _apply_merged_map(self, g: GridInput) -> None:
        if self._stale(InputKind.MERGED_MAP, g):
            return
        try:
            if g.meta.frame_id and g.meta.frame_id != self.map_frame:
                raise ExplorerError(f"global map in frame '{g.meta.frame_id}', expected "
                                    f"'{self.map_frame}'")
            self.explorer.set_global_map(g.occ, g.meta, g.time)
        except ExplorerError as exc:
            self.warn(f"global:{type(exc).__name__}", f"global map dropped: {exc}")

    def _pose_at(self, t: float) -> np.ndarray | None:
        """The newest pose stamped <= t (poses arrive every step)."""
        best = None
        for tp, pose in self._poses:
            if tp <= t + 1e-9:
                best = pose
        return best

    def _update_team(self, t: float) -> None:
        """Hand the team mates' goals to the explorer: those announced within
        team_goal_timeout as goal rows and victim flags (the dissertation's utility
        reduction and the stand-down rule), and with coordination "assignment" every
        team mate remembered (up to claim_memory, weighted by age) with its position and the
        crowded regions it reported."""
        cfg = self.explorer.cfg
        keep = cfg.team_goal_timeout if cfg.coordination == "utility_reduction" else \
            max(cfg.team_goal_timeout, cfg.claim_memory)
        self.team = {k: e for k, e in self.team.items() if t - e.time <= keep}
        rows, victims = self.team_goals_here(t)
        self.explorer.set_team_goals(rows, t, victims)
        mates, regions, _ = teammates_in_frame(self.team, self.alignments, self.map_frame,
                                               self.robot_id, t)
        live = regions[t - regions[:, 3] <= cfg.crowded_memory, :3] if len(regions) else \
            np.zeros((0, 3))
        self.explorer.set_team(mates, live, self.robot_id)

    def _announcement(self, t: float, pose: np.ndarray, dec: Decision
                      ) -> TeamGoalOutput | None:
        """The team goal to send after this step: when the explorer announces its goal (it
        changed, or a victim claim is due again) and, with coordination "assignment", at
        least every team_announce_period s (with radius 0 while there is no goal), so team
        mates keep this robot's position and crowded regions current; with team_search too
        (team mates count what this robot's victim sensor saw from its positions), and with
        mate_wake_radius (team mates know where this robot has driven)."""
        cfg = self.explorer.cfg
        due = dec.announce and dec.status.goal is not None
        if (cfg.coordination == "assignment" or cfg.team_search or
                cfg.mate_wake_radius > 0) and (
                t - self._last_announce_t >= cfg.team_announce_period or
                t < self._last_announce_t):
            due = True
        if not due or not np.all(np.isfinite(pose)):
            return None
        self._last_announce_t = t
        if dec.status.goal is not None:
            gx, gy = dec.status.goal
            radius = float(cfg.team_goal_radius)
        else:
            (gx, gy), radius = pose[:2], 0.0
        zone = self.explorer.crowded_region()
        cx, cy, cr = zone if zone is not None else (0.0, 0.0, 0.0)
        return TeamGoalOutput(float(gx), float(gy), radius, bool(dec.victim_goal),
                              float(pose[0]), float(pose[1]), float(cx), float(cy), float(cr))

    # ----- inputs ---------------------------------------------------------------------------
    def on_map(self, g: GridInput) -> None:
        """The robot's own SLAM map."""
        self._receive(g.stamp, InputKind.OWN_MAP, "", g)

    def on_merged_map(self, g: GridInput) -> None:
        """The ground station's merged map in this robot's frame."""
        self._receive(g.stamp, InputKind.MERGED_MAP, "", g)

    def on_alignments(self, stamp: float, alignments: list[FrameAlignment]) -> None:
        self._receive(stamp, InputKind.ALIGNMENTS, "", tuple(alignments))

    def on_team_goal(self, g: TeamGoalInput) -> None:
        """A goal some robot announced (this robot's own are ignored)."""
        if g.robot_id == self.robot_id:
            return
        if not all(math.isfinite(v) for v in (g.x, g.y, g.radius)):
            self.warn("team:nan", f"team goal of {g.robot_id} is not finite, dropped")
            return
        self._receive(g.stamp, InputKind.TEAM_GOAL, g.robot_id, g)

    def on_victim(self, v: VictimInput) -> None:
        if not (math.isfinite(v.x) and math.isfinite(v.y)):
            self.warn("victim", "victim detection with a non-finite position dropped")
            return
        if self.lockstep:
            self._receive(v.stamp, InputKind.VICTIM, v.victim_id, v)
        else:
            self._body_victims.append(v)

    def on_scan(self, stamp: float, scan: CleanScan | None) -> list[ExploreStep]:
        """A laser scan (None: it was malformed). Returns the step of a pose that waited for
        this scan, if any."""
        if not self.lockstep:
            if scan is not None:
                self._scan = scan
            return []
        if self._scans and stamp > self._scans[-1].stamp + 1e-9:
            gap = stamp - self._scans[-1].stamp
            self._scan_period = gap if self._scan_period is None else min(self._scan_period, gap)
        if scan is not None:
            self._scans = self._scans[-20:] + [StampedScan(stamp, scan)]
        waiting = self._pose_waiting
        if waiting is not None and stamp >= waiting.t - self.scan_lag - 1e-9:
            self._pose_waiting = None
            return self._handle_pose(waiting, force=True)
        return []

    def _safety_scan_missing(self, t: float) -> bool:
        """Lockstep: the scan the pose at t must use (stamped t - scan_lag) is due by the laser's
        rate but has not arrived yet (it travels on its own topic and may be overtaken)."""
        if not self._scans or self._scan_period is None:
            return False
        return self._scans[-1].stamp + self._scan_period <= t - self.scan_lag + 1e-6

    def on_pose(self, p: PoseInput) -> list[ExploreStep]:
        """A SLAM pose: the decisions it brings (none while it waits for its safety scan,
        two when it releases an older waiting pose)."""
        return self._handle_pose(p)

    def _handle_pose(self, p: PoseInput, force: bool = False) -> list[ExploreStep]:
        if p.frame and p.frame != self.map_frame:
            self.warn("pose:frame", f"pose in frame '{p.frame}', expected '{self.map_frame}': "
                      "dropped")
            return []
        out: list[ExploreStep] = []
        pose, t = p.pose, p.t
        finite = bool(np.all(np.isfinite(pose)))
        if self.lockstep:
            if self._pose_waiting is not None:   # a newer pose: go on with what is there
                waiting, self._pose_waiting = self._pose_waiting, None
                out += self._handle_pose(waiting, force=True)
            elif not force and self._safety_scan_missing(t):
                self._pose_waiting = p           # handled when that scan arrives
                self.scan_waits += 1
                return out
            if finite:
                self._poses = self._poses[-50:] + [StampedPose(t, pose.copy())]
            self._release(t)
            usable = [sc for ts, sc in self._scans if ts <= t - self.scan_lag + 1e-9]
            self._scan = usable[-1] if usable else None
        if finite:
            for v in self._body_victims:
                self.explorer.report_victim(body_to_map(pose, v.x, v.y), v.reached)
            self._body_victims.clear()
        if self.team:
            self._update_team(t)
        try:
            dec = self.explorer.step(t, pose, self._scan)
        except (ValueError, IndexError) as exc:  # a defect, not bad input: stop, stay alive
            self.warn(f"step:{type(exc).__name__}", f"explorer step failed: {exc}")
            out.append(ExploreStep(p.stamp_ns, t, 0.0, 0.0, None, None, False))
            return out
        self.decision = dec
        for w in dec.status.warnings:
            self.warn(f"status:{w.split('(')[0]}", w)
        team = self._announcement(t, pose, dec)
        markers = t - self._last_marker_t >= self.marker_period or t < self._last_marker_t
        if markers:
            self._last_marker_t = t
        out.append(ExploreStep(p.stamp_ns, t, float(dec.command.v), float(dec.command.w), dec,
                               team, markers, self._status_due(t, dec.status)))
        return out

    def _status_due(self, t: float, status) -> bool:
        """explore/status goes out when what it says changed (all but the distance travelled,
        which grows every moving step) and at least every `status_period` s: ~3 of 4 steps
        repeat the last status, and its readers (the monitor, a user's view) keep the latest."""
        key = tuple(None if isinstance(v, float) and math.isnan(v) else v for v in (
            status.state, status.strategy, status.p_find, status.utility, status.goal,
            status.frontier_count, status.using_global_map, status.leave_events,
            self.late_inputs, self.late_local_inputs, self.stale_maps))
        due = (key != self._last_status or t - self._last_status_t >= self.status_period
               or t < self._last_status_t)
        if due:
            self._last_status, self._last_status_t = key, t
        return due
