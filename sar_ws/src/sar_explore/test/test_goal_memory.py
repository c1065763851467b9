"""The progress watchdog of `goal_memory.GoalMemory` (fast, no ROS): progress is judged for
the frontier region the robot heads for, not per goal cell (issue 17)."""

import numpy as np
import pytest

from sar_explore.goal_memory import GoalMemory

TIMEOUT, PROGRESS_MIN, REPLAN = 15.0, 0.3, 2.0


def _drive(mem: GoalMemory, goals, cost_at_set, cost_at_check) -> float | None:
    """Re-plan every REPLAN s as the explorer does: the watchdog on the current goal, then the
    next goal is set. goal i has path cost cost_at_set[i] when it is set and
    cost_at_check[i] at the next re-plan. Returns the time the watchdog gave up, or None."""
    t = 0.0
    mem.set(goals[0], 1.0, t, 0, cost_at_set[0])
    for i in range(1, len(goals)):
        t += REPLAN
        if mem.no_progress(cost_at_check[i - 1], t, PROGRESS_MIN, TIMEOUT):
            return t
        mem.set(goals[i], 1.0, t, 0, cost_at_set[i])
    return None


def _sliding(n: int, step: float = 0.35) -> list[tuple[float, float]]:
    # goals a few cells apart along one frontier (the traced case: 0.3-0.4 m steps)
    return [(5.0, 2.0 + step * i) for i in range(n)]


def test_nearby_goals_without_motion_share_one_clock_and_time_out():
    goals = _sliding(40)
    costs = [4.0] * len(goals)   # the robot does not get closer
    mem = GoalMemory(0.5, 60.0, region_radius=0.5)
    t_fire = _drive(mem, goals, costs, costs)
    # the first check records the cost, so it fires within a re-plan after TIMEOUT from then
    assert t_fire is not None and TIMEOUT < t_fire <= TIMEOUT + 2 * REPLAN
    # the region is blacklisted, not just the last cell
    mem.forbid_region(t_fire)
    visited = np.array([g for g in goals if g[1] <= mem.goal[1] + 1e-9])
    assert len(visited) >= int(TIMEOUT / REPLAN)
    assert mem.blacklisted(visited, t_fire + 1.0).all()
    assert not mem.blacklisted(np.array([[5.0, 30.0]]), t_fire + 1.0).any()


def test_per_cell_clock_never_fires_on_the_same_sequence():
    # the rule before issue 17 (region_radius 0): each new cell restarts the clock
    mem = GoalMemory(0.5, 60.0, region_radius=0.0)
    assert _drive(mem, _sliding(40), [4.0] * 40, [4.0] * 40) is None


def test_a_goal_sliding_towards_a_robot_that_stands_still_is_no_progress():
    # each new cell is nearer the robot (its cost lower when chosen), the robot does not move
    costs = [20.0 - 0.35 * i for i in range(40)]
    mem = GoalMemory(0.5, 60.0, region_radius=0.5)
    assert _drive(mem, _sliding(40), costs, costs) is not None


def test_real_progress_towards_the_region_keeps_the_goal():
    goals = _sliding(40)
    # a frontier that recedes as the robot drives at it: each goal is as far as the last
    # when chosen, and 0.4 m nearer two seconds later
    at_set = [6.0] * len(goals)
    at_check = [6.0 - 0.4] * len(goals)
    mem = GoalMemory(0.5, 60.0, region_radius=0.5)
    assert _drive(mem, goals, at_set, at_check) is None


def test_a_goal_beyond_the_region_radius_restarts_the_clock():
    mem = GoalMemory(0.5, 60.0, region_radius=0.5)
    mem.set((0.0, 0.0), 1.0, 0.0, 0)
    assert not mem.no_progress(4.0, 10.0, PROGRESS_MIN, TIMEOUT)
    mem.set((0.0, 2.0), 1.0, 10.0, 0)          # another region
    assert mem.region == [(0.0, 2.0)] and mem.best_t == 10.0 and mem.best_cost == np.inf
    assert not mem.no_progress(4.0, 10.0, PROGRESS_MIN, TIMEOUT)
    assert not mem.no_progress(4.0, 20.0, PROGRESS_MIN, TIMEOUT)
    assert mem.no_progress(4.0, 25.5, PROGRESS_MIN, TIMEOUT)
    mem.set((0.0, 2.3), 1.0, 26.0, 0)          # same region: the clock is kept
    assert mem.best_t == 10.0 and len(mem.region) == 2


def test_unreachable_goal_is_no_progress():
    mem = GoalMemory(0.5, 60.0, region_radius=0.5)
    mem.set((1.0, 1.0), 1.0, 0.0, 0)
    assert mem.no_progress(np.inf, 1.0, PROGRESS_MIN, TIMEOUT)


def test_slow_progress_over_goal_cells_replaced_every_replan_adds_up():
    # 0.2 m closer per re-plan (below progress_min per goal), a new cell every re-plan
    at_set = [6.0] * 40
    at_check = [6.0 - 0.2] * 40
    mem = GoalMemory(0.5, 60.0, region_radius=0.5)
    assert _drive(mem, _sliding(40), at_set, at_check) is None


def test_a_spot_blacklisted_again_stays_blacklisted_longer_with_growth():
    pt = np.array([[1.0, 1.0]])
    mem = GoalMemory(0.5, 60.0, growth=2.0)
    mem.forbid(1.0, 1.0, 0.0)
    assert mem.blacklisted(pt, 59.0)[0] and not mem.blacklisted(pt, 61.0)[0]
    # given up again after it expired (a cell of the same spot): 120 s, then 240 s
    mem.forbid(1.2, 1.0, 70.0)
    assert mem.blacklisted(pt, 189.0)[0] and not mem.blacklisted(pt, 191.0)[0]
    mem.forbid(1.0, 1.1, 200.0)
    assert mem.blacklisted(pt, 439.0)[0] and not mem.blacklisted(pt, 441.0)[0]
    # another spot starts at the base timeout; goals of one region forbidden at one time
    # count once
    far = np.array([[5.0, 5.0]])
    mem.forbid(5.0, 5.0, 300.0)
    mem.forbid(5.2, 5.0, 300.0)
    assert mem.blacklisted(far, 359.0)[0] and not mem.blacklisted(far, 361.0)[0]
    # growth 1 is the fixed timeout, as before
    plain = GoalMemory(0.5, 60.0)
    for t in (0.0, 70.0, 140.0):
        plain.forbid(1.0, 1.0, t)
        assert plain.blacklisted(pt, t + 59.0)[0] and not plain.blacklisted(pt, t + 61.0)[0]
    with pytest.raises(ValueError):
        GoalMemory(0.5, 60.0, growth=0.5)


def test_blocked_passages_mark_a_spot_at_the_second_recovery_near_the_first():
    from sar_explore.goal_memory import BlockedPassages

    bp = BlockedPassages(memory=120.0, robot_radius=0.2, same_spot=0.2)
    assert not bp.on_recovery(10.0, np.array([1.0, 1.0, 0.0]))
    assert not bp.on_recovery(12.0, np.array([3.0, 1.0, 0.0]))       # elsewhere
    assert bp.on_recovery(14.0, np.array([1.1, 1.0, np.pi / 2]))     # again near the first
    (spot,) = bp.active(14.0)
    assert (spot.x, spot.y) == pytest.approx((1.1, 1.3))              # 0.3 m ahead
    assert spot.expiry == pytest.approx(134.0)
    assert bp.active(134.1) == ()
    # a team mate near the spot: it may be what blocks the way, nothing is marked
    bp2 = BlockedPassages(memory=120.0, robot_radius=0.2, same_spot=0.2)
    bp2.on_recovery(0.0, np.array([1.0, 1.0, 0.0]))
    assert not bp2.on_recovery(2.0, np.array([1.0, 1.0, 0.0]), mates=[(1.5, 1.2)])
    # a recovery older than the memory does not count
    bp3 = BlockedPassages(memory=5.0, robot_radius=0.2, same_spot=0.2)
    bp3.on_recovery(0.0, np.array([1.0, 1.0, 0.0]))
    assert not bp3.on_recovery(6.0, np.array([1.0, 1.0, 0.0]))
    # off
    bp4 = BlockedPassages(memory=0.0, robot_radius=0.2, same_spot=0.2)
    bp4.on_recovery(0.0, np.array([1.0, 1.0, 0.0]))
    assert not bp4.on_recovery(1.0, np.array([1.0, 1.0, 0.0]))


def test_blocked_passage_mask_is_its_disc_but_where_the_robot_stands():
    from sar_common.grid import GridMeta
    from sar_explore.goal_memory import BlockedPassages

    meta = GridMeta(0.1)
    bp = BlockedPassages(memory=120.0, robot_radius=0.2, same_spot=0.2)
    bp.on_recovery(0.0, np.array([1.0, 1.0, 0.0]))
    bp.on_recovery(1.0, np.array([1.0, 1.0, 0.0]))
    m = bp.mask((40, 40), meta, 1.0, (0.0, 0.0))
    rows, cols = np.nonzero(m)
    # cells whose index lies within 2 cells of the spot's cell (13, 10)
    assert ((rows - 10) ** 2 + (cols - 13) ** 2 <= 4).all() and m.sum() == 13
    assert not bp.mask((40, 40), meta, 1.0, (1.3, 1.05)).any()       # standing in it
