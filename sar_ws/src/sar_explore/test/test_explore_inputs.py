"""The explore node's input rules without ROS (`explore_inputs.ExploreInputs`): lockstep gating
by stamp, late relayed inputs, the pose waiting for its safety scan, victims into the map
frame, team goals through alignments."""

import math

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_common.validation import sanitize_scan
from sar_explore.explore_inputs import (
    ExploreInputs,
    FrameAlignment,
    GridInput,
    PoseInput,
    TeamGoalInput,
    VictimInput,
    gate_stamp,
)
from sar_explore.explorer import ExplorerConfig

META = GridMeta(0.1, frame_id="r1/map")


def corridor(rows=40, cols=100):
    occ = np.full((rows, cols), -1, dtype=np.int8)
    occ[:, 30:71] = 0
    return occ


def scan():
    return sanitize_scan(np.full(360, np.inf, dtype=np.float32), -math.pi, 2 * math.pi / 360,
                         0.05, 6.0)


def pose(t, x=5.05, y=2.05, yaw=0.0, frame="r1/map"):
    return PoseInput(int(round(t * 1e9)), t, frame, np.array([x, y, yaw]))


def inputs(**kw):
    args = dict(input_lag=1.0, local_input_lag=0.3, scan_lag=0.1, late_input_period=0.5)
    args.update(kw)
    return ExploreInputs(ExplorerConfig(), "r1", "r1/map", lockstep=True, **args)


def test_own_map_is_used_local_input_lag_after_its_stamp():
    ex = inputs(scan_lag=0.0)
    ex.on_map(GridInput(1.0, 1.0, corridor(), META))
    [step] = ex.on_pose(pose(1.2))
    assert step.decision.status.state == "idle" and ex.pending_inputs == 1
    [step] = ex.on_pose(pose(1.3))
    assert step.decision.status.state == "exploring" and ex.pending_inputs == 0
    assert step.stamp_ns == 1_300_000_000 and step.t == 1.3


def test_arrival_order_does_not_change_what_a_pose_uses():
    """Two inputs stamped alike give the same decisions whichever arrives first."""
    def run(order):
        ex = inputs(scan_lag=0.0, input_lag=0.3)
        items = {"map": lambda: ex.on_map(GridInput(0.0, 0.0, corridor(), META)),
                 "merged": lambda: ex.on_merged_map(GridInput(0.0, 0.0, corridor(60, 120),
                                                              META))}
        for k in order:
            items[k]()
        return [(s.v, s.w, s.decision.status.state) for t in (0.1, 0.2, 0.3, 0.4, 0.5)
                for s in ex.on_pose(pose(t))]

    assert run(["map", "merged"]) == run(["merged", "map"])


def test_pose_waits_for_its_safety_scan():
    ex = inputs()
    ex.on_map(GridInput(0.0, 0.0, corridor(), META))
    for k in (1, 2):
        assert ex.on_scan(0.1 * k, scan()) == []
    assert len(ex.on_pose(pose(0.3))) == 1                 # scan 0.2 is there: handled
    assert ex.scan_waits == 0 and not ex.pose_waiting
    assert ex.on_pose(pose(0.4)) == []                      # scan 0.3 not yet: waits
    assert ex.scan_waits == 1 and ex.pose_waiting
    assert ex.released_at == pytest.approx(0.3)
    [step] = ex.on_scan(0.3, scan())                        # ... and goes on with it
    assert step.t == pytest.approx(0.4) and not ex.pose_waiting
    assert ex.released_at == pytest.approx(0.4)
    assert ex.on_pose(pose(0.6)) == []                      # scans 0.4 and 0.5 missing
    steps = ex.on_pose(pose(0.7))                           # a newer pose releases the wait
    assert [s.t for s in steps] == pytest.approx([0.6, 0.7]) and not ex.pose_waiting


def test_late_relay_input_is_gated_by_its_hand_over_step():
    """A merged map stamped 93.1 s that the relay hands over when the link comes back at the
    graph of 114.5 s is used at the same pose whether it reaches the explorer just before
    (last released pose 114.4 s) or just after (114.5 s) that step's pose."""
    assert gate_stamp(93.1, 1, 93.0, 1.0, 0.3, 0.5) == (93.1, False)     # on time
    before = gate_stamp(93.1, 1, 114.4, 1.0, 0.3, 0.5)
    after = gate_stamp(93.1, 1, 114.5, 1.0, 0.3, 0.5)
    assert before == after and before[1] and before[0] == pytest.approx(114.5)
    assert gate_stamp(93.1, 0, 114.4, 1.0, 0.3, 0.5) == (93.1, True)     # own map: next pose
    assert gate_stamp(93.1, 3, 114.4, 1.0, 0.3, 0.0) == (114.4, True)    # no period given


def test_late_input_counted_and_used_after_its_hand_over():
    ex = inputs(scan_lag=0.0)
    for t in (0.1, 0.2, 0.3):
        ex.on_pose(pose(t))
    ex.on_merged_map(GridInput(0.0, 0.0, corridor(), META))   # due at 1.0: already late
    assert ex.late_inputs == 0
    ex.on_merged_map(GridInput(-1.0, -1.0, corridor(), META))
    assert ex.late_inputs == 1 and ex.pending_inputs == 2
    ex.on_pose(pose(1.0))
    assert ex.pending_inputs == 1        # the on-time one; the late one waits for 0.5 + 1.0
    ex.on_pose(pose(1.5))
    assert ex.pending_inputs == 0


def test_victim_is_placed_with_the_pose_of_its_step():
    ex = inputs(scan_lag=0.0, local_input_lag=0.0)
    ex.on_map(GridInput(0.0, 0.0, corridor(), META))
    ex.on_pose(pose(0.1, x=5.0, y=2.0, yaw=math.pi / 2))
    ex.on_victim(VictimInput(0.1, "v1", 1.0, 0.0, False))   # 1 m ahead at 90 deg: (5, 3)
    [step] = ex.on_pose(pose(0.2, x=5.0, y=2.0, yaw=0.0))
    assert step.decision.victim_goal
    assert step.team_goal is not None and step.team_goal.victim
    assert (step.team_goal.x, step.team_goal.y) == pytest.approx((5.0, 3.0), abs=0.11)


def test_non_finite_inputs_and_wrong_frame_are_dropped():
    warnings = []
    ex = ExploreInputs(ExplorerConfig(), "r1", "r1/map", lockstep=True, input_lag=0.0,
                       local_input_lag=0.0, scan_lag=0.0, warn=warnings.append)
    ex.on_victim(VictimInput(0.1, "v1", math.nan, 0.0, False))
    ex.on_team_goal(TeamGoalInput(0.1, 0.1, "r2", "r2/map", math.inf, 0.0, 3.0, False))
    assert ex.pending_inputs == 0
    assert ex.on_pose(pose(0.1, frame="r2/map")) == []
    ex.on_map(GridInput(0.1, 0.1, corridor(), META))
    ex.on_merged_map(GridInput(0.1, 0.1, corridor(), GridMeta(0.1, frame_id="r2/map")))
    [step] = ex.on_pose(pose(0.2))
    assert not step.decision.status.using_global_map
    assert len(warnings) == 4 and any("frame 'r2/map'" in w for w in warnings)


def test_team_goal_converted_with_alignments_and_expired():
    ex = ExploreInputs(ExplorerConfig(coordination="assignment"), "r1", "r1/map", lockstep=True,
                       input_lag=0.0, local_input_lag=0.3, scan_lag=0.0)
    ex.on_alignments(0.0, [FrameAlignment("r1", "r1/map", 0.0, 0.0, 0.0, True),
                           FrameAlignment("r2", "r2/map", 10.0, 0.0, math.pi / 2, True)])
    ex.on_team_goal(TeamGoalInput(0.0, 0.0, "r2", "r2/map", 1.0, 2.0, 3.0, True))
    ex.on_team_goal(TeamGoalInput(0.0, 0.0, "r1", "r1/map", 1.0, 2.0, 3.0, True))  # own
    assert ex.pending_inputs == 2
    ex.on_pose(pose(0.1))
    goals, victims = ex.team_goals_here()
    # r2's (1, 2) rotated by 90 deg -> (-2, 1), shifted by (10, 0) -> (8, 1) in r1/map.
    np.testing.assert_allclose(goals, [[8.0, 1.0, 3.0]], atol=1e-9)
    assert victims.tolist() == [True]
    t_old = 0.1 + ex.explorer.cfg.team_goal_timeout + 0.1
    ex.on_pose(pose(t_old))
    # past team_goal_timeout the goal no longer counts as a goal (nor its victim flag) ...
    assert ex.team_goals_here(t_old)[0].shape == (0, 3)
    assert not ex.explorer._team_victims.any()
    # ... but with coordination "assignment" the team mate is remembered, its claim weighted
    # by age, until claim_memory
    [mate] = ex.explorer._mates
    assert mate.robot_id == "r2" and mate.age == pytest.approx(t_old)
    assert mate.goal == pytest.approx((8.0, 1.0, 3.0))
    ex.on_pose(pose(ex.explorer.cfg.claim_memory + 0.1))
    assert ex.team_goals_here()[0].shape == (0, 3) and ex.explorer._mates == []


def test_utility_reduction_forgets_team_goals_after_their_timeout():
    ex = ExploreInputs(ExplorerConfig(coordination="utility_reduction"), "r1", "r1/map",
                       lockstep=True, input_lag=0.0, local_input_lag=0.0, scan_lag=0.0)
    ex.on_team_goal(TeamGoalInput(0.0, 0.0, "r2", "r1/map", 1.0, 2.0, 3.0, False))
    ex.on_pose(pose(0.1))
    assert ex.team_goals_here()[0].shape == (1, 3)
    ex.on_pose(pose(0.1 + ex.explorer.cfg.team_goal_timeout + 0.1))
    assert ex.team_goals_here()[0].shape == (0, 3) and ex.team == {}


def test_assignment_announces_position_and_crowded_region_periodically():
    cfg = ExplorerConfig(coordination="assignment")
    ex = ExploreInputs(cfg, "r1", "r1/map", lockstep=True, input_lag=0.0,
                       local_input_lag=0.0, scan_lag=0.0)
    ex.on_map(GridInput(0.0, 0.0, corridor(), META))
    ex.on_team_goal(TeamGoalInput(0.0, 0.0, "r2", "r1/map", 1.0, 2.0, 3.0, False, 0.5, 0.5,
                                  4.0, 4.0, 6.0))
    sent = [s.team_goal for k in range(60) for s in ex.on_pose(pose(0.1 * (k + 1)))
            if s.team_goal is not None]
    # the first goal at once, then at least every team_announce_period (2 s) over 6 s
    assert len(sent) >= 3
    assert all(math.isfinite(g.px) and math.isfinite(g.py) for g in sent)
    # the team mate's crowded region reached the explorer in this frame
    np.testing.assert_allclose(ex.explorer._mate_crowded, [[4.0, 4.0, 6.0]])
    [mate] = ex.explorer._mates
    assert mate.position == pytest.approx((0.5, 0.5))


def test_team_search_announces_periodically_under_utility_reduction():
    """Team mates count this robot's victim-sensor views from its announced positions, so
    with team_search the baseline coordination announces every team_announce_period too;
    without it only when the goal changes."""
    counts = {}
    for team_search in (False, True):
        ex = ExploreInputs(ExplorerConfig(team_search=team_search, mate_wake_radius=0.0),
                           "r1", "r1/map", lockstep=True, input_lag=0.0, local_input_lag=0.0,
                           scan_lag=0.0)
        ex.on_map(GridInput(0.0, 0.0, corridor(), META))
        sent = [s.team_goal for k in range(60) for s in ex.on_pose(pose(0.1 * (k + 1)))
                if s.team_goal is not None]
        assert all(math.isfinite(g.px) for g in sent)
        counts[team_search] = len(sent)
    assert counts[False] == 1 and counts[True] >= 3


def test_mate_wake_radius_announces_periodically_under_utility_reduction():
    """Team mates know where this robot drove from its announced positions."""
    counts = {}
    for radius in (0.0, 3.0):
        ex = ExploreInputs(ExplorerConfig(mate_wake_radius=radius), "r1", "r1/map",
                           lockstep=True, input_lag=0.0, local_input_lag=0.0, scan_lag=0.0)
        ex.on_map(GridInput(0.0, 0.0, corridor(), META))
        counts[radius] = sum(s.team_goal is not None for k in range(60)
                             for s in ex.on_pose(pose(0.1 * (k + 1))))
    assert counts[0.0] == 1 and counts[3.0] >= 3


def test_free_running_applies_inputs_on_arrival():
    ex = ExploreInputs(ExplorerConfig(), "r1", "r1/map", lockstep=False)
    ex.on_map(GridInput(5.0, 5.0, corridor(), META))
    assert ex.pending_inputs == 0
    [step] = ex.on_pose(pose(0.1))
    assert step.decision.status.state == "exploring"


def test_a_map_delivered_again_changes_nothing():
    """Transient-local state handed over twice must not force an extra re-plan."""
    def run(repeat):
        ex = inputs(scan_lag=0.0, local_input_lag=0.0)
        first = GridInput(0.1, 0.1, corridor(), META)
        ex.on_map(first)
        out = []
        for k in range(2, 40):
            if repeat and k == 12:
                ex.on_map(first)
            out += [(s.v, s.w) for s in ex.on_pose(pose(0.1 * k, x=3.2 + 0.02 * k))]
        return out, ex.stale_maps

    plain, _ = run(False)
    repeated, stale = run(True)
    assert stale == 1 and repeated == plain


def test_status_is_due_on_a_change_and_at_least_every_status_period():
    """explore/status repeats nothing within `status_period` but the distance travelled;
    every change of what it says goes out at its step."""
    ex = inputs(scan_lag=0.0, local_input_lag=0.3, status_period=1.0)
    ex.on_map(GridInput(0.5, 0.5, corridor(), META))   # idle, then exploring from t=0.8
    steps = [s for k in range(1, 31) for s in ex.on_pose(pose(0.1 * k, x=5.05 + 0.001 * k))]
    assert {s.decision.status.state for s in steps} == {"idle", "exploring"}
    assert steps[0].status_due                                    # the first one
    said, last = None, None
    for s in steps:
        st = s.decision.status
        key = (st.state, st.p_find if not math.isnan(st.p_find) else None, st.goal,
               st.frontier_count, st.utility if not math.isnan(st.utility) else None)
        if key != said:
            assert s.status_due, f"a changed status was held back at t={s.t:.1f}"
        if s.status_due:
            assert last is None or key != said or s.t - last >= 1.0 - 1e-9
            said, last = key, s.t
    assert sum(s.status_due for s in steps) < len(steps)         # repeats were held back
    every = inputs(scan_lag=0.0, local_input_lag=0.0, status_period=0.0)
    assert all(s.status_due for k in range(1, 11) for s in every.on_pose(pose(0.1 * k)))
