"""Per-step lockstep timings from the files lockstep_trace.patch makes the nodes write into
SAR_TRACE_DIR: analyze_trace.py DIR (sim.txt, rK_slam.txt, rK_explore.txt; times in ms)."""

import ast
import glob
import os
import statistics as st
import sys
from collections import Counter

d = sys.argv[1]
steps, acks = {}, {}
for line in open(f"{d}/sim.txt"):
    p = line.split()
    if p[0] == "step":                     # step k, t0 (core starts), t1 (core done), t2, cpu
        steps[int(p[1])] = tuple(map(float, p[2:6]))
    elif p[0] == "ack":
        acks.setdefault(int(p[1]), {})[p[2]] = float(p[3])
slam, expl = {}, {}
for f in glob.glob(f"{d}/r*_slam.txt"):
    rid = os.path.basename(f).split("_")[0]
    for line in open(f):
        p = line.split()
        slam[(rid, int(p[1]))] = tuple(map(float, p[2:6]))
for f in glob.glob(f"{d}/r*_explore.txt"):
    rid = os.path.basename(f).split("_")[0]
    for line in open(f):
        if not line.startswith("pose"):
            continue
        i = line.index("]")
        rest = tuple(map(float, line[i + 1:].split()))
        for k in ast.literal_eval(line[5:i + 1]):
            expl[(rid, k)] = rest
rids = sorted({r for r, _ in slam})
rows = []
for k in sorted(k for k in steps if k + 1 in steps and k > 5):
    t0, t1, t2, cpu = steps[k]
    nxt = steps[k + 1][0]
    a = acks.get(k, {})
    last = max(a, key=a.get) if a else "-"
    row = dict(total=nxt - t0, core=t1 - t0, publish=t2 - t1, simcpu=cpu, wait=nxt - t2,
               ack_to_next=nxt - (a[last] if a else t2), last=last, chains=[])
    for rid in rids:
        s, e = slam.get((rid, k)), expl.get((rid, k))
        if s and e:
            row["chains"].append(dict(
                slam_in=s[0] - t1, slam_proc=s[1] - s[0], slam_pub=s[2] - s[1],
                exp_in=e[0] - s[1], exp_proc=e[1] - e[0], exp_pub=e[2] - e[1],
                ack_in=a.get(f"/{rid}/explore", float("nan")) - e[2], end=e[2] - t2))
    rows.append(row)


def ms(xs, p90=False):
    text = f"mean {st.mean(xs) * 1e3:7.2f} ms  median {st.median(xs) * 1e3:7.2f}"
    return text + (f"  p90 {sorted(xs)[int(0.9 * len(xs))] * 1e3:7.2f}" if p90 else "")


print(f"steps {len(rows)}")
for key in ("total", "core", "publish", "simcpu", "wait", "ack_to_next"):
    print(f"{key:12s} {ms([r[key] for r in rows])}")
print("last ack:", Counter(r["last"] for r in rows).most_common())
for key in ("slam_in", "slam_proc", "slam_pub", "exp_in", "exp_proc", "exp_pub", "ack_in", "end"):
    print(f"{key:12s} {ms([c[key] for r in rows for c in r['chains']], p90=True)}")
ends = [max(c["end"] for c in r["chains"]) for r in rows if r["chains"]]
print(f"max robot end after sim publish: {ms(ends)}")
