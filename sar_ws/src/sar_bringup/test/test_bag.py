"""sar_common.bag: rosbag2-compatible MCAP written here, read back by mcap-ros2-support and rosbags;
truncated and corrupt files give their readable prefix."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2.reader import read_ros2_messages
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import LaserScan

from sar_common.bag import (
    BagError,
    BagReader,
    BagWriter,
    QosOffer,
    message_definition,
    normalize_type,
    qos_from_yaml,
    qos_to_yaml,
    type_hash,
)
from sar_common.grid import GridMeta
from sar_common.messages import grid_to_msg, sec_to_time, yaw_to_quaternion
from sar_interfaces.msg import RadioGraph, RadioLink, TeamGoal

MAP_OFFER = QosOffer(depth=1, durability="transient_local")
SCAN_OFFER = QosOffer(depth=10, reliability="best_effort")


def scan(i: int) -> LaserScan:
    m = LaserScan()
    m.header.stamp = sec_to_time(0.1 * i)
    m.header.frame_id = "r1/laser"
    m.angle_min, m.angle_increment = -math.pi, 2 * math.pi / 360
    m.angle_max = m.angle_min + 359 * m.angle_increment
    m.range_min, m.range_max = 0.05, 6.0
    r = (1.0 + np.arange(360) % 50 * 0.1 + i * 0.001).astype(np.float32)
    r[::7] = np.inf     # REP 117: no return
    m.ranges = r.tolist()
    return m


def odom(i: int) -> Odometry:
    m = Odometry()
    m.header.stamp = sec_to_time(0.1 * i)
    m.header.frame_id, m.child_frame_id = "r1/odom", "r1/base_link"
    m.pose.pose.position.x, m.pose.pose.position.y = 0.01 * i, -0.02 * i
    m.pose.pose.orientation = yaw_to_quaternion(0.05 * i)
    m.pose.covariance = [float(k) for k in range(36)]
    m.twist.twist.linear.x = 0.5
    return m


def grid(i: int) -> OccupancyGrid:
    rng = np.random.default_rng(i)
    occ = rng.choice(np.array([-1, 0, 100, 37], dtype=np.int8), size=(250, 250))
    return grid_to_msg(occ, GridMeta(0.1, -12.5, -12.5, 0.0, "r1/map"), sec_to_time(0.1 * i))


def team_goal(i: int) -> TeamGoal:
    m = TeamGoal(robot_id="r2", radius=1.5)
    m.header.frame_id = "r2/map"
    m.header.stamp = sec_to_time(0.1 * i)
    m.goal.x, m.goal.y = float(i), 2.0
    return m


def radio(i: int) -> RadioGraph:
    m = RadioGraph(nodes=["ground", "r1", "r2"], reachable_ground=["r1"], multi_hop=True)
    m.header.frame_id = "world"
    m.links = [RadioLink(a="ground", b="r1", distance=3.5, quality=0.75, attenuation_db=5.0)]
    return m


TOPICS = {  # topic -> (type, message factory, QoS offer)
    "/r1/scan": ("sensor_msgs/msg/LaserScan", scan, SCAN_OFFER),
    "/r1/odom": ("nav_msgs/msg/Odometry", odom, QosOffer()),
    "/r1/map": ("nav_msgs/msg/OccupancyGrid", grid, MAP_OFFER),
    "/r2/team_goal": ("sar_interfaces/TeamGoal", team_goal, QosOffer()),
    "/sim/radio": ("sar_interfaces/msg/RadioGraph", radio, QosOffer()),
}


def write_bag(path, n=6, chunk_size=64 * 1024, compression="none"):
    """Writes n rounds of every topic; returns [(topic, msg, log_ns, pub_ns)] in order."""
    written = []
    with BagWriter(path, chunk_size=chunk_size, compression=compression) as bag:
        for topic, (typ, _, offer) in TOPICS.items():
            bag.add_topic(topic, typ, [offer])
        for i in range(n):
            for topic, (_, make, _) in TOPICS.items():
                data = serialize_message(make(i))
                # the reference is the message as CDR carries it (float32 fields rounded)
                msg = deserialize_message(data, type(make(i)))
                log_ns, pub_ns = 1_000_000_000 + i * 100_000_000, 999_000_000 + i * 100_000_000
                bag.write(topic, data, log_ns, pub_ns)
                written.append((topic, msg, log_ns, pub_ns))
    return written


def fields_equal(ours, theirs, path="") -> None:
    """Compare an rclpy message field by field with another library's decoded object."""
    for name in ours.get_fields_and_field_types():
        a, b = getattr(ours, name), getattr(theirs, name)
        if hasattr(a, "get_fields_and_field_types"):
            fields_equal(a, b, f"{path}.{name}")
        elif isinstance(a, (list, tuple)) and a and hasattr(a[0], "get_fields_and_field_types"):
            assert len(a) == len(b), f"{path}.{name}"
            for x, y in zip(a, b, strict=True):
                fields_equal(x, y, f"{path}.{name}[]")
        elif isinstance(a, (str, bool, int, float)):
            assert a == b or (isinstance(a, float) and math.isclose(a, b, rel_tol=1e-6)), \
                f"{path}.{name}: {a!r} != {b!r}"
        else:   # numeric arrays
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=f"{path}.{name}")


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_roundtrip_with_our_reader_mcap_ros2_and_rosbags(tmp_path, compression):
    path = tmp_path / "bag.mcap"
    written = write_bag(path, compression=compression)

    # 1. our reader, decoded with rclpy
    reader = BagReader(path)
    got = reader.read_all()
    assert reader.status.complete and reader.status.reason is None
    assert reader.status.offset <= reader.file_size
    assert [(m.topic, m.log_time) for m in got] == [(t, lt) for t, _, lt, _ in written]
    for m, (topic, msg, _, _) in zip(got, written, strict=True):
        assert deserialize_message(m.data, type(msg)) == msg
        assert m.type == normalize_type(TOPICS[topic][0])
    assert reader.profile == "ros2"
    meta = reader.metadata
    assert meta["version"] == 9 and meta["message_count"] == len(written)
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert counts == {t: 6 for t in TOPICS}
    assert reader.topics["/r1/map"].qos == [MAP_OFFER]
    assert reader.topics["/r1/scan"].qos == [SCAN_OFFER]
    # a subset of topics
    assert {m.topic for m in BagReader(path).messages(["/r1/odom"])} == {"/r1/odom"}

    # 2. mcap-ros2-support decodes from the schemas in the file
    theirs = list(read_ros2_messages(str(path), log_time_order=False))
    assert len(theirs) == len(written)
    for m, (topic, msg, log_ns, pub_ns) in zip(theirs, written, strict=True):
        assert m.channel.topic == topic and m.channel.message_encoding == "cdr"
        assert m.schema.encoding == "ros2msg"
        assert m.schema.name == normalize_type(TOPICS[topic][0])
        assert (m.log_time_ns, m.publish_time_ns) == (log_ns, pub_ns)
        assert set(m.channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert m.channel.metadata["topic_type_hash"].startswith("RIHS01_")
        fields_equal(msg, m.ros_msg)

    # 3. rosbags, with a type store built only from the bag's own schemas; AnyReader also
    #    checks our topic_type_hash against the RIHS01 it computes from those schemas
    with AnyReader([path]) as rb:
        conns = {c.topic: c for c in rb.connections}
        assert set(conns) == set(TOPICS)
        assert conns["/r1/map"].ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
        rows = list(rb.messages())
        assert len(rows) == len(written)
        for (conn, ts, raw), (topic, msg, log_ns, _) in zip(rows, written, strict=True):
            assert conn.topic == topic and ts == log_ns
            fields_equal(msg, rb.deserialize(raw, conn.msgtype))

    # 4. the summary a seeking reader uses is there too
    with open(path, "rb") as f:
        seeking = make_reader(f, validate_crcs=True)
        summary = seeking.get_summary()
        assert sum(1 for _ in seeking.iter_messages()) == len(written)   # CRCs check out
    assert summary.statistics.message_count == len(written)
    assert summary.statistics.chunk_count >= 2


def test_schema_text_and_type_hash_follow_rosbag2():
    text = message_definition("sar_interfaces/RadioGraph")
    assert normalize_type("sar_interfaces/RadioGraph") == "sar_interfaces/msg/RadioGraph"
    parts = text.split("\n" + "=" * 80 + "\n")
    assert [p.splitlines()[0] for p in parts[1:]] == [
        "MSG: sar_interfaces/RadioLink", "MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert parts[0].rstrip("\n").endswith("bool multi_hop                  "
                                          "# whether relaying through other robots is enabled")
    # each dependency once, even when reached twice (Odometry: Header via several paths)
    odom_text = message_definition("nav_msgs/msg/Odometry")
    assert odom_text.count("MSG: std_msgs/Header") == 1
    assert odom_text.count("MSG: geometry_msgs/Point\n") == 1
    assert type_hash("sensor_msgs/msg/LaserScan") == (
        "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828")
    assert type_hash("sar_interfaces/msg/TeamGoal").startswith("RIHS01_")
    with pytest.raises(BagError, match="nosuch_msgs"):
        message_definition("nosuch_msgs/msg/Thing")
    with pytest.raises(BagError, match="not a message type"):
        normalize_type("LaserScan")


def test_qos_yaml_roundtrip_and_rosbag2_integers():
    offers = [MAP_OFFER, SCAN_OFFER]
    text = qos_to_yaml(offers)
    assert "transient_local" in text and "sec: 9223372036" in text
    assert qos_from_yaml(text) == offers
    # version 8 bags store policies as integers
    old = yaml.safe_dump([{"history": 1, "depth": 5, "reliability": 2, "durability": 1,
                           "deadline": {"sec": 0, "nsec": 0}, "lifespan": {"sec": 0, "nsec": 0},
                           "liveliness": 1, "liveliness_lease_duration": {"sec": 0, "nsec": 0},
                           "avoid_ros_namespace_conventions": False}])
    (o,) = qos_from_yaml(old)
    assert (o.history, o.depth, o.reliability, o.durability) == (
        "keep_last", 5, "best_effort", "transient_local")
    assert qos_from_yaml("") == [] and qos_from_yaml(": [bad") == []


def chunk_ends(path) -> list[tuple[int, int]]:
    """(end offset, messages) of every chunk, found by an independent walk with mcap's reader."""
    out = []
    with open(path, "rb") as f:
        for rec in StreamReader(f, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                n = sum(1 for r in breakup_chunk(rec) if type(r).__name__ == "Message")
                out.append((f.tell(), n))
    return out


@pytest.mark.parametrize("fraction", [0.3, 0.55, 0.8])
def test_truncated_file_yields_the_complete_chunks(tmp_path, fraction):
    path = tmp_path / "bag.mcap"
    written = write_bag(path, n=12, chunk_size=32 * 1024)
    data = path.read_bytes()
    cut = int(len(data) * fraction)
    short = tmp_path / "short.mcap"
    short.write_bytes(data[:cut])
    expect = sum(n for end, n in chunk_ends(path) if end <= cut)
    assert 0 < expect < len(written)

    reader = BagReader(short)
    got = reader.read_all()
    assert len(got) == expect
    for m, (topic, msg, _, _) in zip(got, written[:expect], strict=True):
        assert m.topic == topic and deserialize_message(m.data, type(msg)) == msg
    st = reader.status
    assert not st.complete and st.offset <= cut and st.messages == expect
    assert "truncated" in st.reason or "without a data-end" in st.reason
    assert f"byte {st.offset}" in st.describe()


def test_corrupt_chunk_stops_there(tmp_path):
    path = tmp_path / "bag.mcap"
    written = write_bag(path, n=12, chunk_size=32 * 1024)
    ends = chunk_ends(path)
    data = bytearray(path.read_bytes())
    # flip bytes inside the third chunk's payload
    start3 = ends[1][0]
    while data[start3] != 0x06:   # skip message indexes after chunk 2 to the chunk record
        start3 += 9 + int.from_bytes(data[start3 + 1:start3 + 9], "little")
    mid = (start3 + ends[2][0]) // 2
    data[mid:mid + 16] = bytes(16)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    reader = BagReader(bad)
    got = reader.read_all()
    assert len(got) == ends[0][1] + ends[1][1]
    assert [m.topic for m in got] == [t for t, *_ in written[:len(got)]]
    assert not reader.status.complete and "corrupt chunk record" in reader.status.reason


def test_bad_input_is_refused(tmp_path):
    path = tmp_path / "a.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/x", "sensor_msgs/msg/LaserScan")
        with pytest.raises(BagError, match="already recorded"):
            bag.add_topic("/x", "nav_msgs/msg/Odometry")
        with pytest.raises(BagError, match="not added"):
            bag.write("/y", b"", 0)
        with pytest.raises(BagError, match="absolute"):
            bag.add_topic("x", "sensor_msgs/msg/LaserScan")
        with pytest.raises(BagError, match="not installed"):
            bag.add_topic("/z", "nosuch_msgs/msg/Thing")
        with pytest.raises(BagError, match="integer ns"):
            bag.write("/x", b"", -5)
    with pytest.raises(BagError, match="exists"):
        BagWriter(path)
    with pytest.raises(BagError, match="compression"):
        BagWriter(tmp_path / "b.mcap", compression="gzip")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a bag at all")
    with pytest.raises(BagError, match="not an MCAP"):
        BagReader(junk)
    with pytest.raises(BagError, match="cannot read"):
        BagReader(tmp_path / "missing.mcap")
    # an empty bag is still a valid, complete bag
    r = BagReader(path)
    assert r.read_all() == [] and r.status.complete
