"""The mission monitor's rules (sar_bringup.mission.monitor), without ROS."""

import math

import numpy as np
import pytest

from sar_bringup.mission.monitor import (
    ABORTED,
    RUNNING,
    SUCCESS,
    TIMEOUT,
    Alignment,
    MissionMonitor,
)
from sar_common.grid import GridMeta

NS = 1_000_000_000


def _drive(mon: MissionMonitor, rid: str, t: float, x: float) -> None:
    mon.on_ground_truth(rid, t, round(t * NS), np.array([x, 0.0, 0.0]))


def test_first_reached_detection_ends_as_success_and_its_step_counts():
    mon = MissionMonitor(["r1", "r2"], "r1", time_limit=10.0)
    for k in range(1, 4):
        t = 0.1 * k
        mon.on_clock(t)
        _drive(mon, "r1", t, 0.1 * k)
        _drive(mon, "r2", t, 0.0)
    assert not mon.on_victim("r2", "v1", False, 0.3)      # seen, not reached
    assert mon.on_victim("r1", "v1", True, 0.3)
    assert not mon.on_victim("r2", "v1", True, 0.3)       # the mission has ended already
    assert (mon.state, mon.reached_by, mon.reached_time) == (SUCCESS, "r1", 0.3)
    assert mon.end_step_missing() == ["r1", "r2"]         # their end-step truth came before
    _drive(mon, "r1", 0.4, 5.0)                           # the simulator steps on: not counted
    _drive(mon, "r2", 0.4, 5.0)
    assert mon.end_step_missing() == []
    rep = mon.report()
    assert rep["robots"]["r1"]["path_length_m"] == pytest.approx(0.2)
    assert rep["robots"]["r2"]["path_length_m"] == 0.0
    assert rep["sim_time_s"] == 0.3 and rep["time_to_victim_s"] == 0.3
    assert mon.status().victims_found == ["v1"]


def test_time_limit_tick_ends_as_timeout_before_that_steps_data():
    mon = MissionMonitor(["r1"], "r1", time_limit=0.2)
    assert not mon.on_clock(0.1).ended
    _drive(mon, "r1", 0.1, 0.0)
    assert mon.on_clock(0.2).ended and mon.state == TIMEOUT
    _drive(mon, "r1", 0.2, 1.0)                           # the end step's data: not counted
    assert mon.report()["robots"]["r1"]["path_length_m"] == 0.0
    assert mon.end_step_missing() == []
    assert not mon.on_clock(0.3).ended                    # ends once


def test_linked_time_coverage_and_merge_errors():
    mon = MissionMonitor(["r1", "r2"], "r1", time_limit=10.0)
    meta = GridMeta(1.0)
    world = np.zeros((4, 4), np.int8)
    mon.on_world(world, meta)
    mon.on_ground_truth("r1", 0.1, NS // 10, np.array([0.5, 0.5, 0.0]))
    mon.on_ground_truth("r2", 0.1, NS // 10, np.array([2.5, 0.5, 0.0]))
    for t, linked in ((1.0, ["r1"]), (2.0, ["r1", "r2"]), (3.0, []), (3.0, ["r1"])):
        mon.on_radio(t, linked)
    assert mon.robots["r1"].linked_time == 1.0            # 1-2 s; a repeated stamp adds 0
    assert mon.robots["r2"].linked_time == 1.0
    seen = np.full((2, 2), -1, np.int8)
    seen[0, :] = 0
    mon.on_map("r1", 0.1, seen, meta)                     # cells (0,0),(0,1) of the world
    mon.on_map("r2", 0.1, seen, GridMeta(1.0, origin_x=-2.0))   # (0,0),(0,1) again
    mon.update_coverage()
    assert mon.cov.coverage == pytest.approx(2 / 16) and mon.cov.redundant == 1.0
    mon.on_alignments(1, 0, [Alignment("r2", 2.0, 0.1, 0.0, "sift", 0.9)])
    err = mon.merge_errors()["r2"]
    assert err["translation_error_m"] == pytest.approx(0.1) and err["method"] == "sift"
    assert mon.mean_merge_errors() == pytest.approx((0.1, 0.0))
    assert all(math.isnan(v) for v in MissionMonitor(["r1"], "r1", 1.0).mean_merge_errors())



def test_report_gives_the_search_sweep_of_the_true_paths():
    """search_coverage / search_redundant: the victim sensor's sweep (search_range) along
    each robot's sampled true path, on the true world."""
    mon = MissionMonitor(["r1", "r2"], "r1", time_limit=10.0, search_range=1.0)
    meta = GridMeta(0.1)
    mon.on_world(np.zeros((40, 40), np.int8), meta)
    for k in range(11):
        t = 0.5 * k
        mon.on_ground_truth("r1", t, int(t * NS), np.array([1.0 + 0.1 * k, 1.0, 0.0]))
        mon.on_ground_truth("r2", t, int(t * NS), np.array([3.0, 3.0, 0.0]))
    rep = mon.report()
    assert 0.0 < rep["search_coverage"] < 1.0
    assert rep["search_redundant"] == 0.0               # 1 m discs 2 m apart at the closest
    both = MissionMonitor(["r1", "r2"], "r1", time_limit=10.0, search_range=1.0)
    both.on_world(np.zeros((40, 40), np.int8), meta)
    for rid in ("r1", "r2"):
        both.on_ground_truth(rid, 0.0, 0, np.array([2.0, 2.0, 0.0]))
    assert both.report()["search_redundant"] == pytest.approx(1.0)

def test_report_of_a_mission_that_never_started():
    mon = MissionMonitor(["r1"], "r1", time_limit=5.0)
    assert mon.state == RUNNING
    mon.state = ABORTED
    rep = mon.report()
    assert rep["state"] == ABORTED and math.isnan(rep["robots"]["r1"]["ate_rmse_m"])
    assert rep["robots"]["r1"]["explorer_state"] == "" and math.isnan(
        rep["robots"]["r1"]["p_find"])


def test_report_counts_each_explorers_late_inputs():
    mon = MissionMonitor(["r1", "r2"], "r1", time_limit=5.0)
    mon.on_explorer_status("r1", "exploring", 0.5, leave_events=1, late_inputs=2,
                           late_local_inputs=1, stale_maps=3)
    mon.on_explorer_status("r2", "exploring", 0.5)
    rep = mon.report()
    assert rep["late_inputs"] == 2 and rep["late_local_inputs"] == 1
    assert rep["leave_events"] == 1
    assert rep["robots"]["r1"]["late_inputs"] == 2 and rep["robots"]["r1"]["stale_maps"] == 3
    assert rep["robots"]["r2"]["late_inputs"] == 0
