"""explore_messages: what the explore node publishes, against the message objects."""

import numpy as np


def _expected_markers(dec, stamp_ns, frame):
    """The frontier markers as message objects, field by field (the oracle for the CDR)."""
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray

    def points(xy):
        return [Point(x=float(x), y=float(y), z=0.0) for x, y in np.reshape(xy, (-1, 2))]

    arr = MarkerArray()
    arr.markers.append(Marker(action=Marker.DELETEALL))
    pts = Marker(ns="frontiers", id=0, type=Marker.POINTS, action=Marker.ADD)
    pts.header.stamp.sec, pts.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    pts.header.frame_id = frame
    pts.scale.x = pts.scale.y = 0.08
    pts.color.r, pts.color.g, pts.color.b, pts.color.a = 0.1, 0.4, 1.0, 1.0
    pts.points = [p for g in dec.frontiers for p in points(g)]
    arr.markers.append(pts)
    if dec.status.goal is not None:
        g = Marker(header=pts.header, ns="goal", id=1, type=Marker.SPHERE, action=Marker.ADD)
        g.pose.position.x, g.pose.position.y = map(float, dec.status.goal)
        g.scale.x = g.scale.y = g.scale.z = 0.3
        g.color.r, g.color.a = 1.0, 1.0
        arr.markers.append(g)
    if len(dec.path):
        path = Marker(header=pts.header, ns="path", id=2, type=Marker.LINE_STRIP,
                      action=Marker.ADD)
        path.scale.x = 0.04
        path.color.g, path.color.a = 0.8, 1.0
        path.points = points(dec.path)
        arr.markers.append(path)
    return arr


def test_frontier_markers_are_the_message_objects_serialized():
    """With and without a goal, path and frontier groups (of one and several cells)."""
    from types import SimpleNamespace

    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray

    from sar_explore.explore_messages import markers_msg

    rng = np.random.default_rng(3)
    for k in range(12):
        groups = [rng.normal(0, 5, (int(rng.integers(1, 30)), 2)) for _ in range(k % 4)]
        goal = None if k % 3 == 0 else tuple(rng.normal(0, 5, 2))
        path = rng.normal(0, 5, (int(rng.integers(0, 3)) * 7, 2))
        dec = SimpleNamespace(frontiers=groups, path=path, status=SimpleNamespace(goal=goal))
        stamp_ns = int(rng.integers(0, 10**12))
        want = _expected_markers(dec, stamp_ns, "r1/map")
        got = markers_msg(dec, stamp_ns, "r1/map")
        assert len(got) == len(serialize_message(want))   # its padding is uninitialised
        assert deserialize_message(got, MarkerArray) == deserialize_message(
            serialize_message(want), MarkerArray)   # float32 colours rounded alike


def test_unreadable_scan_and_pose_bytes_are_dropped_with_a_warning():
    """Bytes that are no LaserScan / pose have no stamp: warned about, no step, the clock
    stays."""
    from sar_explore.explore_inputs import ExploreInputs
    from sar_explore.explore_messages import ExplorePort
    from sar_explore.explorer import ExplorerConfig

    warnings: list[str] = []
    port = ExplorePort(ExploreInputs(ExplorerConfig(), "r1", "r1/map", lockstep=True,
                                     warn=warnings.append))
    assert port.on_scan(b"\x00\x01\x00\x00" + b"\xff" * 9) == []
    assert port.on_pose(b"\x00\x01\x00\x00" + b"\xff" * 9) == []
    assert port.latest_t == 0.0 and "unreadable LaserScan" in warnings[0]
    assert "unreadable PoseWithCovarianceStamped" in warnings[1]


def test_status_carries_the_late_inputs_and_stale_maps_counts():
    """explore/status reports the lockstep inputs that came too late (the run may not repeat)
    and the maps ignored as repeats, and goes out when either count changes."""
    from sar_common.grid import GridMeta
    from sar_explore.explore_inputs import ExploreInputs, GridInput, PoseInput
    from sar_explore.explore_messages import ExplorePort
    from sar_explore.explorer import ExplorerConfig

    ex = ExploreInputs(ExplorerConfig(), "r1", "r1/map", lockstep=True, scan_lag=0.0,
                       status_period=100.0)
    port = ExplorePort(ex)
    occ = np.full((40, 100), -1, np.int8)
    occ[:, 30:71] = 0
    meta = GridMeta(0.1, frame_id="r1/map")

    def status_at(t):
        [step] = ex.on_pose(PoseInput(int(round(t * 1e9)), t, "r1/map",
                                      np.array([5.05, 2.05, 0.0])))
        out = dict(port.outputs(step))
        return out.get("explore/status")

    first = status_at(0.1)
    assert first.late_inputs == 0 and first.stale_maps == 0
    assert status_at(0.2) is None                       # nothing changed: not repeated
    ex.on_merged_map(GridInput(-1.0, -1.0, occ, meta))  # due at 0.0, the pose of 0.2 is past
    late = status_at(0.3)
    assert late is not None and late.late_inputs == 1 and late.late_local_inputs == 0
    assert status_at(0.4) is None
    ex.on_map(GridInput(0.05, 0.05, occ, meta))         # own map, due at 0.35: late too
    assert ex.late_local_inputs == 1
    ex.on_map(GridInput(0.05, 0.05, occ, meta))         # the same map again: a repeat
    local = status_at(0.5)                               # both used here, the repeat ignored
    assert (local.late_inputs, local.late_local_inputs, local.stale_maps) == (3, 2, 1)
