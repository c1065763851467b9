"""Path follower in a closed loop without ROS: unicycle kinematics integrated here."""

import numpy as np
import pytest

from sar_common.motion import wrap_angle
from sar_common.validation import sanitize_scan
from sar_explore.path_follower import (
    BLOCKED,
    NO_PATH,
    REACHED,
    RECOVERING,
    Command,
    FollowerConfig,
    FollowerError,
    PathFollower,
    corridor_clearance,
)

DT = 0.1
CFG = FollowerConfig()
ANGLES = np.linspace(-np.pi, np.pi, 360, endpoint=False)


def wall_scan(pose, wall_x=None, max_range=6.0):
    """Ideal 360-beam scan of a vertical wall at x = wall_x (world) or of nothing."""
    ranges = np.full(ANGLES.size, np.inf)
    if wall_x is not None:
        world = ANGLES + pose[2]
        c = np.cos(world)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (wall_x - pose[0]) / c
        ok = (c > 1e-9) & (t > 0) & (t < max_range)
        ranges[ok] = t[ok]
    return sanitize_scan(ranges.astype(np.float32), -np.pi, 2 * np.pi / 360, 0.05, max_range)


def drive(follower, pose, steps, wall_x=None):
    """Integrate the unicycle; return final pose, states and commands."""
    states, cmds = [], []
    t = 0.0
    for _ in range(steps):
        cmd, state = follower.compute(t, pose, wall_scan(pose, wall_x))
        states.append(state)
        cmds.append(cmd)
        if state == REACHED:
            break
        pose = pose + np.array([cmd.v * np.cos(pose[2]) * DT, cmd.v * np.sin(pose[2]) * DT,
                                cmd.w * DT])
        pose[2] = float(wrap_angle(pose[2]))
        t += DT
    return pose, states, cmds


@pytest.mark.parametrize("path,start", [
    (np.array([[0.0, 0.0], [4.0, 0.0]]), np.array([0.0, 0.0, 0.0])),
    (np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]]), np.array([0.0, 0.0, np.pi])),
    (np.array([[0.0, 0.0], [2.0, 2.0], [0.0, 4.0], [-2.0, 2.0]]), np.array([0.0, 0.0, -1.0])),
])
def test_reaches_goal_within_limits(path, start):
    f = PathFollower(CFG)
    f.set_path(path, 0.0)
    pose, states, cmds = drive(f, start.astype(float), 600)
    assert states[-1] == REACHED
    assert np.hypot(*(pose[:2] - path[-1])) <= CFG.goal_tolerance + 1e-9
    v = np.array([c.v for c in cmds])
    w = np.array([c.w for c in cmds])
    assert np.all(np.abs(v) <= CFG.v_max + 1e-9) and np.all(np.abs(w) <= CFG.w_max + 1e-9)
    # Acceleration limits between consecutive commands (braking may be sharper).
    speed_up = np.diff(np.abs(np.concatenate([[0.0], v])))
    dw = np.diff(np.concatenate([[0.0], w]))
    assert np.all(speed_up <= CFG.a_max * DT + 1e-9)
    assert np.all(np.abs(dw) <= CFG.alpha_max * DT + 1e-9)
    # Reasonably direct: time close to path length / v_max (plus turning).
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    assert len(cmds) * DT < 2.5 * length / CFG.v_max + 6.0
    assert RECOVERING not in states and f.recoveries == 0


def test_safety_stop_before_wall():
    f = PathFollower(CFG)
    f.set_path(np.array([[0.0, 0.0], [5.0, 0.0]]), 0.0)
    pose, states, _ = drive(f, np.array([0.0, 0.0, 0.0]), 80, wall_x=2.0)
    gap = 2.0 - pose[0] - CFG.robot_radius
    assert BLOCKED in states
    assert gap >= CFG.safety_distance - 0.02
    assert gap < CFG.safety_distance + 0.2


def test_recovery_when_blocked_then_backs_off():
    f = PathFollower(CFG)
    f.set_path(np.array([[0.0, 0.0], [5.0, 0.0]]), 0.0)
    pose, states, cmds = drive(f, np.array([0.0, 0.0, 0.0]), 200, wall_x=1.0)
    assert RECOVERING in states
    assert any(c.v < 0 for c in cmds)          # backed off
    assert f.recoveries >= 1


def test_no_path_and_no_scan():
    f = PathFollower(CFG)
    cmd, state = f.compute(0.0, np.zeros(3), None)
    assert state == NO_PATH and cmd == Command(0.0, 0.0)
    f.set_path(np.array([[0.0, 0.0], [3.0, 0.0]]), 0.0)
    cmd, state = f.compute(0.1, np.zeros(3), None)   # no scan: no forward motion
    assert cmd.v == 0.0


def test_corridor_clearance_geometry():
    pts = np.array([[1.0, 0.0], [0.5, 0.5], [-0.5, 0.0]])
    assert corridor_clearance(pts, 0.2) == pytest.approx(1.0)
    assert corridor_clearance(pts, 0.2, forward=False) == pytest.approx(0.5)
    assert corridor_clearance(np.zeros((0, 2)), 0.2) == np.inf
    # Off-axis point: the disc touches it after x - sqrt(R^2 - y^2).
    assert corridor_clearance(np.array([[1.0, 0.12]]), 0.2) == pytest.approx(
        1.0 - np.sqrt(0.04 - 0.0144) + 0.2)


def test_bad_config_and_path():
    with pytest.raises(FollowerError):
        FollowerConfig(v_max=0.0)
    with pytest.raises(FollowerError):
        FollowerConfig(a_max=float("nan"))
    with pytest.raises(FollowerError):
        PathFollower(CFG).set_path(np.array([[0.0, np.nan]]), 0.0)


def test_arc_check_slows_for_obstacles_beside_the_arc():
    from sar_explore.path_follower import arc_is_clear, arc_positions

    pos = arc_positions(0.5, 0.0, 1.0, 4)
    np.testing.assert_allclose(pos[:, 0], [0.125, 0.25, 0.375, 0.5])
    quarter = arc_positions(1.0, 1.0, np.pi / 2, 2)
    np.testing.assert_allclose(quarter[-1], [1.0, 1.0], atol=1e-12)
    post = np.array([[0.4, 0.2]])                  # beside the straight path ahead
    assert not arc_is_clear(post, 0.5, 0.0, 1.0, 0.25)
    assert arc_is_clear(post, 0.5, -1.5, 1.0, 0.25)  # turning away clears it
    touching = np.array([[0.0, 0.22]])             # already closer than the clearance
    assert arc_is_clear(touching, 0.3, 0.0, 0.5, 0.25)   # moving along/away is allowed


def gap_scan(pose, half_gap, post_x=0.5, max_range=6.0):
    """Ideal 360-beam scan of two posts (discs of 0.1 m) at x = post_x, y = +-(half_gap +
    0.1) in the world: a gap of 2 * half_gap between their surfaces."""
    ranges = np.full(ANGLES.size, np.inf)
    d = np.stack([np.cos(ANGLES + pose[2]), np.sin(ANGLES + pose[2])], axis=1)
    for cy in (half_gap + 0.1, -half_gap - 0.1):
        o = pose[:2] - np.array([post_x, cy])
        b = d @ o
        disc = b * b - (o @ o - 0.01)
        ok = disc >= 0
        t = -b - np.sqrt(np.where(ok, disc, 0.0))
        hit = ok & (t > 0) & (t < ranges)
        ranges[hit] = t[hit]
    return sanitize_scan(ranges.astype(np.float32), -np.pi, 2 * np.pi / 360, 0.05, max_range)


@pytest.mark.parametrize("squeeze,narrow_path,passes", [(0.02, True, True),
                                                        (0.05, True, False),
                                                        (0.02, False, False)])
def test_squeezes_through_a_gap_narrower_than_the_safety_margin(squeeze, narrow_path, passes):
    """A 0.46 m gap: the 0.2 m robot fits with 0.03 m a side, less than safety_distance
    (0.05 m). On a path the planner marked narrow, with squeeze_distance 0.02 it creeps
    through at squeeze_speed without ever coming closer than that; with squeezing disabled,
    or on an ordinary path, it never gets past the posts."""
    cfg = FollowerConfig(squeeze_distance=squeeze)
    f = PathFollower(cfg)
    f.set_path(np.array([[0.0, 0.0], [1.5, 0.0]]), 0.0, squeeze=narrow_path)
    pose, t, closest = np.array([0.0, 0.0, 0.0]), 0.0, np.inf
    for _ in range(300):
        cmd, state = f.compute(t, pose, gap_scan(pose, 0.23))
        if state == REACHED:
            break
        pose = pose + np.array([cmd.v * np.cos(pose[2]) * DT, cmd.v * np.sin(pose[2]) * DT,
                                cmd.w * DT])
        t += DT
        for cy in (0.33, -0.33):  # distance from the footprint to the posts' surfaces
            closest = min(closest, float(np.hypot(pose[0] - 0.5, pose[1] - cy)) - 0.1 - 0.2)
    assert (state == REACHED) == passes
    assert (pose[0] > 0.6) == passes
    assert closest >= 0.0   # no contact either way
    if passes:
        assert closest >= squeeze - 0.005


def posts_scan(pose, posts, beams, max_range=6.0):
    """Ideal full-circle scan with `beams` beams of discs `posts` ((x, y, radius) in the
    world)."""
    angles = np.linspace(-np.pi, np.pi, beams, endpoint=False)
    ranges = np.full(beams, np.inf)
    d = np.stack([np.cos(angles + pose[2]), np.sin(angles + pose[2])], axis=1)
    for cx, cy, r in posts:
        o = pose[:2] - np.array([cx, cy])
        b = d @ o
        disc = b * b - (o @ o - r * r)
        t = -b - np.sqrt(np.where(disc >= 0, disc, 0.0))
        hit = (disc >= 0) & (t > 0) & (t < ranges)
        ranges[hit] = t[hit]
    return sanitize_scan(ranges.astype(np.float32), -np.pi, 2 * np.pi / beams, 0.05,
                         max_range)


def test_scan_resolves_by_beam_spacing_in_the_front_half():
    from sar_explore.path_follower import scan_resolves

    pose = np.zeros(3)
    dense, sparse = posts_scan(pose, [], 360), posts_scan(pose, [], 16)
    assert scan_resolves(dense, 0.1, 0.6)        # 1 deg apart: 0.1 m out to 5.7 m
    assert not scan_resolves(sparse, 0.1, 0.6)   # 22.5 deg apart: only within 0.25 m
    assert scan_resolves(sparse, 0.1, 0.25)
    # A 270-degree laser's blind back does not count against it.
    ranges = np.full(1081, np.inf, dtype=np.float32)
    rear_blind = sanitize_scan(ranges, -0.75 * np.pi, 1.5 * np.pi / 1080, 0.05, 6.0)
    assert scan_resolves(rear_blind, 0.1, 0.6)


@pytest.mark.parametrize("beams", [16, 360])
def test_does_not_squeeze_on_beams_too_sparse_to_show_the_passage(beams):
    """A row of rubble cells (posts of 0.05 m, 0.1 m apart, surfaces at y = 0.17) beside a
    path the planner marked narrow that closes in on them. 16 beams 22.5 degrees apart hit
    the row only here and there, at returns that look clear enough to creep on while the
    row's nearest surface is closer: the follower before the beam-spacing check touched it
    (closest gap -0.002 m). Now it does not squeeze on such a scan; with 360 beams it sees
    the row and squeezes along it as before. Neither touches it."""
    posts = [(x, 0.22, 0.05) for x in np.arange(0.3, 1.6, 0.1)]
    f = PathFollower(FollowerConfig())
    f.set_path(np.array([[0.0, 0.0], [1.5, 0.3]]), 0.0, squeeze=True)
    pose, t, closest = np.array([0.0, 0.0, 0.0]), 0.0, np.inf
    for _ in range(100):   # 10 s
        cmd, _state = f.compute(t, pose, posts_scan(pose, posts, beams))
        new = pose + np.array([cmd.v * np.cos(pose[2]) * DT, cmd.v * np.sin(pose[2]) * DT,
                               cmd.w * DT])
        gap = min(float(np.hypot(new[0] - x, new[1] - y)) - r - 0.2 for x, y, r in posts)
        closest = min(closest, gap)
        if gap < 0.0:
            break          # contact: the simulator would stop the robot here
        pose, t = new, t + DT
    assert closest >= 0.0, closest
