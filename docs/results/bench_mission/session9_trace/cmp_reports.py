"""Print the fields in which two report.json files differ: cmp_reports.py A.json B.json"""

import json
import sys


def flat(d, prefix=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from flat(v, f"{prefix}.{k}" if prefix else k)
    else:
        yield prefix, d


a, b = (dict(flat(json.load(open(p)))) for p in sys.argv[1:3])
diff = [(k, a.get(k), b.get(k)) for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
print(f"{len(a)} fields; differing: {len(diff)}")
for k, x, y in diff:
    print(f"  {k}: {x!r} vs {y!r}")
