"""Reliability of `./sar run` as a whole: missions isolated on their own ROS domains, no node
outliving its launcher, bags a killed recorder leaves repaired, `--param` checked against
what the nodes really declare."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sar_bringup.mission import domain as domain_mod
from sar_common.bag import BagReader, BagWriter, bag_is_complete, repair_bag
from sar_common.messages import header_stamp_ns

ROOT = Path(__file__).resolve().parents[1]


def test_domains_are_claimed_once_and_freed_when_the_holder_dies(tmp_path, monkeypatch):
    monkeypatch.setenv("SAR_DOMAIN_LOCK_DIR", str(tmp_path))
    monkeypatch.setenv("SAR_DOMAIN_RANGE", "30-31")
    a = domain_mod.claim_domain()
    b = domain_mod.claim_domain()
    assert {a.domain_id, b.domain_id} == {30, 31}
    with pytest.raises(domain_mod.DomainError, match="every ROS domain in 30-31"):
        domain_mod.claim_domain()
    with pytest.raises(domain_mod.DomainError, match="in use by another"):
        domain_mod.claim_domain(a.domain_id)
    a.release()
    assert domain_mod.claim_domain(a.domain_id).domain_id == a.domain_id
    b.release()
    # A holder that is SIGKILLed frees its domain (the kernel drops the flock).
    code = ("import os, sys, time; from sar_bringup.mission.domain import claim_domain; "
            "c = claim_domain(31); print(c.domain_id, flush=True); time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "31"
        with pytest.raises(domain_mod.DomainError):
            domain_mod.claim_domain(31)
    finally:
        holder.kill()
        holder.wait(timeout=10)
    env = domain_mod.claim_domain(31).env()
    assert env["ROS_DOMAIN_ID"] == "31"
    if os.environ.get("RMW_IMPLEMENTATION", "") in domain_mod.FASTDDS_RMWS:
        # machine-only discovery without shared memory (see the domain module's docstring)
        profile = Path(env["FASTRTPS_DEFAULT_PROFILES_FILE"]).read_text()
        assert "<useBuiltinTransports>false</useBuiltinTransports>" in profile
        assert "<address>127.0.0.1</address>" in profile and "SHM" not in profile
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    else:
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


@pytest.mark.ros
def test_run_nodes_use_no_shared_memory_segment(ros_domain):
    """A node on a run's isolation environment talks over loopback UDP only: it opens no
    /dev/shm/fastrtps_* segment, so an empty segment left by a node killed mid-start cannot
    hang it (it did: every participant opening that port waited forever in rcl_node_init)."""
    if os.environ.get("RMW_IMPLEMENTATION", "") not in domain_mod.FASTDDS_RMWS:
        pytest.skip("the shared-memory hang and its profile are Fast DDS's")
    code = ("import os, sys, rclpy; rclpy.init(); n = rclpy.create_node('shm_probe'); "
            "print('up', flush=True); sys.stdin.readline()")
    node = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True,
                            env={**os.environ, **domain_mod.isolation_env(ros_domain)})
    try:
        assert node.stdout.readline().strip() == "up"
        fd_dir = Path(f"/proc/{node.pid}/fd")
        opened = [os.readlink(f) for f in fd_dir.iterdir() if f.is_symlink()]
        maps = Path(f"/proc/{node.pid}/maps").read_text()
        shm = [f for f in opened if "/dev/shm/fastrtps" in f]
        assert shm == [] and "/dev/shm/fastrtps" not in maps, shm
    finally:
        node.kill()
        node.wait(timeout=10)


def _scan_bag(path: Path, n: int) -> list:
    """A zstd bag of n LaserScans in many small chunks; returns what was written."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import LaserScan

    written = []
    with BagWriter(path, chunk_size=4096, compression="zstd") as bag:
        bag.add_topic("/scan", "sensor_msgs/msg/LaserScan")
        for i in range(n):
            msg = LaserScan(angle_increment=0.01, range_max=10.0,
                            ranges=list(np.linspace(0.5, 5.0, 360) + i * 1e-3))
            msg.header.stamp.sec = i
            data = serialize_message(msg)
            bag.write("/scan", data, i * 1_000_000_000)
            written.append(data)
    return written


@pytest.mark.parametrize("cut", [0.3, 0.55, 0.8, 0.97])
def test_repair_makes_a_cut_bag_readable_by_every_reader(tmp_path, cut):
    """A bag cut anywhere (a killed recorder) is rewritten up to its last complete chunk;
    the mcap library's seeking reader and rosbags then open it, and it holds exactly the
    messages our reader recovers from the cut file, bit for bit."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    full = tmp_path / "full.mcap"
    written = _scan_bag(full, 200)
    data = full.read_bytes()
    cut_bag = tmp_path / "cut.mcap"
    cut_bag.write_bytes(data[: int(len(data) * cut)])
    assert not bag_is_complete(cut_bag)
    recovered = [m.data for m in BagReader(cut_bag).messages()]
    # (a cut in the summary section loses no message)
    assert 0 < len(recovered) <= len(written) and recovered == written[: len(recovered)]
    fixed = tmp_path / "fixed.mcap"
    status = repair_bag(cut_bag, fixed)
    assert status.messages == len(recovered)
    assert cut_bag.read_bytes() == data[: int(len(data) * cut)], "the input was changed"
    assert bag_is_complete(fixed)
    with open(fixed, "rb") as f:
        assert [m.data for _s, _c, m in make_reader(f).iter_messages()] == recovered
    with AnyReader([fixed], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        got = [raw for _c, _t, raw in reader.messages()]
    assert got == recovered


def test_bag_repair_command(tmp_path, capfd):
    from sar_bringup.cli import main as sar

    full = tmp_path / "full.mcap"
    _scan_bag(full, 100)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[:-5000])
    assert sar(["bag", "info", str(cut)]) == 1
    assert json.loads(capfd.readouterr().out)["complete"] is False
    assert sar(["bag", "repair", str(cut), str(tmp_path / "fixed.mcap")]) == 0
    assert sar(["bag", "info", str(tmp_path / "fixed.mcap")]) == 0


def test_param_registry_is_what_the_nodes_declare(tmp_path, rclpy_context):
    """Construct every node the way the launcher does and compare the parameters it declares
    with the table `--param` is checked against: the two cannot drift apart."""
    from sar_bringup.mission.parameters import IMPLICIT, PARAM_NODES, declared_parameters
    from sar_bringup.mission.run_mission import generate_world_files
    from sar_bringup.mission.single_process import node_class

    scenario = generate_world_files(tmp_path / "world", density=0.1, seed=1, n_robots=1,
                                    size=8.0, radio_range=10.0)
    modules = {"sim": ("sar_sim.sim_node", {"scenario": str(scenario), "lockstep": False}),
               "radio_relay": ("sar_sim.radio_relay_node", {"robot_ids": ["r1"]}),
               "slam": ("sar_slam.slam_node", {}),
               "explore": ("sar_explore.explore_node", {}),
               "merge": ("sar_merge.merge_node", {"robot_ids": ["r1"]})}
    assert set(modules) == set(PARAM_NODES)
    from rclpy.parameter import Parameter

    for name, (module, params) in modules.items():
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        node = node_class(module)(context=rclpy_context, parameter_overrides=overrides)
        try:
            declared = set(node.list_parameters([], 0).names) - {
                "start_type_description_service"}
        finally:
            node.destroy_node()
        assert declared == set(declared_parameters(name)) | set(IMPLICIT), name


def _marked_processes(marker: str) -> list[int]:
    """Live (not zombie) processes whose environment carries `marker`."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if marker.encode() not in (entry / "environ").read_bytes():
                continue
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            pids.append(int(entry.name))
    return pids


def _sar_run(args: list[str], env: dict) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sar_bringup.cli", "run", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, cwd=ROOT)


def _wait(condition, timeout: float, period: float = 0.1) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(period)
    return condition()


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _is_recorder(pid: int) -> bool:
    return "sar_bringup.bag.recorder" in _cmdline(pid)


def _describe(pids: list[int]) -> list[str]:
    return [f"{p}: {_cmdline(p)[:120]}" for p in pids]


def _domain_env(ros_domain: int, tmp_path: Path) -> dict:
    env = dict(os.environ)
    # The automatic choice stays inside the suite's range (SAR_TEST_DOMAINS), or else in a few
    # domains from the test's own: a test may run two missions at once, each claims one.
    lo = min(ros_domain, 101 - 3)
    env["SAR_DOMAIN_RANGE"] = os.environ.get("SAR_TEST_DOMAINS", f"{lo}-{lo + 3}")
    return env


@pytest.mark.ros
@pytest.mark.system
def test_sigkilled_launcher_leaves_no_node_alive(tmp_path, ros_domain):
    """SIGKILL `./sar run` mid-mission: within 5 s no node of it but the recorder is left,
    and the recorder (told by the kernel with SIGTERM) exits within its stop grace, its bag
    closed."""
    marker = f"SAR_TEST_MARKER={os.getpid()}-{time.monotonic_ns()}"
    env = _domain_env(ros_domain, tmp_path)
    env[marker.split("=")[0]] = marker.split("=")[1]
    out = tmp_path / "run"
    proc = _sar_run(["--robots", "1", "--size", "10", "--density", "0.2", "--time-limit",
                     "300", "--quiet", "--out", str(out)], env)
    try:
        # the launcher, sim, relay, slam, explore, merge, monitor, recorder
        assert _wait(lambda: len(_marked_processes(marker)) >= 8 and
                     (out / "run.mcap").is_file(), 90), proc.stdout.read() if \
            proc.poll() is not None else "nodes did not start"
        assert _wait(lambda: (out / "run.mcap").stat().st_size > 0, 60)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        # The kernel SIGKILLs every node but the recorder at once; the recorder gets SIGTERM
        # and has its stop grace (run_mission: 30 s) to close the bag, as on a clean stop.
        assert _wait(lambda: all(_is_recorder(p) for p in _marked_processes(marker)), 5.0), \
            f"still alive 5 s later: {_describe(_marked_processes(marker))}"
        assert _wait(lambda: not _marked_processes(marker), 30.0), \
            f"the recorder still alive 30 s later: {_describe(_marked_processes(marker))}"
    finally:
        for pid in _marked_processes(marker):
            os.kill(pid, signal.SIGKILL)
    assert bag_is_complete(out / "run.mcap")


@pytest.mark.ros
@pytest.mark.system
def test_two_missions_at_once_give_the_reports_each_gives_alone(tmp_path, ros_domain):
    """Two `./sar run` at the same time on one machine (different worlds) each report what
    they report alone; each bag holds only its own world map."""
    from sar_bringup.mission.graph import MissionConfig  # noqa: F401 - ROS available

    env = _domain_env(ros_domain, tmp_path)
    common = ["--robots", "1", "--size", "10", "--density", "0.2", "--time-limit", "25",
              "--quiet"]

    def mission(seed: int, name: str) -> subprocess.Popen:
        return _sar_run([*common, "--seed", str(seed), "--out", str(tmp_path / name)], env)

    def figures(name: str) -> dict:
        r = json.loads((tmp_path / name / "report.json").read_text())
        return {"domain": r["ros_domain_id"], "state": r["state"],
                "sim_time": r["sim_time_s"], "path": round(r["total_path_length_m"], 6),
                "coverage": round(r["coverage"], 6)}

    for seed, name in ((3, "alone3"), (4, "alone4")):
        p = mission(seed, name)
        assert p.wait(timeout=400) in (0, 1), p.stdout.read()
    both = [mission(3, "both3"), mission(4, "both4")]
    for p in both:
        assert p.wait(timeout=400) in (0, 1), p.stdout.read()
    a3, a4, b3, b4 = (figures(n) for n in ("alone3", "alone4", "both3", "both4"))
    assert b3["domain"] != b4["domain"]
    for alone, together in ((a3, b3), (a4, b4)):
        alone.pop("domain"), together.pop("domain")
        assert together == alone
    assert a3 != a4
    for name in ("both3", "both4"):
        maps = [m for m in BagReader(tmp_path / name / "run.mcap").messages(["/sim/world_map"])]
        assert len(maps) == 1, (name, len(maps))

    def merged_stamps(name: str) -> list[int]:
        """Stamps of the robot's merged-frame maps in the bag during the mission (the bag
        goes on until the nodes are stopped)."""
        bag = BagReader(tmp_path / name / "run.mcap")
        stamps = [header_stamp_ns(m.data) for m in bag.messages(["/r1/global_map"])]
        return [t for t in stamps if t <= 25e9]

    # Lockstep's contract: the ground station's maps reach the robot within input_lag (1 s)
    # of their stamp, alone and together (a global map publisher created at the first merge
    # was matched after discovery: one robot got its first map 2.6 s after its stamp alone,
    # 0.4 s together, and the two missions parted). The robot counts what it got later than
    # due; the bag's log times cannot show it, as the recorder is no lockstep consumer and
    # under load logs a burst of messages late (measured: scans stamped 3.6-4.0 s and the
    # first merged map all logged at 4.3 s while the robot had them in time).
    for name in ("alone3", "alone4", "both3", "both4"):
        report = json.loads((tmp_path / name / "report.json").read_text())
        assert report["late_inputs"] == 0 and report["late_local_inputs"] == 0, name
    for alone, together in (("alone3", "both3"), ("alone4", "both4")):
        assert merged_stamps(alone) and merged_stamps(together) == merged_stamps(alone)
