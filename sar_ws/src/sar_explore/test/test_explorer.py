"""The explorer's state machine: closed-loop exploration of small hand-made worlds with the
ideal sensor of `sar_explore.ideal_loop`, strategy choices, team goals, bad input."""

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_common.validation import sanitize_scan
from sar_explore.coordination import Teammate
from sar_explore.explorer import (
    EXPLORED,
    EXPLORING,
    IDLE,
    LEAVING,
    STANDBY,
    TO_VICTIM,
    VICTIM_REACHED,
    Explorer,
    ExplorerConfig,
    ExplorerError,
    overlay_maps,
)
from sar_explore.goal_selection import TIGHT
from sar_explore.ideal_loop import IdealLoop
from sar_explore.percolator import PercolatorConfig
from sar_explore.utility import UtilityWeights

META = GridMeta(0.1, frame_id="r1/map")


def hand_world():
    """6 m x 6 m: boundary, a wall with a door, an L-shaped block."""
    occ = np.zeros((60, 60), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[:, 30] = True
    occ[40:48, 30] = False          # 0.8 m door in the wall at x = 3 m
    occ[10:20, 40:50] = True
    occ[10:30, 45] = True
    return occ


def free_reachable(occ):
    import cv2
    n, lab = cv2.connectedComponents((~occ).astype(np.uint8), connectivity=4)
    return lab == lab[10, 10]


def no_scan():
    """A scan with no returns (with search_range > 0, everything within that range of the
    pose counts as searched; tests of plain occupancy frontiers set search_range=0)."""
    return sanitize_scan(np.full(360, np.inf, dtype=np.float32), -np.pi, 2 * np.pi / 360,
                         0.05, 6.0)


@pytest.mark.parametrize("strategy", ["percolator", "nearest_frontier", "utility"])
def test_explores_hand_world_to_completion(strategy):
    occ = hand_world()
    loop = IdealLoop(occ, META, np.array([1.0, 1.0, 0.0]), None,
                     ExplorerConfig(strategy=strategy))
    res = loop.run(400.0, stop_when_explored=True)
    assert res.final_state == EXPLORED, res
    assert res.collisions == 0
    reachable = free_reachable(occ)
    seen = (loop.map >= 0) & reachable
    assert seen.sum() / reachable.sum() > 0.95
    # Explored means standing still, not spinning.
    dec = loop.explorer.step(loop.t + 0.1, loop.pose, loop.sense())
    assert dec.status.state == EXPLORED and dec.command.v == 0.0 and dec.command.w == 0.0


def test_reaches_victim_behind_the_wall():
    occ = hand_world()
    loop = IdealLoop(occ, META, np.array([1.0, 1.0, 0.0]), np.array([5.0, 1.5]),
                     ExplorerConfig())
    res = loop.run(400.0)
    assert res.success and res.collisions == 0
    assert res.victim_detected
    dec = loop.explorer.step(loop.t + 0.1, loop.pose, None)
    assert dec.status.state == VICTIM_REACHED and dec.command.v == 0.0


def test_closed_loop_is_deterministic():
    runs = []
    for _ in range(2):
        loop = IdealLoop(hand_world(), META, np.array([1.0, 1.0, 0.0]), None,
                         ExplorerConfig())
        res = loop.run(25.0, stop_when_explored=True)
        runs.append((res.steps, res.path_length, tuple(loop.pose)))
    assert runs[0] == runs[1]


def corridor_map():
    """4 m x 10 m: known free x in [3, 7] m, unknown left and right: two equal frontiers."""
    occ = np.full((40, 100), -1, dtype=np.int8)
    occ[:, 30:71] = 0
    return occ


def test_team_goal_sends_robot_the_other_way():
    cfg = ExplorerConfig(strategy="utility", coordination="utility_reduction")
    exp = Explorer(cfg)
    exp.set_map(corridor_map(), META)
    first = exp.step(0.0, np.array([5.05, 2.05, 0.0]), no_scan())
    assert first.status.state == EXPLORING
    gx = first.status.goal[0]
    exp2 = Explorer(cfg)
    exp2.set_map(corridor_map(), META)
    exp2.set_team_goals(np.array([[gx, 2.0, 3.0]]), 0.0)
    second = exp2.step(0.0, np.array([5.05, 2.05, 0.0]), no_scan())
    assert (second.status.goal[0] - 5.05) * (gx - 5.05) < 0      # opposite side
    # Team goals expire.
    exp3 = Explorer(ExplorerConfig(strategy="utility", team_goal_timeout=5.0,
                                   coordination="utility_reduction"))
    exp3.set_map(corridor_map(), META)
    exp3.set_team_goals(np.array([[gx, 2.0, 3.0]]), -10.0)
    assert exp3.step(0.0, np.array([5.05, 2.05, 0.0]), no_scan()).status.goal[0] == gx


@pytest.mark.parametrize("share", [False, True])
def test_a_frontier_a_team_mate_reached_and_left_is_blacklisted_with_share_dead_ends(share):
    pose = np.array([5.05, 2.05, 0.0])
    cfg = ExplorerConfig(strategy="nearest_frontier", share_dead_ends=share)
    alone = Explorer(cfg)
    alone.set_map(corridor_map(), META)
    goal = alone.step(0.0, pose, no_scan()).status.goal
    # A team mate claimed that frontier, stood at it, and moved on to the other end.
    exp = Explorer(cfg)
    exp.set_map(corridor_map(), META)
    exp.set_team([Teammate("r2", (1.0, 1.0), (goal[0], goal[1], 3.0), age=0.0)])
    exp.set_team([Teammate("r2", (goal[0], goal[1]), (9.0, 2.0, 3.0), age=0.0)])
    got = exp.step(0.0, pose, no_scan()).status.goal
    if share:
        assert np.hypot(got[0] - goal[0], got[1] - goal[1]) >= cfg.blacklist_radius
        assert exp.stats["mate_dead_ends"] == 1
    else:   # blacklists are each robot's own: the same choice
        assert got == goal and exp.stats["mate_dead_ends"] == 0


@pytest.mark.parametrize("strategy", ["utility", "percolator", "nearest_frontier"])
def test_assignment_leaves_the_team_mates_side_to_it(strategy):
    # (the assignment alone: no mate's wake, which would cover where r2 stands)
    pose = np.array([5.05, 2.05, 0.0])
    alone = Explorer(ExplorerConfig(coordination="assignment", strategy=strategy,
                                    mate_wake_radius=0.0))
    alone.set_map(corridor_map(), META)
    gx = alone.step(0.0, pose, no_scan()).status.goal[0]
    # A team mate in contact stands 1 m nearer that end of the corridor, without a goal yet:
    # the assignment gives it that end, so this robot takes the other one.
    side = np.sign(gx - 5.05)
    mate = Teammate("r2", (5.05 + side, 2.05), None, age=1.0)
    exp = Explorer(ExplorerConfig(coordination="assignment", strategy=strategy,
                                  mate_wake_radius=0.0))
    exp.set_map(corridor_map(), META)
    exp.set_team([mate], own_id="r1")
    assert (exp.step(0.0, pose, no_scan()).status.goal[0] - 5.05) * side < 0
    # Standing where this robot stands, the team mate (r2) comes after r1 in the team's
    # order: r1 keeps its choice and leaves the other end to r2.
    exp = Explorer(ExplorerConfig(coordination="assignment", strategy=strategy,
                                  mate_wake_radius=0.0))
    exp.set_map(corridor_map(), META)
    exp.set_team([Teammate("r2", (5.05, 2.05), None, age=1.0)], own_id="r1")
    assert exp.step(0.0, pose, no_scan()).status.goal[0] == gx


def test_assignment_honours_claims_of_team_mates_out_of_contact_by_their_age():
    pose = np.array([5.05, 2.05, 0.0])
    alone = Explorer(ExplorerConfig(coordination="assignment", strategy="utility"))
    alone.set_map(corridor_map(), META)
    gx = alone.step(0.0, pose, no_scan()).status.goal[0]
    cfg = ExplorerConfig(coordination="assignment", strategy="utility", contact_age=10.0,
                         claim_memory=120.0)
    # Out of contact for 20 s, far away, its last claim is that end: still honoured.
    lost = Teammate("r2", (50.0, 50.0), (gx, 2.0, 3.0), age=20.0)
    exp = Explorer(cfg)
    exp.set_map(corridor_map(), META)
    exp.set_team([lost], own_id="r1")
    assert (exp.step(0.0, pose, no_scan()).status.goal[0] - 5.05) * (gx - 5.05) < 0
    # Past claim_memory it no longer counts.
    exp = Explorer(cfg)
    exp.set_map(corridor_map(), META)
    exp.set_team([Teammate("r2", (50.0, 50.0), (gx, 2.0, 3.0), age=130.0)], own_id="r1")
    assert exp.step(0.0, pose, no_scan()).status.goal[0] == gx
    with pytest.raises(ExplorerError):
        exp.set_team([Teammate("r2", (np.nan, 0.0), None, age=1.0)])


def test_claims_of_team_mates_in_contact_are_honoured_leaving_or_not():
    pose = np.array([5.05, 2.05, 0.0])
    cfg = ExplorerConfig(coordination="assignment", strategy="percolator", switch_margin=0.0,
                         leave_min_distance=0.0)
    alone = Explorer(cfg)
    alone.set_map(corridor_map(), META)
    gx = alone.step(0.0, pose, no_scan()).status.goal[0]
    # r2 stands where r1 stands and claims that end; r1 comes first in the team's order, so
    # the assignment alone would leave that end to r1 -- but an announced goal is taken,
    # also while r1 leaves a crowded region (U_I alone).
    for leaving in (False, True):
        exp = Explorer(cfg)
        exp.set_map(corridor_map(), META)
        exp.leave.leaving = leaving
        exp.set_team([Teammate("r2", (5.05, 2.05), (gx, 2.0, 3.0), age=1.0)], own_id="r1")
        goal = exp.step(0.0, pose, no_scan()).status.goal[0]
        assert (goal - 5.05) * (gx - 5.05) < 0


def _wall_and_void(cols: int) -> np.ndarray:
    """4 m high: a wall at x < 2.8 m, 0.2 m unknown before it, known free from x = 3 m to
    3 m before the right end, unknown beyond (cells of 0.1 m)."""
    occ = np.full((40, cols), -1, dtype=np.int8)
    occ[:, 30:cols - 29] = 0
    occ[:, :28] = 100
    return occ


def _leaving_goal_x(occ, pose, cfg, team_goals=None) -> float:
    """x of the goal a robot picks on `occ` at `pose` while it leaves a crowded region."""
    exp = Explorer(cfg)
    exp.set_map(occ, META)
    exp.leave.leaving = True
    if team_goals is not None:
        exp.set_team_goals(team_goals, 0.0)
    return exp.step(0.0, pose, no_scan()).status.goal[0]


def test_leaving_robot_keeps_off_its_team_mates_side_with_leave_own_side():
    # The right frontier opens onto 3 m of unknown, the left one onto 0.2 m before a wall:
    # by U_I alone the right wins even with the team mate's goal 0.95 m beyond it reducing
    # its gain; with leave_own_side the leaving robot keeps to frontiers nobody covers.
    occ = _wall_and_void(100)
    pose = np.array([5.05, 2.05, 0.0])
    goals = {}
    for own_side in (False, True):
        cfg = ExplorerConfig(strategy="percolator", coordination="utility_reduction",
                             leave_min_distance=0.0, search_range=0.0,
                             leave_own_side=own_side)
        goals[own_side] = _leaving_goal_x(occ, pose, cfg, np.array([[8.0, 2.0, 3.0]]))
    assert goals[False] > 6.5 and goals[True] < 3.5


def test_leave_score_gain_goes_for_the_best_void_utility_counts_the_way_there():
    # A frontier 0.5 m to the left opens onto 0.2 m before a wall, one 23 m to the right onto
    # 3 m of unknown: by U_I alone (section 4.1.2) a leaving robot drives to the far void;
    # with leave_score "utility" the 23 m of travel count (eq. 4.8) and it takes the near one.
    occ = _wall_and_void(300)
    pose = np.array([3.55, 2.05, 0.0])
    goals = {}
    for score in ("gain", "utility"):
        cfg = ExplorerConfig(strategy="percolator", leave_min_distance=0.0, search_range=0.0,
                             leave_score=score)
        goals[score] = _leaving_goal_x(occ, pose, cfg)
    assert goals["gain"] > 20.0 and goals["utility"] < 3.5
    with pytest.raises(ExplorerError, match="leave_score"):
        ExplorerConfig(leave_score="cost")


def test_path_partition_covers_frontiers_nearer_by_path_to_a_team_mate():
    from sar_explore.goal_selection import Candidates
    from sar_explore.path_cost import CostConfig, build_cost_grid

    occ = corridor_map()
    grid = build_cost_grid(occ, 0.1, CostConfig())
    # candidates at both ends; this robot's cost 2 m to each; its gain far higher on the
    # left, so the greedy assignment fixes this robot first, on the left
    rows, cols = np.array([20, 20]), np.array([31, 69])
    xy = np.stack(META.cell_to_world(rows, cols), axis=1)
    cand = Candidates(rows, cols, np.array([2.0, 2.0]), np.array([400.0, 100.0]), xy, None)
    mate = Teammate("r2", (6.55, 2.05), None, age=1.0)   # 0.4 m from the right end
    for share in (0.5, 0.0):
        exp = Explorer(ExplorerConfig(coordination="assignment", strategy="utility",
                                      partition_share=share))
        exp.set_team([mate], own_id="r1")
        cov = exp._assigned_coverage(occ, META, grid, cand)
        np.testing.assert_allclose(cov, [0.0, share])


def test_position_partition_gives_a_team_mate_the_frontiers_it_is_nearer_to_by_path():
    # Standing in the middle of the corridor this robot picks one end; a team mate in
    # contact standing near that end, with no goal announced yet, makes it take the other
    # end with partition_by "position" (the goal split has no site without a goal).
    pose = np.array([5.05, 2.05, 0.0])
    alone = Explorer(ExplorerConfig(strategy="utility", mate_wake_radius=0.0))
    alone.set_map(corridor_map(), META)
    gx = alone.step(0.0, pose, no_scan()).status.goal[0]
    mate = Teammate("r2", (gx - 0.5 * np.sign(gx - 5.05), 2.05), None, age=1.0)
    goals = {}
    for by in ("goal", "position"):
        exp = Explorer(ExplorerConfig(strategy="utility", mate_wake_radius=0.0,
                                      partition_by=by, partition_share=1.0, switch_margin=0.0))
        exp.set_map(corridor_map(), META)
        exp.set_team([mate], own_id="r1")
        goals[by] = exp.step(0.0, pose, no_scan()).status.goal[0]
    assert goals["goal"] == gx
    assert (goals["position"] - 5.05) * (gx - 5.05) < 0
    # a team mate out of contact is no site
    exp = Explorer(ExplorerConfig(strategy="utility", mate_wake_radius=0.0,
                                  partition_by="position", partition_share=1.0))
    exp.set_map(corridor_map(), META)
    exp.set_team([Teammate("r2", mate.position, None, age=60.0)], own_id="r1")
    assert exp.step(0.0, pose, no_scan()).status.goal[0] == gx
    with pytest.raises(ExplorerError, match="partition_by"):
        ExplorerConfig(partition_by="voronoi")


def test_crowded_regions_of_team_mates_reduce_the_gain_there():
    pose = np.array([5.05, 2.05, 0.0])
    alone = Explorer(ExplorerConfig(strategy="percolator"))
    alone.set_map(corridor_map(), META)
    gx = alone.step(0.0, pose, no_scan()).status.goal[0]
    exp = Explorer(ExplorerConfig(strategy="percolator", crowded_gain_factor=0.0))
    exp.set_map(corridor_map(), META)
    exp.set_team([], np.array([[gx, 2.0, 1.5]]), own_id="r1")
    assert (exp.step(0.0, pose, no_scan()).status.goal[0] - 5.05) * (gx - 5.05) < 0


def test_stands_down_while_a_team_mate_heads_for_a_victim():
    cfg = ExplorerConfig(strategy="utility", stand_down_timeout=20.0, team_goal_timeout=30.0)
    exp = Explorer(cfg)
    exp.set_map(corridor_map(), META)
    pose = np.array([5.05, 2.05, 0.0])
    assert exp.step(0.0, pose, no_scan()).status.state == EXPLORING
    exp.set_team_goals(np.array([[1.0, 2.0, 3.0]]), 1.0, np.array([True]))
    dec = exp.step(1.0, pose, no_scan())
    assert dec.status.state == STANDBY and dec.command.v == 0.0 and dec.status.goal is None
    assert exp.step(21.0, pose, no_scan()).status.state == STANDBY     # 20 s after the claim
    exp.set_team_goals(np.array([[1.0, 2.0, 3.0]]), 21.1, np.array([True]))
    assert exp.step(21.2, pose, no_scan()).status.state == EXPLORING   # stood down long enough
    # A plain team goal does not stop it; a claim ending resets the stand-down clock.
    exp.set_team_goals(np.array([[1.0, 2.0, 3.0]]), 22.0, np.array([False]))
    assert exp.step(22.0, pose, no_scan()).status.state == EXPLORING
    exp.set_team_goals(np.array([[1.0, 2.0, 3.0]]), 23.0, np.array([True]))
    assert exp.step(23.0, pose, no_scan()).status.state == STANDBY
    with pytest.raises(ExplorerError):
        exp.set_team_goals(np.array([[1.0, 2.0, 3.0]]), 24.0, np.array([True, False]))
    # Its own victim comes first; heading there it re-announces every team_goal_timeout / 3.
    exp.report_victim((6.0, 2.05), False)
    first = exp.step(24.0, pose, no_scan())
    assert first.status.state == TO_VICTIM and first.announce and first.victim_goal
    assert not exp.step(25.0, pose, no_scan()).announce
    assert exp.step(34.5, pose, no_scan()).announce


def test_nearest_frontier_vs_information_gain():
    occ = np.full((40, 100), -1, dtype=np.int8)
    occ[:, 40:91] = 0                 # frontier at x = 4.05 (1 m away) and x = 9.05 (4 m)
    occ[:, 0:38] = 100                # behind the near frontier: a wall, little to gain
    pose = np.array([5.05, 2.05, 0.0])
    near = Explorer(ExplorerConfig(strategy="nearest_frontier"))
    near.set_map(occ, META)
    assert near.step(0.0, pose, no_scan()).status.goal[0] == pytest.approx(4.05)
    gain_only = Explorer(ExplorerConfig(strategy="utility", search_range=0.0,
                                        weights=UtilityWeights(cost_weight=0.0)))
    gain_only.set_map(occ, META)
    assert gain_only.step(0.0, pose, no_scan()).status.goal[0] == pytest.approx(9.05)


def test_manhattan_cost_model_selectable():
    exp = Explorer(ExplorerConfig(strategy="nearest_frontier", cost_model="manhattan"))
    occ = np.full((40, 100), -1, dtype=np.int8)
    occ[:, 40:91] = 0
    exp.set_map(occ, META)
    assert exp.step(0.0, np.array([5.05, 2.05, 0.0]), no_scan()).status.goal[0] == \
        pytest.approx(4.05)


def test_percolator_leaves_crowded_region_by_gain_alone():
    occ = np.full((40, 120), -1, dtype=np.int8)
    occ[:, 20:111] = 0
    occ[0:12, 40:70] = 100            # crowded region on both sides of the recent path
    occ[28:40, 40:70] = 100
    occ[:, 10:20] = 100
    occ[:, 20:24] = -1                # near frontier (x = 2.45 m) with little behind it
    occ[:, 0:10] = -1
    cfg = ExplorerConfig(percolator=PercolatorConfig(window_s=2.0, sensing_range=1.0,
                                                     threshold=0.95),
                         weights=UtilityWeights(cost_weight=100.0), search_range=0.0)
    exp = Explorer(cfg)
    exp.set_map(occ, META)
    t = 0.0
    for k in range(21):                # drive 2 m along y = 2 through the clutter
        t = 0.1 * k
        dec = exp.step(t, np.array([4.0 + 0.1 * k, 2.05, 0.0]), no_scan())
    assert dec.status.state == LEAVING
    assert dec.status.p_find < 0.95
    # Leaving: goal chosen by information gain only: the open frontier far to the east.
    assert dec.status.goal[0] > 10.0
    plain = Explorer(ExplorerConfig(strategy="utility", weights=UtilityWeights(
        cost_weight=100.0)))
    plain.set_map(occ, META)
    assert plain.step(t, np.array([6.0, 2.05, 0.0]), no_scan()).status.goal[0] < 10.0


def test_victim_overrides_exploration_and_reached_stops():
    exp = Explorer()
    exp.set_map(corridor_map(), META)
    exp.step(0.0, np.array([5.05, 2.05, 0.0]), no_scan())
    exp.report_victim((6.0, 2.0), reached=False)
    dec = exp.step(0.1, np.array([5.05, 2.05, 0.0]), no_scan())
    assert dec.status.state == TO_VICTIM and dec.status.goal == pytest.approx((6.0, 2.0))
    exp.report_victim((6.0, 2.0), reached=True)
    dec = exp.step(0.2, np.array([5.5, 2.05, 0.0]), no_scan())
    assert dec.status.state == VICTIM_REACHED and dec.command.v == 0 and dec.command.w == 0


def test_victim_seen_through_a_slit_is_approached_round_the_wall():
    """A victim seen through a slit narrower than the robot, with the only way round through
    cells not mapped yet: the robot plans round (narrow grid, unknown at a cost) instead of
    heading straight at the slit, where the safety stop would hold it for good."""
    occ = np.zeros((60, 60), dtype=np.int8)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = 100
    occ[:, 30] = 100                     # a wall at x = 3 m ...
    occ[29:31, 30] = 0                   # ... with a 0.2 m slit at y = 3 m
    occ[48:59, 25:36] = -1               # its top end not mapped yet: the way round
    exp = Explorer()
    exp.set_map(occ, META)
    pose = np.array([1.5, 3.0, 0.0])
    exp.step(0.0, pose, no_scan())
    exp.report_victim((4.5, 3.0), reached=False)
    dec = exp.step(0.1, pose, no_scan())
    assert dec.status.state == TO_VICTIM
    assert not any("straight" in w for w in dec.status.warnings), dec.status.warnings
    assert dec.path[:, 1].max() > 4.5, dec.path          # round the top of the wall
    assert dec.path[-1] == pytest.approx((4.5, 3.0))


def test_a_stalled_victim_approach_is_set_aside_then_tried_again():
    """An approach that comes no nearer for victim_progress_timeout (here the robot is held
    where it is) gives the victim up for victim_retry_after: the robot explores, without
    the victim claim that makes team mates stand down, then approaches again."""
    cfg = ExplorerConfig(victim_progress_timeout=10.0, victim_retry_after=20.0)
    exp = Explorer(cfg)
    exp.set_map(corridor_map(), META)
    pose = np.array([5.05, 2.05, 0.0])
    exp.report_victim((6.5, 2.0), reached=False)
    states = {}
    for k in range(80):
        t = 0.5 * k
        dec = exp.step(t, pose, no_scan())
        states[t] = (dec.status.state, dec.victim_goal, dec.status.warnings)
    assert all(states[t][0] == TO_VICTIM and states[t][1] for t in (0.0, 5.0, 10.0))
    aside = [t for t in states if states[t][0] != TO_VICTIM]
    assert aside[0] == pytest.approx(10.5) and aside[-1] == pytest.approx(30.0), aside
    assert states[10.5][0] == EXPLORING and not states[10.5][1]
    assert any("no progress towards the victim" in w for w in states[10.5][2])
    assert states[30.5][0] == TO_VICTIM          # tried again, and set aside once more later
    assert exp.stats["victim_set_aside"] == 1
    off = Explorer(ExplorerConfig(victim_progress_timeout=0.0))
    off.set_map(corridor_map(), META)
    off.report_victim((6.5, 2.0), reached=False)
    assert all(off.step(0.5 * k, pose, no_scan()).status.state == TO_VICTIM for k in range(80))


def test_a_tried_again_approach_keeps_off_where_it_stalled():
    """Two doors to the victim: the approach stalled at the near one, so once set aside and
    tried again it goes through the other."""
    occ = np.zeros((60, 60), dtype=np.int8)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = 100
    occ[:, 30] = 100                     # a wall at x = 3 m with doors at y 1.0-1.8 m and
    occ[10:18, 30] = 0                   # 4.2-5.0 m
    occ[42:50, 30] = 0
    cfg = ExplorerConfig(victim_progress_timeout=5.0, victim_retry_after=5.0)
    exp = Explorer(cfg)
    exp.set_map(occ, META)
    exp.report_victim((4.5, 3.0), reached=False)
    stuck = np.array([2.5, 1.4, 0.0])    # held in front of the lower door
    def door(path):
        """Where the path crosses the wall (pruned: the segment over x = 3 m)."""
        i = int(np.flatnonzero(path[:, 0] >= 3.0)[0])
        (x0, y0), (x1, y1) = path[i - 1], path[i]
        return y0 + (y1 - y0) * (3.0 - x0) / (x1 - x0)

    for k in range(11):
        dec = exp.step(0.5 * k, stuck, no_scan())
        assert door(dec.path) < 1.8, dec.path            # through the lower door
    assert exp.step(5.5, stuck, no_scan()).status.state != TO_VICTIM
    assert exp.stats["victim_set_aside"] == 1
    pose = np.array([1.2, 2.5, 0.0])     # where it went while the victim was set aside
    for k in range(12, 24):
        dec = exp.step(0.5 * k, pose, no_scan())
    assert dec.status.state == TO_VICTIM
    assert door(dec.path) > 4.2, dec.path                # the upper door
    assert dec.path[-1] == pytest.approx((4.5, 3.0))
    # A path round stalled spots may be crept along, though planned on the decision map's
    # grid (measured to help, see _plan_round_stalls); an ordinary approach path may not.
    assert exp.follower.squeeze
    fresh = Explorer(cfg)
    fresh.set_map(occ, META)
    fresh.report_victim((4.5, 3.0), reached=False)
    fresh.step(0.0, pose, no_scan())
    assert not fresh.follower.squeeze


def test_no_frontier_means_explored_until_new_frontiers_appear():
    exp = Explorer()
    occ = np.zeros((40, 40), dtype=np.int8)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = 100
    exp.set_map(occ, META)
    dec = exp.step(0.0, np.array([2.0, 2.0, 0.0]), no_scan())
    assert dec.status.state == EXPLORED and dec.command.v == 0.0 and dec.command.w == 0.0
    assert dec.status.frontier_count == 0
    occ2 = np.full((40, 80), -1, dtype=np.int8)   # size changes: a larger map
    occ2[:, :40] = 0
    exp.set_map(occ2, META)
    assert exp.step(0.1, np.array([2.0, 2.0, 0.0]), no_scan()).status.state == EXPLORING


def test_bad_input_is_reported_not_raised():
    exp = Explorer()
    dec = exp.step(0.0, np.array([1.0, 1.0, 0.0]), None)
    assert dec.status.state == IDLE and "no map" in dec.status.warnings[0]
    with pytest.raises(ExplorerError):
        exp.set_map(np.zeros((0, 5), dtype=np.int8), META)
    with pytest.raises(ExplorerError):
        exp.set_map(np.zeros((3, 3), dtype=np.float64), META)
    with pytest.raises(ExplorerError):
        exp.report_victim((np.nan, 0.0), False)
    with pytest.raises(ExplorerError):
        exp.set_team_goals(np.array([[np.inf, 0.0, 1.0]]), 0.0)
    exp.set_map(np.full((20, 20), -1, dtype=np.int8), META)
    assert exp.step(0.1, np.array([1.0, 1.0, 0.0]), None).status.state == IDLE
    exp.set_map(corridor_map(), META)
    out = exp.step(0.2, np.array([50.0, 2.0, 0.0]), None)
    assert out.status.state == IDLE and "outside" in out.status.warnings[0]
    assert out.command.v == 0.0 and out.command.w == 0.0
    assert exp.step(0.3, np.array([np.nan, 2.0, 0.0]), None).status.state == IDLE
    # The good map is still in use after the rejected ones.
    assert exp.step(0.4, np.array([5.05, 2.05, 0.0]), no_scan()).status.state == EXPLORING
    with pytest.raises(ExplorerError):
        ExplorerConfig(strategy="random")
    with pytest.raises(ExplorerError):
        ExplorerConfig(cost_model="euclid")


def test_pose_inside_obstacle_does_not_crash():
    exp = Explorer()
    occ = corridor_map()
    occ[15:25, 45:55] = 100
    exp.set_map(occ, META)
    dec = exp.step(0.0, np.array([5.0, 2.0, 0.0]), no_scan())
    assert dec.status.state in ("recovering", EXPLORING)


def test_global_map_overlay_and_use():
    own = np.full((20, 20), -1, dtype=np.int8)
    own[5:15, 5:15] = 0
    glob = np.full((40, 100), -1, dtype=np.int8)
    glob[:, 30:71] = 0
    gmeta = GridMeta(0.1, 0.0, 0.0, 0.0, "r1/map")
    ometa = GridMeta(0.1, 0.5, 1.0, 0.0, "r1/map")   # own grid sits at cells (10, 5)
    fused = overlay_maps(glob, gmeta, own, ometa)
    assert fused is not None
    assert (fused[15:25, 10:20] == 0).all()          # own knowledge pasted over unknown
    assert fused[10, 5] == -1 and fused[0, 40] == 0  # own unknown never erases
    assert overlay_maps(glob, gmeta, own, GridMeta(0.05)) is None
    assert overlay_maps(glob, gmeta, own, GridMeta(0.1, 0.033, 0.0)) is None
    ometa = GridMeta(0.1, 4.0, 1.0, 0.0, "r1/map")
    exp = Explorer()
    exp.set_map(own, ometa)
    exp.set_global_map(glob, gmeta, 0.0)
    dec = exp.step(1.0, np.array([5.05, 2.05, 0.0]), no_scan())
    assert dec.status.using_global_map and dec.status.state == EXPLORING
    # A stale merged map is ignored.
    late = exp.step(1000.0, np.array([5.05, 2.05, 0.0]), no_scan())
    assert not late.status.using_global_map


def _pocket_map():
    """A closed room (x < 5 m) whose only exit, a 0.4 m gap in the wall at x = 5.0-5.2 m,
    is narrower than the inflated robot (2 x 0.25 m); beyond it a frontier at x = 7.95 m."""
    occ = np.zeros((40, 100), dtype=np.int8)
    occ[0, :] = occ[39, :] = 100
    occ[:, 0] = 100
    occ[:, 50:52] = 100
    occ[20:24, 50:52] = 0             # the gap: rows 20-23, y in [2.0, 2.4) m
    occ[:, 80:] = -1
    return occ


@pytest.mark.parametrize("trail", [True, False])
def test_own_trail_keeps_a_gap_the_inflation_closes_traversable(trail):
    exp = Explorer(ExplorerConfig(strategy="nearest_frontier", trail_traversable=trail,
                                  search_range=0.0))  # occupancy frontiers only
    exp.set_map(_pocket_map(), META)
    dec = None
    for k in range(41):               # the robot came in through the gap: x 7.0 -> 3.0 m
        dec = exp.step(0.1 * k, np.array([7.0 - 0.1 * k, 2.15, np.pi]), no_scan())
    if trail:
        assert dec.status.state == EXPLORING
        assert dec.status.goal[0] > 7.5
        assert dec.path[:, 0].max() > 5.5   # the path leads back out through the gap
    else:
        # Without the trail only the tight fallback (footprint half a cell smaller: the
        # mapped wall may be up to a cell thicker than the true one) finds the gap.
        assert dec.status.state == EXPLORING and dec.status.goal[0] > 7.5
        assert exp.memory.narrow_mode == TIGHT
    mask = exp.trail_mask(_pocket_map(), META)
    assert mask[21, 30:71].all() and mask.sum() == 41
    # diagnostics: 4 m driven and 4 s spent, split by state
    assert sum(exp.stats["distance_by_state"].values()) == pytest.approx(4.0)
    assert sum(exp.stats["time_by_state"].values()) == pytest.approx(4.0)
    assert exp.stats["goal_switches"] >= (1 if trail else 0)


def test_trail_mask_drawn_incrementally_equals_one_full_drawing():
    from sar_explore.goal_memory import Trail

    occ = np.zeros((60, 60), dtype=np.int8)
    trail = Trail()
    rng = np.random.default_rng(3)
    xy = np.array([1.0, 1.0])
    for k in range(300):
        xy = xy + (rng.normal(0.0, 0.04, 2) if k != 150 else np.array([2.0, 2.0]))  # a jump
        trail.record(np.array([*np.clip(xy, 0.1, 5.8), 0.0]), 1.0)
        if k % 7 == 0:
            trail.mask(occ, META)
    once = Trail()
    once.lines = [list(line) for line in trail.lines]
    assert len(trail.lines) == 2
    np.testing.assert_array_equal(trail.mask(occ, META), once.mask(occ, META))
    shifted = GridMeta(0.1, origin_x=-1.0, frame_id="r1/map")   # other grid: redrawn
    np.testing.assert_array_equal(trail.mask(np.zeros((60, 70), np.int8), shifted),
                                  once.mask(np.zeros((60, 70), np.int8), shifted))


def test_through_narrow_samples_the_pruned_segments():
    from sar_explore.goal_selection import through_narrow as _through_narrow
    from sar_explore.path_cost import CostGrid

    narrow = np.zeros((10, 10), dtype=bool)
    narrow[5, 5] = True
    grid = CostGrid(np.ones((10, 10), bool), np.ones((10, 10)), np.ones((10, 10)), 0.1, narrow)
    assert _through_narrow(grid, np.array([[5, 0], [5, 9]]))       # crosses (5, 5) between
    assert not _through_narrow(grid, np.array([[2, 0], [2, 9], [9, 9]]))
    assert not _through_narrow(CostGrid(grid.traversable, grid.factor, grid.obstacle_distance,
                                        0.1, None), np.array([[5, 0], [5, 9]]))


def _same_field(a, b):
    if a is None or b is None:
        return a is None and b is None
    (ga, fa), (gb, fb) = a, b
    return (np.array_equal(ga.traversable, gb.traversable) and
            np.array_equal(ga.factor, gb.factor) and
            np.array_equal(fa.cost, fb.cost) and
            np.array_equal(fa.predecessors, fb.predecessors) and fa.start == fb.start)


def test_kept_narrow_field_equals_the_recomputed_one():
    """The fallback field kept per level (`Explorer._narrow_field`) is returned only for the
    same map bytes, start cell and trail: on random maps with random changed windows, random
    moves and trail growth, every answer equals a fresh explorer's computation."""
    rng = np.random.default_rng(3)
    ex = Explorer(ExplorerConfig())
    occ = np.where(rng.random((60, 70)) < 0.08, 100, 0).astype(np.int8)
    occ[rng.random(occ.shape) < 0.2] = -1
    pose = np.array([3.0, 3.0, 0.0])
    hits = 0
    for _ in range(60):
        action = rng.integers(4)
        if action == 0:        # a changed window of the map
            r, c = rng.integers(0, 50), rng.integers(0, 60)
            occ = occ.copy()
            occ[r:r + rng.integers(1, 10), c:c + rng.integers(1, 10)] = rng.choice(
                np.array([-1, 0, 100], dtype=np.int8))
        elif action == 1:      # the robot moves (and its trail grows)
            pose = pose + np.array([*rng.normal(scale=0.3, size=2), 0.0])
            pose[:2] = np.clip(pose[:2], 0.2, 5.8)
            ex.trail.record(pose, 1.0)
        tight = bool(rng.integers(2))
        before = ex._narrow_cache.get(tight)
        got = ex._narrow_field(occ, META, pose, tight=tight)
        hits += before is not None and got is before[2]
        fresh = Explorer(ExplorerConfig())
        fresh.trail.lines = [list(line) for line in ex.trail.lines]
        assert _same_field(got, fresh._narrow_field(occ, META, pose, tight=tight))
    assert hits > 5   # the kept field was used


@pytest.mark.parametrize("radius", [0.0, 3.0])
def test_with_mate_wake_radius_a_robot_does_not_follow_a_team_mate_down_its_path(radius):
    """A team mate drove from the middle of the corridor towards the end this robot would
    choose alone and now has no goal: with the rule, the ground along its path is its, and
    this robot takes the other end; without it the same choice as alone."""
    pose = np.array([5.05, 2.05, 0.0])
    cfg = ExplorerConfig(strategy="utility", coordination="utility_reduction",
                         mate_wake_radius=radius)
    alone = Explorer(cfg)
    alone.set_map(corridor_map(), META)
    gx = alone.step(0.0, pose, no_scan()).status.goal[0]
    side = np.sign(gx - 5.05)
    exp = Explorer(cfg)
    exp.set_map(corridor_map(), META)
    for k in range(5):      # announced every 0.5 m, no goal (radius 0: no claim)
        x = 5.05 + side * 0.5 * k
        exp.set_team([Teammate("r2", (x, 2.05), (x, 2.05, 0.0), age=0.0)], own_id="r1")
    got = exp.step(0.0, pose, no_scan()).status.goal[0]
    if radius > 0:
        assert (got - 5.05) * side < 0
    else:
        assert got == gx


def test_a_target_already_chosen_is_kept_when_a_team_mates_wake_grows_past_it():
    """The wake covers the frontiers a robot would choose next, not the one it is heading
    for: a team mate that later drives by it does not make it switch."""
    pose = np.array([5.05, 2.05, 0.0])
    exp = Explorer(ExplorerConfig(strategy="utility", coordination="utility_reduction",
                                  mate_wake_radius=3.0))
    exp.set_map(corridor_map(), META)
    gx, gy = exp.step(0.0, pose, no_scan()).status.goal
    for k in range(5):
        x = gx + 0.5 * (k - 2)
        exp.set_team([Teammate("r2", (x, gy), (x, gy, 0.0), age=0.0)], own_id="r1")
    assert exp.step(exp.cfg.replan_period + 0.1, pose, no_scan()).status.goal[0] == gx


def pocket_corridor_map():
    """4 m x 20 m, known free x in [1, 19] m, unknown at both ends; above the middle a
    mapped block whose interior was never seen and, in front of it, a 2 x 11-cell unknown
    pocket between the block and two wall stubs, open to the corridor."""
    occ = np.full((40, 200), -1, dtype=np.int8)
    occ[:, 10:190] = 0
    occ[17:30, 90:111] = 100
    occ[18:29, 91:110] = -1
    occ[15:17, 94:107] = 100
    occ[15:17, 95:106] = -1
    return occ


@pytest.mark.parametrize("strategy", ["utility", "percolator"])
def test_with_pocket_gain_a_small_enclosed_pocket_does_not_outweigh_an_open_frontier(strategy):
    """Eq. 4.9's square R around the pocket's frontier also counts the block's interior, so
    the pocket 0.4 m away scores nearly a full R and wins over the open ends 9 m away; with
    pocket_gain it scores its 22 cells and the robot heads for an open end."""
    pose = np.array([10.05, 1.05, 0.0])
    goals = {}
    for pocket_gain in (False, True):
        exp = Explorer(ExplorerConfig(strategy=strategy, pocket_gain=pocket_gain,
                                      search_range=0.0))
        exp.set_map(pocket_corridor_map(), META)
        goals[pocket_gain] = exp.step(0.0, pose, no_scan()).status.goal
    assert abs(goals[False][0] - 10.05) < 1.0 and goals[False][1] > 1.3     # the pocket
    assert abs(goals[True][0] - 10.05) > 8.0                                 # an open end


def _blocked_ahead_scan(distance: float = 0.23):
    """A return straight ahead at `distance` (m): something the map does not show stops the
    robot in front of a gap (beams within 3 degrees of the heading)."""
    ranges = np.full(360, np.inf, dtype=np.float32)
    ranges[177:184] = distance
    return sanitize_scan(ranges, -np.pi, 2 * np.pi / 360, 0.05, 6.0)


def _two_door_map():
    """6 m x 6 m: a wall at x = 3 m with a narrow door at y 1.1-1.7 m and a wide one at
    4.2-5.0 m; from x = 3.6 m on unknown (the frontier)."""
    occ = np.zeros((60, 60), dtype=np.int8)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = 100
    occ[:, 30] = 100
    occ[11:17, 30] = 0
    occ[42:50, 30] = 0
    occ[1:-1, 36:-1] = -1
    return occ


def _door(path):
    """Where the path crosses x = 3 m."""
    i = int(np.flatnonzero(path[:, 0] >= 3.0)[0])
    (x0, y0), (x1, y1) = path[i - 1], path[i]
    return y0 + (y1 - y0) * (3.0 - x0) / (x1 - x0)


@pytest.mark.parametrize("memory", [120.0, 0.0])
def test_a_passage_the_robot_was_stopped_at_twice_is_kept_off(memory):
    """Held in front of the near door by something the map does not show, the robot
    recovers twice there; with blocked_passage_memory the next plan goes through the other
    door (and, the disc in sight of the robot, is not seeded beyond it), without it the
    plans keep going through the near door."""
    cfg = ExplorerConfig(strategy="nearest_frontier", blocked_passage_memory=memory,
                         search_range=0.0)
    exp = Explorer(cfg)
    exp.set_map(_two_door_map(), META)
    pose = np.array([2.7, 1.4, 0.0])
    dec = exp.step(0.0, pose, no_scan())
    assert _door(dec.path) < 1.7, dec.path
    recoveries = []
    for k in range(1, 200):
        t = 0.1 * k
        dec = exp.step(t, pose, _blocked_ahead_scan())
        if dec.status.follower_state == "recovering" and (
                not recoveries or recoveries[-1] != exp.follower.recoveries):
            recoveries.append(exp.follower.recoveries)
        if len(recoveries) == 2:
            break
    assert len(recoveries) == 2
    dec = exp.step(t + 0.1, pose, _blocked_ahead_scan())
    if memory:
        assert exp.stats["blocked_passages"] == 1
        spot = exp.blocked.spots[0]
        assert (spot.x, spot.y) == pytest.approx((3.0, 1.4), abs=0.02)
        assert _door(dec.path) > 4.2, dec.path
        # forgotten after blocked_passage_memory: the near door again
        dec = exp.step(t + memory + 1.0, pose, no_scan())
        assert not exp.blocked.active(t + memory + 1.0)
        assert _door(dec.path) < 1.7, dec.path
    else:
        assert exp.stats["blocked_passages"] == 0
        assert _door(dec.path) < 1.7, dec.path
