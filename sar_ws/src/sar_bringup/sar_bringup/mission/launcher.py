"""Start ROS nodes as child processes without ros2 launch: namespaces, remappings, parameter
files, prefixed log forwarding, restart policies and a bounded clean shutdown.

Each node runs as ``python -m <module> --ros-args ...`` in its own process group, so stopping
it also stops anything it started. ``Launcher.shutdown`` sends SIGINT, then SIGTERM, then
SIGKILL, and returns only when every child is reaped (within ``shutdown_timeout``, default 5 s;
a node's ``stop_grace`` may extend it, e.g. for the recorder to finish its bag).

No child outlives the launcher: each is started with ``prctl(PR_SET_PDEATHSIG)``, so the
kernel signals it (``NodeSpec.death_signal``, SIGKILL by default; the recorder takes SIGTERM
to close its bag) when the launcher dies, however it dies (SIGKILL included).
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

RESTART_POLICIES = ("never", "on-failure", "always")


@dataclass
class NodeSpec:
    """How to run one node.

    Attributes:
        name: node name (``__node`` remap), e.g. "slam".
        module: Python module with a ``main()`` that spins the node, e.g. "sar_slam.slam_node".
        namespace: e.g. "/r1" (empty for the root namespace).
        parameter_files: ROS 2 YAML parameter files, applied in order.
        parameters: single parameter overrides (applied after the files).
        remappings: topic remappings {from: to}.
        restart: "never", "on-failure" (non-zero exit or signal) or "always".
        max_restarts: restarts allowed before the node is given up.
        restart_delay: wall seconds before a restart.
        env: extra environment variables for this node.
        arguments: command-line arguments for the module before ``--ros-args``.
        death_signal: what the kernel sends the node when the launcher dies.
        stop_grace: wall seconds the node may take to stop at shutdown (at least the
            launcher's shutdown_timeout).
        prefix: command the node runs under, e.g. ["ip", "netns", "exec", "robot1"] to put
            it on another (network) host.
    """

    name: str
    module: str
    namespace: str = ""
    parameter_files: list[str] = field(default_factory=list)
    parameters: dict = field(default_factory=dict)
    remappings: dict = field(default_factory=dict)
    restart: str = "on-failure"
    max_restarts: int = 3
    restart_delay: float = 0.5
    env: dict = field(default_factory=dict)
    arguments: list[str] = field(default_factory=list)
    death_signal: int = signal.SIGKILL
    stop_grace: float = 0.0
    prefix: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.restart not in RESTART_POLICIES:
            raise ValueError(f"node {self.name}: restart must be one of {RESTART_POLICIES}, "
                             f"got {self.restart!r}")

    @property
    def label(self) -> str:
        ns = self.namespace.strip("/")
        return f"{ns}/{self.name}" if ns else self.name

    def ros_args(self) -> list[str]:
        args = ["--ros-args", "-r", f"__node:={self.name}"]
        if self.namespace:
            args += ["-r", f"__ns:=/{self.namespace.strip('/')}"]
        for f in self.parameter_files:
            args += ["--params-file", str(f)]
        for k, v in self.parameters.items():
            args += ["-p", f"{k}:={format_parameter(v)}"]
        for a, b in self.remappings.items():
            args += ["-r", f"{a}:={b}"]
        return args

    def command(self) -> list[str]:
        from sar_common import profiling

        if profiling.profile_dir() is not None:  # ./sar bench mission --profile
            head = profiling.wrapped_command(self.label, self.module)
        else:
            head = [sys.executable, "-m", self.module]
        return [*self.prefix, *head, *self.arguments, *self.ros_args()]


def format_parameter(value) -> str:
    """A value in the YAML form `-p name:=value` expects."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return "[" + ",".join(format_parameter(v) for v in value) + "]"
    if isinstance(value, str):
        return value if value else "''"
    return repr(value)


@dataclass
class LaunchEvent:
    kind: str          # "started", "exited", "restarting", "gave_up", "stopped"
    label: str
    pid: int | None
    returncode: int | None
    restarts: int


class _Child:
    def __init__(self, spec: NodeSpec):
        self.spec = spec
        self.proc: subprocess.Popen | None = None
        self.restarts = 0
        self.done = False          # no further restarts
        self.restart_at: float | None = None
        self.reader: threading.Thread | None = None


PR_SET_PDEATHSIG = 1


def _die_with_parent(sig: int) -> Callable[[], None]:
    """preexec_fn: the kernel sends `sig` to the child when its parent exits."""
    parent = os.getpid()

    def preexec() -> None:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
        if os.getppid() != parent:   # the parent died before prctl took effect
            os.kill(os.getpid(), int(sig))
    return preexec


class Launcher:
    """Runs a set of nodes; use as a context manager so children never outlive it.

    Args:
        env: environment every child gets on top of this process's (e.g. ROS_DOMAIN_ID).
    """

    def __init__(self, output: TextIO | None = None, log_dir: str | os.PathLike | None = None,
                 on_event: Callable[[LaunchEvent], None] | None = None,
                 shutdown_timeout: float = 5.0, poll_period: float = 0.1,
                 env: dict[str, str] | None = None):
        self._output = output if output is not None else sys.stdout
        self._log_dir = Path(log_dir) if log_dir else None
        self._on_event = on_event
        self._shutdown_timeout = shutdown_timeout
        self._poll_period = poll_period
        self._env = dict(env or {})
        self._children: list[_Child] = []
        self._lock = threading.RLock()
        self._out_lock = threading.Lock()
        self._stopping = threading.Event()
        self._monitor: threading.Thread | None = None
        self.events: list[LaunchEvent] = []

    # -- public API ---------------------------------------------------------------------
    def add(self, spec: NodeSpec) -> None:
        """Start a node now (and keep it running according to its restart policy)."""
        with self._lock:
            child = _Child(spec)
            self._children.append(child)
            self._spawn(child)
        if self._monitor is None:
            self._monitor = threading.Thread(target=self._watch, name="launcher", daemon=True)
            self._monitor.start()

    def pids(self) -> dict[str, int]:
        with self._lock:
            return {c.spec.label: c.proc.pid for c in self._children
                    if c.proc is not None and c.proc.poll() is None}

    def alive(self, label: str) -> bool:
        return label in self.pids()

    def kill(self, label: str, sig: int = signal.SIGKILL) -> None:
        """Send `sig` to a node's process group (fault injection); its policy decides the rest."""
        with self._lock:
            for c in self._children:
                if c.spec.label == label and c.proc is not None and c.proc.poll() is None:
                    _signal_group(c.proc, sig)

    def restart_counts(self) -> dict[str, int]:
        """{label: restarts done} for every node restarted at least once."""
        with self._lock:
            return {c.spec.label: c.restarts for c in self._children if c.restarts}

    def shutdown(self) -> None:
        """Stop every child: SIGINT, then SIGTERM, then SIGKILL; bounded by shutdown_timeout
        (or the longest stop_grace of a node still running)."""
        self._stopping.set()
        with self._lock:
            children = [c for c in self._children if c.proc is not None]
        grace = max([self._shutdown_timeout] + [c.spec.stop_grace for c in children
                                                if c.proc.poll() is None])
        deadline = time.monotonic() + grace
        for sig, share in ((signal.SIGINT, 0.5), (signal.SIGTERM, 0.8), (signal.SIGKILL, 1.0)):
            for c in children:
                if c.proc.poll() is None:
                    _signal_group(c.proc, sig)
            step_deadline = time.monotonic() + (deadline - time.monotonic()) * share
            if sig == signal.SIGKILL:
                step_deadline = deadline
            while time.monotonic() < step_deadline and any(c.proc.poll() is None
                                                           for c in children):
                time.sleep(0.02)
        for c in children:
            try:
                c.proc.wait(timeout=max(0.05, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
            # A node may have left helpers in its group: make sure none survive it.
            _signal_group(c.proc, signal.SIGKILL)
            c.done = True
            self._emit("stopped", c)
        if self._monitor is not None and self._monitor is not threading.current_thread():
            self._monitor.join(timeout=1.0)
        for c in children:
            if c.reader is not None:
                c.reader.join(timeout=0.5)

    def __enter__(self) -> Launcher:
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()

    # -- internals ----------------------------------------------------------------------
    def _spawn(self, child: _Child) -> None:
        spec = child.spec
        env = dict(os.environ)
        env.update(self._env)
        env.update({k: str(v) for k, v in spec.env.items()})
        env["PYTHONUNBUFFERED"] = "1"
        env.setdefault("RCUTILS_CONSOLE_OUTPUT_FORMAT", "[{severity}] [{time}] {message}")
        child.proc = subprocess.Popen(
            spec.command(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, env=env, start_new_session=True, bufsize=1, text=True,
            errors="replace", preexec_fn=_die_with_parent(spec.death_signal))
        child.restart_at = None
        log_file = None
        if self._log_dir is not None:
            self._log_dir.mkdir(parents=True, exist_ok=True)
            log_file = open(self._log_dir / (spec.label.replace("/", "_") + ".log"), "a")  # noqa: SIM115
        child.reader = threading.Thread(target=self._forward,
                                        args=(child.proc, spec.label, log_file), daemon=True)
        child.reader.start()
        self._emit("started", child)

    def _forward(self, proc: subprocess.Popen, label: str, log_file) -> None:
        try:
            for line in proc.stdout:
                line = line.rstrip("\n")
                with self._out_lock:
                    try:
                        self._output.write(f"[{label}] {line}\n")
                        self._output.flush()
                    except (ValueError, OSError):
                        pass
                if log_file is not None:
                    log_file.write(line + "\n")
        finally:
            if log_file is not None:
                log_file.close()

    def _watch(self) -> None:
        while not self._stopping.is_set():
            now = time.monotonic()
            with self._lock:
                for c in self._children:
                    if c.done or c.proc is None:
                        continue
                    if c.restart_at is not None:
                        if now >= c.restart_at and not self._stopping.is_set():
                            c.restarts += 1
                            self._spawn(c)
                        continue
                    rc = c.proc.poll()
                    if rc is None:
                        continue
                    self._emit("exited", c)
                    failed = rc != 0
                    policy = c.spec.restart
                    wants = policy == "always" or (policy == "on-failure" and failed)
                    if wants and c.restarts < c.spec.max_restarts:
                        c.restart_at = now + c.spec.restart_delay
                        self._emit("restarting", c)
                    else:
                        c.done = True
                        if wants:
                            self._emit("gave_up", c)
            self._stopping.wait(self._poll_period)

    def _emit(self, kind: str, child: _Child) -> None:
        proc = child.proc
        event = LaunchEvent(kind, child.spec.label, proc.pid if proc else None,
                            proc.returncode if proc else None, child.restarts)
        self.events.append(event)
        if kind in ("exited", "restarting", "gave_up"):
            with self._out_lock:
                detail = f" (exit code {event.returncode})" if kind == "exited" else ""
                if kind == "restarting":
                    detail = f" (restart {child.restarts + 1}/{child.spec.max_restarts})"
                try:
                    self._output.write(f"[launcher] {child.spec.label} {kind}{detail}\n")
                    self._output.flush()
                except (ValueError, OSError):
                    pass
        if self._on_event is not None:
            self._on_event(event)


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass
