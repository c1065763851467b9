"""analyze.py DIR: per-step lockstep times from the sitecustomize trace (ms)."""
import glob
import os
import statistics as st
import sys

d = sys.argv[1]
start, acks = {}, {}
for line in open(f"{d}/sim.txt"):
    p = line.split()
    if p[0] == "step":
        start[int(p[1])] = float(p[2])
    elif p[0] == "ack":
        acks.setdefault(int(p[1]), {})[p[2]] = float(p[3])
slam = {}
for f in glob.glob(f"{d}/r*_slam.txt"):
    rid = os.path.basename(f).split("_")[0]
    rows = [line.split() for line in open(f)]
    poses = [tuple(map(float, line.split()[1:])) for line in open(f"{d}/{rid}_explore.txt")]
    for row, pose in zip(rows, poses, strict=False):   # a last line may be cut at the end
        k = int(row[1])
        t_in, t_ack, t_end, upd = float(row[2]), float(row[3]), float(row[4]), int(row[5])
        slam[(rid, k)] = dict(upd=upd, proc_to_ack=t_ack - t_in, proc=t_end - t_in,
                              in_after_step=t_in - start.get(k, t_in),
                              exp_wait=pose[0] - t_ack, exp_proc=pose[1] - pose[0],
                              exp_to_ack=pose[2] - pose[0], exp_after_ack=pose[1] - pose[2],
                              chain_end=pose[1] - start.get(k, t_in))
ks = sorted(k for k in start if k + 1 in start and k > 5)
rids = sorted({r for r, _ in slam})
period = {k: start[k + 1] - start[k] for k in ks}
upd_steps = [k for k in ks if any(slam.get((r, k), {}).get("upd") for r in rids)]
other = [k for k in ks if k not in set(upd_steps)]


def ms(xs):
    xs = list(xs)
    if not xs:
        return "-"
    return (f"n {len(xs):4d} mean {st.mean(xs) * 1e3:6.2f} median {st.median(xs) * 1e3:6.2f} "
            f"p90 {sorted(xs)[int(0.9 * len(xs))] * 1e3:6.2f}")


print(f"steps {len(ks)}, wall {start[ks[-1]+1] - start[ks[0]]:.2f} s, "
      f"sim-s per wall-s {len(ks) * 0.1 / (start[ks[-1]+1] - start[ks[0]]):.3f}")
print("step period, all        ", ms(period[k] for k in ks))
print("step period, SLAM update", ms(period[k] for k in upd_steps))
print("step period, no update  ", ms(period[k] for k in other))
u = [v for v in slam.values() if v["upd"]]
print("SLAM update: scan in -> ack ", ms(v["proc_to_ack"] for v in u))
print("SLAM update: scan in -> done", ms(v["proc"] for v in u))
print("explorer after an update: ack -> pose in", ms(v["exp_wait"] for v in u))
print("explorer after an update: its step      ", ms(v["exp_proc"] for v in u))
print("update chain end after step start       ", ms(v["chain_end"] for v in u))
n = [v for v in slam.values() if not v["upd"]]
print("no update: SLAM scan in -> ack", ms(v["proc_to_ack"] for v in n))
print("no update: explorer step      ", ms(v["exp_proc"] for v in n))
last = []
for k in ks:
    a = acks.get(k, {})
    if a:
        last.append(start[k + 1] - max(a.values()))
print("last ack -> next step start", ms(last))
a = list(slam.values())
print("explorer: pose in -> ack   ", ms(v["exp_to_ack"] for v in a))
print("explorer: ack -> done      ", ms(v["exp_after_ack"] for v in a))
