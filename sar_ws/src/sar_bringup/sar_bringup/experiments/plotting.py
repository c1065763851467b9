"""Figures drawn with OpenCV (the project carries no plotting library): grouped bar charts
and line charts with mean +- standard deviation bars, in the style of the dissertation's
chapter 5 figures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

SERIES_BGR = [(180, 119, 31), (14, 127, 255), (44, 160, 44), (40, 39, 214), (189, 103, 148),
              (75, 86, 140)]
W, H = 900, 560
LEFT, RIGHT, TOP, BOTTOM = 90, 30, 60, 90


def _nice_ticks(lo: float, hi: float, n: int = 5) -> np.ndarray:
    if not math.isfinite(lo) or not math.isfinite(hi) or hi <= lo:
        return np.array([0.0, 1.0])
    raw = (hi - lo) / n
    mag = 10 ** math.floor(math.log10(raw))
    step = min((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw), default=raw)
    return np.arange(math.floor(lo / step) * step, hi + step * 0.5, step)


def _canvas(title: str, xlabel: str, ylabel: str, y_hi: float, y_lo: float = 0.0):
    import cv2

    img = np.full((H, W, 3), 255, np.uint8)
    ticks = _nice_ticks(y_lo, y_hi)
    top_val = float(ticks[-1]) if len(ticks) else y_hi
    y_lo = float(ticks[0]) if len(ticks) else y_lo

    def ypx(v: float) -> int:
        return int(H - BOTTOM - (v - y_lo) / max(top_val - y_lo, 1e-12) * (H - TOP - BOTTOM))

    for t in ticks:
        y = ypx(float(t))
        cv2.line(img, (LEFT, y), (W - RIGHT, y), (225, 225, 225), 1)
        cv2.putText(img, f"{t:g}", (8, y + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)
    cv2.line(img, (LEFT, TOP), (LEFT, H - BOTTOM), (0, 0, 0), 1)
    cv2.line(img, (LEFT, H - BOTTOM), (W - RIGHT, H - BOTTOM), (0, 0, 0), 1)
    cv2.putText(img, title, (LEFT, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.65, (0, 0, 0), 1)
    cv2.putText(img, xlabel, (W // 2 - 6 * len(xlabel) // 2, H - 20), cv2.FONT_HERSHEY_SIMPLEX,
                0.5, (0, 0, 0), 1)
    cv2.putText(img, ylabel, (8, TOP - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
    return img, ypx


def _legend(img, names: list[str]) -> None:
    import cv2

    x = W - RIGHT - 230
    for i, name in enumerate(names):
        y = TOP + 10 + 20 * i
        cv2.rectangle(img, (x, y - 10), (x + 14, y + 2), SERIES_BGR[i % len(SERIES_BGR)], -1)
        cv2.putText(img, name, (x + 20, y), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)


def bar_chart(path: str | Path, groups: list[str], series: dict[str, tuple], title: str,
              xlabel: str, ylabel: str) -> Path:
    """Grouped bars: `series` maps a name to (means, stds), one value per group."""
    import cv2

    highs = [m + (s if np.isfinite(s) else 0) for ms, ss in series.values()
             for m, s in zip(ms, ss, strict=True) if np.isfinite(m)]
    img, ypx = _canvas(title, xlabel, ylabel, max(highs, default=1.0) * 1.1 or 1.0)
    n_s = max(len(series), 1)
    slot = (W - LEFT - RIGHT) / max(len(groups), 1)
    bar = slot * 0.7 / n_s
    for gi, g in enumerate(groups):
        x0 = LEFT + gi * slot + slot * 0.15
        cv2.putText(img, g, (int(LEFT + gi * slot + slot / 2 - 4 * len(g)), H - BOTTOM + 22),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
        for si, (_name, (means, stds)) in enumerate(series.items()):
            m, s = float(means[gi]), float(stds[gi])
            if not np.isfinite(m):
                continue
            xa, xb = int(x0 + si * bar), int(x0 + (si + 1) * bar - 2)
            cv2.rectangle(img, (xa, ypx(m)), (xb, ypx(0.0)), SERIES_BGR[si % len(SERIES_BGR)], -1)
            if np.isfinite(s) and s > 0:
                xc = (xa + xb) // 2
                cv2.line(img, (xc, ypx(m - s)), (xc, ypx(m + s)), (0, 0, 0), 1)
                for v in (m - s, m + s):
                    cv2.line(img, (xc - 5, ypx(v)), (xc + 5, ypx(v)), (0, 0, 0), 1)
    _legend(img, list(series))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img)
    return path


def line_chart(path: str | Path, x: list[float], series: dict[str, tuple], title: str,
               xlabel: str, ylabel: str) -> Path:
    """Lines with std bars: `series` maps a name to (means, stds) over `x`."""
    import cv2

    highs = [m + (s if np.isfinite(s) else 0) for ms, ss in series.values()
             for m, s in zip(ms, ss, strict=True) if np.isfinite(m)]
    img, ypx = _canvas(title, xlabel, ylabel, max(highs, default=1.0) * 1.1 or 1.0)
    x = [float(v) for v in x]
    lo, hi = min(x), max(x)

    def xpx(v: float) -> int:
        return int(LEFT + 30 + (v - lo) / max(hi - lo, 1e-12) * (W - LEFT - RIGHT - 60))

    for v in x:
        cv2.putText(img, f"{v:g}", (xpx(v) - 10, H - BOTTOM + 22), cv2.FONT_HERSHEY_SIMPLEX,
                    0.5, (0, 0, 0), 1)
    for si, (_name, (means, stds)) in enumerate(series.items()):
        colour = SERIES_BGR[si % len(SERIES_BGR)]
        pts = [(xpx(v), ypx(float(m))) for v, m in zip(x, means, strict=True) if np.isfinite(m)]
        if len(pts) > 1:
            cv2.polylines(img, [np.array(pts, np.int32)], False, colour, 2)
        for v, m, s in zip(x, means, stds, strict=True):
            if not np.isfinite(m):
                continue
            cv2.circle(img, (xpx(v), ypx(float(m))), 4, colour, -1)
            if np.isfinite(s) and s > 0:
                cv2.line(img, (xpx(v), ypx(m - s)), (xpx(v), ypx(m + s)), colour, 1)
    _legend(img, list(series))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img)
    return path
