"""Scenario files: which world, which robots (start poses, limits, sensors, noise), which
victims, the radio settings and the seed.

A scenario YAML looks like this (every robot field but ``id`` and ``start`` has a default)::

    name: d05
    world: d05.yaml            # map_server YAML, relative to this file
    seed: 3
    robots:
      - id: r1
        start: {x: 1.0, y: 12.5, yaw: 0.0}      # world frame (m, rad)
        radius: 0.2                              # m
        v_max: 0.5                               # m/s
        w_max: 1.5                               # rad/s
        accel_v: 1.0                             # m/s^2
        accel_w: 3.0                             # rad/s^2
        odometry_noise: {alpha1: 0.05, alpha2: 0.01, alpha3: 0.05, alpha4: 0.01}
        laser: {beams: 360, fov: 6.283185307179586, max_range: 6.0, range_min: 0.05,
                rate_hz: 10.0, noise_uniform_pct: 0.0, noise_gaussian_sd: 0.01,
                dropout_prob: 0.0}
        victim_sensor: {range: 3.0, reach: 0.5}  # m
    victims:
      - {id: v1, x: 12.0, y: 14.0}
    radio: {range_m: 8.0}       # passed through to sar_sim.radio.RadioParams.from_dict
    world_info: {...}           # informational (generator, achieved density)

Every error is a ScenarioError whose message is one line naming the file and the field.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sar_common.map_io import MapFileError
from sar_common.motion import OdometryNoise
from sar_sim.footprint import discs_collide
from sar_sim.world import World, load_world

_ID_RE = re.compile(r"^[a-z][a-z0-9_]*$")


class ScenarioError(ValueError):
    """A scenario file is unreadable or wrong; the message names the file and the field."""


@dataclass(frozen=True)
class LaserSpec:
    """A planar laser scanner at the robot's base origin.

    Attributes:
        beams: number of beams.
        fov: field of view (rad); 2*pi is a full circle without a duplicated beam.
        max_range: farthest return (m); beyond it the beam reports +inf (REP 117).
        range_min: nearest valid return (m).
        rate_hz: scans per second.
        noise_uniform_pct: uniform noise bound k, range * (1 + U(-k, k) / 100) (the
            dissertation's "noise bound", sec. 5.5, e.g. 10 %).
        noise_gaussian_sd: additive Gaussian noise (m).
        dropout_prob: probability that a beam reports no return (+inf).
    """

    beams: int = 360
    fov: float = 2.0 * math.pi
    max_range: float = 6.0
    range_min: float = 0.05
    rate_hz: float = 10.0
    noise_uniform_pct: float = 0.0
    noise_gaussian_sd: float = 0.01
    dropout_prob: float = 0.0

    @property
    def full_circle(self) -> bool:
        return abs(self.fov - 2.0 * math.pi) < 1e-6

    @property
    def angle_min(self) -> float:
        return -math.pi if self.full_circle else -0.5 * self.fov

    @property
    def angle_increment(self) -> float:
        if self.beams == 1:
            return 0.0
        return self.fov / self.beams if self.full_circle else self.fov / (self.beams - 1)

    @property
    def angle_max(self) -> float:
        return self.angle_min + self.angle_increment * (self.beams - 1)

    def angles(self) -> np.ndarray:
        """Beam angles (rad) in the laser frame."""
        return self.angle_min + self.angle_increment * np.arange(self.beams)


@dataclass(frozen=True)
class RobotSpec:
    """One robot. Start pose in the ``world`` frame (m, rad); limits in SI units."""

    id: str
    x: float
    y: float
    yaw: float = 0.0
    radius: float = 0.2
    v_max: float = 0.5
    w_max: float = 1.5
    accel_v: float = 1.0
    accel_w: float = 3.0
    odometry_noise: OdometryNoise = field(default_factory=OdometryNoise)
    laser: LaserSpec = field(default_factory=LaserSpec)
    victim_range: float = 3.0
    victim_reach: float = 0.5


@dataclass(frozen=True)
class VictimSpec:
    id: str
    x: float
    y: float


@dataclass
class Scenario:
    """A loaded scenario.

    Attributes:
        world_yaml: absolute path of the world map YAML.
        robots, victims: the specs, in file order.
        radio: the ``radio:`` section as a dict (for sar_sim.radio.RadioParams.from_dict).
        seed: seed of the simulator's noise.
        name: a label.
        world_info: informational metadata (e.g. the achieved density), passed through.
        world: the loaded world grid (None only for a scenario built in memory without one).
    """

    world_yaml: Path
    robots: tuple[RobotSpec, ...]
    victims: tuple[VictimSpec, ...] = ()
    radio: dict = field(default_factory=dict)
    seed: int = 0
    name: str = ""
    world_info: dict = field(default_factory=dict)
    world: World | None = None

    def robot(self, robot_id: str) -> RobotSpec:
        for r in self.robots:
            if r.id == robot_id:
                return r
        raise KeyError(robot_id)


# --- parsing ------------------------------------------------------------------------------

_TOP_KEYS = {"name", "world", "seed", "robots", "victims", "radio", "world_info"}
_ROBOT_KEYS = {"id", "start", "radius", "v_max", "w_max", "accel_v", "accel_w",
               "odometry_noise", "laser", "victim_sensor"}


def _num(path: Path, where: str, value: Any, positive: bool = False,
         nonneg: bool = False, lo: float | None = None, hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{path}: {where}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ScenarioError(f"{path}: {where}: must be finite, got {value!r}")
    if positive and v <= 0:
        raise ScenarioError(f"{path}: {where}: must be > 0, got {value!r}")
    if nonneg and v < 0:
        raise ScenarioError(f"{path}: {where}: must be >= 0, got {value!r}")
    if lo is not None and v < lo or hi is not None and v > hi:
        raise ScenarioError(f"{path}: {where}: must be in [{lo}, {hi}], got {value!r}")
    return v


def _mapping(path: Path, where: str, value: Any, known: set[str]) -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(f"{path}: {where}: expected a mapping, got {value!r}")
    for key in value:
        if key not in known:
            raise ScenarioError(
                f"{path}: {where}.{key}: unknown key (known: {', '.join(sorted(known))})")
    return value


def _parse_laser(path: Path, where: str, d: Any) -> LaserSpec:
    known = {f.name for f in fields(LaserSpec)}
    d = _mapping(path, where, d, known)
    kw: dict[str, Any] = {}
    for key, val in d.items():
        w = f"{where}.{key}"
        if key == "beams":
            if isinstance(val, bool) or not isinstance(val, int) or not 1 <= val <= 100_000:
                raise ScenarioError(f"{path}: {w}: expected an integer in 1..100000, got {val!r}")
            kw[key] = int(val)
        elif key == "fov":
            kw[key] = _num(path, w, val, lo=1e-6, hi=2 * math.pi + 1e-9)
        elif key in ("max_range", "rate_hz"):
            kw[key] = _num(path, w, val, positive=True)
        elif key in ("range_min", "noise_gaussian_sd"):
            kw[key] = _num(path, w, val, nonneg=True)
        elif key == "noise_uniform_pct":
            kw[key] = _num(path, w, val, lo=0.0, hi=100.0)
        elif key == "dropout_prob":
            kw[key] = _num(path, w, val, lo=0.0, hi=1.0)
    laser = LaserSpec(**kw)
    if laser.range_min >= laser.max_range:
        raise ScenarioError(f"{path}: {where}.range_min: must be < max_range "
                            f"({laser.range_min} >= {laser.max_range})")
    return laser


def _parse_robot(path: Path, i: int, d: Any) -> RobotSpec:
    where = f"robots[{i}]"
    d = _mapping(path, where, d, _ROBOT_KEYS)
    if "id" not in d:
        raise ScenarioError(f"{path}: {where}.id: missing")
    rid = d["id"]
    if not isinstance(rid, str) or not _ID_RE.match(rid) or rid == "ground":
        raise ScenarioError(f"{path}: {where}.id: must be a lower-case ROS name token such as "
                            f"'r1' (not 'ground'), got {rid!r}")
    if "start" not in d:
        raise ScenarioError(f"{path}: {where}.start: missing")
    start = _mapping(path, f"{where}.start", d["start"], {"x", "y", "yaw"})
    for key in ("x", "y"):
        if key not in start:
            raise ScenarioError(f"{path}: {where}.start.{key}: missing")
    kw: dict[str, Any] = {
        "id": rid,
        "x": _num(path, f"{where}.start.x", start["x"]),
        "y": _num(path, f"{where}.start.y", start["y"]),
        "yaw": _num(path, f"{where}.start.yaw", start.get("yaw", 0.0)),
    }
    for key in ("radius", "v_max", "w_max", "accel_v", "accel_w"):
        if key in d:
            kw[key] = _num(path, f"{where}.{key}", d[key], positive=True)
    if "odometry_noise" in d:
        on = _mapping(path, f"{where}.odometry_noise", d["odometry_noise"],
                      {"alpha1", "alpha2", "alpha3", "alpha4"})
        alphas = {k: _num(path, f"{where}.odometry_noise.{k}", v, nonneg=True)
                  for k, v in on.items()}
        kw["odometry_noise"] = OdometryNoise(**alphas)
    if "laser" in d:
        kw["laser"] = _parse_laser(path, f"{where}.laser", d["laser"])
    if "victim_sensor" in d:
        vs = _mapping(path, f"{where}.victim_sensor", d["victim_sensor"], {"range", "reach"})
        if "range" in vs:
            kw["victim_range"] = _num(path, f"{where}.victim_sensor.range", vs["range"],
                                      positive=True)
        if "reach" in vs:
            kw["victim_reach"] = _num(path, f"{where}.victim_sensor.reach", vs["reach"],
                                      positive=True)
    return RobotSpec(**kw)


def _parse_victim(path: Path, i: int, d: Any) -> VictimSpec:
    where = f"victims[{i}]"
    d = _mapping(path, where, d, {"id", "x", "y"})
    for key in ("id", "x", "y"):
        if key not in d:
            raise ScenarioError(f"{path}: {where}.{key}: missing")
    if not isinstance(d["id"], str) or not d["id"]:
        raise ScenarioError(f"{path}: {where}.id: expected a non-empty string, got {d['id']!r}")
    return VictimSpec(d["id"], _num(path, f"{where}.x", d["x"]), _num(path, f"{where}.y", d["y"]))


def check_scenario(scenario: Scenario, path: str | os.PathLike = "<scenario>") -> None:
    """Check poses against the world: every start footprint free and inside the map, every
    victim inside the map and not inside an obstacle, ids unique.

    Raises:
        ScenarioError: naming the field.
    """
    path = Path(path)
    ids = [r.id for r in scenario.robots]
    for i, rid in enumerate(ids):
        if rid in ids[:i]:
            raise ScenarioError(f"{path}: robots[{i}].id: duplicate id {rid!r}")
    vids = [v.id for v in scenario.victims]
    for i, vid in enumerate(vids):
        if vid in vids[:i]:
            raise ScenarioError(f"{path}: victims[{i}].id: duplicate id {vid!r}")
    world = scenario.world
    if world is None:
        return
    for i, r in enumerate(scenario.robots):
        if not world.contains(r.x, r.y):
            raise ScenarioError(f"{path}: robots[{i}].start: ({r.x}, {r.y}) is outside the "
                                f"map {tuple(round(v, 3) for v in world.extent)}")
        if discs_collide(world.occupied, world.meta, np.array([[r.x, r.y]]), r.radius)[0]:
            raise ScenarioError(f"{path}: robots[{i}].start: ({r.x}, {r.y}) puts the "
                                f"{r.radius} m footprint inside an obstacle")
    for i, r in enumerate(scenario.robots):
        for j in range(i):
            o = scenario.robots[j]
            if math.hypot(r.x - o.x, r.y - o.y) < r.radius + o.radius:
                raise ScenarioError(f"{path}: robots[{i}].start: overlaps robot {o.id!r}")
    for i, v in enumerate(scenario.victims):
        if not world.contains(v.x, v.y):
            raise ScenarioError(f"{path}: victims[{i}]: ({v.x}, {v.y}) is outside the map "
                                f"{tuple(round(e, 3) for e in world.extent)}")
        row, col = world.meta.world_to_cell(v.x, v.y)
        if world.occupied[row, col]:
            raise ScenarioError(f"{path}: victims[{i}]: ({v.x}, {v.y}) is inside an obstacle")


def load_scenario(path: str | os.PathLike, load_world_map: bool = True) -> Scenario:
    """Read and check a scenario file (and its world map).

    Raises:
        ScenarioError: one line naming the file and the field.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a text file (a scenario YAML is expected)") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ScenarioError(f"{path}: not valid YAML ({str(e).splitlines()[0]})") from None
    doc = _mapping(path, "top level", doc, _TOP_KEYS) if doc is not None else None
    if doc is None:
        raise ScenarioError(f"{path}: top level: empty file")
    if "world" not in doc:
        raise ScenarioError(f"{path}: world: missing (the map_server YAML of the world)")
    if not isinstance(doc["world"], str) or not doc["world"]:
        raise ScenarioError(f"{path}: world: expected a file path, got {doc['world']!r}")
    world_yaml = Path(doc["world"])
    if not world_yaml.is_absolute():
        world_yaml = (path.parent / world_yaml).resolve()
    seed = doc.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"{path}: seed: expected an integer >= 0, got {seed!r}")
    robots_doc = doc.get("robots")
    if not isinstance(robots_doc, list) or not robots_doc:
        raise ScenarioError(f"{path}: robots: expected a non-empty list, got {robots_doc!r}")
    robots = tuple(_parse_robot(path, i, r) for i, r in enumerate(robots_doc))
    victims_doc = doc.get("victims", []) or []
    if not isinstance(victims_doc, list):
        raise ScenarioError(f"{path}: victims: expected a list, got {victims_doc!r}")
    victims = tuple(_parse_victim(path, i, v) for i, v in enumerate(victims_doc))
    radio = doc.get("radio", {}) or {}
    if not isinstance(radio, dict):
        raise ScenarioError(f"{path}: radio: expected a mapping, got {radio!r}")
    info = doc.get("world_info", {}) or {}
    if not isinstance(info, dict):
        raise ScenarioError(f"{path}: world_info: expected a mapping, got {info!r}")
    name = doc.get("name", path.stem)
    if not isinstance(name, str):
        raise ScenarioError(f"{path}: name: expected a string, got {name!r}")
    world = None
    if load_world_map:
        try:
            world = load_world(world_yaml)
        except (MapFileError, ValueError) as e:
            raise ScenarioError(f"{path}: world: {e}") from None
    sc = Scenario(world_yaml, robots, victims, dict(radio), int(seed), name, dict(info), world)
    check_scenario(sc, path)
    return sc


def _robot_to_dict(r: RobotSpec) -> dict:
    n = r.odometry_noise
    las = r.laser
    return {
        "id": r.id,
        "start": {"x": float(r.x), "y": float(r.y), "yaw": float(r.yaw)},
        "radius": r.radius, "v_max": r.v_max, "w_max": r.w_max,
        "accel_v": r.accel_v, "accel_w": r.accel_w,
        "odometry_noise": {"alpha1": n.alpha1, "alpha2": n.alpha2, "alpha3": n.alpha3,
                           "alpha4": n.alpha4},
        "laser": {f.name: getattr(las, f.name) for f in fields(LaserSpec)},
        "victim_sensor": {"range": r.victim_range, "reach": r.victim_reach},
    }


def scenario_to_dict(scenario: Scenario, relative_to: Path | None = None) -> dict:
    """The YAML document of a scenario; the world path relative to `relative_to` if given."""
    world = Path(scenario.world_yaml)
    if relative_to is not None:
        world = Path(os.path.relpath(world.resolve(), Path(relative_to).resolve()))
    doc: dict[str, Any] = {"name": scenario.name, "world": str(world), "seed": int(scenario.seed),
                           "robots": [_robot_to_dict(r) for r in scenario.robots],
                           "victims": [{"id": v.id, "x": float(v.x), "y": float(v.y)}
                                       for v in scenario.victims],
                           "radio": dict(scenario.radio)}
    if scenario.world_info:
        doc["world_info"] = dict(scenario.world_info)
    return doc


def save_scenario(path: str | os.PathLike, scenario: Scenario) -> Path:
    """Write a scenario YAML (world path relative to the file's folder).

    Returns:
        The written path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = scenario_to_dict(scenario, relative_to=path.parent)
    path.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    return path


def with_robots(scenario: Scenario, robots: tuple[RobotSpec, ...]) -> Scenario:
    """A copy with other robots (e.g. the benchmark's 10-robot team)."""
    return replace(scenario, robots=tuple(robots))
