import json, sys
a = json.load(open(sys.argv[1])); b = json.load(open(sys.argv[2]))
WALL = {"wall_time_s", "real_time_factor", "wall_s", "started", "finished", "ros_domain_id", "out_dir"}
def flat(d, p=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from flat(v, f"{p}.{k}" if p else k)
    else:
        yield p, d
fa, fb = dict(flat(a)), dict(flat(b))
diff = [(k, fa.get(k), fb.get(k)) for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)]
print(f"{len(fa)} fields; differing: {len(diff)}")
for k, x, y in diff:
    print(f"  {k}: {x!r} vs {y!r}")
