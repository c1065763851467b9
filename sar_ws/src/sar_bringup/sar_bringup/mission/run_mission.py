"""`./sar run`: a search-and-rescue mission end to end.

Starts the simulator, the radio relay, per-robot SLAM and explorer, the ground-station merge
node, the mission monitor and the recorder (each its own process, or all in one process with
--single-process), shows a live view, and ends when a robot reaches a victim or at the time
limit. Exit 0 on success, 1 when no victim was reached in time, 2 on bad input (one line on
stderr, nothing started, nothing written).

Each run claims a ROS domain of its own (``--domain-id``, or the first free one of
``SAR_DOMAIN_RANGE``) with discovery on this machine only, writes into a new run folder (an
existing one is refused), and checks every ``--param`` against the parameters the node
declares before anything starts.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading
import time
from pathlib import Path

STRATEGIES = ("percolator", "nearest_frontier", "utility")


class MissionInputError(ValueError):
    """Bad arguments or scenario: reported in one line, exit 2."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", help="scenario YAML (default: generate a world)")
    parser.add_argument("--robots", type=int, default=3, help="team size (default 3)")
    parser.add_argument("--seed", type=int, default=1, help="seed of world and noise")
    parser.add_argument("--density", type=float, default=0.5,
                        help="obstacle density of a generated world, 0..1 (default 0.5)")
    parser.add_argument("--size", type=float, default=25.0, help="generated area side (m)")
    parser.add_argument("--strategy", default="percolator", choices=STRATEGIES)
    parser.add_argument("--no-merge", action="store_true", help="no ground-station merging")
    parser.add_argument("--comm", choices=("radio", "unlimited"), default="radio",
                        help="'radio' (limited range, keypoint merging; default) or "
                             "'unlimited' (dissertation fig. 5.9: every message arrives, maps "
                             "fused with the known start poses)")
    parser.add_argument("--radio-range", type=float, default=None,
                        help="radio range (m); default from the scenario (generated: 10)")
    parser.add_argument("--real-time-factor", type=float, default=None,
                        help="free-running pace instead of lockstep (0 = as fast as possible)")
    parser.add_argument("--time-limit", type=float, default=600.0, help="sim seconds")
    parser.add_argument("--particles", type=int, default=None, help="SLAM particles per robot")
    parser.add_argument("--out", default=None, help="output folder (default runs/<time>)")
    parser.add_argument("--record", dest="record", action="store_true", default=True)
    parser.add_argument("--no-record", dest="record", action="store_false")
    parser.add_argument("--single-process", action="store_true",
                        help="all nodes in this process on a MultiThreadedExecutor")
    parser.add_argument("--wall-limit", type=float, default=None,
                        help="abort after this many wall seconds")
    parser.add_argument("--quiet", action="store_true", help="no live view")
    parser.add_argument("--foxglove", action="store_true",
                        help="serve a Foxglove WebSocket on 127.0.0.1 to watch the mission")
    parser.add_argument("--foxglove-port", type=int, default=8765,
                        help="port of the Foxglove WebSocket, 1..65535 (default 8765)")
    parser.add_argument("--domain-id", type=int, default=None,
                        help="ROS_DOMAIN_ID of this run, 0..101 (default: the first domain of "
                        "SAR_DOMAIN_RANGE, default 1-101, no other ./sar run is using)")
    parser.add_argument("--param", action="append", default=[], metavar="NODE:NAME=VALUE",
                        help="set a node parameter, e.g. explore:input_lag=1.0 (NODE: "
                        f"{', '.join(PARAM_NODES)}; VALUE in YAML); repeatable")


PARAM_NODES = ("sim", "radio_relay", "slam", "explore", "merge")


def parse_param_overrides(items: list[str]) -> dict:
    """``NODE:NAME=VALUE`` strings -> {node: {name: value}} (VALUE parsed as YAML), each
    checked against the parameters the node declares (name and type).

    Raises:
        MissionInputError: a malformed item, an unknown node or parameter, a wrong type.
    """
    import yaml

    from sar_bringup.mission.parameters import ParameterCheckError, check_overrides

    out: dict = {}
    for item in items:
        head, sep, text = item.partition("=")
        node, colon, name = head.partition(":")
        if not (sep and colon and name.strip() and text.strip()):
            raise MissionInputError(f"--param wants NODE:NAME=VALUE, got {item!r}")
        if node not in PARAM_NODES:
            raise MissionInputError(f"--param: unknown node {node!r} (one of "
                                    f"{', '.join(PARAM_NODES)})")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise MissionInputError(f"--param: {text!r} is not a YAML value") from None
        if value is None or isinstance(value, dict):
            raise MissionInputError(f"--param: {text!r} is not a parameter value")
        out.setdefault(node, {})[name.strip()] = value
    try:
        check_overrides(out)
    except ParameterCheckError as e:
        raise MissionInputError(str(e)) from None
    return out


def check_arguments(args: argparse.Namespace) -> None:
    if not 1 <= args.robots <= 16:
        raise MissionInputError(f"--robots must be 1..16, got {args.robots}")
    if not (math.isfinite(args.density) and 0.0 <= args.density <= 1.0):
        raise MissionInputError(f"--density must be in 0..1, got {args.density}")
    if not (math.isfinite(args.time_limit) and args.time_limit > 0):
        raise MissionInputError(f"--time-limit must be > 0, got {args.time_limit}")
    if args.radio_range is not None and not (math.isfinite(args.radio_range)
                                             and args.radio_range > 0):
        raise MissionInputError(f"--radio-range must be > 0, got {args.radio_range}")
    if args.real_time_factor is not None and not (math.isfinite(args.real_time_factor)
                                                  and args.real_time_factor >= 0):
        raise MissionInputError(f"--real-time-factor must be >= 0, got {args.real_time_factor}")
    if args.particles is not None and not 1 <= args.particles <= 1000:
        raise MissionInputError(f"--particles must be 1..1000, got {args.particles}")
    if not (math.isfinite(args.size) and args.size > 0):
        raise MissionInputError(f"--size must be > 0 m, got {args.size}")
    if args.wall_limit is not None and not (math.isfinite(args.wall_limit)
                                            and args.wall_limit > 0):
        raise MissionInputError(f"--wall-limit must be > 0 s, got {args.wall_limit}")
    if not 1 <= args.foxglove_port <= 65535:
        raise MissionInputError(f"--foxglove-port must be 1..65535, got {args.foxglove_port}")
    if args.domain_id is not None and not 0 <= args.domain_id <= 101:
        raise MissionInputError(f"--domain-id must be 0..101, got {args.domain_id}")
    if args.scenario:   # read and checked now: a bad one must not leave a run folder
        from sar_sim.scenario import ScenarioError, load_scenario

        try:
            load_scenario(args.scenario)
        except ScenarioError as e:
            raise MissionInputError(str(e)) from None
    parse_param_overrides(args.param)


def new_run_folder(out: str | None) -> Path:
    """The run folder, created now: --out must not exist yet (or be an empty folder); the
    default runs/<time> gets a -2, -3 ... suffix when a run started in the same second.

    Raises:
        MissionInputError: --out exists (a run folder is never reused).
    """
    from sar_common.outputs import OutputPathError, check_output

    if out is not None:
        try:
            folder = check_output(out, folder=True, option="--out")
        except OutputPathError as e:
            raise MissionInputError(str(e)) from None
        if folder.exists():
            if not (folder.is_dir() and not any(folder.iterdir())):
                raise MissionInputError(f"--out {out} exists already (a run folder is never "
                                        "reused: give a new one)")
            return folder
        folder.mkdir(parents=True)
        return folder
    base = Path("runs") / time.strftime("%Y%m%d-%H%M%S")
    for k in range(1, 1000):
        folder = (base if k == 1 else base.with_name(f"{base.name}-{k}")).resolve()
        try:
            folder.mkdir(parents=True)
            return folder
        except FileExistsError:
            continue
    raise MissionInputError(f"cannot find a free run folder next to {base}")


def generate_world_files(folder: Path, density: float, seed: int, n_robots: int, size: float,
                         radio_range: float, extra: list[str] | None = None) -> Path:
    """Generate a world exactly as `./sar world` does; returns the scenario YAML path."""
    from sar_sim import world_cli

    parser = argparse.ArgumentParser(prog="sar run")
    world_cli.add_arguments(parser)
    wargs = parser.parse_args(["-o", str(folder), "--density", str(density), "--seed", str(seed),
                               "--robots", str(n_robots), "--size", str(size),
                               "--radio-range", str(radio_range), *(extra or [])])
    rc = world_cli.main(wargs)
    if rc != 0:
        raise MissionInputError(f"world generation failed (exit {rc})")
    return folder / "scenario.yaml"


def prepare_scenario(args: argparse.Namespace, out_dir: Path):
    """Load the given scenario, or generate the default world; returns (path, Scenario)."""
    from sar_sim.scenario import ScenarioError, load_scenario, save_scenario

    if args.scenario:
        try:
            scenario = load_scenario(args.scenario)
        except ScenarioError as e:
            raise MissionInputError(str(e)) from None
        path = Path(args.scenario).resolve()
    else:
        path = generate_world_files(out_dir / "world", density=args.density, seed=args.seed,
                                    n_robots=args.robots, size=args.size,
                                    radio_range=args.radio_range or 10.0)
        scenario = load_scenario(path)
    if args.radio_range is not None and args.scenario:
        from dataclasses import replace

        scenario = replace(scenario, radio={**scenario.radio, "range_m": args.radio_range})
        path = save_scenario(out_dir / "scenario.yaml", scenario)
    return path, scenario


def main(args: argparse.Namespace) -> int:
    from sar_bringup.mission.domain import DomainError, claim_domain

    out_dir = None
    try:
        check_arguments(args)
        claim = claim_domain(args.domain_id)
        existed = args.out is not None and Path(args.out).is_dir()
        out_dir = new_run_folder(args.out)
        scenario_path, scenario = prepare_scenario(args, out_dir)
    except (MissionInputError, DomainError, OSError) as e:
        if out_dir is not None and out_dir.is_dir():   # leave nothing behind on bad input
            import shutil

            shutil.rmtree(out_dir, ignore_errors=True)
            if existed:   # the user's empty folder stays
                out_dir.mkdir(exist_ok=True)
        print(f"sar run: {e}", file=sys.stderr)
        return 2
    from sar_bringup.mission.graph import MissionConfig

    if not args.quiet:
        print(f"[sar run] run folder {out_dir}, ROS domain {claim.domain_id} "
              f"(discovery {claim.discovery_range})", flush=True)

    cfg = MissionConfig(
        scenario=str(scenario_path), robot_ids=[r.id for r in scenario.robots],
        out_dir=str(out_dir), lockstep=args.real_time_factor is None,
        real_time_factor=args.real_time_factor or 0.0, strategy=args.strategy,
        merge=not args.no_merge, comm=args.comm, record=args.record, time_limit=args.time_limit,
        seed=args.seed, particles=args.particles,
        victims_xy=[c for v in scenario.victims for c in (v.x, v.y)],
        overrides=parse_param_overrides(args.param),
        foxglove_port=args.foxglove_port if args.foxglove else None)
    result = run(cfg, single_process=args.single_process, quiet=args.quiet,
                 wall_limit=args.wall_limit, domain=claim)
    claim.release()
    return 0 if result.get("state") == "success" else 1


def run(cfg, single_process: bool = False, quiet: bool = False,
        wall_limit: float | None = None, faults=None, domain=None, placement=None) -> dict:
    """Run a mission graph to its end and return the report (also in cfg.out_dir).

    Args:
        cfg: MissionConfig.
        single_process: all nodes in this process.
        quiet: no live view.
        wall_limit: abort after this many wall seconds.
        faults: optional callable(launcher, mission_status) called on every status, for fault
            injection in system tests.
        domain: the run's DomainClaim (None: the ROS_DOMAIN_ID of the environment).
        placement: optional callable(NodeSpec) run on every node before it starts, e.g. to
            put robots' nodes on other hosts (``hosts.NetnsTeam.place``).
    """
    import os

    import rclpy

    from sar_bringup.mission.graph import mission_specs, recorder_ready_topics
    from sar_bringup.mission.launcher import Launcher, NodeSpec
    from sar_bringup.mission.live_view import LiveView, summary_table
    from sar_common.qos import RELIABLE_QOS
    from sar_common.ros_utils import make_executor
    from sar_interfaces.msg import ExplorerStatus, MissionStatus

    out_dir = Path(cfg.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    specs = mission_specs(cfg)
    if cfg.record:
        specs.append(NodeSpec("recorder", "sar_bringup.bag.recorder",
                              # every topic but the lockstep acks (70 a second, no data)
                              arguments=["-o", str(out_dir / "run.mcap"), "--all",
                                         "--exclude", "/sim/step_ack",
                                         *(["--ready-topics", *recorder_ready_topics(cfg)]
                                           if cfg.lockstep else [])],
                              parameters={"use_sim_time": True}, restart="never",
                              # SIGTERM, not SIGKILL, if `sar run` dies: the bag is closed
                              death_signal=signal.SIGTERM, stop_grace=30.0))
    if placement is not None:
        for s in specs:
            placement(s)
    domain_env = domain.env() if domain is not None else {}
    saved_env = {k: os.environ.get(k) for k in domain_env}
    os.environ.update(domain_env)   # this process's own context and --single-process nodes
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("sar_run", context=context)
    latest: dict = {"mission": None, "robots": {rid: None for rid in cfg.robot_ids}}
    node.create_subscription(MissionStatus, "/mission/status",
                             lambda m: latest.__setitem__("mission", m), RELIABLE_QOS)
    for rid in cfg.robot_ids:
        node.create_subscription(ExplorerStatus, f"/{rid}/explore/status",
                                 lambda m, r=rid: latest["robots"].__setitem__(r, m),
                                 RELIABLE_QOS)
    stop = threading.Event()
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in previous:
        signal.signal(s, lambda *_: stop.set())
    view = None if quiet else LiveView()
    log = open(out_dir / "nodes.log", "a")  # noqa: SIM115 - closed in finally

    def on_event(ev):
        if ev.kind in ("restarting", "gave_up") or (ev.kind == "exited" and ev.returncode):
            print(f"[sar run] {ev.label} {ev.kind} (exit code {ev.returncode})", flush=True)

    launcher = Launcher(output=log, log_dir=out_dir / "logs", on_event=on_event,
                        env=domain_env)
    t0 = time.monotonic()
    in_process = None
    executor = make_executor(context=context)
    executor.add_node(node)
    try:
        if single_process:
            from sar_bringup.mission.single_process import InProcessGraph

            in_process = InProcessGraph([s for s in specs if s.name != "recorder"])
            in_process.start()
            for s in specs:
                if s.name == "recorder":
                    launcher.add(s)
        else:
            for s in specs:
                launcher.add(s)
        final_state = None
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
            m = latest["mission"]
            if view is not None:
                view.render(m, latest["robots"])
            if faults is not None:
                faults(launcher, m)
            if m is not None and m.state not in ("running", ""):
                final_state = m.state
                break
            if not single_process and "sim" not in launcher.pids() and time.monotonic() - t0 > 5:
                print("[sar run] the simulator stopped; ending the mission", flush=True)
                break
            if wall_limit is not None and time.monotonic() - t0 > wall_limit:
                print(f"[sar run] wall-time limit of {wall_limit:.0f} s reached", flush=True)
                break
        if view is not None:
            view.render(latest["mission"], latest["robots"], force=True)
        report_file = out_dir / "report.json"
        if final_state is not None:
            # The monitor writes the report as it announces the end; wait for the file.
            deadline = time.monotonic() + 15.0
            while time.monotonic() < deadline and not report_file.is_file():
                executor.spin_once(timeout_sec=0.1)
    finally:
        wall = time.monotonic() - t0
        if in_process is not None:
            in_process.stop()
        launcher.shutdown()
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
        log.close()
        for s, h in previous.items():
            signal.signal(s, h)
        for k, v in saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    report_file = out_dir / "report.json"
    try:
        report = json.loads(report_file.read_text())
    except (OSError, ValueError):
        report = {"state": "aborted", "robots": {}}
    m = latest["mission"]
    sim_elapsed = float(report.get("sim_time_s") or (m.elapsed if m is not None else 0.0))
    report["wall_time_s"] = wall
    report["real_time_factor"] = sim_elapsed / wall if wall > 0 else 0.0
    report["restarts"] = sorted(launcher.restart_counts().items())
    report["ros_domain_id"] = int(os.environ.get("ROS_DOMAIN_ID", "0") if domain is None
                                  else domain.domain_id)
    report["bag"] = str(out_dir / "run.mcap") if cfg.record else None
    if cfg.record:
        report["bag_check"] = check_bag(out_dir / "run.mcap")
        bag_file = out_dir / "run.mcap"
        if bag_file.is_file() and sim_elapsed > 0:
            report["bag_mb"] = round(bag_file.stat().st_size / 1e6, 2)
            report["bag_mb_per_sim_min"] = round(report["bag_mb"] / (sim_elapsed / 60.0), 2)
    report_file.write_text(json.dumps(report, indent=2))
    if not quiet:
        print(summary_table(report), flush=True)
        print(f"report: {report_file}", flush=True)
    return report


def check_bag(path: Path) -> dict:
    """Is the run's bag complete? If the recorder did not close it (killed), repair it in
    place: the damaged file is kept as ``run.damaged.mcap`` and ``run.mcap`` is rewritten
    with every message up to the last complete chunk, readable by any MCAP reader."""
    from sar_common.bag import BagError, bag_is_complete, repair_bag

    if not path.is_file():
        return {"state": "missing"}
    try:
        if bag_is_complete(path):
            return {"state": "complete"}
        damaged = path.with_name(path.stem + ".damaged.mcap")
        path.replace(damaged)
        status = repair_bag(damaged, path)
    except (BagError, OSError) as e:
        return {"state": "unreadable", "reason": str(e)}
    print(f"[sar run] the recorder did not close {path.name}: repaired ({status.describe()}); "
          f"the original is {damaged.name}", flush=True)
    return {"state": "repaired", "messages": status.messages, "reason": status.reason,
            "original": str(damaged)}
