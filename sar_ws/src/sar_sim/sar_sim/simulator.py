"""Multi-robot 2-D simulator core (no ROS): differential-drive robots with circular
footprints in a static occupancy world, wheel odometry, laser scans and a victim sensor.

Per step of dt seconds, for every robot in a fixed order:
1. command: non-finite (v, w) is ignored with a warning and the target becomes (0, 0) (the
   robot brakes to a stop within its acceleration limit); finite ones are clipped to
   |v| <= v_max, |w| <= w_max;
2. velocity: moved toward the target by at most accel_v * dt and accel_w * dt;
3. motion: the unicycle arc is integrated exactly in sub-steps of at most a quarter cell;
   a sub-step whose footprint would overlap an obstacle cell, leave the map or overlap
   another robot is not taken: the robot stays, its linear velocity drops to zero, the step
   is "blocked" and a new contact counts as one collision. Nothing ever passes through an
   obstacle;
4. wheel odometry: the true motion of the step, decomposed as (rot1, trans, rot2), is
   corrupted with the odometry motion model (dissertation algorithm 3.3.1, shared
   sar_common.motion with the robot's alpha1..alpha4) and accumulated in the robot's
   odometry frame, which starts at (0, 0, 0) at the start pose;
5. laser (when due by its rate): exact ray casting (sar_sim.raycast) against the world and
   the other robots' discs; noise per beam: uniform +-k % of the range (the dissertation's
   noise bound, sec. 5.5), additive Gaussian, dropouts as +inf; no return is +inf (REP 117);
6. victims: within the sensor range and in line of sight (a ray to the victim that hits
   nothing before it); "reached" within the reach distance.

Randomness comes from per-robot generators spawned from one seed, so the same seed and the
same commands give bit-identical poses, odometry and scans.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from sar_common.motion import (
    apply_odometry_motion,
    compose,
    inverse,
    odometry_delta,
    odometry_spread,
    wrap_angle,
)
from sar_sim.footprint import discs_collide
from sar_sim.raycast import GridRaycaster, cast_discs
from sar_sim.scenario import RobotSpec, Scenario, VictimSpec, check_scenario
from sar_sim.world import World


class SimulationError(ValueError):
    """Bad simulator input that is not a per-step command (setup, dt)."""


@dataclass(frozen=True)
class VictimObservation:
    """A victim seen by a robot, in the robot's body frame (m, rad)."""

    victim_id: str
    x: float
    y: float
    range: float
    bearing: float
    reached: bool


@dataclass(frozen=True)
class RobotObservation:
    """What one robot produced in one step.

    Attributes:
        robot_id: e.g. "r1".
        true_pose: (x, y, yaw) in ``world`` (m, rad), evaluation only.
        true_twist: (v m/s, w rad/s) at the end of the step (v is 0 after a collision).
        odom_pose: (x, y, yaw) in ``rK/odom`` (m, rad), noisy.
        odom_twist: (v, w) from the odometry increment of this step.
        scan: float32 ranges (m, +inf = no return) when a scan was due, else None.
        victims: detections this step.
        blocked: the motion was stopped by a collision this step.
        collisions: collision events so far (a new contact counts once).
        blocked_steps: steps with a blocked motion so far.
    """

    robot_id: str
    true_pose: np.ndarray
    true_twist: tuple[float, float]
    odom_pose: np.ndarray
    odom_twist: tuple[float, float]
    scan: np.ndarray | None
    victims: tuple[VictimObservation, ...]
    blocked: bool
    collisions: int
    blocked_steps: int


@dataclass(frozen=True)
class StepResult:
    """One simulator step: index (1-based), time (ns since start), per-robot observations in
    scenario order, and warnings (bad commands) raised during the step."""

    step: int
    time_ns: int
    robots: tuple[RobotObservation, ...]
    warnings: tuple[str, ...] = ()

    @property
    def time(self) -> float:
        return self.time_ns * 1e-9

    def robot(self, robot_id: str) -> RobotObservation:
        for r in self.robots:
            if r.robot_id == robot_id:
                return r
        raise KeyError(robot_id)


@dataclass
class _Robot:
    spec: RobotSpec
    pose: np.ndarray
    odom: np.ndarray
    v: float = 0.0
    w: float = 0.0
    in_contact: bool = False
    collisions: int = 0
    blocked_steps: int = 0
    bad_commands: int = 0
    next_scan_ns: int = 0
    angles: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rng_odom: np.random.Generator | None = None
    rng_scan: np.random.Generator | None = None


def _arc(pose: np.ndarray, v: float, w: float, dt: float) -> np.ndarray:
    """Exact unicycle motion with constant (v, w) for dt seconds."""
    x, y, th = pose
    if abs(w) < 1e-9:
        return np.array([x + v * dt * math.cos(th), y + v * dt * math.sin(th), th])
    th2 = th + w * dt
    return np.array([x + v / w * (math.sin(th2) - math.sin(th)),
                     y - v / w * (math.cos(th2) - math.cos(th)), float(wrap_angle(th2))])


class MultiRobotSimulator:
    """The simulator core.

    Args:
        source: a Scenario (with its world loaded) or a bare World.
        seed: noise seed; None takes the scenario's seed (0 for a bare World).
        robots: robot specs, required with a bare World, overriding the scenario's otherwise.
        victims: victim specs with a bare World (or overriding the scenario's).
        robots_block_lasers: other robots appear in scans as discs.

    Raises:
        SimulationError: no world, no robots, or a start pose in collision.
    """

    def __init__(self, source: Scenario | World, seed: int | None = None,
                 robots: Sequence[RobotSpec] | None = None,
                 victims: Sequence[VictimSpec] | None = None,
                 robots_block_lasers: bool = True) -> None:
        if isinstance(source, Scenario):
            if source.world is None:
                raise SimulationError("the scenario has no world loaded")
            world = source.world
            specs = tuple(robots) if robots is not None else source.robots
            vics = tuple(victims) if victims is not None else source.victims
            seed = source.seed if seed is None else seed
        elif isinstance(source, World):
            world = source
            specs = tuple(robots or ())
            vics = tuple(victims or ())
            seed = 0 if seed is None else seed
        else:
            raise SimulationError(f"expected a Scenario or a World, got {type(source).__name__}")
        if not specs:
            raise SimulationError("no robots to simulate")
        check = Scenario(world_yaml=None, robots=specs, victims=vics, world=world)  # type: ignore
        try:
            check_scenario(check, "<simulator>")
        except ValueError as e:
            raise SimulationError(str(e)) from None
        self.world = world
        self.seed = int(seed)
        self.victims = vics
        self.robots_block_lasers = robots_block_lasers
        max_range = max([r.laser.max_range for r in specs] + [r.victim_range for r in specs])
        self.caster = GridRaycaster(world.occupied, world.meta, max_range)
        self._edt = world.clearance()
        self._edt_margin = math.sqrt(2.0) * world.meta.resolution
        children = np.random.SeedSequence(self.seed).spawn(len(specs))
        self._robots: list[_Robot] = []
        for spec, ss in zip(specs, children, strict=True):
            odom_ss, scan_ss = ss.spawn(2)
            self._robots.append(_Robot(
                spec=spec, pose=np.array([spec.x, spec.y, float(wrap_angle(spec.yaw))]),
                odom=np.zeros(3), angles=spec.laser.angles(),
                rng_odom=np.random.default_rng(odom_ss), rng_scan=np.random.default_rng(scan_ss)))
        self._radii = np.array([r.spec.radius for r in self._robots])
        self._victim_xy = np.array([[v.x, v.y] for v in vics]).reshape(-1, 2)
        self._scan_layouts: dict[tuple[int, ...], tuple] = {}
        self.step_index = 0
        self.time_ns = 0

    # --- accessors --------------------------------------------------------------------

    @property
    def robot_ids(self) -> tuple[str, ...]:
        return tuple(r.spec.id for r in self._robots)

    @property
    def specs(self) -> tuple[RobotSpec, ...]:
        return tuple(r.spec for r in self._robots)

    def true_poses(self) -> dict[str, np.ndarray]:
        """Ground-truth poses (x, y, yaw) in ``world``, copies."""
        return {r.spec.id: r.pose.copy() for r in self._robots}

    def collisions(self) -> dict[str, int]:
        return {r.spec.id: r.collisions for r in self._robots}

    def bad_commands(self) -> dict[str, int]:
        return {r.spec.id: r.bad_commands for r in self._robots}

    # --- stepping ---------------------------------------------------------------------

    def _targets(self, commands: Mapping[str, tuple[float, float]],
                 warnings: list[str]) -> list[tuple[float, float]]:
        out = []
        for r in self._robots:
            cmd = commands.get(r.spec.id, (0.0, 0.0))
            try:
                v, w = float(cmd[0]), float(cmd[1])
            except (TypeError, ValueError, IndexError):
                v, w = math.nan, math.nan
            if not (math.isfinite(v) and math.isfinite(w)):
                r.bad_commands += 1
                warnings.append(f"{r.spec.id}: ignored non-finite command {cmd!r}; stopping")
                v, w = 0.0, 0.0
            out.append((min(max(v, -r.spec.v_max), r.spec.v_max),
                        min(max(w, -r.spec.w_max), r.spec.w_max)))
        return out

    def _hits_world(self, x: float, y: float, radius: float) -> bool:
        """Footprint vs. world: a distance-transform lookup settles the clear cases (a disc
        centred anywhere in a cell whose centre is D from the nearest obstacle centre is clear
        when D - sqrt(2) * res >= radius), the exact square test the rest."""
        meta = self.world.meta
        col = math.floor((x - meta.origin_x) / meta.resolution)
        row = math.floor((y - meta.origin_y) / meta.resolution)
        h, w = self._edt.shape
        if 0 <= row < h and 0 <= col < w and self._edt[row, col] - self._edt_margin >= radius:
            return False
        return bool(discs_collide(self.world.occupied, meta, np.array([[x, y]]), radius)[0])

    def _hits(self, i: int, pose: np.ndarray, radius: float) -> bool:
        """Would robot i's footprint at `pose` overlap the world or another robot?"""
        if self._hits_world(pose[0], pose[1], radius):
            return True
        for j, o in enumerate(self._robots):
            if j != i and math.hypot(o.pose[0] - pose[0], o.pose[1] - pose[1]) < \
                    radius + o.spec.radius:
                return True
        return False

    def _move(self, dt: float) -> list[bool]:
        """Integrate all robots over dt with collision checks; returns blocked flags."""
        res = self.world.meta.resolution
        n_sub = max(1, max(math.ceil(abs(r.v) * dt / (0.25 * res)) for r in self._robots))
        h = dt / n_sub
        blocked = [False] * len(self._robots)
        for _ in range(n_sub):
            for i, r in enumerate(self._robots):
                if r.v == 0.0 and r.w == 0.0:
                    continue
                new = _arc(r.pose, r.v, r.w, h)
                if r.v != 0.0 and self._hits(i, new, r.spec.radius):
                    # Move up to the contact (bisection on the sub-step, ~h/256), then stop;
                    # a disc can still turn in place.
                    lo, hi = 0.0, 1.0
                    for _ in range(8):
                        mid = 0.5 * (lo + hi)
                        if self._hits(i, _arc(r.pose, r.v, r.w, h * mid), r.spec.radius):
                            hi = mid
                        else:
                            lo = mid
                    stop = _arc(r.pose, r.v, r.w, h * lo)
                    new = np.array([stop[0], stop[1], new[2]])
                    r.v = 0.0
                    blocked[i] = True
                r.pose = new
        return blocked

    def _scan_layout(self, due: tuple[int, ...]) -> tuple:
        """Per-beam constants of a set of due robots (their specs never change): block
        bounds, range limits, Gaussian noise and minimum ranges."""
        layout = self._scan_layouts.get(due)
        if layout is None:
            lasers = [self._robots[i].spec.laser for i in due]
            sizes = [self._robots[i].angles.size for i in due]
            layout = (sizes, np.cumsum([0] + sizes),
                      np.repeat([las.max_range for las in lasers], sizes),
                      np.repeat([las.noise_gaussian_sd for las in lasers], sizes),
                      np.repeat([las.range_min for las in lasers], sizes))
            self._scan_layouts[due] = layout
        return layout

    def _scan(self, due: list[int]) -> dict[int, np.ndarray]:
        if not due:
            return {}
        robots = [self._robots[i] for i in due]
        sizes, bounds, limits, gaussian_sd, range_min = self._scan_layout(tuple(due))
        origins = np.repeat(np.array([r.pose[:2] for r in robots]), sizes, axis=0)
        angles = np.concatenate([r.pose[2] + r.angles for r in robots])
        ranges = self.caster.cast(origins, angles, limits)
        if self.robots_block_lasers and len(self._robots) > 1:
            # Discs each due robot's laser can reach (not its own); each robot's beams are
            # tested against its reachable discs only.
            centres = np.array([r.pose[:2] for r in self._robots])
            rel = centres[None, :, :] - centres[due][:, None, :]
            near = np.hypot(rel[..., 0], rel[..., 1]) <= limits[bounds[:-1], None] + \
                self._radii[None, :]
            near[np.arange(len(due)), due] = False
            for k in np.flatnonzero(near.any(axis=1)):
                js = np.flatnonzero(near[k])
                b = slice(bounds[k], bounds[k + 1])
                np.minimum(ranges[b], cast_discs(origins[b], angles[b], centres[js],
                                                 self._radii[js]), out=ranges[b])
        # Noise: each robot draws from its own stream (all three draws always, so the stream
        # does not depend on the values); the arithmetic runs once over all due robots.
        u, g, drop = [], [], []
        for r, n in zip(robots, sizes, strict=True):
            las = r.spec.laser
            u.append(r.rng_scan.uniform(-las.noise_uniform_pct, las.noise_uniform_pct, n))
            g.append(r.rng_scan.normal(0.0, 1.0, n))
            drop.append(r.rng_scan.random(n) < las.dropout_prob)
        noisy = ranges * (1.0 + np.concatenate(u) / 100.0) + np.concatenate(g) * gaussian_sd
        with np.errstate(invalid="ignore"):
            noisy = np.where(np.isfinite(ranges), np.maximum(noisy, range_min), np.inf)
            noisy[(noisy > limits) | np.concatenate(drop)] = np.inf
        noisy = noisy.astype(np.float32)
        return {i: noisy[bounds[k]:bounds[k + 1]] for k, i in enumerate(due)}

    def _victims(self) -> list[tuple[VictimObservation, ...]]:
        n_r, n_v = len(self._robots), len(self.victims)
        if n_v == 0:
            return [()] * n_r
        pos = np.array([r.pose for r in self._robots])
        d = self._victim_xy[None, :, :] - pos[:, None, :2]              # (R, V, 2)
        dist = np.hypot(d[..., 0], d[..., 1])
        rng = np.array([r.spec.victim_range for r in self._robots])
        cand = np.argwhere(dist <= rng[:, None])
        if cand.size == 0:
            return [()] * n_r
        ri, vi = cand[:, 0], cand[:, 1]
        ang = np.arctan2(d[ri, vi, 1], d[ri, vi, 0])
        lim = np.maximum(dist[ri, vi] - 1e-6, 1e-6)
        free = np.isinf(self.caster.cast(pos[ri, :2], ang, lim))
        out: list[list[VictimObservation]] = [[] for _ in range(n_r)]
        for a, b, ok, world_bearing in zip(ri, vi, free, ang, strict=True):
            if not ok:
                continue
            r = self._robots[a]
            bearing = float(wrap_angle(world_bearing - r.pose[2]))
            rr = float(dist[a, b])
            out[a].append(VictimObservation(self.victims[b].id, rr * math.cos(bearing),
                                            rr * math.sin(bearing), rr, bearing,
                                            rr <= r.spec.victim_reach))
        return [tuple(o) for o in out]

    def step(self, dt: float, commands: Mapping[str, tuple[float, float]] | None = None
             ) -> StepResult:
        """Advance the world by dt seconds.

        Args:
            dt: step length (s), > 0; time advances by round(dt * 1e9) ns exactly.
            commands: robot id -> (v m/s, w rad/s); missing robots get (0, 0).

        Returns:
            StepResult for the new time.

        Raises:
            SimulationError: dt not finite and > 0, or a command for an unknown robot.
        """
        if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
            raise SimulationError(f"dt must be finite and > 0, got {dt!r}")
        commands = commands or {}
        unknown = set(commands) - set(self.robot_ids)
        if unknown:
            raise SimulationError(f"commands for unknown robots {sorted(unknown)}")
        dt_ns = int(round(dt * 1e9))
        dt = dt_ns * 1e-9
        warnings: list[str] = []
        targets = self._targets(commands, warnings)
        prev = [r.pose.copy() for r in self._robots]
        for r, (vt, wt) in zip(self._robots, targets, strict=True):
            dv, dw = r.spec.accel_v * dt, r.spec.accel_w * dt
            r.v += min(max(vt - r.v, -dv), dv)
            r.w += min(max(wt - r.w, -dw), dw)
        blocked = self._move(dt)
        self.step_index += 1
        self.time_ns += dt_ns
        due = []
        for i, r in enumerate(self._robots):
            if self.time_ns >= r.next_scan_ns - dt_ns // 2:
                due.append(i)
                period = int(round(1e9 / r.spec.laser.rate_hz))
                r.next_scan_ns = max(r.next_scan_ns + period, self.time_ns + period // 2)
        scans = self._scan(due)
        victims = self._victims()
        # Wheel odometry: corrupt this step's true motion (algorithm 3.3.1); each robot
        # draws from its own stream, the arithmetic runs once for all robots.
        deltas = [odometry_delta(p, r.pose) for p, r in zip(prev, self._robots, strict=True)]
        spread = [odometry_spread(d, r.spec.odometry_noise)
                  for d, r in zip(deltas, self._robots, strict=True)]
        z = np.concatenate([r.rng_odom.standard_normal((3, 1)) for r in self._robots], axis=1)
        old_odoms = [r.odom for r in self._robots]
        new_odoms = apply_odometry_motion(np.array(old_odoms), np.array(deltas).T,
                                          np.array(spread).T, z)
        obs = []
        for i, r in enumerate(self._robots):
            old_odom = old_odoms[i]
            r.odom = new_odoms[i]
            rel = compose(inverse(old_odom), r.odom)
            if blocked[i]:
                r.blocked_steps += 1
                if not r.in_contact:
                    r.collisions += 1
            r.in_contact = blocked[i]
            obs.append(RobotObservation(
                r.spec.id, r.pose.copy(), (float(r.v), float(r.w)),
                r.odom.copy(), (float(rel[0] / dt), float(rel[2] / dt)), scans.get(i),
                victims[i], blocked[i], r.collisions, r.blocked_steps))
        return StepResult(self.step_index, self.time_ns, tuple(obs), tuple(warnings))
