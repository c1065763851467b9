"""Pure-pursuit path follower with a scan-based safety stop and stuck recovery.

Pure pursuit (Coulter 1992): steer on the arc through a look-ahead point on the path,
curvature k = 2 sin(alpha) / L_d, w = v k. Turns sharper than `rotate_in_place_angle` are made
on the spot first (a round robot can always turn in place). Forward speed is capped by the
braking law v <= sqrt(2 a_max (d_front - d_safe)), with d_front the free distance ahead of the
footprint in the latest scan, so the robot stops `safety_distance` short of anything in its
corridor. When the distance to the goal has not dropped by `stuck_progress` within
`stuck_timeout` seconds the follower backs off (if the scan shows room behind) and turns.

Time is passed in (sim seconds); no clock is read. Poses (x, y, theta) in m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sar_common.motion import wrap_angle
from sar_common.validation import CleanScan


class FollowerError(ValueError):
    """Bad configuration or path for the follower."""


@dataclass(frozen=True)
class FollowerConfig:
    """Attributes (units in brackets):
        v_max [m/s], w_max [rad/s]: command limits.
        a_max [m/s^2], alpha_max [rad/s^2]: acceleration limits between commands.
        lookahead [m]: pure-pursuit look-ahead distance L_d in open space.
        min_lookahead [m]: L_d shrinks to the nearest scan return, not below this.
        goal_tolerance [m]: the goal is reached within this distance.
        rotate_in_place_angle [rad]: heading errors above this are turned on the spot.
        heading_gain [1/s]: w = gain * error while rotating in place.
        robot_radius [m]: footprint radius for the scan corridor.
        safety_distance [m]: free gap kept between the footprint and obstacles, straight
            ahead (braking law) and along the predicted arc of the command.
        blocked_timeout [s]: blocked by the safety stop this long = stuck.
        stuck_timeout [s], stuck_progress [m]: no progress of this much in this long = stuck.
        backoff_time [s], backoff_speed [m/s], recovery_turn_time [s]: the recovery manoeuvre.
        squeeze_distance [m], squeeze_speed [m/s]: on a path through a narrow passage
            (`set_path(squeeze=True)`), when the arc is not clear by safety_distance, the
            robot may still creep on at squeeze_speed if it stays squeeze_distance clear:
            the planner routes through passages between the bare radius and radius +
            margin (`path_cost.CostConfig.narrow_cost`), which the full gap would never let
            it pass (measured: a robot held 300 s at a 0.47 m gap).
            squeeze_distance >= safety_distance disables it. Squeezing trusts the scan to show
            the passage's walls, so it is allowed only when the beams in the front half are
            close enough to resolve an obstacle `resolve_size` wide out to `lookahead`
            (`scan_resolves`): 16 beams 22.5 degrees apart resolve a 0.1 m cell only within
            0.25 m, and creeping on their sparse returns drove the robot into rubble between
            the beams (`fig5_9_same_world_ir` at 15 m, seeds 3-12: 61 collisions, 0 with
            squeezing off); the default 360-beam laser resolves it out to 5.7 m.
        resolve_size [m]: the smallest obstacle the scan must resolve (one map cell).
    """

    v_max: float = 0.5
    w_max: float = 1.5
    a_max: float = 1.0
    alpha_max: float = 3.0
    lookahead: float = 0.6
    min_lookahead: float = 0.25
    goal_tolerance: float = 0.25
    rotate_in_place_angle: float = 0.8
    heading_gain: float = 2.5
    robot_radius: float = 0.2
    safety_distance: float = 0.05
    blocked_timeout: float = 1.5
    stuck_timeout: float = 5.0
    stuck_progress: float = 0.15
    backoff_time: float = 1.0
    backoff_speed: float = 0.15
    recovery_turn_time: float = 1.5
    squeeze_distance: float = 0.02
    squeeze_speed: float = 0.08
    resolve_size: float = 0.1

    def __post_init__(self) -> None:
        for name, v in self.__dict__.items():
            if not (np.isfinite(v) and v >= 0):
                raise FollowerError(f"{name} must be finite and >= 0, got {v}")
        for name in ("v_max", "w_max", "lookahead", "stuck_timeout"):
            if getattr(self, name) <= 0:
                raise FollowerError(f"{name} must be > 0")


@dataclass(frozen=True)
class Command:
    """A velocity command: v forward (m/s), w counter-clockwise (rad/s)."""

    v: float = 0.0
    w: float = 0.0


# Follower states reported to the explorer.
FOLLOWING, ROTATING, BLOCKED, RECOVERING, REACHED, NO_PATH = (
    "following", "rotating", "blocked", "recovering", "reached", "no_path")


def scan_points(scan: CleanScan) -> np.ndarray:
    """(K, 2) body-frame points (m) of the valid returns (the laser sits at the body origin)."""
    ok = scan.valid
    r = scan.ranges[ok].astype(float)
    a = scan.angles[ok].astype(float)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def scan_resolves(scan: CleanScan, size: float, distance: float) -> bool:
    """Whether the scan's beams in the front half (|bearing| < 90 deg) are close enough that
    an obstacle `size` (m) wide cannot hide between two of them within `distance` (m): the
    widest gap g there satisfies distance * g <= size. Beams that said nothing (NaN) do not
    count; a gap is in the front half when any part of it is."""
    a = np.sort(np.asarray(wrap_angle(scan.angles[scan.valid | scan.max_range].astype(float))))
    if a.size == 0:
        return False
    gaps = np.diff(np.append(a, a[0] + 2.0 * np.pi))
    mids = np.asarray(wrap_angle(a + 0.5 * gaps))
    front = np.abs(mids) - 0.5 * gaps < 0.5 * np.pi
    return bool(distance * float(gaps[front].max(initial=0.0)) <= size)


def arc_positions(v: float, w: float, horizon: float, n: int = 8) -> np.ndarray:
    """(n, 2) body-frame positions along the unicycle arc of (v, w) for t in (0, horizon]."""
    t = np.linspace(horizon / n, horizon, n)
    if abs(w) < 1e-6:
        return np.stack([v * t, np.zeros_like(t)], axis=1)
    r = v / w
    return np.stack([r * np.sin(w * t), r * (1.0 - np.cos(w * t))], axis=1)


def arc_is_clear(points: np.ndarray, v: float, w: float, horizon: float, clearance: float
                 ) -> bool:
    """Whether driving the arc (v, w) for `horizon` seconds keeps every scan point at least
    `clearance` (m) from the body origin -- or, where a point is already closer, does not
    bring the robot any closer to it (so it can always drive out of a tight spot)."""
    if points.size == 0 or v == 0.0:
        return True
    pos = arc_positions(v, w, horizon)
    d0 = np.hypot(points[:, 0], points[:, 1])
    near = d0 < clearance + abs(v) * horizon + 1e-9
    if not near.any():
        return True
    p = points[near]
    d = np.hypot(p[None, :, 0] - pos[:, None, 0], p[None, :, 1] - pos[:, None, 1])
    ok = (d >= clearance) | (d >= d0[near][None, :] - 1e-9)
    return bool(ok.all())


def corridor_clearance(points: np.ndarray, half_width: float, forward: bool = True) -> float:
    """Free distance (m) along +x (or -x) before a point enters the corridor |y| <= half_width,
    measured from the body origin; inf if the corridor is empty."""
    if points.size == 0:
        return float("inf")
    x = points[:, 0] if forward else -points[:, 0]
    y = np.abs(points[:, 1])
    inside = (x > 0) & (y <= half_width)
    if not inside.any():
        return float("inf")
    # A disc of radius half_width moving straight touches point (x, y) after travelling
    # x - sqrt(half_width^2 - y^2); the result adds half_width back so callers subtract
    # the radius as for a point on the axis.
    return float((x[inside] - np.sqrt(half_width ** 2 - y[inside] ** 2)).min() + half_width)


class PathFollower:
    """Stateful follower of one path; call `compute` every control step."""

    def __init__(self, cfg: FollowerConfig) -> None:
        self.cfg = cfg
        self._path = np.zeros((0, 2))
        self._last = Command()
        self._last_t: float | None = None
        self._best_dist = np.inf
        self._best_t = 0.0
        self._recover_until = -np.inf
        self._backoff_until = -np.inf
        self._turn_dir = 1.0
        self.recoveries = 0
        self._blocked_since: float | None = None
        self.remaining = float("inf")
        self._ld = cfg.lookahead
        self._idx = 0
        self._squeeze = False

    @property
    def path(self) -> np.ndarray:
        return self._path

    @property
    def squeeze(self) -> bool:
        """Whether the current path may be crept through a passage (set_path's squeeze)."""
        return self._squeeze

    def set_path(self, path_xy: np.ndarray | None, t: float, keep_progress: bool = False,
                 squeeze: bool = False) -> None:
        """Follow `path_xy` ((K, 2) m) from time t; None or empty clears it (the robot stops).

        Args:
            keep_progress: a replanned path to the same goal keeps the stuck timer running.
            squeeze: the path runs through a passage narrower than radius + margin (the
                planner's narrow cells): creeping with squeeze_distance is allowed.
        """
        self._squeeze = bool(squeeze)
        if path_xy is None or len(path_xy) == 0:
            self._path = np.zeros((0, 2))
        else:
            p = np.asarray(path_xy, dtype=float)
            if p.ndim != 2 or p.shape[1] != 2 or not np.all(np.isfinite(p)):
                raise FollowerError(f"path must be a finite (K, 2) array, got {p.shape}")
            self._path = p
        self._idx = 0
        self.remaining = float("inf")
        if not keep_progress:
            self._best_dist = np.inf
            self._best_t = t

    def _limit(self, cmd: Command, t: float, allow_brake: bool = True) -> Command:
        cfg = self.cfg
        v = float(np.clip(cmd.v, -cfg.v_max, cfg.v_max))
        w = float(np.clip(cmd.w, -cfg.w_max, cfg.w_max))
        # The first command starts from rest: with no previous time it may not accelerate.
        dt = 0.0 if self._last_t is None else float(np.clip(t - self._last_t, 0.0, 1.0))
        dv, dw = cfg.a_max * dt, cfg.alpha_max * dt
        if not (allow_brake and abs(v) < abs(self._last.v) and v * self._last.v >= 0):
            v = float(np.clip(v, self._last.v - dv, self._last.v + dv))
        w = float(np.clip(w, self._last.w - dw, self._last.w + dw))
        out = Command(v, w)
        self._last, self._last_t = out, t
        return out

    def stop(self, t: float) -> Command:
        """Zero command (braking is never acceleration-limited)."""
        out = Command(0.0, 0.0)
        self._last, self._last_t = out, t
        return out

    def _lookahead_point(self, xy: np.ndarray) -> np.ndarray:
        """The point `lookahead` metres along the path beyond the robot's projection on it.
        Progress is monotone: segments before the last projection are not searched again."""
        p = self._path
        if len(p) == 1:
            self.remaining = float(np.hypot(*(p[0] - xy)))
            return p[0]
        a, b = p[self._idx:-1], p[self._idx + 1:]
        seg = b - a
        len2 = np.maximum((seg * seg).sum(axis=1), 1e-12)
        s = np.clip(((xy - a) * seg).sum(axis=1) / len2, 0.0, 1.0)
        proj = a + s[:, None] * seg
        k = int(np.argmin(np.hypot(*(proj - xy).T)))
        self._idx += k
        point = proj[k]
        rest = np.hypot(*np.diff(p[self._idx + 1:], axis=0).T).sum() if \
            len(p) - self._idx > 2 else 0.0
        self.remaining = float(np.hypot(*(p[self._idx + 1] - point)) + rest)
        remaining = self._ld
        for i in range(self._idx, len(p) - 1):
            nxt = p[i + 1]
            d = float(np.hypot(*(nxt - point)))
            if d >= remaining:
                return point + (nxt - point) * (remaining / max(d, 1e-12))
            remaining -= d
            point = nxt
        return p[-1]

    def compute(self, t: float, pose: np.ndarray, scan: CleanScan | None
                ) -> tuple[Command, str]:
        """The command for time t (s) at `pose` given the latest scan (None = no scan yet,
        no safety information: the robot only turns).

        Returns:
            (command, follower state).
        """
        cfg = self.cfg
        pose = np.asarray(pose, dtype=float)
        if len(self._path) == 0:
            return self.stop(t), NO_PATH
        xy = pose[:2]
        goal = self._path[-1]
        dist_goal = float(np.hypot(*(goal - xy)))
        if dist_goal <= cfg.goal_tolerance:
            return self.stop(t), REACHED
        points = scan_points(scan) if scan is not None else np.zeros((0, 2))
        half = cfg.robot_radius + 0.01
        front = corridor_clearance(points, half) - cfg.robot_radius if scan is not None else 0.0
        # Shorter look-ahead in tight space: pure pursuit cuts corners by about L_d^2 / 8R, so
        # near obstacles the robot must track the planned (clearance-keeping) path closely.
        near = float(np.hypot(points[:, 0], points[:, 1]).min()) if len(points) else np.inf
        self._ld = float(np.clip(near, cfg.min_lookahead, cfg.lookahead))
        target = self._lookahead_point(xy)
        # Progress bookkeeping for stuck detection: remaining length along the path.
        if self.remaining < self._best_dist - cfg.stuck_progress:
            self._best_dist, self._best_t = self.remaining, t
        elif not np.isfinite(self._best_dist):
            self._best_dist, self._best_t = self.remaining, t
        if t < self._recover_until:
            return self._recover(t, points), RECOVERING
        blocked_long = (self._blocked_since is not None and
                        t - self._blocked_since > cfg.blocked_timeout)
        if t - self._best_t > cfg.stuck_timeout or blocked_long:
            self._blocked_since = None
            self.recoveries += 1
            rear = corridor_clearance(points, half, forward=False) - cfg.robot_radius
            self._backoff_until = t + (cfg.backoff_time if rear > cfg.safety_distance + 0.2
                                       else 0.0)
            self._recover_until = self._backoff_until + cfg.recovery_turn_time
            self._turn_dir = self._escape_direction(points)
            self._best_dist, self._best_t = self.remaining, self._recover_until
            return self._recover(t, points), RECOVERING
        dx, dy = target - xy
        alpha = float(wrap_angle(np.arctan2(dy, dx) - pose[2]))
        if abs(alpha) > cfg.rotate_in_place_angle:
            w = float(np.clip(cfg.heading_gain * alpha, -cfg.w_max, cfg.w_max))
            return self._limit(Command(0.0, w), t), ROTATING
        ld = max(float(np.hypot(dx, dy)), 1e-6)
        curvature = 2.0 * np.sin(alpha) / ld
        v = cfg.v_max * max(0.0, np.cos(alpha))
        v = min(v, cfg.v_max * max(0.2, dist_goal / max(cfg.lookahead, 1e-6)))
        # Braking law against the nearest obstacle in the corridor ahead.
        v_brake = np.sqrt(2.0 * cfg.a_max * max(0.0, front - cfg.safety_distance))
        state = FOLLOWING
        if v_brake < 1e-3:
            v, state = 0.0, BLOCKED
        v = min(v, v_brake)
        w = v * curvature
        if abs(w) > cfg.w_max:  # keep the arc: slow down rather than cut the corner
            v *= cfg.w_max / abs(w)
            w = float(np.sign(w)) * cfg.w_max
        # The arc actually driven must keep the footprint clear: predict it over the
        # stopping time plus a reaction margin and slow down (same curvature) until it does.
        if state != BLOCKED and scan is not None:
            arc = self._clear_arc(points, v, w, cfg.safety_distance, (1.0, 0.5, 0.25))
            if arc is None and v > 0.0 and self._squeeze and \
                    cfg.squeeze_distance < cfg.safety_distance and \
                    scan_resolves(scan, cfg.resolve_size, cfg.lookahead):
                v_sq = min(v, cfg.squeeze_speed)
                arc = self._clear_arc(points, v_sq, w * (v_sq / v), cfg.squeeze_distance,
                                      (1.0, 0.5))
            if arc is None:
                state = BLOCKED
            v, w = arc if arc is not None else (0.0, 0.0)
        if state == BLOCKED:
            w = float(np.clip(cfg.heading_gain * alpha, -cfg.w_max, cfg.w_max))
            if self._blocked_since is None:
                self._blocked_since = t
        else:
            self._blocked_since = None
        return self._limit(Command(float(v), float(w)), t), state

    def _clear_arc(self, points: np.ndarray, v: float, w: float, gap: float,
                   scales: tuple[float, ...]) -> tuple[float, float] | None:
        """The first of (v, w) scaled by `scales` whose arc, predicted over the stopping time
        plus a reaction margin, keeps the footprint `gap` clear; None if none does."""
        clearance = self.cfg.robot_radius + gap
        for scale in scales:
            vs, ws = v * scale, w * scale
            horizon = abs(vs) / max(self.cfg.a_max, 1e-6) + 0.3
            if arc_is_clear(points, vs, ws, horizon, clearance):
                return vs, ws
        return None

    def _escape_direction(self, points: np.ndarray) -> float:
        """Turn away from the side with the nearest obstacle (+1 = counter-clockwise)."""
        if points.size == 0:
            return 1.0 if self.recoveries % 2 else -1.0
        near = np.argmin(np.hypot(points[:, 0], points[:, 1]))
        return -1.0 if points[near, 1] > 0 else 1.0

    def _recover(self, t: float, points: np.ndarray) -> Command:
        cfg = self.cfg
        if t < self._backoff_until:
            rear = corridor_clearance(points, cfg.robot_radius + 0.01, forward=False)
            if rear - cfg.robot_radius > cfg.safety_distance:
                return self._limit(Command(-cfg.backoff_speed, 0.0), t)
        return self._limit(Command(0.0, self._turn_dir * 0.5 * cfg.w_max), t)
