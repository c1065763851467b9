import sys, glob, os, statistics as st, ast
d = sys.argv[1]
steps = {}; acks = {}; cmds = {}
for line in open(f"{d}/sim.txt"):
    p = line.split()
    if p[0] == "step":
        k = int(p[1]); steps[k] = tuple(map(float, p[2:6]))
    elif p[0] == "ack":
        acks.setdefault(int(p[1]), {})[p[2]] = float(p[3])
    elif p[0] == "cmd":
        cmds.setdefault(int(p[1]), {})[p[2]] = float(p[3])
slam = {}; expl = {}
for f in glob.glob(f"{d}/r*_slam.txt"):
    rid = os.path.basename(f).split("_")[0]
    for line in open(f):
        p = line.split()
        slam[(rid, int(p[1]))] = tuple(map(float, p[2:6]))
for f in glob.glob(f"{d}/r*_explore.txt"):
    rid = os.path.basename(f).split("_")[0]
    for line in open(f):
        if not line.startswith("pose"): continue
        i = line.index("]")
        ks = ast.literal_eval(line[5:i+1]); rest = list(map(float, line[i+1:].split()))
        for k in ks:
            expl[(rid, k)] = tuple(rest)
rids = sorted({r for r, _ in slam})
ks = sorted(k for k in steps if k + 1 in steps and k > 5)
rows = []
for k in ks:
    t0, t1, t2, cpu = steps[k]
    nxt = steps[k + 1][0]
    a = acks.get(k, {})
    last_ack = max(a.values()) if a else t2
    last_name = max(a, key=a.get) if a else "-"
    r = dict(total=nxt - t0, core=t1 - t0, publish=t2 - t1, simcpu=cpu, wait=nxt - t2,
             ack_to_next=nxt - last_ack, last=last_name)
    chains = []
    for rid in rids:
        s = slam.get((rid, k)); e = expl.get((rid, k))
        if not s or not e: continue
        chains.append(dict(rid=rid, slam_in=s[0] - t1, slam_proc=s[1] - s[0], slam_pub=s[2] - s[1],
                           exp_in=e[0] - s[1], exp_proc=e[1] - e[0], exp_pub=e[2] - e[1],
                           ack_in=a.get(f"/{rid}/explore", float('nan')) - e[2], end=e[2] - t2))
    r["chains"] = chains
    rows.append(r)
def med(xs): return st.median(xs) * 1e3
def mean(xs): return st.mean(xs) * 1e3
print(f"steps {len(rows)}")
for key in ("total", "core", "publish", "simcpu", "wait", "ack_to_next"):
    xs = [r[key] for r in rows]
    print(f"{key:12s} mean {mean(xs):7.2f} ms  median {med(xs):7.2f}")
from collections import Counter
print("last ack:", Counter(r["last"] for r in rows).most_common())
for key in ("slam_in", "slam_proc", "slam_pub", "exp_in", "exp_proc", "exp_pub", "ack_in", "end"):
    xs = [c[key] for r in rows for c in r["chains"]]
    print(f"{key:12s} mean {mean(xs):7.2f} ms  median {med(xs):7.2f}  p90 {sorted(xs)[int(.9*len(xs))]*1e3:7.2f}")
# critical chain: last robot end
xs = [max(c["end"] for c in r["chains"]) for r in rows if r["chains"]]
print(f"max robot end after sim publish: mean {mean(xs):.2f} median {med(xs):.2f}")
