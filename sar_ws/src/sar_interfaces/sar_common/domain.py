"""A ROS domain of its own for each `./sar run` (and each ROS benchmark), so missions on one
machine never mix. Pure Python (no rclpy): the environment must be set before rclpy starts.

A run holds an exclusive ``flock`` on ``<lock dir>/domain-<N>.lock`` for as long as it lives;
the kernel drops the lock when the process ends in any way (SIGKILL included), so a domain is
never left claimed by a dead run. The automatic choice takes the first free domain of
``SAR_DOMAIN_RANGE`` ("lo-hi", default 1-101: 0 is where other ROS software on the machine
talks by default, and Linux DDS port numbers stay valid up to 101). Discovery is confined to
this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless the user's environment sets
another range (see the README on running nodes on several machines).

On Fast DDS, "this machine only" is a profile (``loopback_profile``: UDPv4 on 127.0.0.1, no
shared memory) instead of rmw's LOCALHOST mode, which always adds the shared-memory
transport: a process killed while it creates a shared-memory port leaves an empty
``/dev/shm/fastrtps_port*`` segment, and every later participant that opens that port waits
for it forever inside ``rcl_node_init``, where no signal but SIGKILL reaches it. Nodes die
by SIGKILL here on purpose (restart tests, launcher escalation), so one such segment used to
hang every following mission on the machine.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

DEFAULT_RANGE = (1, 101)
MAX_DOMAIN = 101
LOOPBACK = "127.0.0.1"
FASTDDS_RMWS = ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")


class DomainError(ValueError):
    """No free domain, a bad range, or the requested domain is held by another run."""


def lock_dir() -> Path:
    return Path(os.environ.get("SAR_DOMAIN_LOCK_DIR", Path(tempfile.gettempdir())
                               / "sar-ros-domains"))


def domain_range(text: str | None = None) -> tuple[int, int]:
    """``SAR_DOMAIN_RANGE`` ("lo-hi") -> (lo, hi).

    Raises:
        DomainError: not "lo-hi" with 0 <= lo <= hi <= 101.
    """
    text = os.environ.get("SAR_DOMAIN_RANGE") if text is None else text
    if not text:
        return DEFAULT_RANGE
    try:
        lo, hi = (int(v) for v in text.split("-"))
    except ValueError:
        raise DomainError(f"SAR_DOMAIN_RANGE={text!r}: expected 'lo-hi', e.g. 1-101") from None
    if not 0 <= lo <= hi <= MAX_DOMAIN:
        raise DomainError(f"SAR_DOMAIN_RANGE={text!r}: domains must lie in 0-{MAX_DOMAIN}")
    return lo, hi


# Socket buffers of the UDP transport: the kernel default (208 KiB) overflowed on bursts of
# maps and scans (84 datagrams dropped in a 40 s default mission at idle, each a reliable
# sample repaired only by a later NACK); the kernel caps the request at net.core.rmem_max.
UDP_BUFFER_BYTES = 4 << 20


def fastdds_profile(interfaces: list[str], peers: list[str], peers_range: int = 16) -> str:
    """A Fast DDS XML profile: UDPv4 only (no shared memory), on these interface addresses,
    discovering these peer addresses by unicast (each address covers `peers_range`
    participant ids; participants with higher ids are still found when they announce)."""
    allowed = "".join(f"<address>{a}</address>" for a in interfaces)
    initial = "".join(f"<locator><udpv4><address>{a}</address></udpv4></locator>"
                      for a in peers)
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com">
 <profiles>
  <transport_descriptors>
   <transport_descriptor>
    <transport_id>sar_udp</transport_id>
    <type>UDPv4</type>
    <maxInitialPeersRange>{peers_range}</maxInitialPeersRange>
    <sendBufferSize>{UDP_BUFFER_BYTES}</sendBufferSize>
    <receiveBufferSize>{UDP_BUFFER_BYTES}</receiveBufferSize>
    <interfaceWhiteList>{allowed}</interfaceWhiteList>
   </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="sar_host" is_default_profile="true">
   <rtps>
    <userTransports><transport_id>sar_udp</transport_id></userTransports>
    <useBuiltinTransports>false</useBuiltinTransports>
    <builtin><initialPeersList>{initial}</initialPeersList></builtin>
   </rtps>
  </participant>
 </profiles>
</dds>
"""


def loopback_profile() -> Path:
    """The machine-only Fast DDS profile (loopback UDPv4, 32 participant ids), written once
    into the lock folder and rewritten only if its text changed."""
    path = lock_dir() / "fastdds_loopback.xml"
    text = fastdds_profile([LOOPBACK], [LOOPBACK], peers_range=32)
    try:
        if path.read_text() == text:
            return path
    except OSError:
        pass
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    tmp.write_text(text)
    tmp.replace(path)   # atomic: a concurrent reader sees the old or the new file, whole
    return path


def isolation_env(domain_id: int, discovery_range: str = "LOCALHOST") -> dict[str, str]:
    """The environment that puts a process's ROS traffic on `domain_id`, discovered over
    `discovery_range`. LOCALHOST on Fast DDS (unless the user set a profile file of their
    own) is the loopback profile, with the range left to it."""
    env = {"ROS_DOMAIN_ID": str(domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": discovery_range}
    own_profile = os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE")
    if (discovery_range == "LOCALHOST"
            and os.environ.get("RMW_IMPLEMENTATION", "") in FASTDDS_RMWS
            and (not own_profile or Path(own_profile).name == "fastdds_loopback.xml")):
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"   # the profile decides
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(loopback_profile())
    return env


@dataclass
class DomainClaim:
    """A claimed domain; the claim lasts until ``release()`` or the end of the process."""

    domain_id: int
    discovery_range: str
    _fd: int | None = None

    def env(self) -> dict[str, str]:
        """The environment every node of the run gets."""
        return isolation_env(self.domain_id, self.discovery_range)

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def _try_lock(domain_id: int) -> int | None:
    folder = lock_dir()
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder / f"domain-{domain_id}.lock", os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return fd


def claim_domain(requested: int | None = None) -> DomainClaim:
    """Claim `requested`, or the first free domain of the range.

    Raises:
        DomainError: the requested domain is out of range or held by another run, or every
            domain of the range is held.
    """
    discovery = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "LOCALHOST"
    if requested is not None:
        if not 0 <= requested <= MAX_DOMAIN:
            raise DomainError(f"--domain-id must be 0..{MAX_DOMAIN}, got {requested}")
        fd = _try_lock(requested)
        if fd is None:
            raise DomainError(f"ROS domain {requested} is in use by another ./sar run on "
                              "this machine (leave out --domain-id to get a free one)")
        return DomainClaim(requested, discovery, fd)
    lo, hi = domain_range()
    for domain_id in range(lo, hi + 1):   # flock decides races between runs started together
        fd = _try_lock(domain_id)
        if fd is not None:
            return DomainClaim(domain_id, discovery, fd)
    raise DomainError(f"every ROS domain in {lo}-{hi} is in use by another ./sar run "
                      "(set SAR_DOMAIN_RANGE or --domain-id)")
