"""Radio channel model: which radio nodes (robots, ground station) can talk, and how well.

The dissertation (section 5.4) assumes a limited communication range that is the same for every
robot: robots exchange maps only while they are within it, and the ground station receives a
robot's map only while a link exists. It gives no propagation model, so this module adds the
smallest one that captures rubble (documented here, all constants are parameters):

* range disk: a link between nodes a and b can exist only if their distance d <= ``range_m``
  (section 5.4's assumption);
* attenuation through rubble (optional): the line of sight a->b is sampled at most half a cell
  apart; the length L_occ (m) of it inside occupied cells costs
  ``A = attenuation_db_per_m * L_occ`` dB;
* link quality q = clip(1 - A / ``link_budget_db``, 0, 1): the share of the fade margin left.
  The link is up when q > 0. q is the per-message delivery probability before the base loss,
  so a message crossing one hop arrives with probability q * (1 - ``loss_probability``);
* multi-hop (optional): any radio node forwards for the others, so a robot reaches the ground
  station when a chain of live links connects them (breadth-first search); a message over a
  chain arrives with the product of the per-hop probabilities.

With the defaults (no attenuation, no loss) this is exactly the dissertation's range disk.
No rclpy here: positions in, a ``LinkGraph`` out.
"""

from __future__ import annotations

import math
import zlib
from collections import deque
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from sar_common.grid import GridMeta

GROUND = "ground"


@dataclass(frozen=True)
class RadioParams:
    """Settings of the radio channel.

    Attributes:
        range_m: maximum link distance (m), > 0 (dissertation 5.4: equal for every robot).
        ground_x: ground-station x in the world frame (m).
        ground_y: ground-station y in the world frame (m).
        attenuation_db_per_m: loss per metre of line of sight inside occupied cells (dB/m);
            0 disables the rubble model.
        link_budget_db: fade margin (dB) that attenuation may use up before the link fails, > 0.
        multi_hop: whether radio nodes relay for each other.
        loss_probability: base probability in [0, 1) that a message on a perfect hop is lost.
        occupied_threshold: occupancy value (1..100) from which a cell counts as rubble.
        seed: seed of the message-loss draws (``LossModel``).
    """

    range_m: float = 8.0
    ground_x: float = 0.0
    ground_y: float = 0.0
    attenuation_db_per_m: float = 0.0
    link_budget_db: float = 20.0
    multi_hop: bool = False
    loss_probability: float = 0.0
    occupied_threshold: int = 65
    seed: int = 0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type in ("float", float):
                if (isinstance(v, bool)
                        or not isinstance(v, (int, float, np.integer, np.floating))
                        or not math.isfinite(v)):
                    raise ValueError(f"radio parameter '{f.name}' must be a finite number, "
                                     f"got {v!r}")
            elif f.type in ("int", int):
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                    raise ValueError(f"radio parameter '{f.name}' must be an integer, got {v!r}")
            elif f.type in ("bool", bool) and not isinstance(v, (bool, np.bool_)):
                raise ValueError(f"radio parameter '{f.name}' must be true or false, got {v!r}")
        if self.range_m <= 0:
            raise ValueError(f"radio parameter 'range_m' must be > 0, got {self.range_m}")
        if self.attenuation_db_per_m < 0:
            raise ValueError("radio parameter 'attenuation_db_per_m' must be >= 0, "
                             f"got {self.attenuation_db_per_m}")
        if self.link_budget_db <= 0:
            raise ValueError(f"radio parameter 'link_budget_db' must be > 0, "
                             f"got {self.link_budget_db}")
        if not 0.0 <= self.loss_probability < 1.0:
            raise ValueError("radio parameter 'loss_probability' must be in [0, 1), "
                             f"got {self.loss_probability}")
        if not 1 <= self.occupied_threshold <= 100:
            raise ValueError("radio parameter 'occupied_threshold' must be in 1..100, "
                             f"got {self.occupied_threshold}")
        if self.seed < 0:
            raise ValueError(f"radio parameter 'seed' must be >= 0, got {self.seed}")

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RadioParams:
        """Build from a mapping (e.g. the ``radio:`` section of a scenario file).

        Raises:
            ValueError: naming an unknown key or a value of the wrong type or range.
        """
        if not isinstance(d, dict):
            raise ValueError(f"radio settings must be a mapping, got {type(d).__name__}")
        known = {f.name for f in fields(cls)}
        for key in d:
            if key not in known:
                raise ValueError(f"unknown radio parameter '{key}' "
                                 f"(known: {', '.join(sorted(known))})")
        return cls(**d)


@dataclass(frozen=True)
class Link:
    """One live, undirected link. ``distance`` (m), ``quality`` 0..1, ``attenuation_db`` (dB)."""

    a: str
    b: str
    distance: float
    quality: float
    attenuation_db: float


@dataclass(frozen=True)
class LinkGraph:
    """The radio nodes ("ground" first), their live links and who reaches the ground station."""

    nodes: tuple[str, ...]
    links: tuple[Link, ...]
    reachable_ground: frozenset[str]
    multi_hop: bool

    @classmethod
    def from_links(cls, nodes: list[str] | tuple[str, ...], links: list[Link] | tuple[Link, ...],
                   multi_hop: bool) -> LinkGraph:
        """Assemble a graph and derive ``reachable_ground`` (direct, or by BFS if multi_hop)."""
        links = tuple(lk for lk in links if lk.quality > 0.0)
        adj = _adjacency(links)
        if multi_hop:
            reach = _component(adj, GROUND) - {GROUND}
        else:
            reach = set(adj.get(GROUND, {}))
        return cls(tuple(nodes), links, frozenset(reach), bool(multi_hop))

    def neighbours(self, node: str) -> set[str]:
        """Nodes with a direct live link to ``node``."""
        return set(_adjacency(self.links).get(node, {}))

    def reaches_ground(self, robot: str) -> bool:
        return robot in self.reachable_ground

    def route(self, src: str, dst: str, loss_probability: float = 0.0) -> list[str] | None:
        """The most reliable chain of live links src -> dst, or None when there is none.

        Without multi-hop only the direct link counts. With it, the path maximising the product
        of per-hop delivery probabilities q * (1 - loss) (Dijkstra on -log p) is chosen; the
        constant per-hop loss makes shorter chains win ties.
        """
        if src == dst:
            return [src]
        adj = _adjacency(self.links)
        if not self.multi_hop:
            return [src, dst] if dst in adj.get(src, {}) else None
        keep = 1.0 - loss_probability
        best = {src: 0.0}
        prev: dict[str, str] = {}
        done: set[str] = set()
        while True:
            open_nodes = [(c, n) for n, c in best.items() if n not in done]
            if not open_nodes:
                return None
            cost, node = min(open_nodes)
            if node == dst:
                break
            done.add(node)
            for nb, q in adj.get(node, {}).items():
                c = cost - math.log(max(q * keep, 1e-300))
                if nb not in done and c < best.get(nb, math.inf):
                    best[nb] = c
                    prev[nb] = node
        path = [dst]
        while path[-1] != src:
            path.append(prev[path[-1]])
        return path[::-1]

    def delivery_probability(self, src: str, dst: str, loss_probability: float = 0.0) -> float:
        """Probability that one message src -> dst arrives over ``route`` (0 without a route)."""
        path = self.route(src, dst, loss_probability)
        if path is None:
            return 0.0
        adj = _adjacency(self.links)
        p = 1.0
        for u, v in zip(path[:-1], path[1:], strict=True):
            p *= adj[u][v] * (1.0 - loss_probability)
        return p


def _adjacency(links: tuple[Link, ...]) -> dict[str, dict[str, float]]:
    adj: dict[str, dict[str, float]] = {}
    for lk in links:
        adj.setdefault(lk.a, {})[lk.b] = lk.quality
        adj.setdefault(lk.b, {})[lk.a] = lk.quality
    return adj


def _component(adj: dict[str, dict[str, float]], start: str) -> set[str]:
    """Breadth-first search: every node connected to ``start`` by live links."""
    seen = {start}
    queue = deque([start])
    while queue:
        for nb in adj.get(queue.popleft(), {}):
            if nb not in seen:
                seen.add(nb)
                queue.append(nb)
    return seen


def occupied_length(starts: np.ndarray, ends: np.ndarray, occupancy: np.ndarray,
                    meta: GridMeta, occupied_threshold: int = 65) -> np.ndarray:
    """Length (m) of each segment starts[i] -> ends[i] that lies inside occupied cells.

    Every segment is sampled at the midpoints of n equal pieces, n chosen so that pieces are at
    most half a cell long; each sample in a cell with occupancy >= ``occupied_threshold`` counts
    for one piece. Samples outside the grid or in unknown cells count as free (open air).

    Args:
        starts, ends: (M, 2) segment end points (m) in the grid's frame.
        occupancy: int8 grid (-1 unknown, 0..100) in the project's [row, col] convention.
        meta: where the grid sits.
    Returns:
        (M,) lengths in metres.
    """
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    ends = np.asarray(ends, dtype=float).reshape(-1, 2)
    if starts.shape != ends.shape:
        raise ValueError(f"starts {starts.shape} and ends {ends.shape} differ in shape")
    occupancy = np.asarray(occupancy)
    if occupancy.ndim != 2:
        raise ValueError(f"occupancy must be a 2-D grid, got shape {occupancy.shape}")
    if starts.shape[0] == 0:
        return np.zeros(0)
    seg = ends - starts
    dist = np.hypot(seg[:, 0], seg[:, 1])
    n = max(1, int(np.ceil(dist.max() / (0.5 * meta.resolution))))
    t = (np.arange(n) + 0.5) / n                                   # piece midpoints
    pts = starts[:, None, :] + t[None, :, None] * seg[:, None, :]  # (M, n, 2)
    row, col = meta.world_to_cell(pts[..., 0], pts[..., 1])
    h, w = occupancy.shape
    inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
    occ = np.zeros(row.shape, dtype=bool)
    occ[inside] = occupancy[row[inside], col[inside]] >= occupied_threshold
    return occ.sum(axis=1) * (dist / n)


def compute_link_graph(positions: dict[str, tuple[float, float]], params: RadioParams,
                       occupancy: np.ndarray | None = None,
                       meta: GridMeta | None = None) -> LinkGraph:
    """The link graph for robots at ``positions`` (world frame, m) plus the ground station.

    Args:
        positions: robot id -> (x, y) in the world frame (m). "ground" is reserved.
        params: channel settings; the ground station sits at (ground_x, ground_y).
        occupancy, meta: the world grid, needed only when ``params.attenuation_db_per_m`` > 0
            (without it the rubble model is off).
    Returns:
        LinkGraph with nodes ["ground", robots in sorted order], live links only.
    Raises:
        ValueError: a robot named "ground", or a non-finite position.
    """
    if GROUND in positions:
        raise ValueError(f"'{GROUND}' is reserved for the ground station, not a robot id")
    robots = sorted(positions)
    nodes = [GROUND, *robots]
    xy = np.array([[params.ground_x, params.ground_y]]
                  + [[float(positions[r][0]), float(positions[r][1])] for r in robots],
                  dtype=float)
    if not np.all(np.isfinite(xy)):
        bad = [n for n, p in zip(nodes, xy, strict=True) if not np.all(np.isfinite(p))]
        raise ValueError(f"non-finite radio position for {', '.join(bad)}")
    ia, ib = np.triu_indices(len(nodes), k=1)
    dist = np.hypot(*(xy[ib] - xy[ia]).T)
    in_range = dist <= params.range_m
    ia, ib, dist = ia[in_range], ib[in_range], dist[in_range]
    atten = np.zeros_like(dist)
    if params.attenuation_db_per_m > 0 and occupancy is not None and dist.size:
        if meta is None:
            raise ValueError("an occupancy grid needs its GridMeta for the attenuation model")
        atten = params.attenuation_db_per_m * occupied_length(
            xy[ia], xy[ib], occupancy, meta, params.occupied_threshold)
    quality = np.clip(1.0 - atten / params.link_budget_db, 0.0, 1.0)
    links = [Link(nodes[a], nodes[b], float(d), float(q), float(at))
             for a, b, d, q, at in zip(ia, ib, dist, quality, atten, strict=True) if q > 0.0]
    return LinkGraph.from_links(nodes, links, params.multi_hop)


class LossModel:
    """Seeded, order-independent per-message loss decisions.

    The k-th message on a stream (e.g. "/r1/map->/ground/r1/map") is delivered when
    u_k < p, with u_k drawn from ``np.random.default_rng([seed, crc32(stream), k])``. Because
    each draw depends only on (seed, stream, k), the decisions on one stream do not change when
    messages of other streams interleave differently (separate processes, lockstep replays).
    """

    def __init__(self, seed: int = 0) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"loss seed must be an integer >= 0, got {seed!r}")
        self.seed = int(seed)
        self._counters: dict[str, int] = {}

    def delivered(self, stream: str, probability: float) -> bool:
        """Decide whether the next message on ``stream`` arrives, given its delivery probability.

        Every call advances the stream's counter, also for certain outcomes (p <= 0 or >= 1),
        so decisions stay aligned with message indices.
        """
        k = self._counters.get(stream, 0)
        self._counters[stream] = k + 1
        if not probability > 0.0:
            return False
        if probability >= 1.0:
            return True
        u = np.random.default_rng([self.seed, zlib.crc32(stream.encode()), k]).random()
        return bool(u < probability)


def main() -> None:
    """Demo and timing on a synthetic 25 m x 25 m rubble grid; prints one JSON line."""
    import json
    import time

    rng = np.random.default_rng(0)
    occ = np.where(rng.random((250, 250)) < 0.3, 100, 0).astype(np.int8)
    meta = GridMeta(0.1, 0.0, 0.0, 0.0, "world")
    out = {}
    for n in (3, 10):
        pos = {f"r{i + 1}": tuple(rng.uniform(0.0, 25.0, 2)) for i in range(n)}
        params = RadioParams(range_m=8.0, attenuation_db_per_m=4.0, link_budget_db=20.0,
                             multi_hop=True)
        reps = 50
        t = time.perf_counter()
        for _ in range(reps):
            g = compute_link_graph(pos, params, occ, meta)
        out[f"link_graph_ms_{n}_robots"] = round((time.perf_counter() - t) / reps * 1e3, 3)
        out[f"links_{n}_robots"] = len(g.links)
        out[f"reach_ground_{n}_robots"] = len(g.reachable_ground)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
