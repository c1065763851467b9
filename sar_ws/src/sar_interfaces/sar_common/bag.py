"""rosbag2-compatible MCAP bags: a writer and a truncation-tolerant reader (no rclpy needed).

The layout follows what rosbag2's MCAP storage plugin (``rosbag2_storage_mcap``, Jazzy) writes,
so Foxglove, ``ros2 bag`` and the independent ``rosbags`` library read our bags:

* header profile ``ros2``;
* one schema per message type, named ``pkg/msg/Type``, encoding ``ros2msg``: the root ``.msg``
  text and, for each dependency (each once, in rosbag2's sorted depth-first order), a line of
  80 ``=``, ``MSG: pkg/Type`` and that type's text;
* one channel per topic, message encoding ``cdr`` (rclpy ``serialize_message`` bytes), metadata
  ``offered_qos_profiles`` (the publishers' QoS as rosbag2's version-9 YAML) and
  ``topic_type_hash`` (RIHS01, from the type description the interface generator installed
  next to the ``.msg`` file, which is the hash the type support reports);
* ``log_time`` = receive time, ``publish_time`` = source time;
* a metadata record named ``rosbag2`` whose ``serialized_metadata`` is the bag's metadata YAML;
* small chunks, each with a CRC, written to disk as soon as they are full (and on ``flush()``),
  so a killed recorder leaves a file readable up to its last complete chunk.

``BagReader`` reads with the mcap library's non-seeking stream reader from the front (no
summary needed): a truncated or corrupt file yields every message of the complete, CRC-valid
chunks before the damage and reports where and why it stopped (``BagReader.status``).
"""

from __future__ import annotations

import importlib
import json
import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import yaml
from mcap.records import Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

MCAP_MAGIC = b"\x89MCAP0\r\n"
PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
METADATA_NAME = "rosbag2"
BAG_VERSION = 9                      # rosbag2 metadata version of Jazzy
DEFAULT_CHUNK_SIZE = 256 * 1024      # bytes; small, so little is lost if the recorder dies
INFINITE_NS = 9223372036854775807    # RMW_DURATION_INFINITE = {9223372036 s, 854775807 ns}
_DELIMITER = "=" * 80
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
               "uint16", "int32", "uint32", "int64", "uint64", "string"}
# rosbag2_storage_mcap's MSG_FIELD_TYPE_REGEX: the type token at the start of a field line
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg|srv)/)?([a-zA-Z][a-zA-Z0-9_]*)$")


class BagError(Exception):
    """A bag cannot be written or opened: bad path, unknown type, bad topic, not an MCAP file."""


# -- message types ---------------------------------------------------------------------------
def normalize_type(type_name: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``.

    Raises:
        BagError: not a ROS message type name.
    """
    m = _TYPE_NAME.match(type_name or "")
    if not m:
        raise BagError(f"'{type_name}' is not a message type name like pkg/msg/Type")
    return f"{m.group(1)}/{m.group(2) or 'msg'}/{m.group(3)}"


def _share_file(type_name: str, ext: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    pkg, ns, name = normalize_type(type_name).split("/")
    try:
        share = Path(get_package_share_directory(pkg))
    except PackageNotFoundError:
        raise BagError(f"message package '{pkg}' of {type_name} is not installed") from None
    path = share / ns / f"{name}{ext}"
    if not path.is_file():
        raise BagError(f"no definition of {type_name} ({path} is missing)")
    return path


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of a type, as rosbag2 builds it (message_definition_cache).

    Raises:
        BagError: the type or one of its dependencies has no installed ``.msg`` file.
    """
    root = normalize_type(type_name)
    seen: set[str] = set()

    def text_of(name: str, pkg_context: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f"definition of {root} nests too deep")
        text = _share_file(name, ".msg").read_text()
        deps = set()
        for m in _FIELD_TYPE.finditer(text):
            t = m.group(1)
            if t in _PRIMITIVES:
                continue
            deps.add(t if "/" in t else f"{pkg_context}/{t}")
        out = text
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                out += f"\n{_DELIMITER}\nMSG: {dep}\n" + text_of(dep, dep.split("/")[0],
                                                                 depth - 1)
        return out

    return text_of(root, root.split("/")[0], 50)


def type_hash(type_name: str) -> str | None:
    """RIHS01 type hash of a type from its installed type description (``Type.json``), or None.

    The interface generator writes the same hash the type support returns (REP 2011), which is
    what rosbag2 stores as ``topic_type_hash``.
    """
    full = normalize_type(type_name)
    try:
        doc = json.loads(_share_file(full, ".json").read_text())
    except (BagError, OSError, ValueError):
        return None
    for entry in doc.get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string")) or None
    return None


def import_message_type(type_name: str):
    """The Python class of a message type (``nav_msgs/msg/OccupancyGrid`` -> OccupancyGrid).

    Raises:
        BagError: the package or type is not importable here.
    """
    pkg, ns, name = normalize_type(type_name).split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{ns}"), name)
    except (ImportError, AttributeError):
        raise BagError(f"message type {type_name} is not available in this environment") \
            from None


# -- QoS offers ------------------------------------------------------------------------------
@dataclass(frozen=True)
class QosOffer:
    """One publisher's QoS as rosbag2 records it (policy names as in rmw, durations in ns)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    @classmethod
    def from_rclpy(cls, profile) -> QosOffer:
        """From an rclpy ``QoSProfile`` (e.g. ``TopicEndpointInfo.qos_profile``)."""
        def ns(d) -> int:
            return int(getattr(d, "nanoseconds", d))

        return cls(profile.history.name.lower(), int(profile.depth),
                   profile.reliability.name.lower(), profile.durability.name.lower(),
                   ns(profile.deadline), ns(profile.lifespan), profile.liveliness.name.lower(),
                   ns(profile.liveliness_lease_duration),
                   bool(profile.avoid_ros_namespace_conventions))

    def to_rclpy(self):
        """An rclpy ``QoSProfile`` offering the same reliability, durability and history."""
        from rclpy.qos import (
            DurabilityPolicy,
            HistoryPolicy,
            LivelinessPolicy,
            QoSProfile,
            ReliabilityPolicy,
        )

        def pick(enum, name, default):
            try:
                v = enum[name.upper()]
            except KeyError:
                return default
            return default if v.name in ("UNKNOWN", "SYSTEM_DEFAULT") else v

        history = pick(HistoryPolicy, self.history, HistoryPolicy.KEEP_LAST)
        return QoSProfile(
            history=history, depth=max(1, self.depth),
            reliability=pick(ReliabilityPolicy, self.reliability, ReliabilityPolicy.RELIABLE),
            durability=pick(DurabilityPolicy, self.durability, DurabilityPolicy.VOLATILE),
            liveliness=pick(LivelinessPolicy, self.liveliness, LivelinessPolicy.AUTOMATIC))

    def to_dict(self) -> dict:
        def t(ns: int) -> dict:
            ns = min(max(int(ns), 0), INFINITE_NS)
            return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

        return {"history": self.history, "depth": int(self.depth),
                "reliability": self.reliability, "durability": self.durability,
                "deadline": t(self.deadline_ns), "lifespan": t(self.lifespan_ns),
                "liveliness": self.liveliness,
                "liveliness_lease_duration": t(self.liveliness_lease_duration_ns),
                "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions)}

    @classmethod
    def from_dict(cls, d: dict) -> QosOffer:
        """From one entry of ``offered_qos_profiles`` (version 9 names, or older integers)."""
        names = {"history": ["system_default", "keep_last", "keep_all"],
                 "reliability": ["system_default", "reliable", "best_effort"],
                 "durability": ["system_default", "transient_local", "volatile"],
                 "liveliness": ["system_default", "automatic", "manual_by_node",
                                "manual_by_topic"]}

        def name(key: str) -> str:
            v = d.get(key, "unknown")
            if isinstance(v, int):
                return names[key][v] if 0 <= v < len(names[key]) else "unknown"
            return str(v).lower()

        def ns(key: str) -> int:
            t = d.get(key) or {}
            total = int(t.get("sec", 0)) * 1_000_000_000 + int(t.get("nsec", 0))
            return min(total, INFINITE_NS)

        return cls(name("history"), int(d.get("depth", 0)), name("reliability"),
                   name("durability"), ns("deadline"), ns("lifespan"), name("liveliness"),
                   ns("liveliness_lease_duration"),
                   bool(d.get("avoid_ros_namespace_conventions", False)))


def qos_to_yaml(offers: Iterable[QosOffer]) -> str:
    """``offered_qos_profiles`` text: a YAML sequence of rosbag2 version-9 QoS maps."""
    offers = list(offers)
    if not offers:
        return ""
    return yaml.safe_dump([o.to_dict() for o in offers], sort_keys=False,
                          default_flow_style=False)


def qos_from_yaml(text: str) -> list[QosOffer]:
    """Parse ``offered_qos_profiles`` (empty or malformed text -> [])."""
    try:
        doc = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        return []
    if not isinstance(doc, list):
        return []
    out = []
    for d in doc:
        if isinstance(d, dict):
            try:
                out.append(QosOffer.from_dict(d))
            except (TypeError, ValueError, AttributeError):
                continue
    return out


# -- writing ---------------------------------------------------------------------------------
@dataclass
class TopicInfo:
    """A topic of a bag: type ``pkg/msg/Type``, recorded QoS offers, type hash, count."""

    topic: str
    type: str
    qos: list[QosOffer] = field(default_factory=list)
    type_hash: str | None = None
    message_definition: str = ""
    message_count: int = 0
    channel_id: int = 0


_COMPRESSION = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD,
                "lz4": CompressionType.LZ4}


class BagWriter:
    """Writes a rosbag2-compatible MCAP file. Use as a context manager or call ``close()``.

    Args:
        path: output ``.mcap`` file; must not exist unless ``overwrite``.
        chunk_size: bytes of messages per chunk before it is written out (> 0).
        compression: "none" (rosbag2's default), "zstd" or "lz4".
    Raises:
        BagError: the file exists, cannot be created, or a setting is invalid.
    """

    def __init__(self, path: str | os.PathLike, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 compression: str = "none", overwrite: bool = False) -> None:
        self.path = Path(path)
        if compression not in _COMPRESSION:
            raise BagError(f"compression must be one of {sorted(_COMPRESSION)}, "
                           f"got '{compression}'")
        if not (isinstance(chunk_size, int) and chunk_size > 0):
            raise BagError(f"chunk_size must be a positive integer, got {chunk_size!r}")
        try:
            self._file = open(self.path, "wb" if overwrite else "xb")  # noqa: SIM115
        except FileExistsError:
            raise BagError(f"{self.path} exists already (will not overwrite)") from None
        except OSError as e:
            raise BagError(f"cannot create {self.path}: {e.strerror or e}") from None
        try:
            self._writer = Writer(self._file, chunk_size=chunk_size,
                                  compression=_COMPRESSION[compression])
        except Exception as e:  # missing compression library
            self._file.close()
            raise BagError(f"cannot write {compression} chunks: {e}") from None
        self._writer.start(profile=PROFILE, library="sar_common.bag (mcap python)")
        self.topics: dict[str, TopicInfo] = {}
        self._schemas: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self.message_count = 0
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.closed = False

    def add_topic(self, topic: str, type_name: str, qos: Iterable[QosOffer] | None = None,
                  topic_type_hash: str | None = None,
                  definition: str | None = None) -> TopicInfo:
        """Declare a topic (once). The schema text and type hash come from the installed type
        unless given (``definition``: a bag's own schema text, e.g. when repairing it).

        Raises:
            BagError: bad topic name, unknown type, or the topic exists with another type.
        """
        if self.closed:
            raise BagError(f"{self.path} is closed")
        if not topic.startswith("/") or any(c.isspace() for c in topic):
            raise BagError(f"topic names must be absolute without spaces, got '{topic}'")
        full = normalize_type(type_name)
        if topic in self.topics:
            if self.topics[topic].type != full:
                raise BagError(f"topic {topic} is already recorded as {self.topics[topic].type},"
                               f" not {full}")
            return self.topics[topic]
        if full not in self._schemas:
            definition = definition or message_definition(full)
            self._schemas[full] = self._writer.register_schema(full, SCHEMA_ENCODING,
                                                               definition.encode())
        offers = list(qos or [])
        h = topic_type_hash or type_hash(full)
        meta = {"offered_qos_profiles": qos_to_yaml(offers)}
        if h:
            meta["topic_type_hash"] = h
        cid = self._writer.register_channel(topic, MESSAGE_ENCODING, self._schemas[full], meta)
        info = TopicInfo(topic, full, offers, h, "", 0, cid)
        self.topics[topic] = info
        self._sequence[topic] = 0
        return info

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message. Times in integer nanoseconds (>= 0).

        Raises:
            BagError: unknown topic, closed bag, or a bad time.
        """
        if self.closed:
            raise BagError(f"{self.path} is closed")
        info = self.topics.get(topic)
        if info is None:
            raise BagError(f"topic {topic} was not added to the bag")
        pub = log_time_ns if publish_time_ns is None else publish_time_ns
        if not (isinstance(log_time_ns, int) and isinstance(pub, int)
                and log_time_ns >= 0 and pub >= 0):
            raise BagError(f"message times must be integer ns >= 0, got {log_time_ns}, {pub}")
        self._sequence[topic] += 1
        self._writer.add_message(info.channel_id, log_time=log_time_ns, data=bytes(data),
                                 publish_time=pub, sequence=self._sequence[topic] & 0xFFFFFFFF)
        info.message_count += 1
        self.message_count += 1
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = log_time_ns if self.end_ns is None else max(self.end_ns, log_time_ns)

    def flush(self) -> None:
        """Write the chunk in progress to disk now (it survives a killed process)."""
        if not self.closed:
            self._writer.flush()
            os.fsync(self._file.fileno())

    def metadata(self) -> dict:
        """The bag's rosbag2 metadata (version 9), as stored in the ``rosbag2`` record."""
        start = self.start_ns or 0
        duration = (self.end_ns - start) if self.end_ns is not None else 0
        return {
            "version": BAG_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.topic, "type": t.type,
                                    "serialization_format": MESSAGE_ENCODING,
                                    "offered_qos_profiles": [o.to_dict() for o in t.qos],
                                    "type_description_hash": t.type_hash or ""},
                 "message_count": t.message_count}
                for t in self.topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.path.name],
            "files": [{"path": self.path.name,
                       "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration},
                       "message_count": self.message_count}],
            "custom_data": {},
            "ros_distro": os.environ.get("ROS_DISTRO", "jazzy"),
        }

    def close(self) -> None:
        """Finalise: last chunk, the ``rosbag2`` metadata record, summary and footer."""
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.add_metadata(METADATA_NAME, {
                "serialized_metadata": yaml.safe_dump(self.metadata(), sort_keys=False)})
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
        finally:
            self._file.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# -- reading ---------------------------------------------------------------------------------
class BagMessage(NamedTuple):
    """One message read back: topic, type ``pkg/msg/Type``, CDR bytes, log and publish
    time (ns)."""

    topic: str
    type: str
    data: bytes
    log_time: int
    publish_time: int = 0


@dataclass
class ReadStatus:
    """How far a read got.

    Attributes:
        complete: the data section ended properly (DataEnd or Footer seen).
        offset: end (bytes) of the last record read intact; everything after is unread.
        file_size: size of the file (bytes).
        messages: messages yielded.
        last_log_time: log time (ns) of the last message yielded, or None.
        reason: why reading stopped early (None when complete).
    """

    complete: bool = False
    offset: int = 0
    file_size: int = 0
    messages: int = 0
    last_log_time: int | None = None
    reason: str | None = None

    def describe(self) -> str:
        """One line for users: complete, or where and why reading stopped."""
        if self.complete:
            return f"read {self.messages} messages, bag complete"
        t = "" if self.last_log_time is None else f", last log time {self.last_log_time} ns"
        return (f"stopped at byte {self.offset} of {self.file_size} after {self.messages} "
                f"messages{t}: {self.reason}")


class BagReader:
    """Reads a bag written by ``BagWriter`` or rosbag2 from the front, tolerating damage.

    Built on the mcap library's non-seeking ``StreamReader`` (no summary needed): chunks are
    opened one at a time and CRC-checked, so a truncated or corrupt file yields every message
    of the complete, valid chunks before the damage and reports where and why it stopped
    (``BagReader.status``).

    Raises:
        BagError: the file is missing, unreadable, or not an MCAP file at all.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        try:
            self.file_size = self.path.stat().st_size
            with open(self.path, "rb") as f:
                magic = f.read(len(MCAP_MAGIC))
        except OSError as e:
            raise BagError(f"cannot read {self.path}: {e.strerror or e}") from None
        if magic != MCAP_MAGIC:
            raise BagError(f"{self.path} is not an MCAP file (bad magic)")
        self.topics: dict[str, TopicInfo] = {}
        self.metadata: dict | None = None
        self.profile: str | None = None
        self.schemas: dict[int, Schema] = {}
        self.status = ReadStatus(file_size=self.file_size)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Yield messages in file order (``topics``: only these). See ``status`` afterwards."""
        from mcap.records import DataEnd, Footer
        from mcap.stream_reader import StreamReader

        wanted = set(topics) if topics is not None else None
        channels: dict[int, TopicInfo] = {}
        st = self.status = ReadStatus(file_size=self.file_size, offset=len(MCAP_MAGIC))
        self.topics = {}
        self.schemas = {}

        def on_channel(c: Channel) -> None:
            s = self.schemas.get(c.schema_id)
            info = TopicInfo(c.topic, s.name if s is not None else "", qos_from_yaml(
                c.metadata.get("offered_qos_profiles", "")), c.metadata.get("topic_type_hash")
                or None, s.data.decode(errors="replace") if s is not None else "", 0, c.id)
            channels[c.id] = info
            self.topics.setdefault(c.topic, info)

        with open(self.path, "rb") as f:
            # record_size_limit: no record can be larger than the file (a damaged length
            # field must not make the reader allocate gigabytes).
            stream = StreamReader(f, emit_chunks=True, record_size_limit=self.file_size)
            records = stream.records
            while True:
                rec = None
                try:
                    rec = next(records)
                    inner = _open_record(rec, f.tell(), self.file_size)
                except StopIteration:
                    st.complete = True
                    return
                except Exception as e:  # noqa: BLE001 - any damage (a decompressor's own
                    st.reason = _damage(e, st.offset, self.file_size, rec)  # error type too)
                    return
                pending = []
                for r in inner:
                    if isinstance(r, Schema):
                        self.schemas[r.id] = r
                    elif isinstance(r, Channel):
                        on_channel(r)
                    elif isinstance(r, Message):
                        info = channels.get(r.channel_id)
                        if info is None:
                            continue  # a message without its channel cannot be typed
                        info.message_count += 1
                        if wanted is None or info.topic in wanted:
                            pending.append(BagMessage(info.topic, info.type, r.data,
                                                      r.log_time, r.publish_time))
                    elif isinstance(r, Header):
                        self.profile = r.profile
                    elif isinstance(r, Metadata) and r.name == METADATA_NAME:
                        try:
                            self.metadata = yaml.safe_load(
                                r.metadata.get("serialized_metadata", "")) or None
                        except yaml.YAMLError:
                            self.metadata = None
                st.offset = f.tell()
                for m in pending:
                    st.messages += 1
                    st.last_log_time = m.log_time
                    yield m
                if isinstance(rec, DataEnd | Footer):
                    st.complete = True
                    st.reason = None
                    return

    def read_all(self, topics: Iterable[str] | None = None) -> list[BagMessage]:
        return list(self.messages(topics))

    def topic_summary(self) -> tuple[dict[str, TopicInfo], ReadStatus | None]:
        """Topics with message counts: from the summary when intact, else by reading through.

        Returns:
            (topic -> TopicInfo, the ReadStatus of the read, or None when the summary served).
        """
        from mcap.reader import make_reader

        try:
            with open(self.path, "rb") as f:
                summary = make_reader(f).get_summary()
            if summary is not None and summary.channels:
                out = {}
                counts = summary.statistics.channel_message_counts if summary.statistics \
                    else {}
                for c in summary.channels.values():
                    s = summary.schemas.get(c.schema_id)
                    out[c.topic] = TopicInfo(c.topic, s.name if s else "", qos_from_yaml(
                        c.metadata.get("offered_qos_profiles", "")),
                        c.metadata.get("topic_type_hash") or None,
                        s.data.decode(errors="replace") if s else "", counts.get(c.id, 0),
                        c.id)
                return out, None
        except Exception:  # noqa: BLE001 - no or damaged summary: read the data instead
            pass
        for _ in self.messages():
            pass
        return dict(self.topics), self.status


def _open_record(rec, end: int, file_size: int) -> list:
    """The records a top-level record carries (a chunk is CRC-checked and opened).

    Raises:
        ValueError: a chunk or message cut short by the end of the file.
    """
    if isinstance(rec, Chunk):
        if rec.compression == "" and len(rec.data) != rec.uncompressed_size:
            raise ValueError(f"chunk holds {len(rec.data)} bytes, its header says "
                             f"{rec.uncompressed_size}")
        return breakup_chunk(rec, validate_crc=True)   # checks the CRC when one is stored
    if isinstance(rec, Message) and end >= file_size:
        # mcap reads a cut message's data short without complaint; a whole message
        # record never ends a bag (a data-end record follows it).
        raise ValueError("message record cut short by the end of the file")
    return [rec]


def _damage(e: Exception, offset: int, file_size: int, record=None) -> str:
    """Why a read stopped, in one line (`record`: the record read when it failed)."""
    from mcap.exceptions import EndOfFile

    if isinstance(e, EndOfFile | EOFError) or offset >= file_size:
        if offset >= file_size:
            return "file ends without a data-end record (writer did not finish)"
        return f"truncated record after byte {offset} (file ends at {file_size})"
    kind = f"{type(record).__name__.lower()} record" if record is not None else "record"
    return f"corrupt {kind} after byte {offset}: {type(e).__name__}: {e}"


def bag_is_complete(path: str | os.PathLike) -> bool:
    """Did the writer finish the bag (footer and summary intact)? Cheap: reads the summary."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            return make_reader(f).get_summary() is not None
    except Exception:  # noqa: BLE001 - any reader error means the end of the file is damaged
        return False


def repair_bag(src: str | os.PathLike, dst: str | os.PathLike,
               compression: str = "zstd") -> ReadStatus:
    """Rewrite a bag whose writer did not finish (like ``ros2 bag reindex``): every message up
    to the last complete, CRC-valid chunk, with its topics' schemas, QoS and type hashes, into
    a finished bag (summary, footer, rosbag2 metadata) every MCAP reader opens.

    Returns:
        How far the damaged bag could be read.
    Raises:
        BagError: `src` is not an MCAP file, `dst` exists or cannot be written, or they are
            the same file.
    """
    src, dst = Path(src), Path(dst)
    if dst.exists() and src.exists() and dst.resolve() == src.resolve():
        raise BagError(f"{dst} is the bag being repaired: write the repaired bag elsewhere")
    reader = BagReader(src)
    writer = BagWriter(dst, compression=compression)
    try:
        for m in reader.messages():
            if m.topic not in writer.topics:
                info = reader.topics[m.topic]
                writer.add_topic(m.topic, info.type, info.qos, info.type_hash,
                                 info.message_definition or None)
            writer.write(m.topic, m.data, m.log_time, m.publish_time)
    except BaseException:
        writer.close()
        dst.unlink(missing_ok=True)
        raise
    writer.close()
    return reader.status
