"""Placing several robots' maps in one global frame (dissertation 4.2 for n robots).

Pairwise estimates (:func:`sar_merge.merger.estimate_transform`) form a graph: robots are
nodes, an accepted pairwise merge is an edge weighted by its confidence. Each robot is placed
in the global frame (the reference robot's map frame) by composing transforms along the path
of a maximum spanning tree rooted at the reference, so a robot that overlaps only another
robot (C overlaps B, B overlaps A) is still placed, through the most confident chain.

Stability: a published alignment is kept unless the new one agrees with it (then it is
refined only if clearly more confident) or is clearly better (confidence higher by
``replace_margin``); a re-estimate that jumps to a different transform with similar
confidence is ignored, so downstream users do not see the global map flicker.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sar_common.grid import GridMeta
from sar_common.motion import compose, inverse, wrap_angle
from sar_merge.merger import MergeResult


@dataclass
class Alignment:
    """A robot's map frame in the global frame: p_global = R(theta) p + (x, y).

    Attributes:
        robot_id: e.g. "r2".
        x, y [m], theta [rad]: the transform.
        confidence: 0..1 (product of the pairwise confidences along the chain).
        inliers: RANSAC inliers of the last pairwise link.
        method: "reference", a pairwise method ("sift", "area", "hybrid") or "chain".
        accepted: whether the robot is placed.
        reason: why not, if not.
        via: robot ids of the chain from the reference to this robot.
    """

    robot_id: str
    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0
    confidence: float = 0.0
    inliers: int = 0
    method: str = ""
    accepted: bool = False
    reason: str = ""
    via: list[str] = field(default_factory=list)

    def pose(self) -> np.ndarray:
        return np.array([self.x, self.y, self.theta])


@dataclass(frozen=True)
class StabilityParams:
    """Attributes:
        same_translation [m], same_rotation [rad]: a new transform this close to the
            published one is "the same".
        replace_margin: a different transform replaces the published one only if its
            confidence exceeds the published confidence by this much.
        refine_margin: a same transform replaces the published one if its confidence is
            higher by this much (a refinement as the maps grow).
    """

    same_translation: float = 0.3
    same_rotation: float = np.deg2rad(3.0)
    replace_margin: float = 0.1
    refine_margin: float = 0.02


def maximum_spanning_tree(nodes: list[str], edges: dict[tuple[str, str], float], root: str
                          ) -> dict[str, str]:
    """Prim's algorithm on the confidence graph: parent of each node reachable from root.

    Args:
        nodes: robot ids.
        edges: (i, j) -> weight (> 0), undirected.
        root: the reference robot.

    Returns:
        {node: parent} for every node reachable from root (root not included).
    """
    adj: dict[str, dict[str, float]] = {n: {} for n in nodes}
    for (i, j), w in edges.items():
        if i in adj and j in adj and w > 0:
            adj[i][j] = max(w, adj[i].get(j, 0.0))
            adj[j][i] = max(w, adj[j].get(i, 0.0))
    parent: dict[str, str] = {}
    if root not in adj:
        return parent
    in_tree = {root}
    while True:
        best = None
        for u in in_tree:
            for v, w in adj[u].items():
                if v not in in_tree and (best is None or w > best[0]
                                         or (w == best[0] and (u, v) < (best[1], best[2]))):
                    best = (w, u, v)
        if best is None:
            return parent
        _, u, v = best
        parent[v] = u
        in_tree.add(v)


class MultiRobotAligner:
    """Keeps pairwise estimates and the global alignment of every robot.

    Args:
        reference: robot id whose map frame is the global frame.
        stability: when a published alignment may change.
    """

    def __init__(self, reference: str = "r1", stability: StabilityParams | None = None):
        self.reference = reference
        self.stability = stability or StabilityParams()
        self.pairs: dict[tuple[str, str], MergeResult] = {}
        self.published: dict[str, Alignment] = {}
        self.accepted_count = 0
        self.rejected_count = 0

    def update_pair(self, id_a: str, id_b: str, result: MergeResult) -> None:
        """Record a pairwise estimate (B's frame into A's) and count it."""
        if result.accepted:
            self.accepted_count += 1
        else:
            self.rejected_count += 1
        key = (id_a, id_b)
        old = self.pairs.get(key)
        # keep the last accepted estimate of a pair if the new attempt failed
        if result.accepted or old is None or not old.accepted:
            self.pairs[key] = result

    def estimate_pairs(self, maps: dict[str, tuple[np.ndarray, GridMeta]], changed: set[str],
                       estimator: Callable[..., MergeResult]) -> list[tuple[str, str]]:
        """Re-estimate every pair that involves a changed map.

        Args:
            maps: robot id -> (grid, meta).
            changed: ids whose maps changed since the last call.
            estimator: ``estimate_transform``-like callable (grid_a, meta_a, grid_b, meta_b).

        Returns:
            The pairs estimated.
        """
        ids = sorted(maps)
        done = []
        for i, a in enumerate(ids):
            for b in ids[i + 1:]:
                if a in changed or b in changed or (a, b) not in self.pairs:
                    ga, ma = maps[a]
                    gb, mb = maps[b]
                    self.update_pair(a, b, estimator(ga, ma, gb, mb))
                    done.append((a, b))
        return done

    def _edge_pose(self, u: str, v: str) -> tuple[np.ndarray, MergeResult]:
        """Pose of v's frame in u's frame from the stored pair, either direction."""
        if (u, v) in self.pairs:
            r = self.pairs[(u, v)]
            return np.array([r.x, r.y, r.theta]), r
        r = self.pairs[(v, u)]
        return inverse(np.array([r.x, r.y, r.theta])), r

    def solve(self, robot_ids: list[str]) -> dict[str, Alignment]:
        """Place every robot via the maximum spanning tree and apply the stability rule.

        Returns:
            robot id -> Alignment (the published one after this call), for all robot_ids.
        """
        nodes = sorted(set(robot_ids) | {self.reference})
        edges = {k: r.confidence for k, r in self.pairs.items() if r.accepted}
        parent = maximum_spanning_tree(nodes, edges, self.reference)
        fresh: dict[str, Alignment] = {
            self.reference: Alignment(self.reference, 0.0, 0.0, 0.0, 1.0, 0, "reference",
                                      True, "", [self.reference])}

        def place(n: str) -> Alignment:
            if n in fresh:
                return fresh[n]
            p = parent[n]
            up = place(p)
            rel, r = self._edge_pose(p, n)
            pose = compose(up.pose(), rel)
            method = r.method if p == self.reference else "chain"
            al = Alignment(n, float(pose[0]), float(pose[1]), float(pose[2]),
                           float(up.confidence * r.confidence), r.inliers, method, True, "",
                           up.via + [n])
            fresh[n] = al
            return al

        for n in nodes:
            if n in parent:
                place(n)
        out: dict[str, Alignment] = {}
        for n in nodes:
            new = fresh.get(n)
            old = self.published.get(n)
            if new is None:
                if old is not None and old.accepted:
                    out[n] = old  # lost its link for now: keep the last placement
                else:
                    out[n] = Alignment(n, accepted=False,
                                       reason="no accepted merge links this map to the "
                                              f"reference {self.reference}")
                continue
            out[n] = self._stable(old, new)
        self.published = {k: v for k, v in out.items()}
        return {n: out[n] for n in robot_ids if n in out} | {
            self.reference: out[self.reference]}

    def _stable(self, old: Alignment | None, new: Alignment) -> Alignment:
        if old is None or not old.accepted or new.method == "reference":
            return new
        s = self.stability
        same = (np.hypot(new.x - old.x, new.y - old.y) <= s.same_translation
                and abs(float(wrap_angle(new.theta - old.theta))) <= s.same_rotation)
        margin = s.refine_margin if same else s.replace_margin
        return new if new.confidence > old.confidence + margin else old


def fused_map(maps: dict[str, tuple[np.ndarray, GridMeta]], alignments: dict[str, Alignment],
              target: str | None = None, weights: dict[str, float] | None = None,
              frame_id: str = "global", mode: str = "weighted", max_cells: int = 40_000_000
              ) -> tuple[np.ndarray, GridMeta]:
    """Fuse every placed robot's map (eq. 4.49) in the global frame, or in robot ``target``'s
    own map frame (the map sent back to that robot).

    Args:
        maps: robot id -> (grid, meta) in the robot's own frame.
        alignments: robot id -> Alignment into the global frame (only accepted ones are used).
        target: None for the global frame, else a placed robot id.
        weights: robot id -> reliability weight (default 1 each).
        frame_id: frame of the output.
        mode: fusion mode, see :func:`sar_merge.fusion.fuse`.
        max_cells: output size limit.

    Raises:
        FusionError: nothing placed, target not placed, or an oversized output.
    """
    from sar_merge.fusion import FusionError, PlacedGrid, fuse
    from sar_merge.geometry import rigid_matrix

    placed = [k for k in sorted(maps) if k in alignments and alignments[k].accepted]
    if not placed:
        raise FusionError("no placed maps to fuse")
    if target is not None and target not in placed:
        raise FusionError(f"robot {target} is not placed in the global frame")
    to_target = np.eye(3)
    if target is not None:
        to_target = np.linalg.inv(rigid_matrix(*alignments[target].pose()))
    first = target if target is not None else (
        next((k for k in placed if alignments[k].method == "reference"), placed[0]))
    order = [first] + [k for k in placed if k != first]
    w = weights or {}
    grids = [PlacedGrid(maps[k][0], maps[k][1],
                        to_target @ rigid_matrix(*alignments[k].pose()), float(w.get(k, 1.0)))
             for k in order]
    return fuse(grids, frame_id=frame_id, mode=mode, max_cells=max_cells)
