"""The terminal view of a running mission, fed by /mission/status and rK/explore/status."""

from __future__ import annotations

import math
import shutil
import sys
import time
from typing import TextIO


def progress_bar(fraction: float, width: int = 30) -> str:
    fraction = min(max(fraction, 0.0), 1.0)
    full = int(round(fraction * width))
    return "[" + "#" * full + "-" * (width - full) + "]"


class LiveView:
    """Redraws a block of lines on a terminal, or prints a line every `period` s otherwise."""

    def __init__(self, out: TextIO | None = None, period: float = 1.0):
        self.out = out if out is not None else sys.stdout
        self.tty = hasattr(self.out, "isatty") and self.out.isatty()
        self.period = period if self.tty else max(period, 5.0)
        self._last = 0.0
        self._lines = 0
        self.t0 = time.monotonic()

    def render(self, mission, robots: dict, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last < self.period:
            return
        self._last = now
        wall = now - self.t0
        elapsed = mission.elapsed if mission is not None else 0.0
        limit = mission.time_limit if mission is not None and mission.time_limit > 0 else math.nan
        rtf = elapsed / wall if wall > 0 else 0.0
        head = (f"sim {elapsed:7.1f} s  wall {wall:6.1f} s  RTF {rtf:5.1f}x  "
                f"{progress_bar(elapsed / limit if limit == limit else 0.0)}")
        lines = [head]
        if mission is not None:
            lines.append(
                f"state {mission.state:8s} coverage {mission.coverage * 100:5.1f} %  "
                f"redundant {mission.redundant_coverage * 100:5.1f} %  merges "
                f"{mission.merges_accepted} ok / {mission.merges_rejected} rejected  "
                f"victims {','.join(mission.victims_found) or '-'}")
        for rid in sorted(robots):
            st = robots[rid]
            pf = "  -  " if st is None or not math.isfinite(st.p_find) else f"{st.p_find:5.2f}"
            state = st.state if st is not None else "waiting"
            dist = st.distance_travelled if st is not None else 0.0
            merged = " merged-map" if st is not None and st.using_global_map else ""
            lines.append(f"  {rid}: {state:14s} P_find {pf}  path {dist:6.1f} m{merged}")
        if self.tty:
            cols = shutil.get_terminal_size((100, 20)).columns
            if self._lines:
                self.out.write(f"\x1b[{self._lines}F")
            for line in lines:
                self.out.write("\x1b[2K" + line[:cols] + "\n")
            self._lines = len(lines)
        else:
            self.out.write(" | ".join(lines) + "\n")
        self.out.flush()


def summary_table(report: dict) -> str:
    """The end-of-mission table printed by `./sar run`."""
    rows = [("robot", "path (m)", "ATE (m)", "collisions", "linked (s)", "state")]
    for rid, r in sorted(report.get("robots", {}).items()):
        ate = r.get("ate_rmse_m")
        rows.append((rid, f"{r.get('path_length_m', 0.0):.1f}",
                     "-" if ate is None else f"{ate:.3f}", str(r.get("collisions", 0)),
                     f"{r.get('linked_time_s', 0.0):.0f}", r.get("explorer_state", "")))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) for row in rows]
    t = report.get("time_to_victim_s")
    lines += [
        "",
        f"result: {report.get('state')}"
        + (f" - victim reached by {report.get('reached_by')} at {t:.1f} s" if t else ""),
        f"total path {report.get('total_path_length_m', 0.0):.1f} m, coverage "
        f"{100 * (report.get('coverage') or 0):.1f} % (redundant "
        f"{100 * (report.get('redundant_coverage') or 0):.1f} %), merges "
        f"{report.get('merges_accepted', 0)} accepted / {report.get('merges_rejected', 0)} "
        f"rejected, real-time factor {report.get('real_time_factor', 0.0):.1f}x, wall "
        f"{report.get('wall_time_s', 0.0):.0f} s",
    ]
    for rid, e in sorted(report.get("merge_errors", {}).items()):
        lines.append(f"merge {rid}: {e['translation_error_m']:.3f} m, "
                     f"{e['rotation_error_deg']:.2f} deg ({e['method']})")
    if report.get("late_local_inputs"):
        lines.append(f"lockstep: {report['late_local_inputs']} own map(s) / victim(s) reached an "
                     "explorer after the pose due to use them: this run may not repeat "
                     "(see nodes.log)")
    return "\n".join(lines)
