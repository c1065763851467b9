"""`./sar bench slam` prints figures and a last JSON line with the required fields."""

import argparse
import json

from sar_slam import bench


def test_bench_reports_median_p95_and_memory(capsys):
    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    assert bench.main(p.parse_args(["--particles", "2", "4", "--duration", "15"])) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    out = json.loads(last)
    assert out["beams"] == 360 and set(out["particles"]) == {"2", "4"}
    for r in out["particles"].values():
        assert r["updates"] >= 5
        assert 0 < r["update_ms_median"] <= r["update_ms_p95"]
        assert r["map_tiles_mb"] > 0 and r["peak_traced_mb"] > 0
        assert r["update_cpu_ms_median"] > 0
