"""`./sar slam BAG.mcap --out DIR`: run the SLAM core over a rosbag2-compatible MCAP log.

Reads sensor_msgs/LaserScan and nav_msgs/Odometry from the bag in one streaming pass (the
project's one bag reader, ``sar_common.bag``, over the mcap stream reader, so a bag without a
summary or with a damaged tail is read up to the damage), decodes CDR with rclpy (fallback:
mcap-ros2-support's decoder), feeds
the scans in header-stamp order with odometry interpolated at each scan's stamp to the same
ParticleFilterSlam the node uses, and writes

* ``trajectory.txt``: TUM format ``t x y z qx qy qz qw``, one line per input scan, stamped with
  that scan's header stamp, in the FINAL corrected estimate (best particle's path, odometry-
  interpolated between filter updates; scans the filter had to skip are interpolated from
  the final path at their stamp);
* ``odometry.txt``: the same for raw odometry (dead reckoning, for comparison);
* ``map.yaml`` + ``map.pgm``: the best particle's map (map_server format, sar_common.map_io);
* ``map_corrected.yaml`` + ``.pgm`` (with a back end): the keyframe scans mapped at the back
  end's poses (`backend.corrected_map`) -- the map of ``trajectory.txt``, where a loop the
  filter left doubled is closed;
* ``summary.json``: counts, warnings, timings.

Copes with real logs: 180 or 360 degree scanners at 0.25-1 degree steps, max-range and
inf/NaN readings, absolute Unix stamps, odometry at a different rate than scans, a laser
mounted off the base (``--laser-pose``). Progress goes to stderr. Exit codes: 0 done, 1 ran
but produced nothing usable, 2 bad input (missing/corrupt bag, topic not found) with one line
on stderr.
"""

from __future__ import annotations

import argparse
import bisect
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from sar_common.map_io import save_map
from sar_common.messages import quaternion_to_yaw, time_to_ns, time_to_sec
from sar_common.motion import OdometryNoise, wrap_angle
from sar_common.validation import ScanValidationError, sanitize_scan, validate_scan_fields
from sar_slam.backend import BackendConfig, corrected_map, refine_trajectory
from sar_slam.loop_closure import refine_with_loops
from sar_slam.particle_filter import ParticleFilterSlam, SlamConfig
from sar_slam.slam_inputs import OdometryBuffer

SCAN_TYPES = {"sensor_msgs/msg/LaserScan", "sensor_msgs/LaserScan"}
ODOM_TYPES = {"nav_msgs/msg/Odometry", "nav_msgs/Odometry"}


class OfflineInputError(Exception):
    """The bag or its topics cannot be used (exit code 2)."""


# --backend: what runs after the filter (sar_slam.backend, sar_slam.loop_closure)
BACKENDS = ("loops", "refine", "graph", "none")
DEFAULT_BACKEND = "loops"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="rosbag2 MCAP file with LaserScan and Odometry")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--scan-topic", default="/scan", help="LaserScan topic (default /scan)")
    parser.add_argument("--odom-topic", default="/odom", help="Odometry topic (default /odom)")
    parser.add_argument("--laser-pose", nargs=3, type=float, metavar=("X", "Y", "YAW"),
                        default=None,
                        help="laser pose in the base frame (m, m, rad; default: from the "
                             "bag's /tf_static (or /tf) transform from the odometry's "
                             "child frame to the scans' frame, else 0 0 0)")
    parser.add_argument("--particles", type=int, default=15,
                        help="particles (default 15: the back end refines every scan; a poor "
                             "update doubles them for a while, SlamConfig.recovery_*)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--proposal", choices=("scan_match", "odometry"), default="scan_match",
                        help="proposal distribution (default scan_match)")
    parser.add_argument("--resolution", type=float, default=0.05, help="map cell (m)")
    parser.add_argument("--max-range", type=float, default=0.0,
                        help="usable range (m); 0 = from the data: the 99th percentile of "
                             "the returns of the first 300 scans, within [1, 15] m and below "
                             "range_max (the filter's cost grows with its square)")
    parser.add_argument("--alphas", nargs=4, type=float, default=None,
                        metavar=("A1", "A2", "A3", "A4"), help="odometry noise alphas")
    parser.add_argument("--backend", choices=BACKENDS, default=DEFAULT_BACKEND,
                        help="after the filter: 'refine' matches every scan against the map "
                             "of the filter's path (sar_slam.backend); 'loops' also closes "
                             "loops by scan-to-submap matches in a keyframe pose graph "
                             "(sar_slam.loop_closure), refines that path too and keeps the "
                             "one whose map explains the scans better; 'graph' fuses the "
                             "calibrated odometry in a sparse pose graph (less accurate on "
                             "the benchmark logs); 'none' keeps the filter's path (default "
                             f"{DEFAULT_BACKEND})")
    parser.add_argument("--max-scans", type=int, default=0,
                        help="use only the first N scans of the bag (0 = all)")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.add_argument("--params-file", default=None,
                        help="the SLAM node's ROS 2 parameter file (e.g. share/sar_slam/config/"
                             "slam.yaml): use exactly the node's settings, so a recorded run's "
                             "map is reproduced; --seed still applies")
    parser.add_argument("--namespace", default="",
                        help="robot namespace for entries like /r1/slam in --params-file")


# -- decoding ------------------------------------------------------------------------------------
def _decoder():
    """(type name -> deserialize(bytes)) factory: rclpy's CDR, else mcap-ros2-support."""
    try:
        import importlib

        from rclpy.serialization import deserialize_message

        cache: dict[str, object] = {}

        def decode(type_name: str, data: bytes, schema=None):
            cls = cache.get(type_name)
            if cls is None:
                # "pkg/msg/Type" -> pkg.msg.Type (rclpy's C deserialiser: ~10x faster than
                # decoding from the schema in Python)
                pkg, _, typ = (type_name if "/msg/" in type_name
                               else type_name.replace("/", "/msg/")).split("/")
                cls = cache[type_name] = getattr(importlib.import_module(f"{pkg}.msg"), typ)
            return deserialize_message(data, cls)
        return decode
    except ImportError:  # no ROS: decode from the schema stored in the bag
        from mcap_ros2.decoder import DecoderFactory

        factory = DecoderFactory()
        decoders: dict[int, object] = {}

        def decode(type_name: str, data: bytes, schema=None):
            d = decoders.get(schema.id)
            if d is None:
                d = decoders[schema.id] = factory.decoder_for("cdr", schema)
            return d(data)
        return decode


def _stamp(header) -> tuple[int, float]:
    """(stamp in ns, stamp in s); the seconds as the node computes them (`time_to_sec`, which
    differs from ns * 1e-9 in the last bit: enough to flip the filter's update gating)."""
    return time_to_ns(header.stamp), time_to_sec(header.stamp)


def _open_messages(path: Path, topics: list[str]):
    """Yield (topic, schema, None, message) through the project's one bag reader
    (``sar_common.bag``, over the mcap stream reader): a bag without a summary or with a
    damaged tail is read up to the damage, then ("__error__", None, None, reason)."""
    from mcap.records import Schema

    from sar_common.bag import BagError, BagReader

    try:
        reader = BagReader(path)
    except BagError as e:
        raise OfflineInputError(str(e)) from None
    schemas: dict[str, Schema] = {}
    for m in reader.messages(topics):
        schema = schemas.get(m.topic)
        if schema is None:
            info = reader.topics[m.topic]
            schema = schemas[m.topic] = Schema(id=info.channel_id, name=info.type,
                                               encoding="ros2msg",
                                               data=info.message_definition.encode())
        yield m.topic, schema, None, m
    if not reader.status.complete:
        yield "__error__", None, None, reader.status.reason


PROBE_SCANS = 300       # scans read ahead to choose the data-driven defaults
RANGE_QUANTILE = 0.99   # max_range_used: this quantile of the returns of those scans ...
RANGE_LIMITS = (1.0, 15.0)  # ... within these bounds (m): per-update cost grows with range^2


def _pose2d(tf) -> tuple[str, str, np.ndarray]:
    t, q = tf.transform.translation, tf.transform.rotation
    return (tf.header.frame_id.lstrip("/"), tf.child_frame_id.lstrip("/"),
            np.array([t.x, t.y, quaternion_to_yaw(q)]))


def probe(bag: Path, scan_topic: str, odom_topic: str, decode) -> dict:
    """Look ahead in the bag for the data-driven defaults: the returns of the first
    PROBE_SCANS scans (their RANGE_QUANTILE quantile), the scans' and odometry's frames and
    the static transforms between them (/tf_static, else /tf)."""
    from mcap_ros2.decoder import DecoderFactory

    from sar_common.motion import compose

    schema_decoders = DecoderFactory()   # /tf from its schema: tf2_msgs may not be installed
    returns: list[np.ndarray] = []
    scan_frame = base_frame = ""
    edges: dict[str, tuple[str, np.ndarray]] = {}
    range_max = math.inf
    n = 0
    for topic, schema, _c, message in _open_messages(bag, [scan_topic, odom_topic,
                                                           "/tf_static", "/tf"]):
        if topic == "__error__" or schema is None:
            break
        try:
            if topic in ("/tf_static", "/tf"):
                msg = schema_decoders.decoder_for("cdr", schema)(message.data)
            else:
                msg = decode(schema.name, message.data, schema)
        except Exception:  # noqa: BLE001 -- the main pass reports undecodable messages
            continue
        if topic == scan_topic and schema.name in SCAN_TYPES:
            r = np.asarray(msg.ranges, dtype=np.float64)
            range_max = float(msg.range_max)
            ok = np.isfinite(r) & (r > msg.range_min) & (r < msg.range_max)
            returns.append(r[ok])
            scan_frame = msg.header.frame_id.lstrip("/")
            n += 1
        elif topic == odom_topic and schema.name in ODOM_TYPES:
            base_frame = msg.child_frame_id.lstrip("/") or base_frame
        elif topic in ("/tf_static", "/tf") and hasattr(msg, "transforms"):
            for tf in msg.transforms:
                parent, child, pose = _pose2d(tf)
                if topic == "/tf_static" or child not in edges:
                    edges[child] = (parent, pose)
        if n >= PROBE_SCANS:   # (odometry and /tf_static come with the first scans)
            break
    out: dict = {"scans": n, "scan_frame": scan_frame, "base_frame": base_frame}
    finite = np.concatenate(returns) if returns else np.zeros(0)
    if finite.size:
        q = float(np.quantile(finite, RANGE_QUANTILE))
        out["max_range"] = float(np.clip(q, *RANGE_LIMITS))
        if math.isfinite(range_max):
            out["max_range"] = min(out["max_range"], range_max - 1e-3)
    # The laser's pose in the base frame: walk the transform tree up from the scan frame.
    if scan_frame and base_frame:
        pose, frame = np.zeros(3), scan_frame
        for _ in range(8):
            if frame == base_frame:
                out["laser_pose"] = tuple(float(v) for v in pose)
                break
            if frame not in edges:
                break
            parent, rel = edges[frame]
            pose, frame = compose(rel, pose), parent
    return out


def _tum_line(stamp_ns: int, pose: np.ndarray) -> str:
    qz, qw = math.sin(pose[2] / 2.0), math.cos(pose[2] / 2.0)
    return (f"{stamp_ns // 1_000_000_000}.{stamp_ns % 1_000_000_000:09d} "
            f"{pose[0]:.6f} {pose[1]:.6f} 0.000000 0.000000 0.000000 {qz:.9f} {qw:.9f}")


def _interp_path(t: np.ndarray, poses: np.ndarray, q: float) -> np.ndarray:
    i = int(np.searchsorted(t, q))
    if i <= 0:
        return poses[0].copy()
    if i >= len(t):
        return poses[-1].copy()
    f = (q - t[i - 1]) / max(t[i] - t[i - 1], 1e-12)
    out = poses[i - 1] + f * (poses[i] - poses[i - 1])
    out[2] = float(wrap_angle(poses[i - 1, 2] + f * float(wrap_angle(poses[i, 2]
                                                                    - poses[i - 1, 2]))))
    return out


def _node_config(args: argparse.Namespace) -> tuple[SlamConfig, bool] | None:
    """(SlamConfig, start_at_odometry) the node would use with --params-file (None without)."""
    if not getattr(args, "params_file", None):
        return None
    from sar_common.params import ParameterFileError, load_parameter_file
    from sar_slam.slam_node import PARAMETERS, config_from_parameters

    try:
        given = load_parameter_file(args.params_file, "slam", getattr(args, "namespace", ""))
    except ParameterFileError as e:
        raise OfflineInputError(str(e)) from None
    unknown = sorted(set(given) - set(PARAMETERS) - {"use_sim_time"})
    if unknown:
        raise OfflineInputError(f"{args.params_file}: unknown SLAM parameter(s) {unknown}")
    values = {name: default for name, (default, _text) in PARAMETERS.items()}
    values.update({k: v for k, v in given.items() if k in PARAMETERS})
    try:
        return config_from_parameters(values), bool(values["start_at_odometry"])
    except (TypeError, ValueError) as e:
        raise OfflineInputError(f"{args.params_file}: {e}") from None


def run(args: argparse.Namespace) -> dict:
    """Do the work; raises OfflineInputError for bad input. Returns the summary."""
    bag = Path(args.bag)
    if not bag.is_file():
        raise OfflineInputError(f"bag not found: {bag}")
    if args.particles < 1:
        raise OfflineInputError(f"--particles must be >= 1, got {args.particles}")
    if args.laser_pose is not None and not all(math.isfinite(v) for v in args.laser_pose):
        raise OfflineInputError(f"--laser-pose must be finite, got {args.laser_pose}")
    if getattr(args, "max_scans", 0) < 0:
        raise OfflineInputError(f"--max-scans must be >= 0, got {args.max_scans}")
    if not (args.resolution > 0 and args.max_range >= 0):
        raise OfflineInputError("--resolution must be > 0 and --max-range >= 0")
    out = Path(args.out)
    decode = _decoder()
    odom = OdometryBuffer()   # the node's, with no horizon: the whole log
    pending: list[tuple[int, float, object]] = []    # scans waiting for odometry
    records: list[tuple[int, float, bool]] = []       # every input scan: stamp, accepted
    pf: ParticleFilterSlam | None = None
    warnings: dict[str, int] = {}
    seen_topics: dict[str, str] = {}
    stream_error = ""
    n_scans = 0
    t_first = t_last = None
    wall0 = time.monotonic()
    cpu0 = time.process_time()
    last_progress = wall0
    dr_poses: list[np.ndarray] = []

    def warn(kind: str) -> None:
        warnings[kind] = warnings.get(kind, 0) + 1

    node_config = _node_config(args)
    keep_rays = getattr(args, "backend", "none") != "none"
    max_scans = int(getattr(args, "max_scans", 0) or 0)
    scan_rays: list = []
    settings: dict = {}
    probed = {} if node_config is not None else probe(bag, args.scan_topic, args.odom_topic,
                                                      decode)

    def make_filter(msg, odom_pose: np.ndarray) -> ParticleFilterSlam:
        if node_config is not None:   # exactly as slam_node builds it at its first scan
            config, at_odom = node_config
            return ParticleFilterSlam(config, np.random.default_rng(args.seed),
                                      initial_pose=odom_pose.copy() if at_odom else None)
        max_range = args.max_range or probed.get("max_range",
                                                 min(float(msg.range_max) - 1e-3, 10.0))
        laser = args.laser_pose if args.laser_pose is not None else probed.get(
            "laser_pose", (0.0, 0.0, 0.0))
        noise = OdometryNoise(*args.alphas) if args.alphas else OdometryNoise()
        cfg = SlamConfig(particles=args.particles, proposal=args.proposal, noise=noise,
                         resolution=args.resolution, laser_pose=tuple(laser),
                         max_range_used=max_range, recovery=True)
        settings.update({
            "max_range_used": round(max_range, 3),
            "max_range_from": "--max-range" if args.max_range else (
                f"q{RANGE_QUANTILE:g} of {probed.get('scans', 0)} scans"
                if "max_range" in probed else "range_max capped at 10 m"),
            "laser_pose": [round(float(v), 4) for v in laser],
            "laser_pose_from": "--laser-pose" if args.laser_pose is not None else (
                f"tf {probed['base_frame']} -> {probed['scan_frame']}"
                if "laser_pose" in probed else "default 0 0 0"),
            "noise": [noise.alpha1, noise.alpha2, noise.alpha3, noise.alpha4],
            "noise_from": "--alphas" if args.alphas else "default alphas",
            "particles": args.particles})
        if not args.quiet:
            print("slam: settings: " + ", ".join(f"{k}={v}" for k, v in settings.items()),
                  file=sys.stderr)
        return ParticleFilterSlam(cfg, np.random.default_rng(args.seed))

    def handle(ns: int, t: float, msg) -> None:
        nonlocal pf
        o = odom.at(t)
        dr_poses.append(o)
        ranges = np.asarray(msg.ranges, dtype=np.float32)
        try:
            validate_scan_fields(msg.angle_min, msg.angle_max, msg.angle_increment,
                                 ranges.size, msg.range_min, msg.range_max)
        except ScanValidationError:
            warn("bad_scan")
            records.append((ns, t, False))
            return
        clean = sanitize_scan(ranges, msg.angle_min, msg.angle_increment, msg.range_min,
                              msg.range_max)
        if clean.n_invalid:
            warnings["invalid_beams"] = warnings.get("invalid_beams", 0) + clean.n_invalid
        if pf is None:
            pf = make_filter(msg, o)
        est = pf.process(t, o, clean)
        records.append((ns, t, est.accepted))
        if est.accepted and keep_rays:
            scan_rays.append(pf.scan_rays(clean))

    def drain(final: bool = False) -> None:
        while pending and odom.t and (final or odom.t[-1] >= pending[0][1]):
            ns, t, msg = pending.pop(0)
            handle(ns, t, msg)

    for topic, schema, _channel, message in _open_messages(bag, [args.scan_topic,
                                                                  args.odom_topic]):
        if topic == "__error__":
            stream_error = message
            break
        type_name = schema.name if schema is not None else ""
        seen_topics[topic] = type_name
        if topic == args.scan_topic:
            if max_scans and n_scans >= max_scans:
                continue
            if type_name not in SCAN_TYPES:
                raise OfflineInputError(f"{topic} has type {type_name}, not a LaserScan")
            msg = decode(type_name, message.data, schema)
            ns, t = _stamp(msg.header)
            n_scans += 1
            t_first = t if t_first is None else min(t_first, t)
            t_last = t if t_last is None else max(t_last, t)
            bisect.insort(pending, (ns, t, msg), key=lambda item: item[0])
            # Odometry that never arrives must not hold thousands of scans in memory.
            if len(pending) > 200 and odom.t:
                warn("odometry_late")
                handle(*pending.pop(0))
        else:
            if type_name not in ODOM_TYPES:
                raise OfflineInputError(f"{topic} has type {type_name}, not an Odometry")
            msg = decode(type_name, message.data, schema)
            _, t = _stamp(msg.header)
            p = msg.pose.pose
            pose = np.array([p.position.x, p.position.y, quaternion_to_yaw(p.orientation)])
            if not np.all(np.isfinite(pose)):
                warn("bad_odometry")
            elif not odom.add(t, pose):
                warn("out_of_order_odometry")
        drain()
        if max_scans and n_scans >= max_scans and not pending:
            break   # the excerpt is complete and every scan of it had its odometry
        now = time.monotonic()
        if not args.quiet and now - last_progress >= 2.0 and t_first is not None:
            last_progress = now
            ups = pf.n_updates if pf else 0
            print(f"slam: {n_scans} scans, {ups} updates, {t_last - t_first:.1f} s of log in "
                  f"{now - wall0:.1f} s", file=sys.stderr)
    if n_scans == 0 and args.scan_topic not in seen_topics:
        if stream_error and not seen_topics:
            raise OfflineInputError(f"{bag} is corrupt: {stream_error}")
        raise OfflineInputError(f"scan topic {args.scan_topic} not found in {bag}")
    if not odom.t:
        raise OfflineInputError(f"odometry topic {args.odom_topic} not found in {bag} "
                                "(or it holds no usable message)")
    drain(final=True)
    if pf is None or not any(acc for _, _, acc in records):
        return {"ok": False, "reason": "no usable scan in the bag", "scans": n_scans,
                "warnings": warnings}

    # Final corrected trajectory, one pose per input scan (in input order).
    t_acc, poses = pf.trajectory()
    backend_stats = None
    if keep_rays:
        c = pf.config
        bcfg = BackendConfig(keyframe_distance=c.linear_update, keyframe_turn=c.angular_update,
                             use_odometry=args.backend == "graph")
        if args.backend == "loops":
            poses, backend_stats = refine_with_loops(poses, scan_rays, pf.scan_odometry(),
                                                     c.resolution, c.sensor, bcfg)
        else:
            poses, backend_stats = refine_trajectory(
                poses, scan_rays, pf.scan_odometry(), c.resolution, c.sensor, bcfg)
    out.mkdir(parents=True, exist_ok=True)
    lines, dr_lines = [], []
    k = 0
    for (ns, t, accepted), dr in zip(records, dr_poses, strict=True):
        if accepted:
            pose = poses[k]
            k += 1
        else:
            pose = _interp_path(t_acc, poses, t)
        lines.append(_tum_line(ns, pose))
        dr_lines.append(_tum_line(ns, dr))
    (out / "trajectory.txt").write_text("\n".join(lines) + "\n")
    (out / "odometry.txt").write_text("\n".join(dr_lines) + "\n")
    occ, meta = pf.map("map")
    save_map(out / "map.yaml", occ, meta)
    if keep_rays:
        c = pf.config
        save_map(out / "map_corrected.yaml",
                 *corrected_map(poses, scan_rays, c.resolution, c.sensor, c.linear_update,
                                c.angular_update))
    for kk, v in pf.warnings.items():
        warnings[kk] = warnings.get(kk, 0) + v
    wall = time.monotonic() - wall0
    cpu = time.process_time() - cpu0
    duration = (t_last - t_first) if t_first is not None else 0.0
    times = np.asarray(pf.update_times_ms)
    summary = {
        "ok": True, "scans": n_scans, "poses_written": len(lines), "updates": pf.n_updates,
        "log_duration_s": round(duration, 3), "wall_s": round(wall, 3),
        "speedup": round(duration / wall, 2) if wall > 0 else None,
        # CPU time of the process (all threads): what the run costs on a shared machine
        "cpu_s": round(cpu, 3), "cpu_speedup": round(duration / cpu, 2) if cpu > 0 else None,
        "poor_updates": pf.poor_updates, "particles_final": int(pf.poses.shape[0]),
        "update_ms_median": round(float(np.median(times)), 3),
        "update_ms_p95": round(float(np.percentile(times, 95)), 3),
        "map_cells": [int(occ.shape[0]), int(occ.shape[1])],
        "map_memory_mb": round(pf.memory_bytes() / 1e6, 2), "warnings": warnings,
        "stream_error": stream_error, "particles": args.particles, "seed": args.seed,
        "backend": getattr(args, "backend", "none"), "backend_stats": backend_stats,
        "settings": settings,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def main(args: argparse.Namespace) -> int:
    try:
        summary = run(args)
    except OfflineInputError as e:
        print(f"sar slam: {e}", file=sys.stderr)
        return 2
    if not summary.get("ok"):
        print(f"sar slam: {summary.get('reason')}", file=sys.stderr)
        return 1
    if summary["stream_error"]:
        print(f"sar slam: warning: the bag ends in damage ({summary['stream_error']}); "
              "used everything before it", file=sys.stderr)
    if not args.quiet:
        print(f"slam: {summary['scans']} scans, {summary['updates']} updates, "
              f"{summary['log_duration_s']} s of log in {summary['wall_s']} s "
              f"-> {args.out}", file=sys.stderr)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    p = argparse.ArgumentParser(prog="sar slam")
    add_arguments(p)
    sys.exit(main(p.parse_args()))
