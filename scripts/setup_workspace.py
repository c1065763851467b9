#!/usr/bin/env python3
"""Set the SAR workspace up on a fresh machine: venv, pinned packages, ROS 2 build fixes, colcon.

Standard library only, so it runs before anything is installed. Every step is skipped when
its inputs have not changed since it last succeeded, so a second run takes about a second.
Where a regular ROS 2 Jazzy install exists (/opt/ros/jazzy) it is used instead of the PyPI
wheels. On failure it prints which step failed and why, and exits 1.

Usage: scripts/setup_workspace.py [--if-needed] [--force] [--quiet]
"""

from __future__ import annotations

import argparse
import fcntl
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv"
WS = ROOT / "sar_ws"
REQUIREMENTS = ROOT / "requirements.txt"
STAMP = VENV / "sar_setup_stamp.json"
ROS_DISTRO_DIR = Path("/opt/ros/jazzy")
# Strings the PyPI wheels' exported cmake files hard-code from the wheel builder (ROS_ON_PYPI.md).
WHEEL_BUILDER_PY_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
WHEEL_BUILDER_NUMPY_INCLUDE = (
    "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include")
BUILD_FILES = ("package.xml", "setup.py", "setup.cfg", "CMakeLists.txt")


class StepFailed(RuntimeError):
    def __init__(self, step: str, why: str):
        super().__init__(f"setup failed at step '{step}': {why}")


def log(msg: str, quiet: bool = False) -> None:
    if not quiet:
        print(f"[sar setup] {msg}", flush=True)


def venv_python() -> Path:
    return VENV / "bin" / "python"


def use_system_ros() -> bool:
    return (ROS_DISTRO_DIR / "setup.bash").is_file() and not os.environ.get("SAR_FORCE_WHEELS")


def system_ros_env() -> dict:
    out = subprocess.run(["bash", "-c", f"source {ROS_DISTRO_DIR}/setup.bash && env -0"],
                         capture_output=True, check=True)
    env = {}
    for item in out.stdout.split(b"\0"):
        if b"=" in item:
            k, v = item.split(b"=", 1)
            env[k.decode()] = v.decode()
    return env


def build_env() -> dict:
    """The environment colcon and cmake need to find ROS packages."""
    env = system_ros_env() if use_system_ros() else dict(os.environ)
    prefix = str(VENV)
    env["VIRTUAL_ENV"] = prefix
    env["PATH"] = f"{VENV / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    if not use_system_ros():
        for var in ("AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH"):
            parts = [p for p in env.get(var, "").split(os.pathsep) if p]
            env[var] = os.pathsep.join([prefix] + [p for p in parts if p != prefix])
        pyver = f"python{sys.version_info.major}.{sys.version_info.minor}"
        site = VENV / "lib" / pyver / "site-packages"
        libs = [str(VENV / "lib")] + sorted(str(p) for p in site.glob("ros_*.libs"))
        old = [p for p in env.get("LD_LIBRARY_PATH", "").split(os.pathsep) if p]
        env["LD_LIBRARY_PATH"] = os.pathsep.join(libs + old)
        env["_ROS_WHEELS_BOOTSTRAP_COMPLETE"] = "1"
    env.pop("PYTHONHOME", None)
    return env


def digest(paths: list[Path], names_only: list[Path] = ()) -> str:
    h = hashlib.sha256()
    for p in sorted(paths):
        h.update(str(p.relative_to(ROOT)).encode())
        h.update(p.read_bytes())
    for p in sorted(names_only):
        h.update(str(p.relative_to(ROOT)).encode())
    return h.hexdigest()


def requirement_lines() -> list[str]:
    lines = []
    for raw in REQUIREMENTS.read_text().splitlines():
        line, _, comment = raw.partition("#")
        line = line.strip()
        if not line:
            continue
        if use_system_ros() and (line.startswith("ros-jazzy-") or comment.strip() == "apt"):
            continue  # the apt install provides ROS and the libraries its bindings need
        lines.append(line)
    return lines


def workspace_digest() -> str:
    src = WS / "src"
    files = [p for p in src.rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    build = [p for p in files if p.name in BUILD_FILES or p.suffix in (".msg", ".srv")]
    # ament_python packages are installed as egg-links (new modules need no rebuild); files
    # installed one by one (config, resource markers, sar_common) need one when added.
    installed_by_name = [p for p in files if {"config", "resource", "sar_common"} & set(p.parts)]
    return digest(build, names_only=installed_by_name)


def load_stamp() -> dict:
    try:
        return json.loads(STAMP.read_text())
    except (OSError, ValueError):
        return {}


def save_stamp(stamp: dict) -> None:
    STAMP.write_text(json.dumps(stamp, indent=1))


def run(step: str, cmd: list[str], env: dict | None = None, quiet: bool = False,
        cwd: Path | None = None) -> None:
    shown = " ".join(str(c) for c in cmd)
    log(f"{step}: {shown if len(shown) < 160 else shown[:150] + ' ...'}", quiet)
    proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-25:])
        shown = " ".join(map(str, cmd))
        raise StepFailed(step, f"command exited {proc.returncode}: {shown}\n{tail}")


def step_python() -> None:
    if sys.version_info < (3, 10):  # noqa: UP036 - runs under whatever python3 the user has
        raise StepFailed("python", f"Python >= 3.10 needed, this is {sys.version.split()[0]}")
    if use_system_ros() and sys.version_info[:2] != (3, 12):
        # Jazzy's apt packages are built for Ubuntu 24.04's Python 3.12.
        log("note: /opt/ros/jazzy found; its Python bindings expect Python 3.12")


def step_venv(quiet: bool) -> None:
    if venv_python().exists():
        return
    cmd = [sys.executable, "-m", "venv", str(VENV)]
    if use_system_ros():
        cmd.insert(3, "--system-site-packages")
    run("venv", cmd, quiet=quiet)
    run("venv", [str(venv_python()), "-m", "pip", "install", "-q", "--upgrade", "pip"], quiet=quiet)


def step_packages(stamp: dict, force: bool, quiet: bool) -> None:
    key = hashlib.sha256("\n".join(requirement_lines()).encode()).hexdigest()
    if stamp.get("packages") == key and not force:
        return
    run("packages", [str(venv_python()), "-m", "pip", "install", "-q",
                     "--disable-pip-version-check", *requirement_lines()], quiet=quiet)
    stamp["packages"] = key
    stamp.pop("patch", None)
    save_stamp(stamp)


def step_patch(stamp: dict, quiet: bool) -> None:
    """Point the wheels' exported cmake files at this interpreter's headers (ROS_ON_PYPI.md #3)."""
    if use_system_ros() or stamp.get("patch") == stamp.get("packages"):
        return
    out = subprocess.run([str(venv_python()), "-c",
                          "import numpy, sysconfig; print(sysconfig.get_paths()['include']);"
                          "print(numpy.get_include())"], capture_output=True, text=True,
                         env=build_env())
    if out.returncode != 0:
        raise StepFailed("patch", f"cannot ask the venv for its include dirs: {out.stderr.strip()}")
    py_inc, np_inc = out.stdout.split()
    n = 0
    for f in (VENV / "share").rglob("*.cmake"):
        text = f.read_text(errors="surrogateescape")
        if WHEEL_BUILDER_PY_INCLUDE in text or WHEEL_BUILDER_NUMPY_INCLUDE in text:
            text = text.replace(WHEEL_BUILDER_NUMPY_INCLUDE, np_inc)
            text = text.replace(WHEEL_BUILDER_PY_INCLUDE, py_inc)
            f.write_text(text, errors="surrogateescape")
            n += 1
    log(f"patch: rewrote wheel-builder paths in {n} cmake files", quiet)
    stamp["patch"] = stamp.get("packages")
    save_stamp(stamp)


def step_build(stamp: dict, force: bool, quiet: bool) -> None:
    key = build_key()
    installed = (WS / "install" / "setup.bash").is_file()
    if stamp.get("build") == key and installed and not force:
        return
    t0 = time.monotonic()
    run("build", [str(VENV / "bin" / "colcon"), "--log-base", "log", "build", "--symlink-install",
                  "--base-paths", "src", "--event-handlers", "console_direct-",
                  "--cmake-args", f"-DPython3_EXECUTABLE={venv_python()}", "-DBUILD_TESTING=OFF"],
        env=build_env(), quiet=quiet, cwd=WS)
    log(f"build: colcon build finished in {time.monotonic() - t0:.1f} s", quiet)
    stamp["build"] = key
    save_stamp(stamp)


def build_key() -> str:
    return workspace_digest() + ("system" if use_system_ros() else "wheels")


def needs_setup() -> bool:
    stamp = load_stamp()
    if not venv_python().exists() or not (WS / "install" / "setup.bash").is_file():
        return True
    key = hashlib.sha256("\n".join(requirement_lines()).encode()).hexdigest()
    return (stamp.get("packages") != key
            or stamp.get("build") != build_key())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--if-needed", action="store_true", help="do nothing when set up already")
    ap.add_argument("--force", action="store_true", help="reinstall packages and rebuild")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    try:
        if args.if_needed and not args.force and not needs_setup():
            return 0
        # One setup at a time: concurrent colcon builds in one workspace corrupt each other.
        VENV.parent.mkdir(parents=True, exist_ok=True)
        lock = open(ROOT / ".sar_setup.lock", "w")  # noqa: SIM115 - held until exit
        fcntl.flock(lock, fcntl.LOCK_EX)
        if args.if_needed and not args.force and not needs_setup():
            return 0
        t0 = time.monotonic()
        step_python()
        step_venv(args.quiet)
        stamp = load_stamp()
        step_packages(stamp, args.force, args.quiet)
        step_patch(stamp, args.quiet)
        step_build(stamp, args.force, args.quiet)
        source = f"ROS from {ROS_DISTRO_DIR}" if use_system_ros() else "ROS from PyPI wheels"
        log(f"ready in {time.monotonic() - t0:.1f} s ({source})", args.quiet)
        return 0
    except StepFailed as e:
        print(f"[sar setup] {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"[sar setup] setup failed: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
