"""`./sar world`: generate a rubble-field world (or wrap an existing map_server map) and write
``<name>.pgm`` + ``<name>.yaml`` (map_server), ``scenario.yaml`` and ``preview.png`` into the
output folder.

Examples::

    ./sar world --density 0.5 --seed 3 -o worlds/d05
    ./sar world --density 0.7 --seed 1 --buildings --robots 2 --noise-pct 10,15 -o worlds/d07
    ./sar world --from-map ../shared/maps/nav2_depot/depot.yaml --seed 0 -o worlds/depot

Exit codes: 0 written, 1 no world met the request (e.g. a density the generator cannot reach),
2 bad arguments (one line on stderr).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import cv2
import numpy as np

from sar_common.map_io import MapFileError
from sar_sim.scenario import (
    LaserSpec,
    RobotSpec,
    Scenario,
    ScenarioError,
    VictimSpec,
    check_scenario,
    save_scenario,
)
from sar_sim.world import (
    WorldGenerationError,
    WorldParams,
    generate_world,
    load_world,
    occupied_share,
    place_in_world,
    preview_image,
    save_world,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of `sar world`."""
    parser.add_argument("-o", "--output", required=True,
                        help="output folder; files are named after its last component")
    parser.add_argument("--density", type=float, default=0.5,
                        help="occupied share of the area inside the boundary, 0..1; 1 = "
                             "densest field that keeps the victims reachable (default 0.5)")
    parser.add_argument("--seed", type=int, default=0, help="generator and simulator seed")
    parser.add_argument("--size", type=float, default=25.0,
                        help="side of the square area (m), default 25")
    parser.add_argument("--size-y", type=float, default=None,
                        help="other side (m) for a rectangular area (default: --size)")
    parser.add_argument("--resolution", type=float, default=0.1, help="cell size (m)")
    parser.add_argument("--robots", type=int, default=3, help="number of robots (1..64)")
    parser.add_argument("--victims", type=int, default=1, help="number of victims (0..64)")
    parser.add_argument("--buildings", action="store_true",
                        help="add building remnants (rooms with breached walls)")
    parser.add_argument("--robot-radius", type=float, default=0.2, help="footprint radius (m)")
    parser.add_argument("--noise-pct", default="0",
                        help="laser noise bound k (uniform +-k %% of range), one value or a "
                             "comma list per robot, e.g. 10,15")
    parser.add_argument("--radio-range", type=float, default=8.0,
                        help="radio range (m); the ground station sits at r1's start")
    parser.add_argument("--from-map", default=None,
                        help="use this map_server YAML as the world instead of generating one")


def _check(args: argparse.Namespace) -> tuple[list[float], float]:
    """Validate; raises ValueError with a one-line reason."""
    if not 0.0 <= args.density <= 1.0:
        raise ValueError(f"--density must be in [0, 1], got {args.density}")
    size_y = args.size if args.size_y is None else args.size_y
    for name, v in (("--size", args.size), ("--size-y", size_y),
                    ("--resolution", args.resolution), ("--robot-radius", args.robot_radius),
                    ("--radio-range", args.radio_range)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v}")
    if not 1 <= args.robots <= 64:
        raise ValueError(f"--robots must be in 1..64, got {args.robots}")
    if not 0 <= args.victims <= 64:
        raise ValueError(f"--victims must be in 0..64, got {args.victims}")
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    try:
        noise = [float(v) for v in str(args.noise_pct).split(",")]
    except ValueError:
        raise ValueError(f"--noise-pct must be numbers separated by commas, "
                         f"got {args.noise_pct!r}") from None
    if len(noise) not in (1, args.robots) or not all(0 <= v <= 100 for v in noise):
        raise ValueError(f"--noise-pct needs 1 or {args.robots} values in 0..100, "
                         f"got {args.noise_pct!r}")
    if len(noise) == 1:
        noise = noise * args.robots
    return noise, size_y


def main(args: argparse.Namespace) -> int:
    try:
        noise, size_y = _check(args)
    except ValueError as e:
        print(f"sar world: {e}", file=sys.stderr)
        return 2
    out = Path(args.output)
    name = out.name or "world"
    if out.exists() and not out.is_dir():
        print(f"sar world: output {out} exists and is not a folder", file=sys.stderr)
        return 2
    rng = np.random.default_rng(args.seed)
    if args.from_map:
        try:
            world = load_world(args.from_map)
            starts, victims = place_in_world(world, args.robots, args.victims,
                                             args.robot_radius, rng)
        except (MapFileError, WorldGenerationError) as e:   # the given map is the problem
            print(f"sar world: {args.from_map}: {e}" if isinstance(e, WorldGenerationError)
                  else f"sar world: {e}", file=sys.stderr)
            return 2
        info = {"generator": "sar_sim.world from map", "source_map": str(args.from_map),
                "density_definition": "occupied share of the whole map (unknown = occupied)",
                "density_achieved": round(occupied_share(world, border=False), 4),
                "seed": int(args.seed)}
    else:
        params = WorldParams(size_x=args.size, size_y=size_y, resolution=args.resolution,
                             density=args.density, n_robots=args.robots,
                             n_victims=args.victims, robot_radius=args.robot_radius,
                             buildings=args.buildings)
        try:
            gen = generate_world(params, args.seed)
        except ValueError as e:
            print(f"sar world: {e}", file=sys.stderr)
            return 2
        except WorldGenerationError as e:
            print(f"sar world: {e}", file=sys.stderr)
            return 1
        world, starts, victims, info = gen.world, gen.starts, gen.victims, gen.info()
    robots = tuple(RobotSpec(f"r{i + 1}", float(s[0]), float(s[1]), float(s[2]),
                             radius=args.robot_radius, laser=LaserSpec(noise_uniform_pct=noise[i]))
                   for i, s in enumerate(starts))
    vics = tuple(VictimSpec(f"v{j + 1}", float(v[0]), float(v[1]))
                 for j, v in enumerate(victims))
    radio = {"range_m": float(args.radio_range), "ground_x": float(starts[0][0]),
             "ground_y": float(starts[0][1])}
    map_yaml = out / f"{name}.yaml"
    sc = Scenario(map_yaml, robots, vics, radio, int(args.seed), name, info, world)
    try:   # the rules `./sar run` applies: never write a world it would refuse
        check_scenario(sc, out / "scenario.yaml")
    except ScenarioError as e:
        print(f"sar world: {e}", file=sys.stderr)
        return 2 if args.from_map else 1
    try:
        out.mkdir(parents=True, exist_ok=True)
        map_yaml = save_world(map_yaml, world, info)
        sc_path = save_scenario(out / "scenario.yaml", sc)
        cv2.imwrite(str(out / "preview.png"), preview_image(world, starts, victims))
    except (OSError, MapFileError) as e:
        print(f"sar world: cannot write to {out}: {e}", file=sys.stderr)
        return 2
    print(f"wrote {map_yaml}, {sc_path}, {out / 'preview.png'}: {world.shape[1]} x "
          f"{world.shape[0]} cells, density {info['density_achieved']:.3f}, "
          f"{len(robots)} robots, {len(vics)} victims")
    return 0
