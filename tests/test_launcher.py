"""The launcher starts real node processes, restarts one that dies, and leaves none behind."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from sar_bringup.mission.launcher import Launcher, NodeSpec, format_parameter

FIXTURES = Path(__file__).parent / "fixtures"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie is dead for our purposes.
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def _wait(cond, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.05)
    return cond()


def test_ros_args_and_parameter_formatting():
    spec = NodeSpec("slam", "sar_slam.slam_node", namespace="/r1", parameter_files=["a.yaml"],
                    parameters={"use_sim_time": True, "particles": 30, "ids": ["r1", "r2"],
                                "frame": ""}, remappings={"scan": "scan_filtered"})
    assert spec.label == "r1/slam"
    assert spec.ros_args() == [
        "--ros-args", "-r", "__node:=slam", "-r", "__ns:=/r1", "--params-file", "a.yaml",
        "-p", "use_sim_time:=true", "-p", "particles:=30", "-p", "ids:=[r1,r2]",
        "-p", "frame:=''", "-r", "scan:=scan_filtered"]
    assert format_parameter(0.5) == "0.5"
    with pytest.raises(ValueError, match="restart must be one of"):
        NodeSpec("x", "m", restart="sometimes")


@pytest.mark.ros
def test_restart_forward_and_shutdown(ros_domain):
    out = io.StringIO()
    env = {"PYTHONPATH": f"{FIXTURES}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    with Launcher(output=out, shutdown_timeout=5.0) as launcher:
        launcher.add(NodeSpec("ticker", "ticker_node", namespace="/r1", env=env,
                              restart="on-failure", restart_delay=0.1))
        launcher.add(NodeSpec("ticker", "ticker_node", namespace="/r2", env=env,
                              restart="never", parameters={"start": 5}))
        assert _wait(lambda: "ticker up in namespace /r2" in out.getvalue()
                     and "ticker up in namespace /r1" in out.getvalue(), 30)
        first = launcher.pids()["r1/ticker"]
        launcher.kill("r1/ticker")
        assert _wait(lambda: launcher.pids().get("r1/ticker", first) != first, 15), out.getvalue()
        assert "[launcher] r1/ticker restarting" in out.getvalue()
        launcher.kill("r2/ticker", signal.SIGKILL)
        assert _wait(lambda: "r2/ticker" not in launcher.pids(), 10)
        pids = list(launcher.pids().values())
    assert all(not _alive(p) for p in pids)
    assert "[r1/ticker]" in out.getvalue()
    kinds = [(e.kind, e.label) for e in launcher.events]
    assert ("restarting", "r1/ticker") in kinds and ("restarting", "r2/ticker") not in kinds


ORCHESTRATOR = textwrap.dedent('''
    import json, signal, sys, threading
    from sar_bringup.mission.launcher import Launcher, NodeSpec
    pid_file, env_path = sys.argv[1], sys.argv[2]
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *a: stop.set())
    signal.signal(signal.SIGTERM, lambda *a: stop.set())
    def dump(_event=None):
        with open(pid_file, "w") as f:
            json.dump(launcher.pids(), f)
    launcher = Launcher(on_event=dump)
    for ns in ("/a", "/b", "/c"):
        launcher.add(NodeSpec("ticker", "ticker_node", namespace=ns,
                              env={"PYTHONPATH": env_path}))
    while not stop.wait(0.1):
        dump()
    launcher.shutdown()
    print("orchestrator stopped", flush=True)
''')


@pytest.mark.ros
def test_sigint_leaves_no_child(ros_domain, tmp_path):
    pid_file = tmp_path / "pids.json"
    env_path = f"{FIXTURES}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"
    proc = subprocess.Popen([sys.executable, "-c", ORCHESTRATOR, str(pid_file), env_path],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    def three_children():
        try:
            return len(json.loads(pid_file.read_text())) == 3
        except (OSError, ValueError):
            return False

    try:
        assert _wait(three_children, 30)
        pids = list(json.loads(pid_file.read_text()).values())
        assert all(_alive(p) for p in pids)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=10)
        assert time.monotonic() - t0 < 6.0
        assert "orchestrator stopped" in out
        assert _wait(lambda: not any(_alive(p) for p in pids), 2.0), pids
    finally:
        if proc.poll() is None:
            proc.kill()
