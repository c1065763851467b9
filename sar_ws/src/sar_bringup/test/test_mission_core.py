"""The core mission runner: deterministic, both communication modes deliver what they should,
bad input refused. Small worlds, few particles, short time limits (fast on 2 cores)."""

from __future__ import annotations

import contextlib
import io
import math

import pytest

pytest.importorskip("rclpy")  # message serialization (no graph, no rclpy.init)

from sar_bringup.mission.run_mission import generate_world_files  # noqa: E402
from sar_bringup.mission_core import CoreMission, CoreMissionError, run_core_mission  # noqa: E402

FAST = {"slam": {"particles": 3}}


def _world(tmp_path, robots: int, radio_range: float, seed: int = 2, size: float = 10.0):
    with contextlib.redirect_stdout(io.StringIO()):
        return generate_world_files(tmp_path / "world", density=0.4, seed=seed,
                                    n_robots=robots, size=size, radio_range=radio_range)


def test_same_seed_same_mission(tmp_path):
    cfg = {"robots": 1, "size": 8.0, "density": 0.4, "time_limit": 12.0, "particles": 3,
           "comm": "unlimited"}
    a = run_core_mission(cfg, 4)
    b = run_core_mission(cfg, 4)
    for key in ("state", "time_to_victim", "path_length_total", "steps", "coverage"):
        va, vb = a[key], b[key]
        assert va == vb or (isinstance(va, float) and math.isnan(va) and math.isnan(vb)), key
    assert a["steps"] >= 1 and 0.0 < a["coverage"] <= 1.0
    assert a["path_length_total"] > 0.0, "the robot never moved"
    assert a["path_length_r1"] == a["path_length_total"]
    assert (a["state"] == "success") == math.isfinite(a["path_to_victim_total"])


def test_radio_out_of_range_robot_never_reaches_the_ground(tmp_path):
    # Ground station at r1's start; a 0.5 m range leaves r2 unlinked for the whole run.
    path = _world(tmp_path, robots=2, radio_range=0.5)
    m = CoreMission(path, comm="radio", merge=True, seed=2, time_limit=8.0, overrides=FAST)
    res = m.run()
    assert res["state"] in ("timeout", "success")
    assert "r2" not in m.station.maps, "an unlinked robot's map reached the ground station"
    last = m.explore["r2"].inputs.decision
    assert not last.status.using_global_map, "an unlinked robot got a merged map"
    assert res["linked_time"][1] == 0.0
    assert res["linked_time"][0] > 0.0 and "r1" in m.station.maps


def test_unlimited_comm_gives_every_robot_the_joint_map(tmp_path):
    path = _world(tmp_path, robots=2, radio_range=0.5)
    m = CoreMission(path, comm="unlimited", merge=True, seed=2, time_limit=6.0,
                    overrides={**FAST, "merge": {"merge_period": 2.0}})
    res = m.run()
    assert res["joint_maps"] >= 2
    for rid in ("r1", "r2"):
        # a merged map in another frame would be dropped, not used
        assert m.explore[rid].inputs.decision.status.using_global_map, rid
        # The joint map knows at least as many cells as the robot's own.
        from sar_common.messages import msg_to_grid

        joint = msg_to_grid(m.station.published[f"/ground/{rid}/global_map"])[0]
        own = m.monitor.robots[rid].map[0]   # the robot's last map, as the monitor has it
        assert (joint >= 0).sum() >= (own >= 0).sum()
        # Team mates' frames are known: alignments hold the true relative start poses.
        assert set(m.explore[rid].inputs.alignments) >= {"r1", "r2"}
    # no keypoint merging: the alignments are the known start poses, exact
    assert res["merges_accepted"] == 0
    assert res["merge_translation_error"] == pytest.approx(0.0, abs=1e-9)


def test_bad_configuration_is_refused(tmp_path):
    path = _world(tmp_path, robots=1, radio_range=5.0)
    with pytest.raises(CoreMissionError, match="comm"):
        CoreMission(path, comm="telepathy")
    with pytest.raises(CoreMissionError, match="time_limit"):
        CoreMission(path, time_limit=-1.0)
    with pytest.raises(CoreMissionError, match="robot_ids"):
        CoreMission(path, robot_ids=["r7"])
    with pytest.raises(CoreMissionError, match="unknown mission config"):
        run_core_mission({"robots": 1, "colour": "red"}, 1)
    with pytest.raises(CoreMissionError):
        CoreMission(tmp_path / "missing.yaml")
