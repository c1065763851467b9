import json, sys, multiprocessing as mp
def trial(item):
    from sar_bringup.experiments.bench_team import run_team_trial
    r = item
    res = run_team_trial(r["config"], r["seed"])
    return r, res
if __name__ == "__main__":
    rows = [json.loads(l) for l in open(sys.argv[1])]
    with mp.get_context("spawn").Pool(2) as pool, open(sys.argv[2], "w") as out:
        for r, res in pool.imap_unordered(trial, rows):
            c = r["config"]
            line = {"file": r["file"], "config": c, "seed": r["seed"], "old": {k: r["result"].get(k) for k in ("time_to_victim", "to_victim_time", "redundant_coverage", "state")},
                    "new": {k: res.get(k) for k in ("time_to_victim", "to_victim_time", "redundant_coverage", "state")}}
            out.write(json.dumps(line, default=float) + "\n"); out.flush()
            print(c["family"], r["seed"], c["robots"], c["strategy"], c.get("coordination"), c.get("explore"), "old", line["old"]["time_to_victim"], round(line["old"]["to_victim_time"],1), "new", line["new"]["time_to_victim"], round(line["new"]["to_victim_time"] or 0,1), flush=True)
