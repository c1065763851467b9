"""Medians of an ab_core.sh output: CPU-time real-time factor, process CPU per sim s, and
each component and breakdown part in ms CPU per sim s, before and after.
usage: python summ_core.py ab_core.txt"""
import json
import statistics
import sys

runs: dict[str, list[dict]] = {"before": [], "after": []}
current = None
for line in open(sys.argv[1]):
    if line.startswith("== "):
        current = line.split()[1]
    elif line.startswith("{") and current:
        runs[current].append(json.loads(line)["robots"]["3"])


def median(rows, value) -> float:
    return statistics.median(value(r) for r in rows)


def part(key: str):
    def value(r: dict) -> float:
        table = r["components_cpu_s"] if key in r["components_cpu_s"] else r["breakdown_cpu_s"]
        return table[key] / r["sim_seconds"] * 1e3
    return value


print("runs:", {k: len(v) for k, v in runs.items()})
print("loads at start:", {k: [r["load_average_start"] for r in v] for k, v in runs.items()})
print("path_length_total:",
      {k: sorted({r["path_length_total"] for r in v}) for k, v in runs.items()})
for k, v in runs.items():
    rtf = [r["cpu_real_time_factor"] for r in v]
    cpu = median(v, lambda r: r["cpu_seconds"] / r["sim_seconds"])
    print(f"CPU-time RTF {k}: {rtf} median {statistics.median(rtf)}; "
          f"process CPU s per sim s {cpu:.4f}")
print(f"{'part (ms CPU per sim s)':46s} {'before':>8s} {'after':>8s} {'after/before':>12s}")
keys = list(runs["after"][0]["components_cpu_s"]) + list(runs["after"][0]["breakdown_cpu_s"])
for key in keys:
    b, a = median(runs["before"], part(key)), median(runs["after"], part(key))
    print(f"{key:46s} {b:8.2f} {a:8.2f} {a / b if b else float('nan'):12.2f}")
