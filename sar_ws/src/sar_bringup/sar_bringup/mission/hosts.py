"""Robots as separate hosts: each robot's SLAM and explorer on its own (network) host, the
station (simulator, radio relay, merge, monitor) on another, over DDS.

On real machines, each computer runs its nodes with the same ``ROS_DOMAIN_ID`` and a Fast DDS
profile (``fastdds_profile``) listing the interfaces it may use and the addresses of its peers
(README, "Running the nodes on several machines"). Here the hosts are Linux network
namespaces (``NetnsTeam``, root only): robot K's namespace is joined to the station by two
veth links,

* the *body* link (10.231.K.0/24): what a robot's own sensors and motors would carry -- the
  simulator's scans, odometry, clock and steps to the robot, its velocity commands back; the
  simulator only listens on body links;
* the *radio* link (10.232.K.0/24): robot <-> radio relay (maps, team goals, global map,
  alignments); the relay only listens on radio links,

so ``ip link set <radio link> down`` is a real radio loss for that robot and nothing else:
it keeps exploring on its own map, and the station hears from it again when the link is up.
Shared-memory transport is off everywhere (``useBuiltinTransports`` false), so no DDS traffic
passes between namespaces except through these links.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from sar_common.domain import fastdds_profile

BODY_NET = "10.231"
RADIO_NET = "10.232"


class NetnsError(RuntimeError):
    """Network namespaces cannot be made here (not root, no iproute2, not permitted)."""


def _ip(*args: str, netns: str | None = None) -> None:
    cmd = ["ip", *(["netns", "exec", netns, "ip"] if netns else []), *args]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise NetnsError(f"{' '.join(cmd)}: {done.stderr.strip() or done.returncode}")


def netns_available() -> str | None:
    """None if network namespaces can be made here, else why not."""
    if shutil.which("ip") is None:
        return "needs iproute2 ('ip netns')"
    if os.geteuid() != 0:
        return "needs root to create network namespaces"
    name = f"sarprobe{os.getpid()}"
    try:
        _ip("netns", "add", name)
    except NetnsError as e:
        return f"network namespaces not permitted here ({e})"
    subprocess.run(["ip", "netns", "del", name], capture_output=True)
    return None


def remove_stale_namespaces() -> list[str]:
    """Remove namespaces (and their station-side links) a killed NetnsTeam left behind: those
    named ``sar<pid>...`` whose pid is no longer alive. Returns their names."""
    import re

    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    stale = []
    for line in listed.splitlines():
        m = re.match(r"(sar(\d+)r\w+)", line.strip())
        if m is None or Path(f"/proc/{m.group(2)}").exists():
            continue
        stale.append(m.group(1))
        subprocess.run(["ip", "netns", "del", m.group(1)], capture_output=True)
        links = subprocess.run(["ip", "-o", "link"], capture_output=True, text=True).stdout
        for name in re.findall(rf"\d+: (s[br]{m.group(2)}\d+)[@:]", links):
            subprocess.run(["ip", "link", "del", name], capture_output=True)
    return stale


class NetnsTeam:
    """One network namespace per robot, joined to the station by a body and a radio link.

    Use as a context manager; everything is removed on exit. ``profiles`` holds the Fast DDS
    profile file of every role; ``place(spec)`` puts a NodeSpec on its host.
    """

    def __init__(self, robot_ids: list[str], folder: str | os.PathLike) -> None:
        self.robot_ids = list(robot_ids)
        self.folder = Path(folder)
        tag = os.getpid()   # names carry the owner's pid: stale ones can be found and removed
        self.netns = {rid: f"sar{tag}{rid}" for rid in self.robot_ids}
        self.links = {rid: (f"sb{tag}{k}", f"sr{tag}{k}")   # station ends: body, radio
                      for k, rid in enumerate(self.robot_ids, start=1)}
        self.index = {rid: k for k, rid in enumerate(self.robot_ids, start=1)}
        self.profiles: dict[str, Path] = {}

    def station_address(self, rid: str, link: str) -> str:
        return f"{BODY_NET if link == 'body' else RADIO_NET}.{self.index[rid]}.1"

    def robot_address(self, rid: str, link: str) -> str:
        return f"{BODY_NET if link == 'body' else RADIO_NET}.{self.index[rid]}.2"

    def radio_link(self, rid: str) -> str:
        """The station-side name of a robot's radio link (for ``ip link set ... down``)."""
        return self.links[rid][1]

    def __enter__(self) -> NetnsTeam:
        try:
            self._create()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _create(self) -> None:
        remove_stale_namespaces()
        for rid in self.robot_ids:
            ns = self.netns[rid]
            _ip("netns", "add", ns)
            _ip("link", "set", "lo", "up", netns=ns)
            for link, host_end in zip(("body", "radio"), self.links[rid], strict=True):
                peer_end = host_end + "p"
                _ip("link", "add", host_end, "type", "veth", "peer", "name", peer_end)
                _ip("link", "set", peer_end, "netns", ns)
                _ip("addr", "add", self.station_address(rid, link) + "/24", "dev", host_end)
                _ip("link", "set", host_end, "up")
                _ip("addr", "add", self.robot_address(rid, link) + "/24", "dev", peer_end,
                    netns=ns)
                _ip("link", "set", peer_end, "up", netns=ns)
        self.folder.mkdir(parents=True, exist_ok=True)
        body = [self.station_address(r, "body") for r in self.robot_ids]
        radio = [self.station_address(r, "radio") for r in self.robot_ids]
        roles = {
            "station_body": (["127.0.0.1", *body],
                             ["127.0.0.1", *(self.robot_address(r, "body")
                                             for r in self.robot_ids)]),
            "station_radio": (["127.0.0.1", *radio],
                              ["127.0.0.1", *(self.robot_address(r, "radio")
                                              for r in self.robot_ids)]),
            "station_local": (["127.0.0.1"], ["127.0.0.1"]),
        }
        for rid in self.robot_ids:
            mine = [self.robot_address(rid, "body"), self.robot_address(rid, "radio")]
            roles[f"robot_{rid}"] = (["127.0.0.1", *mine],
                                     ["127.0.0.1", self.station_address(rid, "body"),
                                      self.station_address(rid, "radio")])
        for role, (interfaces, peers) in roles.items():
            path = self.folder / f"fastdds_{role}.xml"
            path.write_text(fastdds_profile(interfaces, peers))
            self.profiles[role] = path

    def place(self, spec) -> None:
        """Run a robot's nodes in its namespace; give every node its host's DDS profile."""
        rid = spec.namespace.strip("/")
        if rid in self.netns:
            spec.prefix = ["ip", "netns", "exec", self.netns[rid]]
            role = f"robot_{rid}"
        elif spec.name == "radio_relay":
            role = "station_radio"
        elif spec.name == "merge":
            role = "station_local"
        else:   # simulator, monitor, recorder: the station's body side (and loopback)
            role = "station_body"
        spec.env = {**spec.env,   # a copy: specs may share one env dict
                    "FASTRTPS_DEFAULT_PROFILES_FILE": str(self.profiles[role]),
                    "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}   # the profile decides

    def set_radio(self, rid: str, up: bool) -> None:
        _ip("link", "set", self.radio_link(rid), "up" if up else "down")

    def close(self) -> None:
        for rid in self.robot_ids:
            for host_end in self.links[rid]:
                subprocess.run(["ip", "link", "del", host_end], capture_output=True)
            subprocess.run(["ip", "netns", "del", self.netns[rid]], capture_output=True)


def radio_loss_demo(out: str | os.PathLike, down_at: float = 20.0, up_at: float = 45.0,
                    time_limit: float = 75.0, seed: int = 5) -> dict:
    """Two robots on their own network hosts, r2's radio link down from `down_at` to `up_at`
    sim seconds; no victim, so the mission runs to `time_limit`. Writes ``out/world``,
    ``out/run`` (report, bag) and ``out/radio_events.json``; returns the report.

    Run it in a process of its own (``python -m sar_bringup.mission.hosts OUT``): Fast DDS
    keeps the first profile a process loads, so this process talks only over the links.
    """
    import json
    from dataclasses import replace

    from sar_bringup.mission.graph import MissionConfig
    from sar_bringup.mission.run_mission import generate_world_files, run
    from sar_sim.scenario import load_scenario, save_scenario

    out = Path(out)
    # radio range beyond the field: the only radio loss is the link going down
    scenario = generate_world_files(out / "world", density=0.25, seed=seed, n_robots=2,
                                    size=12.0, radio_range=30.0)
    save_scenario(scenario, replace(load_scenario(scenario), victims=()))
    cfg = MissionConfig(scenario=str(scenario), robot_ids=["r1", "r2"],
                        out_dir=str(out / "run"), seed=seed, time_limit=time_limit)
    events: dict[str, float] = {}
    with NetnsTeam(cfg.robot_ids, out / "hosts") as team:
        # this process (the `sar run` side of the station) talks over the body links
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(team.profiles["station_body"])
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"

        def faults(launcher, status) -> None:
            if status is None:
                return
            if "down" not in events and status.elapsed >= down_at:
                team.set_radio("r2", up=False)
                events["down"] = status.elapsed
            if "up" not in events and status.elapsed >= up_at:
                team.set_radio("r2", up=True)
                events["up"] = status.elapsed

        report = run(cfg, quiet=True, wall_limit=400, faults=faults, placement=team.place)
    (out / "radio_events.json").write_text(json.dumps(events))
    return report


if __name__ == "__main__":
    import sys

    if len(sys.argv) != 2 or (why := netns_available()) is not None:
        print("usage: python -m sar_bringup.mission.hosts OUT (root, iproute2)"
              + ("" if len(sys.argv) != 2 else f": {why}"), file=sys.stderr)
        sys.exit(2)
    result = radio_loss_demo(sys.argv[1])
    sys.exit(0 if result.get("state") in ("timeout", "success") else 1)
