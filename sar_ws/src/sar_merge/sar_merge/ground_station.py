"""The ground station's merge logic without ROS: the map store, the merge tick and its output.

One class used by the ``merge`` node (merge_node.py) and by the in-process mission runner
(sar_bringup.mission_core), so both decide the same way when to merge, what with, and what
comes out.

Per tick (a /clock tick in lockstep, a timer tick otherwise): maps that arrived are stored
(in lockstep only once their stamp is ``input_lag`` behind the clock, so the result does not
depend on delivery timing); if a map changed and ``merge_period`` passed since the last
merge, the pairs involving changed maps are re-estimated (sar_merge.merger), every robot is
placed via the most confident chain (sar_merge.multi_robot) and the maps are fused (eq. 4.49).

Merge latency: the estimation takes a second or more of CPU for three robots. In lockstep the
whole simulation waits for the merge node's ack, so a merge computed inside the tick stalls
every robot. With ``merge_latency`` > 0 the merge started at tick t runs in a worker thread
on a snapshot of the maps, and its result is handed out at the first tick >= t +
merge_latency (waiting for the worker only if it is not done by then). The result is the
same function of the same inputs, published at a fixed sim time, so lockstep runs stay
deterministic; meanwhile the robots keep moving, as they would while a real ground station
computes. No new merge starts while one is in flight.

Known start poses (``known_starts``, dissertation 5.2 / 5.5, figs. 5.9 and 5.26: every robot
knows the others' start poses): no keypoint merging; the alignments are the true relative
start poses, handed out at the first tick, and every merge fuses the maps with them.
"""

from __future__ import annotations

import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from sar_common.grid import GridMeta
from sar_common.motion import compose, inverse
from sar_merge.correlation_search import CorrelationParams
from sar_merge.fusion import FusionError
from sar_merge.merger import MergeInputError, MergeParams, MergeResult, estimate_transform
from sar_merge.multi_robot import Alignment, MultiRobotAligner, StabilityParams, fused_map
from sar_merge.ransac import RansacParams
from sar_merge.verification import VerificationParams


def merge_params_from(p: dict) -> MergeParams:
    """MergeParams from the merge node's parameter values (names as in merge.yaml)."""
    return MergeParams(
        keypoints=p["keypoints"], unknown_as=p["unknown_as"],
        area_binarisation=p["area_binarisation"], sift_ratio=float(p["sift_ratio"]),
        max_work_dim=int(p["max_work_dim"]), seed=int(p["seed"]),
        ambiguity_ratio=float(p["ambiguity_ratio"]),
        symmetry_step_deg=float(p["symmetry_step_deg"]),
        correlation=bool(p["correlation"]),
        correlation_params=CorrelationParams(
            rotation_step_deg=float(p["correlation_step_deg"]),
            max_dim=int(p["correlation_max_dim"])),
        ransac=RansacParams(iterations=int(p["ransac_iterations"]),
                            inlier_tolerance=float(p["inlier_tolerance"])),
        verification=VerificationParams(tolerance=float(p["agreement_tolerance"]),
                                        min_overlap_cells=int(p["min_overlap_cells"]),
                                        min_kappa=float(p["min_kappa"])))


def reliability_weights(robot_ids: list[str], noise: list[float]) -> dict[str, float]:
    """Eq. 4.49 weights from per-robot noise levels (inverse variance, normalised); empty
    (equal weights) unless every robot has a positive level."""
    if len(noise) != len(robot_ids) or not all(n > 0 for n in noise):
        return {}
    inv = 1.0 / np.asarray(noise, float) ** 2
    return {rid: float(w) for rid, w in zip(robot_ids, inv / inv.sum(), strict=True)}


@dataclass
class MergeOutput:
    """What one merge produced, for the node to publish.

    Attributes:
        stamp: sim time (s) the merge was handed out at, the stamp of what is published
            (receivers time their use of a message by its stamp, so it must be the tick it
            is published at for lockstep runs to be deterministic).
        started: sim time (s) the merge was started at: the maps it used are from then.
        alignments: robot id -> Alignment into the global frame (accepted or not).
        accepted_count, rejected_count: the aligner's running totals.
        pairs: the pairs re-estimated, with (accepted, reason).
        merged: the fused map in the global frame, or None (nothing placed).
        per_robot: robot id -> the fused map in that robot's own frame.
        seconds: CPU-bound wall time of the computation (s).
        errors: fusion errors, for the node to log.
    """

    stamp: float
    started: float
    alignments: dict[str, Alignment]
    accepted_count: int
    rejected_count: int
    pairs: list[tuple[str, str, bool, str]] = field(default_factory=list)
    merged: tuple[np.ndarray, GridMeta] | None = None
    per_robot: dict[str, tuple[np.ndarray, GridMeta]] = field(default_factory=dict)
    seconds: float = 0.0
    errors: list[str] = field(default_factory=list)


class GroundStation:
    """Map store and merge scheduling of the ground station.

    Args:
        p: the merge node's parameter values (see merge_node.DEFAULTS).
        noise: per-robot range-noise levels in robot_ids order (eq. 4.49 weights).
        background: compute merges in a worker thread when ``merge_latency`` > 0 (the node);
            False computes at the start tick and holds the result until it is due (same
            output, for single-threaded runners).
        global_map: also fuse the map in the global frame (the node publishes it).
    """

    def __init__(self, p: dict, noise: list[float] | None = None, background: bool = True,
                 global_map: bool = True, known_starts: list[float] | None = None) -> None:
        self.p = p
        self.reference = str(p["reference_robot"])
        self.global_frame = str(p["global_frame"])
        self.merge_period = float(p["merge_period"])
        self.lockstep = bool(p.get("lockstep", False))
        self.input_lag = float(p.get("input_lag", 0.0))
        self.latency = float(p.get("merge_latency", 0.0)) if self.lockstep else 0.0
        self.remerge_growth = float(p.get("remerge_growth", 0.0))
        if not (np.isfinite(self.merge_period) and self.merge_period >= 0):
            raise ValueError(f"merge_period must be >= 0, got {self.merge_period}")
        if not (np.isfinite(self.latency) and 0 <= self.latency):
            raise ValueError(f"merge_latency must be >= 0, got {self.latency}")
        if not (np.isfinite(self.remerge_growth) and 0 <= self.remerge_growth):
            raise ValueError(f"remerge_growth must be >= 0, got {self.remerge_growth}")
        self.robot_ids = list(p["robot_ids"])
        self.weights = reliability_weights(self.robot_ids, list(noise or []))
        self.params = merge_params_from(p)
        self.aligner = MultiRobotAligner(self.reference, StabilityParams(
            same_translation=float(p["same_translation"]),
            same_rotation=float(p["same_rotation"]),
            replace_margin=float(p["replace_margin"])))
        self.global_map = global_map
        self.known: set[str] = set(self.robot_ids) | {self.reference}
        self.maps: dict[str, tuple[np.ndarray, GridMeta]] = {}
        self.changed: set[str] = set()
        self.last_merge: float | None = None
        self.alignments: dict[str, Alignment] = {}
        self.merge_seconds = 0.0
        self.accepted_count = 0   # the aligner's totals as of the last merge handed out
        self.rejected_count = 0
        self._pending: list[tuple[float, str, np.ndarray, GridMeta]] = []
        # known cells of each robot's map when its transforms were last estimated
        self._estimated_known: dict[str, int] = {}
        self._background = bool(background) and self.latency > 0
        self._pool: ThreadPoolExecutor | None = None
        self._job: Future | MergeOutput | None = None
        self._job_due = 0.0
        self.known_alignments = self._known_alignments(list(known_starts or []))
        self._announced = False

    def _known_alignments(self, starts: list[float]) -> dict[str, Alignment]:
        """Alignments from known start poses (x, y, yaw per robot in robot_ids order, in one
        world frame): each map frame's pose in the reference's (eqs. 4.47-4.48)."""
        if not starts:
            return {}
        if len(starts) != 3 * len(self.robot_ids):
            raise ValueError(f"known_starts needs 3 values per robot of {self.robot_ids}, got "
                             f"{len(starts)}")
        poses = {rid: np.array(starts[3 * i:3 * i + 3], dtype=float)
                 for i, rid in enumerate(self.robot_ids)}
        if self.reference not in poses or not all(np.all(np.isfinite(v)) for v in poses.values()):
            raise ValueError(f"known_starts must be finite and include the reference "
                             f"{self.reference}")
        ref = inverse(poses[self.reference])
        out = {}
        for rid, pose in poses.items():
            x, y, th = (float(v) for v in compose(ref, pose))
            out[rid] = Alignment(rid, x, y, th, 1.0, 0, "known_start", True)
        return out

    @property
    def pending_maps(self) -> int:
        """Lockstep: maps received and not yet input_lag old."""
        return len(self._pending)

    # ---- maps --------------------------------------------------------------------------
    def add_robot(self, rid: str) -> None:
        self.known.add(rid)

    def add_map(self, rid: str, stamp: float, grid: np.ndarray, meta: GridMeta) -> None:
        """A validated map of robot `rid` stamped `stamp` (s) arrived."""
        self.known.add(rid)
        if self.lockstep:
            self._pending.append((float(stamp), rid, grid.copy(), meta))
        else:
            self._store(rid, grid, meta)

    def _store(self, rid: str, grid: np.ndarray, meta: GridMeta) -> None:
        old = self.maps.get(rid)
        if old is not None and old[0].shape == grid.shape and old[1] == meta and \
                np.array_equal(old[0], grid):
            return
        self.maps[rid] = (grid.copy(), meta)
        self.changed.add(rid)

    def _release_pending(self, now: float) -> None:
        """Lockstep: take maps stamped at least input_lag before `now`, oldest first."""
        cut = now - self.input_lag + 1e-9
        due = sorted((e for e in self._pending if e[0] <= cut), key=lambda e: (e[0], e[1]))
        if due:
            self._pending = [e for e in self._pending if e[0] > cut]
            for _t, rid, grid, meta in due:
                self._store(rid, grid, meta)

    # ---- ticks -------------------------------------------------------------------------
    def tick(self, now: float) -> MergeOutput | None:
        """Handle the tick at sim time `now`; returns a merge's output when one is due."""
        if self.lockstep:
            self._release_pending(now)
        if self.known_alignments and not self._announced:   # frames known from the start
            self._announced = True
            self.alignments = dict(self.known_alignments)
            return MergeOutput(now, now, dict(self.known_alignments), 0, 0)
        out = None
        if self._job is not None and now >= self._job_due - 1e-9:
            job, self._job = self._job, None
            out = job.result() if isinstance(job, Future) else job
            out.stamp = now
            self._handed_out(out)
        if self._job is not None or not self.changed:
            return out
        if self.last_merge is not None and now - self.last_merge < self.merge_period - 1e-9:
            return out
        self.last_merge = now
        changed, self.changed = self.changed, set()
        maps = dict(self.maps)   # the grids themselves are never modified in place
        known = set(self.known)
        if self.latency <= 0:
            result = self._merge(now, maps, changed, known)
            self._handed_out(result)
            return result   # (no latency: no job was in flight, out is None)
        self._job_due = now + self.latency
        if self._background:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="merge")
            self._job = self._pool.submit(self._merge, now, maps, changed, known)
        else:
            self._job = self._merge(now, maps, changed, known)
        return out

    def _handed_out(self, out: MergeOutput) -> None:
        self.merge_seconds += out.seconds
        self.alignments = out.alignments
        self.accepted_count, self.rejected_count = out.accepted_count, out.rejected_count

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def _grown(self, maps: dict, changed: set[str]) -> set[str]:
        """The changed robots whose maps hold at least ``remerge_growth`` more known cells
        than when their transforms were last estimated: a map that barely grew brings no
        new evidence for the transform, only for the fused map (which always uses the
        newest maps). Pairs never estimated are estimated regardless (estimate_pairs)."""
        out = set()
        for rid in changed:
            before = self._estimated_known.get(rid)
            if before is None or (maps[rid][0] >= 0).sum() >= (1 + self.remerge_growth) * before:
                out.add(rid)
        return out

    def _merge(self, now: float, maps: dict, changed: set[str], known: set[str]) -> MergeOutput:
        t0 = time.perf_counter()

        def estimator(ga, ma, gb, mb):
            try:
                return estimate_transform(ga, ma, gb, mb, self.params)
            except MergeInputError as e:
                return MergeResult(False, reason=str(e))

        if self.known_alignments:
            alignments, pairs = dict(self.known_alignments), []
        else:
            done = self.aligner.estimate_pairs(maps, self._grown(maps, changed), estimator)
            for a, b in done:
                for rid in (a, b):
                    self._estimated_known[rid] = int((maps[rid][0] >= 0).sum())
            pairs = [(a, b, bool(self.aligner.pairs[(a, b)].accepted),
                      self.aligner.pairs[(a, b)].reason) for a, b in done]
            alignments = self.aligner.solve(sorted(set(maps) | known))
        out = MergeOutput(now, now, alignments, int(self.aligner.accepted_count),
                          int(self.aligner.rejected_count), pairs)
        placed = {k: a for k, a in alignments.items() if a.accepted and k in maps}
        if placed and self.reference in placed:
            # the fused grid may hold every robot's map, but no more (a wrong far transform
            # must not allocate a huge canvas)
            limit = int(self.p["max_cells"]) * max(1, len(placed))
            w = self.weights or None
            mode = self.p["fusion_mode"]
            try:
                if self.global_map:
                    out.merged = fused_map(maps, placed, None, w, self.global_frame, mode, limit)
                for rid in placed:
                    out.per_robot[rid] = fused_map(maps, placed, rid, w, f"{rid}/map", mode,
                                                   limit)
            except FusionError as e:
                out.merged, out.per_robot = None, {}
                out.errors.append(str(e))
        out.seconds = time.perf_counter() - t0
        return out
