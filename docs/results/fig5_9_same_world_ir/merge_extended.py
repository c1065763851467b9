"""Merge an experiment's rows with the longer-limit reruns of `extend_limit.py`: a row that
finished keeps its result (a rerun of it must be identical: checked), a timed-out row takes its
rerun's; every config gets the new limit and the explore pin the rows ran with
(mate_wake_radius 0, the default then). The old rows are kept as runs_<LIMIT_BEFORE>s_<COMMIT>.

    ./sar exec -- python merge_extended.py EXPERIMENT_DIR OUT.jsonl LIMIT KEEP_NAME
"""

import json
import shutil
import sys
from pathlib import Path


def key(cfg: dict, seed: int) -> tuple[str, int]:
    return json.dumps({k: v for k, v in cfg.items() if k != "time_limit"}, sort_keys=True), seed


def main() -> None:
    folder, ext_path = Path(sys.argv[1]), sys.argv[2]
    limit, keep = float(sys.argv[3]), sys.argv[4]
    rows = [json.loads(line) for line in open(folder / "runs.jsonl")]
    reruns = {}
    for line in open(ext_path):
        d = json.loads(line)
        reruns[key(d["config_before"], d["seed"])] = d["result"]
    out, checked = [], 0
    for r in rows:
        k = key(r["config"], r["seed"])
        cfg = json.loads(json.dumps(r["config"]))
        cfg["time_limit"] = limit
        cfg.setdefault("overrides", {}).setdefault("explore", {}).setdefault(
            "mate_wake_radius", 0.0)
        res = r["result"]
        if res["success"]:
            if k in reruns:
                e = reruns[k]
                same = all(e[f] == res[f] for f in ("success", "time_to_victim",
                                                    "path_length_total", "steps"))
                if not same:
                    sys.exit(f"rerun of finished row {k} differs: not merged")
                checked += 1
        else:
            res = reruns[k]
        out.append({"config": cfg, "seed": r["seed"], "result": res})
    shutil.copy(folder / "runs.jsonl", folder / keep)
    with open(folder / "runs.jsonl", "w") as f:
        f.writelines(json.dumps(r) + "\n" for r in out)
    print(f"{len(out)} rows, {sum(r['result']['success'] for r in out)} reached, "
          f"{checked} identity checks passed")


if __name__ == "__main__":
    main()
