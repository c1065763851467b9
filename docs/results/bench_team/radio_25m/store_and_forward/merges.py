"""Three-robot missions of two bench files paired by (family, strategy, coordination, seed):
how many kept their time, and the ground station's accepted / rejected merges per mission.

    ./sar exec -- python docs/results/bench_team/radio_25m/store_and_forward/merges.py \
        OFF.jsonl ON.jsonl
"""

import json
import statistics as st
import sys


def load(path: str) -> dict:
    out = {}
    for line in open(path):
        row = json.loads(line)
        c = row["config"]
        if c["robots"] == 3:
            out[(c["family"], c["strategy"], c.get("coordination"), row["seed"])] = row["result"]
    return out


def main(off_path: str, on_path: str) -> None:
    off, on = load(off_path), load(on_path)
    keys = sorted(set(off) & set(on))
    for strategy in sorted({k[1] for k in keys}):
        ks = [k for k in keys if k[1] == strategy]
        same = sum(off[k]["time_to_victim"] == on[k]["time_to_victim"] for k in ks)
        figures = {arm: {kind: [res[k][f"merges_{kind}"] for k in ks]
                         for kind in ("accepted", "rejected")}
                   for arm, res in (("off", off), ("on", on))}
        print(f"{strategy}: {len(ks)} pairs, same time {same}; merges accepted per mission "
              f"off / on {st.mean(figures['off']['accepted']):.2f} / "
              f"{st.mean(figures['on']['accepted']):.2f}, rejected "
              f"{st.mean(figures['off']['rejected']):.2f} / "
              f"{st.mean(figures['on']['rejected']):.2f}; missions with an accepted merge "
              f"{sum(m > 0 for m in figures['off']['accepted'])} / "
              f"{sum(m > 0 for m in figures['on']['accepted'])}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
