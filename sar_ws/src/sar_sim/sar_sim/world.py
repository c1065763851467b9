"""Procedural disaster worlds: rubble fields with optional building remnants.

The dissertation's experiments (ch. 5, figs. 5.3-5.5, 5.10, 5.24-5.25) use 250 x 250 cell areas
with "obstacles of random size, shape and orientation" and an obstacle density from 0 (empty)
to 1 (most complex), "evaluated according to the obstacle area, linearly" (sec. 5.5, fig.
5.26). Here the density is made exact: it is the occupied share of the area inside the
boundary wall. Obstacles (rotated rectangles, long slabs, irregular polygons,
discs) are dropped one at a time; an obstacle is kept only if every robot start and every
victim stay in one connected component of the free configuration space of the robot's
circular footprint (obstacles inflated by the radius with a distance transform). Density 1.0
means "keep adding until nothing more fits": the densest field that still leaves the victims
reachable. The achieved density is reported and written into the files.

Grids follow sar_common.grid: ``[row, col]``, row along +y, row 0 at the map origin.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from sar_common.distance import euclidean_distance
from sar_common.grid import FREE, OCCUPIED, GridMeta
from sar_common.map_io import load_map, save_map

WORLD_FRAME = "world"
_SHIFT = 4  # cv2 sub-pixel bits for polygon vertices
_SCALE = 1 << _SHIFT


class WorldGenerationError(RuntimeError):
    """No world meeting the request (density, reachability) could be generated."""


@dataclass(frozen=True)
class World:
    """A static world: boolean occupancy (True = obstacle) and where it sits in `world`.

    Attributes:
        occupied: (H, W) bool, grid convention; unknown map cells are stored as occupied.
        meta: resolution (m/cell) and origin (m) in the ``world`` frame, origin_yaw must be 0.
    """

    occupied: np.ndarray
    meta: GridMeta

    def __post_init__(self) -> None:
        if self.occupied.ndim != 2 or self.occupied.size == 0:
            raise ValueError(f"world grid must be a non-empty 2-D array, got {self.occupied.shape}")
        if self.meta.origin_yaw != 0.0:
            raise ValueError("world maps with a rotated origin are not supported")

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.occupied.shape[0]), int(self.occupied.shape[1])

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the map area (m)."""
        h, w = self.shape
        r = self.meta.resolution
        return (self.meta.origin_x, self.meta.origin_y,
                self.meta.origin_x + w * r, self.meta.origin_y + h * r)

    def occupancy(self) -> np.ndarray:
        """int8 occupancy grid: 100 obstacle, 0 free."""
        return np.where(self.occupied, OCCUPIED, FREE).astype(np.int8)

    def contains(self, x: float, y: float) -> bool:
        x0, y0, x1, y1 = self.extent
        return x0 <= x < x1 and y0 <= y < y1

    def clearance(self) -> np.ndarray:
        """Distance (m) from each cell centre to the nearest obstacle cell centre (EDT)."""
        return euclidean_distance(~self.occupied) * float(self.meta.resolution)


@dataclass(frozen=True)
class WorldParams:
    """What to generate. Lengths in metres.

    Attributes:
        size_x, size_y: area (m), default the dissertation's 25 m x 25 m.
        resolution: cell size (m/cell), default 0.1 (250 x 250 cells).
        density: requested occupied share of the area inside the boundary, 0..1; 1.0 means
            the densest field that keeps every start and victim reachable.
        n_robots: start poses to place, on different sides of the area (W, E, S, N, ...).
        n_victims: victims to place in free space.
        robot_radius: footprint radius used for the reachability check (m).
        buildings: add building remnants (rooms with breached walls) before the rubble.
        border: surround the area with a one-cell wall (counted outside the density).
        obstacle_min, obstacle_max: obstacle size range (m), the longest side / diameter.
        start_clearance: obstacle-free radius kept around each start (m).
        victim_clearance: obstacle-free radius kept around each victim (m).
        victim_min_distance: least distance from a victim to any start, as a share of the
            shorter side of the area.
        density_tolerance: accepted |achieved - requested| share for density < 1.
        max_attempts: sub-seeds tried before giving up.
        max_failures: consecutive rejected obstacles after which the field counts as full.
    """

    size_x: float = 25.0
    size_y: float = 25.0
    resolution: float = 0.1
    density: float = 0.5
    n_robots: int = 3
    n_victims: int = 1
    robot_radius: float = 0.2
    buildings: bool = False
    border: bool = True
    obstacle_min: float = 0.3
    obstacle_max: float = 2.0
    start_clearance: float = 0.8
    victim_clearance: float = 0.6
    victim_min_distance: float = 0.35
    density_tolerance: float = 0.01
    max_attempts: int = 8
    max_failures: int = 300

    def validate(self) -> None:
        """Raises ValueError naming the first bad field."""
        checks = [
            ("size_x", self.size_x > 0 and math.isfinite(self.size_x)),
            ("size_y", self.size_y > 0 and math.isfinite(self.size_y)),
            ("resolution", self.resolution > 0 and math.isfinite(self.resolution)),
            ("density", 0.0 <= self.density <= 1.0),
            ("n_robots", 1 <= self.n_robots <= 64),
            ("n_victims", 0 <= self.n_victims <= 64),
            ("robot_radius", 0 < self.robot_radius < min(self.size_x, self.size_y) / 4),
            ("obstacle_min", 0 < self.obstacle_min <= self.obstacle_max),
            ("max_attempts", self.max_attempts >= 1),
        ]
        for name, ok in checks:
            if not ok:
                raise ValueError(f"bad world parameter {name}={getattr(self, name)!r}")
        cells = (self.size_x / self.resolution) * (self.size_y / self.resolution)
        if cells > 16_000_000:
            raise ValueError(f"world of {cells:.0f} cells is too large (limit 16e6)")
        if min(self.size_x, self.size_y) < 4 * self.start_clearance + 2 * self.resolution:
            raise ValueError(f"area {self.size_x} x {self.size_y} m is too small for the starts")


@dataclass
class GeneratedWorld:
    """A generated world with its starts and victims (all in the ``world`` frame).

    Attributes:
        world: the grid.
        starts: (N, 3) start poses (x m, y m, yaw rad).
        victims: (M, 2) victim positions (m).
        density_requested, density_achieved: occupied share inside the boundary.
        seed: the user seed; attempt: which sub-seed succeeded (0-based).
        n_obstacles: obstacles placed (rubble pieces, not counting building walls).
    """

    world: World
    starts: np.ndarray
    victims: np.ndarray
    density_requested: float
    density_achieved: float
    seed: int
    attempt: int
    n_obstacles: int
    params: WorldParams = field(default_factory=WorldParams)

    def info(self) -> dict:
        """Plain-dict description written into the map and scenario YAML files."""
        return {
            "generator": "sar_sim.world rubble field",
            "seed": int(self.seed),
            "attempt": int(self.attempt),
            "density_definition": "occupied share of the area inside the boundary wall",
            "density_requested": round(float(self.density_requested), 4),
            "density_achieved": round(float(self.density_achieved), 4),
            "n_obstacles": int(self.n_obstacles),
            "buildings": bool(self.params.buildings),
            "robot_radius": float(self.params.robot_radius),
        }


# --- reachability ------------------------------------------------------------------------

def free_configuration_space(occupied: np.ndarray, resolution: float,
                             radius: float) -> np.ndarray:
    """Cells where a disc of `radius` (m) centred anywhere in the cell clears every obstacle.

    The distance transform gives centre-to-centre distances; a disc centred anywhere in a free
    cell stays clear of all obstacle squares when that distance exceeds radius + one cell
    diagonal (conservative, so a path found here is also collision-free in the simulator).
    """
    dist = euclidean_distance(~occupied) * float(resolution)
    return dist > radius + resolution * math.sqrt(2.0)


def reachable_together(occupied: np.ndarray, resolution: float, radius: float,
                       cells: np.ndarray) -> bool:
    """True when all (row, col) `cells` lie in one component of the free C-space (4-conn.)."""
    cfree = free_configuration_space(occupied, resolution, radius)
    _, labels = cv2.connectedComponents(cfree.astype(np.uint8), connectivity=4)
    lab = labels[cells[:, 0], cells[:, 1]]
    return bool(lab[0] != 0 and np.all(lab == lab[0]))


def reachable_mask(world: World, radius: float, x: float, y: float) -> np.ndarray:
    """Boolean mask of the C-space component containing the point (x, y) (empty if blocked)."""
    cfree = free_configuration_space(world.occupied, world.meta.resolution, radius)
    _, labels = cv2.connectedComponents(cfree.astype(np.uint8), connectivity=4)
    row, col = world.meta.world_to_cell(x, y)
    h, w = world.shape
    if not (0 <= row < h and 0 <= col < w) or labels[row, col] == 0:
        return np.zeros(world.shape, dtype=bool)
    return labels == labels[row, col]


# --- shapes ------------------------------------------------------------------------------

def _fill_polygon(canvas: np.ndarray, pts_cells: np.ndarray) -> None:
    """Fill a polygon given in (col, row) cell coordinates (floats) on a uint8 canvas."""
    # cv2 pixel centres sit at integer coordinates, cells' centres at +0.5.
    p = np.round((pts_cells - 0.5) * _SCALE).astype(np.int32).reshape(-1, 1, 2)
    cv2.fillPoly(canvas, [p], 1, lineType=cv2.LINE_8, shift=_SHIFT)


def draw_obstacle(canvas: np.ndarray, rng: np.random.Generator, cx: float, cy: float,
                          size: float) -> str:
    """Rasterise one obstacle of longest extent `size` (cells) centred at (cx, cy) (cells).

    Returns:
        The shape kind drawn: "rect", "slab", "polygon" or "disc".
    """
    kind = ("rect", "slab", "polygon", "disc")[int(rng.integers(4))]
    angle = rng.uniform(0.0, np.pi)
    if kind in ("rect", "slab"):
        if kind == "rect":
            w, h = size, size * rng.uniform(0.4, 1.0)
        else:
            w, h = size * rng.uniform(1.0, 1.6), max(1.0, size * rng.uniform(0.08, 0.2))
        box = cv2.boxPoints(((cx, cy), (w, h), math.degrees(angle)))
        _fill_polygon(canvas, box)
    elif kind == "polygon":
        k = int(rng.integers(5, 10))
        th = np.sort(rng.uniform(0.0, 2 * np.pi, k))
        rad = 0.5 * size * rng.uniform(0.45, 1.0, k)
        pts = np.stack([cx + rad * np.cos(th + angle), cy + rad * np.sin(th + angle)], axis=1)
        _fill_polygon(canvas, pts)
    else:
        r = 0.5 * size * rng.uniform(0.6, 1.0)
        cv2.circle(canvas, (int(round((cx - 0.5) * _SCALE)), int(round((cy - 0.5) * _SCALE))),
                   max(1, int(round(r * _SCALE))), 1, thickness=-1, lineType=cv2.LINE_8,
                   shift=_SHIFT)
    return kind


def scatter_obstacles(shape: tuple[int, int], rng: np.random.Generator, density: float,
                      size_cells: tuple[float, float], keep_free: np.ndarray | None = None,
                      border_cells: int = 0, max_obstacles: int = 100_000) -> np.ndarray:
    """A rubble field for tests and benchmarks: `draw_obstacle` shapes at uniform random
    centres and sizes until `density` of the cells outside `keep_free` are occupied, with no
    reachability check (`generate_world` makes the mission worlds).

    Args:
        shape: (H, W) cells.
        rng: seeded generator.
        density: target occupied share of the cells outside keep_free, 0..1.
        size_cells: (smallest, largest) obstacle extent (cells).
        keep_free: (H, W) bool cells that stay free (e.g. a corridor along a path).
        border_cells: width of a wall drawn around the field afterwards (0 = none).
        max_obstacles: stop after this many (a density that cannot be met still ends).

    Returns:
        (H, W) bool occupied.
    """
    if not 0.0 <= density <= 1.0:
        raise ValueError(f"density must be in [0, 1], got {density}")
    lo, hi = float(size_cells[0]), float(size_cells[1])
    if not 0 < lo <= hi:
        raise ValueError(f"size_cells must be 0 < smallest <= largest, got {size_cells}")
    h, w = shape
    canvas = np.zeros((h, w), dtype=np.uint8)
    zone = np.ones((h, w), np.uint8) if keep_free is None else (~keep_free).astype(np.uint8)
    target = density * int(zone.sum())
    placed, batch = 0, 8
    while placed < max_obstacles and cv2.countNonZero(cv2.bitwise_and(canvas, zone)) < target:
        for _ in range(batch):
            draw_obstacle(canvas, rng, rng.uniform(0, w), rng.uniform(0, h),
                          rng.uniform(lo, hi))
        placed += batch
        # grow the batch while far from the target so dense fields take few counts
        if cv2.countNonZero(cv2.bitwise_and(canvas, zone)) < 0.5 * target:
            batch = min(256, 2 * batch)
        else:
            batch = 8
    occupied = canvas.astype(bool)
    if keep_free is not None:
        occupied &= ~keep_free
    if border_cells > 0:
        b = int(border_cells)
        occupied[:b, :] = occupied[-b:, :] = True
        occupied[:, :b] = occupied[:, -b:] = True
    return occupied


def _draw_buildings(occ: np.ndarray, rng: np.random.Generator, res: float,
                    interior: tuple[int, int, int, int]) -> None:
    """Building remnants: rectangular rooms (walls 0.2 m) with breaches, sometimes split by an
    inner wall with a doorway. Drawn straight into `occ` (uint8)."""
    r0, c0, r1, c1 = interior
    h, w = r1 - r0, c1 - c0
    n_rooms = int(rng.integers(1, 4))
    thick = max(1, int(round(0.2 / res)))
    for _ in range(n_rooms):
        rw = int(rng.uniform(0.18, 0.35) * w)
        rh = int(rng.uniform(0.18, 0.35) * h)
        top = int(rng.integers(r0 + 2, max(r0 + 3, r1 - rh - 2)))
        left = int(rng.integers(c0 + 2, max(c0 + 3, c1 - rw - 2)))
        room = np.zeros_like(occ)
        cv2.rectangle(room, (left, top), (left + rw, top + rh), 1, thickness=thick)
        if rng.random() < 0.6:  # an inner wall with a doorway
            if rng.random() < 0.5:
                x = left + int(rw * rng.uniform(0.35, 0.65))
                cv2.line(room, (x, top), (x, top + rh), 1, thickness=thick)
            else:
                y = top + int(rh * rng.uniform(0.35, 0.65))
                cv2.line(room, (left, y), (left + rw, y), 1, thickness=thick)
        # Breaches: knock gaps of 1.0-1.8 m into the walls at random points of the outline.
        n_breach = int(rng.integers(2, 5))
        gap = rng.uniform(1.0, 1.8, n_breach) / res
        perim = np.array([[left, top], [left + rw, top], [left + rw, top + rh],
                          [left, top + rh]], dtype=float)
        for g in gap:
            side = int(rng.integers(4))
            a, b = perim[side], perim[(side + 1) % 4]
            t = rng.uniform(0.15, 0.85)
            centre = a + t * (b - a)
            cv2.circle(room, (int(centre[0]), int(centre[1])), int(g / 2), 0, thickness=-1)
        # Inner doorways too: a breach at a random point inside the room.
        cy = top + rng.uniform(0.2, 0.8) * rh
        cx = left + rng.uniform(0.2, 0.8) * rw
        cv2.circle(room, (int(cx), int(cy)), int(0.6 / res), 0, thickness=-1)
        occ |= room


# --- starts and victims -------------------------------------------------------------------

_SIDES = ("west", "east", "south", "north")


def _start_poses(n: int, params: WorldParams, rng: np.random.Generator) -> np.ndarray:
    """Start poses on different sides of the area, facing inwards (world frame, m/rad)."""
    sx, sy = params.size_x, params.size_y
    margin = params.start_clearance + params.resolution
    poses = np.zeros((n, 3))
    for i in range(n):
        side = _SIDES[i % 4]
        lap = i // 4  # more than four robots: spread along the side
        laps = (n + 3 - (i % 4)) // 4
        lo = 0.2 + 0.6 * lap / max(laps, 1)
        hi = 0.2 + 0.6 * (lap + 1) / max(laps, 1)
        u = rng.uniform(lo, hi)
        if side == "west":
            x, y, yaw = margin, u * sy, 0.0
        elif side == "east":
            x, y, yaw = sx - margin, u * sy, np.pi
        elif side == "south":
            x, y, yaw = u * sx, margin, np.pi / 2
        else:
            x, y, yaw = u * sx, sy - margin, -np.pi / 2
        yaw += rng.normal(0.0, 0.3)
        poses[i] = (x, y, math.atan2(math.sin(yaw), math.cos(yaw)))
    return poses


def _victim_positions(m: int, starts: np.ndarray, params: WorldParams,
                      rng: np.random.Generator) -> np.ndarray:
    """Victims inside the area, at least victim_min_distance (share of the short side) from
    every start and 2 m from each other."""
    sx, sy = params.size_x, params.size_y
    margin = params.victim_clearance + params.resolution
    min_d = params.victim_min_distance * min(sx, sy)
    out: list[np.ndarray] = []
    for _ in range(20000):
        if len(out) == m:
            break
        p = np.array([rng.uniform(margin, sx - margin), rng.uniform(margin, sy - margin)])
        if np.min(np.hypot(*(starts[:, :2] - p).T)) < min_d:
            continue
        if out and np.min(np.hypot(*(np.array(out) - p).T)) < 2.0:
            continue
        out.append(p)
    if len(out) < m:
        raise WorldGenerationError(f"could not place {m} victims {min_d:.1f} m from the starts")
    return np.array(out).reshape(m, 2)


def _disc_mask(shape: tuple[int, int], centres_cells: np.ndarray,
               radius_cells: float) -> np.ndarray:
    mask = np.zeros(shape, dtype=np.uint8)
    for c in centres_cells:
        cv2.circle(mask, (int(round((c[1] - 0.5) * _SCALE)), int(round((c[0] - 0.5) * _SCALE))),
                   int(round(radius_cells * _SCALE)), 1, thickness=-1, shift=_SHIFT)
    return mask.astype(bool)


# --- generation ---------------------------------------------------------------------------

def _generate_once(params: WorldParams, rng: np.random.Generator) -> tuple:
    res = params.resolution
    w = int(round(params.size_x / res))
    h = int(round(params.size_y / res))
    occ = np.zeros((h, w), dtype=np.uint8)
    b = 1 if params.border else 0
    interior = np.zeros((h, w), dtype=bool)
    interior[b:h - b, b:w - b] = True
    if params.border:
        occ[~interior] = 1
    n_interior = int(interior.sum())

    starts = _start_poses(params.n_robots, params, rng)
    victims = _victim_positions(params.n_victims, starts, params, rng)
    # (row, col) of every point that must stay reachable: starts then victims.
    pts = np.vstack([starts[:, :2], victims]) if params.n_victims else starts[:, :2]
    cells = np.stack([np.floor(pts[:, 1] / res), np.floor(pts[:, 0] / res)], axis=1).astype(int)
    protected = _disc_mask((h, w), cells[: params.n_robots] + 0.5, params.start_clearance / res)
    if params.n_victims:
        protected |= _disc_mask((h, w), cells[params.n_robots:] + 0.5,
                                params.victim_clearance / res)

    if params.buildings:
        bld = np.zeros_like(occ)
        _draw_buildings(bld, rng, res, (b, b, h - b, w - b))
        bld[protected | ~interior] = 0
        trial = occ | bld
        if reachable_together(trial.astype(bool), res, params.robot_radius, cells):
            occ = trial

    target = int(round(params.density * n_interior))
    full = params.density >= 1.0
    occupied = int(occ[interior].sum())
    failures = 0
    n_obstacles = 0
    canvas = np.zeros_like(occ)
    lo, hi = params.obstacle_min / res, params.obstacle_max / res
    while (full or occupied < target) and failures < params.max_failures:
        remaining = max(target - occupied, 1) if not full else n_interior
        # Shrink pieces near the target (so the share is met closely) and once the field is
        # crowded (small pieces still fit into gaps: that is how density 1.0 gets dense).
        top = min(hi, max(lo, 1.3 * math.sqrt(remaining)))
        top = max(lo, top * (0.5 ** (failures // 60)))
        size = rng.uniform(min(lo, top), top)
        cx = rng.uniform(b, w - b)
        cy = rng.uniform(b, h - b)
        canvas.fill(0)
        draw_obstacle(canvas, rng, cx, cy, size)
        new = canvas.astype(bool) & ~occ.astype(bool) & ~protected & interior
        n_new = int(new.sum())
        if n_new == 0:
            failures += 1
            continue
        trial = occ.copy()
        trial[new] = 1
        if not reachable_together(trial.astype(bool), res, params.robot_radius, cells):
            failures += 1
            continue
        occ = trial
        occupied += n_new
        n_obstacles += 1
        failures = 0
    density = occupied / n_interior if n_interior else 0.0
    meta = GridMeta(res, 0.0, 0.0, 0.0, WORLD_FRAME)
    return World(occ.astype(bool), meta), starts, victims, density, n_obstacles


def generate_world(params: WorldParams, seed: int) -> GeneratedWorld:
    """Generate a reproducible rubble world.

    Args:
        params: what to build (validated first).
        seed: the same seed and params give the same world, bit for bit.

    Returns:
        GeneratedWorld with starts, victims and the achieved density.

    Raises:
        ValueError: a parameter is out of range.
        WorldGenerationError: after `max_attempts` sub-seeds none met the density (< 1.0
            requested) with every start and victim reachable.
    """
    params.validate()
    best = 0.0
    for attempt in range(params.max_attempts):
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), attempt]))
        try:
            world, starts, victims, density, n_obs = _generate_once(params, rng)
        except WorldGenerationError:
            continue
        best = max(best, density)
        ok_density = params.density >= 1.0 or abs(density - params.density) <= \
            params.density_tolerance
        if ok_density:
            return GeneratedWorld(world, starts, victims, params.density, density, int(seed),
                                  attempt, n_obs, params)
    raise WorldGenerationError(
        f"density {params.density:.3f} not reached with reachable starts and victims after "
        f"{params.max_attempts} attempts (best {best:.3f}; density 1.0 gives the densest field)")


# --- files --------------------------------------------------------------------------------

def load_world(yaml_path: str | os.PathLike, unknown_is_occupied: bool = True) -> World:
    """Load any map_server map (PGM/PNG + YAML) as a world.

    Cells at or above the occupied threshold are obstacles; unknown cells are obstacles too
    by default (a robot must not drive into unmapped space), else free.

    Raises:
        sar_common.map_io.MapFileError: naming the file and field.
    """
    occ, meta = load_map(yaml_path, frame_id=WORLD_FRAME)
    occupied = occ >= 65
    if unknown_is_occupied:
        occupied |= occ < 0
    if meta.origin_yaw != 0.0:
        from sar_common.map_io import MapFileError
        raise MapFileError(f"{yaml_path}: field 'origin' yaw must be 0 for a world map")
    return World(np.ascontiguousarray(occupied), meta)


def save_world(yaml_path: str | os.PathLike, world: World, info: dict | None = None) -> Path:
    """Write the world as a map_server pair; `info` (e.g. the density) goes into the YAML.

    Returns:
        The YAML path.
    """
    extra = {"sar_world": info} if info else None
    return save_map(yaml_path, world.occupancy(), world.meta, extra=extra)


def occupied_share(world: World, border: bool = True) -> float:
    """Occupied share of the area, inside the one-cell boundary when `border`."""
    occ = world.occupied[1:-1, 1:-1] if border else world.occupied
    return float(occ.mean()) if occ.size else 0.0


def place_in_world(world: World, n_robots: int, n_victims: int, radius: float,
                   rng: np.random.Generator, clearance: float = 0.5,
                   victim_min_distance: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Starts and victims for an existing map (e.g. a map_server map): all in the largest
    C-space component, starts spread apart by farthest-point sampling, victims at least
    `victim_min_distance` (m) from every start (or, on small maps, among the farthest cells).

    Returns:
        (starts (N, 3) world poses, victims (M, 2) world points).

    Raises:
        WorldGenerationError: no free component fits the footprint.
    """
    res = world.meta.resolution
    cfree = free_configuration_space(world.occupied, res, max(radius, clearance))
    # Beyond the map is no free space (the simulator and check_scenario treat it as
    # obstacle): keep the footprint and clearance inside the map on maps without a wall.
    margin = int(math.ceil(max(radius, clearance) / res))
    cfree[:margin, :] = cfree[-margin:, :] = False
    cfree[:, :margin] = cfree[:, -margin:] = False
    n, labels = cv2.connectedComponents(cfree.astype(np.uint8), connectivity=4)
    if n <= 1:
        raise WorldGenerationError("no free space large enough for the robot footprint")
    counts = np.bincount(labels.ravel())
    counts[0] = 0
    rows, cols = np.nonzero(labels == int(np.argmax(counts)))
    xs, ys = world.meta.cell_to_world(rows, cols)
    pts = np.stack([xs, ys], axis=1)
    chosen = [int(rng.integers(len(pts)))]
    d = np.hypot(*(pts - pts[chosen[0]]).T)
    for _ in range(1, n_robots):
        chosen.append(int(np.argmax(d)))
        d = np.minimum(d, np.hypot(*(pts - pts[chosen[-1]]).T))
    starts = np.zeros((n_robots, 3))
    starts[:, :2] = pts[chosen]
    centre = pts.mean(axis=0)
    starts[:, 2] = np.arctan2(centre[1] - starts[:, 1], centre[0] - starts[:, 0])
    far = np.nonzero(d >= victim_min_distance)[0]
    if far.size < n_victims:
        # Small maps: fall back to the cells farthest from every start.
        far = np.argsort(d)[-max(n_victims, min(len(d), 50)):]
    idx = rng.choice(far, size=n_victims, replace=False) if n_victims else []
    return starts, pts[idx].reshape(n_victims, 2)


def preview_image(world: World, starts: np.ndarray, victims: np.ndarray,
                  scale: int = 3) -> np.ndarray:
    """A BGR preview (row 0 at the top, as images are): obstacles dark, starts as blue discs
    with a heading tick, victims as red crosses."""
    img = np.where(world.occupied, 40, 235).astype(np.uint8)
    img = cv2.cvtColor(np.flipud(img), cv2.COLOR_GRAY2BGR)
    img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    h = world.shape[0]
    res = world.meta.resolution

    def px(x: float, y: float) -> tuple[int, int]:
        col = (x - world.meta.origin_x) / res
        row = h - (y - world.meta.origin_y) / res
        return int(round(col * scale)), int(round(row * scale))

    for i, (x, y, yaw) in enumerate(starts):
        c = px(x, y)
        cv2.circle(img, c, max(3, int(0.3 / res * scale)), (200, 80, 0), -1)
        tip = px(x + 0.6 * math.cos(yaw), y + 0.6 * math.sin(yaw))
        cv2.line(img, c, tip, (200, 80, 0), 2)
        cv2.putText(img, f"r{i + 1}", (c[0] + 6, c[1] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (200, 80, 0), 1)
    for x, y in victims:
        c = px(x, y)
        cv2.drawMarker(img, c, (0, 0, 220), cv2.MARKER_TILTED_CROSS, max(8, 4 * scale), 2)
    return img
