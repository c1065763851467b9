"""Particle trajectories as a parent-pointer tree, and the per-scan corrected trajectory.

Each filter update adds one node per particle (its pose at that update, a pointer to the node
of its parent at the previous update). Resampling only copies node indices, so keeping every
particle's whole history costs N nodes per update instead of N copies of a path. At the end the
best particle's chain is walked back once.

Scans between updates carry no particle poses of their own; their corrected pose is the pose of
the last update before them composed with the odometry travelled since (odometry
interpolation), so every input scan gets a pose in the final corrected estimate.
"""

from __future__ import annotations

import numpy as np

from sar_common.motion import compose, inverse


class TrajectoryTree:
    """Append-only pose tree (node 0 is the common start)."""

    def __init__(self, start_pose: np.ndarray, capacity: int = 1024) -> None:
        self._poses = np.zeros((capacity, 3))
        self._parent = np.full(capacity, -1, dtype=np.int64)
        self._update = np.zeros(capacity, dtype=np.int64)
        self._poses[0] = start_pose
        self._n = 1

    def __len__(self) -> int:
        return self._n

    def _grow(self, extra: int) -> None:
        need = self._n + extra
        if need <= self._poses.shape[0]:
            return
        cap = max(need, 2 * self._poses.shape[0])
        self._poses = np.resize(self._poses, (cap, 3))
        self._parent = np.resize(self._parent, cap)
        self._update = np.resize(self._update, cap)

    def add(self, parents: np.ndarray, poses: np.ndarray, update_index: int) -> np.ndarray:
        """Append one node per particle; returns their node indices."""
        parents = np.asarray(parents, dtype=np.int64)
        k = parents.size
        self._grow(k)
        idx = np.arange(self._n, self._n + k)
        self._poses[idx] = poses
        self._parent[idx] = parents
        self._update[idx] = update_index
        self._n += k
        return idx

    def path(self, node: int) -> tuple[np.ndarray, np.ndarray]:
        """(update indices, poses) from the root to `node`, in time order."""
        chain = []
        while node >= 0:
            chain.append(node)
            node = int(self._parent[node])
        chain.reverse()
        chain = np.asarray(chain, dtype=np.int64)
        return self._update[chain], self._poses[chain].copy()


def interpolate_scan_poses(update_poses: np.ndarray, update_odom: np.ndarray,
                           scan_update: np.ndarray, scan_odom: np.ndarray) -> np.ndarray:
    """Corrected pose of every scan from the corrected poses at updates and odometry.

    Args:
        update_poses: (U, 3) corrected poses at updates 0..U-1 (map frame).
        update_odom: (U, 3) odometry poses at those updates.
        scan_update: (S,) index of the last update at or before each scan.
        scan_odom: (S, 3) odometry pose at each scan.

    Returns:
        (S, 3) map-frame poses: pose_u (+) (odom_u^-1 (+) odom_scan).
    """
    out = np.empty((scan_odom.shape[0], 3))
    for i in range(scan_odom.shape[0]):
        u = int(scan_update[i])
        rel = compose(inverse(update_odom[u]), scan_odom[i])
        out[i] = compose(update_poses[u], rel)
    return out
