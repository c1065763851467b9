"""Mission traces of the results scripts of this folder: stepping an in-process mission
(`sar_bringup.mission_core.CoreMission`) second by second, its poses in the world frame, its
ground-truth paths. Reading a trace back: `trace_files`.

Scripts one folder down import it after ``sys.path.insert(0, <this folder>)``."""

from collections.abc import Iterator

import numpy as np

from sar_common.motion import compose

# the result keys a trace keeps
RESULT_KEYS = ("success", "time_to_victim", "reached_by", "path_length_total",
               "path_length_per_robot", "redundant_coverage", "leave_events", "sim_time")


def start_poses(m) -> dict[str, np.ndarray]:
    """Each robot's start pose (x, y, yaw) in the world frame: its odometry frame's origin."""
    return {r: np.array([m.scenario.robot(r).x, m.scenario.robot(r).y,
                         m.scenario.robot(r).yaw]) for r in m.robot_ids}


def to_world(start: np.ndarray, xy) -> list[float]:
    """A point of a robot's frame (it started at ``start``) in the world frame, to 1 cm."""
    p = compose(start, np.array([xy[0], xy[1], 0.0]))
    return [round(float(p[0]), 2), round(float(p[1]), 2)]


def each_second(m) -> Iterator[float]:
    """Step the mission to its end, yielding its time (to 0.1 s) once per simulated second."""
    last = -1.0
    while m.step() == "running":
        if m.t - last >= 1.0:
            last = m.t
            yield round(m.t, 1)


def ground_paths(m) -> dict[str, list[list[float]]]:
    """Each robot's ground-truth path, to 1 cm."""
    return {r: [[round(float(p[0]), 2), round(float(p[1]), 2)]
                for p in m.monitor.robots[r].trajectory] for r in m.robot_ids}
