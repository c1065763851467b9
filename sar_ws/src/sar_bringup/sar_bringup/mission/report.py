"""The mission report: report.json figures and a report.png in the style of dissertation
fig. 5.6 (true world, each robot's path, areas seen by one robot or several, merged map)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sar_common.grid import GridMeta

ROBOT_COLOURS_BGR = [(40, 40, 220), (200, 120, 0), (0, 160, 0), (160, 0, 160), (0, 140, 200),
                     (120, 120, 0), (80, 0, 200), (0, 100, 100)]


def _grid_image(occ: np.ndarray) -> np.ndarray:
    """Occupancy -> BGR image with row 0 at the top (image convention)."""
    occ = np.asarray(occ)
    img = np.full(occ.shape + (3,), 180, dtype=np.uint8)          # unknown grey
    img[(occ >= 0) & (occ < 50)] = (255, 255, 255)
    img[occ >= 50] = (0, 0, 0)
    return np.flipud(img).copy()


def render_report(path: str | Path, world_occ: np.ndarray, world_meta: GridMeta,
                  seen_count: np.ndarray | None, trajectories: dict[str, np.ndarray],
                  victims: list[tuple[float, float]], merged: np.ndarray | None = None,
                  scale: int = 3) -> Path:
    """Draw the report PNG and return its path."""
    import cv2

    img = _grid_image(world_occ)
    if seen_count is not None:
        overlay = np.flipud(np.asarray(seen_count))
        free = np.flipud(np.asarray(world_occ) == 0)
        img[(overlay == 1) & free] = (200, 235, 200)              # seen by one robot
        img[(overlay > 1) & free] = (150, 190, 250)               # seen by several
    h = img.shape[0]
    img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)

    def to_px(x: float, y: float) -> tuple[int, int]:
        col = (x - world_meta.origin_x) / world_meta.resolution
        row = h - (y - world_meta.origin_y) / world_meta.resolution
        return int(col * scale), int(row * scale)

    for i, (rid, traj) in enumerate(sorted(trajectories.items())):
        colour = ROBOT_COLOURS_BGR[i % len(ROBOT_COLOURS_BGR)]
        pts = np.array([to_px(x, y) for x, y in np.asarray(traj)[:, :2]], dtype=np.int32)
        if len(pts) > 1:
            cv2.polylines(img, [pts], False, colour, 2)
        if len(pts):
            cv2.circle(img, tuple(pts[0]), 5, colour, -1)
            cv2.putText(img, rid, tuple(pts[0] + 6), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1)
    for vx, vy in victims:
        cv2.drawMarker(img, to_px(vx, vy), (0, 0, 255), cv2.MARKER_STAR, 16, 2)
    panels = [img]
    if merged is not None and np.asarray(merged).size:
        m = _grid_image(merged)
        fy = img.shape[0] / m.shape[0]
        m = cv2.resize(m, None, fx=fy, fy=fy, interpolation=cv2.INTER_NEAREST)
        panels.append(np.full((img.shape[0], 10, 3), 255, np.uint8))
        panels.append(m)
    out = np.hstack(panels)
    legend = np.full((24, out.shape[1], 3), 255, np.uint8)
    cv2.putText(legend, "green: seen by one robot   orange: seen by several   star: victim"
                + ("   right: merged map (global frame)" if len(panels) > 1 else ""),
                (4, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)
    out = np.vstack([out, legend])
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), out)
    return path


def write_report_json(path: str | Path, report: dict) -> Path:
    """Write report.json (NaN becomes null so every JSON reader accepts it)."""

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x) for x in v]
        if isinstance(v, float | np.floating):
            return None if not np.isfinite(v) else float(v)
        if isinstance(v, np.integer):
            return int(v)
        return v

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(clean(report), indent=2))
    return path
