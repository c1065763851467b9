"""Draw a `trace.py` trace on its world: ground-truth paths (r1 blue, r2 red, r3 green),
every goal held (crosses), starts (discs), victim (star). OpenCV only.

    ./sar exec -- python docs/results/bench_team/team_search/draw.py TRACE.json OUT.png
"""

import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np
from world import FIXED, same_world

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from trace_files import load_trace

from sar_sim.scenario import load_scenario

d = load_trace(sys.argv[1])
fixed = FIXED
with tempfile.TemporaryDirectory() as tmp:
    path = same_world(Path(tmp))
    world = load_scenario(path).world
    occ, meta = world.occupancy(), world.meta
S = 3
h, w = occ.shape
img = np.where(occ > 50, 128, 255).astype(np.uint8)[::-1]   # row 0 = top = largest y
can = cv2.cvtColor(cv2.resize(img, (w * S, h * S), interpolation=cv2.INTER_NEAREST),
                   cv2.COLOR_GRAY2BGR)


def px(x, y):
    return int(x / meta.resolution * S), int((h - y / meta.resolution) * S)


cols = {"r1": (255, 0, 0), "r2": (0, 0, 255), "r3": (0, 160, 0)}
for rec in d["trace"]:
    for r, c in cols.items():
        if r in rec and rec[r]["goal"] is not None:
            cv2.drawMarker(can, px(*rec[r]["goal"]), c, cv2.MARKER_CROSS, 8, 1)
for r, p in d["paths"].items():
    if len(p) > 1:
        cv2.polylines(can, [np.array([px(x, y) for x, y in p], np.int32)], False, cols[r], 2)
cv2.drawMarker(can, px(*d["victim"]), (0, 0, 0), cv2.MARKER_STAR, 25, 3)
for r, s in d["starts"].items():
    cv2.circle(can, px(s[0], s[1]), 8, cols[r], -1)
res = d["result"]
cv2.putText(can, f"{d['strategy']} seed {d['seed']} {d['explore'] or 'defaults'}: "
            f"{res['time_to_victim']} s, redundant {res['redundant_coverage']:.2f}", (10, 25),
            cv2.FONT_HERSHEY_SIMPLEX, 0.7, (0, 0, 0), 2)
cv2.imwrite(sys.argv[2], cv2.resize(can, (750, 750)))
