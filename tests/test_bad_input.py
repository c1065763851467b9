"""Every `sar` entry point against a table of bad inputs: missing, empty, binary, truncated,
wrong-type and out-of-range values, unwritable outputs, output = input.

Each case must exit 2 with exactly one line on stderr, no traceback, and leave every input
file byte-for-byte unchanged. The cases run in this process through the `sar` dispatcher
(most fail in argument checking, before ROS starts); stderr is captured at the file-descriptor
level, so a line a C library prints (OpenCV, rcl) counts too.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import pytest

from sar_bringup.cli import main as sar

UNWRITABLE = "/proc/sar-nope/out"   # /proc refuses new entries, even to root


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """Inputs of every kind, made once."""
    import cv2
    import yaml

    root = tmp_path_factory.mktemp("bad_inputs")
    f: dict[str, Path] = {}
    f["empty"] = root / "empty.yaml"
    f["empty"].write_bytes(b"")
    f["binary"] = root / "binary.yaml"
    f["binary"].write_bytes(bytes(np.random.default_rng(0).integers(0, 256, 4096, np.uint8)))
    f["text"] = root / "text.mcap"
    f["text"].write_text("hello, not a bag\n")
    # a real map (PGM + YAML) and the PGM passed where a YAML belongs
    img = np.full((40, 40), 254, np.uint8)
    img[0, :] = img[-1, :] = img[:, 0] = img[:, -1] = 0
    cv2.imwrite(str(root / "map.pgm"), img)
    f["map"] = root / "map.yaml"
    f["map"].write_text(yaml.safe_dump({"image": "map.pgm", "resolution": 0.1,
                                        "origin": [0.0, 0.0, 0.0], "negate": 0,
                                        "occupied_thresh": 0.65, "free_thresh": 0.25}))
    f["pgm"] = root / "map.pgm"
    # a PGM cut in the middle of its pixels, behind a valid YAML
    data = (root / "map.pgm").read_bytes()
    (root / "cut.pgm").write_bytes(data[: len(data) // 3])
    f["cut_map"] = root / "cut.yaml"
    f["cut_map"].write_text(f["map"].read_text().replace("map.pgm", "cut.pgm"))
    # a 1x1 map, and an all-free map without a boundary wall
    cv2.imwrite(str(root / "one.pgm"), np.full((1, 1), 254, np.uint8))
    f["one_cell"] = root / "one.yaml"
    f["one_cell"].write_text(f["map"].read_text().replace("map.pgm", "one.pgm"))
    cv2.imwrite(str(root / "open.pgm"), np.full((60, 60), 254, np.uint8))
    f["all_free"] = root / "open.yaml"
    f["all_free"].write_text(f["map"].read_text().replace("map.pgm", "open.pgm"))
    # a small valid bag and an existing output file
    from sar_common.bag import BagWriter

    f["bag"] = root / "good.mcap"
    with BagWriter(f["bag"]) as bag:
        bag.add_topic("/scan", "sensor_msgs/msg/LaserScan")
    f["existing"] = root / "existing.mcap"
    f["existing"].write_bytes(b"keep me")
    # a run folder with a finished run in it
    f["run"] = root / "old_run"
    f["run"].mkdir()
    (f["run"] / "report.json").write_text('{"state": "success"}\n')
    return f


def _digest(paths: list[Path]) -> dict[str, str]:
    out = {}
    for root in paths:
        for p in sorted([root, *root.rglob("*")] if root.is_dir() else [root]):
            if p.is_file():
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


# (id, argv with {name} placeholders for the fixture files)
CASES = [
    # run (all fail before ROS starts)
    ("run-robots-zero", "run --robots 0"),
    ("run-robots-text", "run --robots x"),
    ("run-density-range", "run --density 2"),
    ("run-time-nan", "run --time-limit nan"),
    ("run-size-negative", "run --size -5"),
    ("run-particles-zero", "run --particles 0"),
    ("run-scenario-missing", "run --scenario {missing}"),
    ("run-scenario-empty", "run --scenario {empty}"),
    ("run-scenario-binary", "run --scenario {binary}"),
    ("run-scenario-pgm", "run --scenario {pgm}"),
    ("run-param-type", "run --param slam:particles=abc"),
    ("run-param-unknown", "run --param slam:no_such_param=1"),
    ("run-param-node", "run --param nobody:x=1"),
    ("run-param-form", "run --param slam"),
    ("run-foxglove-port", "run --foxglove --foxglove-port 99999"),
    ("run-wall-limit", "run --wall-limit -1"),
    ("run-domain-id", "run --domain-id 500"),
    ("run-out-reused", "run --out {run}"),
    ("run-out-unwritable", f"run --out {UNWRITABLE}"),
    # world
    ("world-map-missing", "world -o {tmp}/w --from-map {missing}"),
    ("world-map-empty", "world -o {tmp}/w --from-map {empty}"),
    ("world-map-binary", "world -o {tmp}/w --from-map {binary}"),
    ("world-map-pgm", "world -o {tmp}/w --from-map {pgm}"),
    ("world-map-truncated", "world -o {tmp}/w --from-map {cut_map}"),
    ("world-map-one-cell", "world -o {tmp}/w --from-map {one_cell}"),
    ("world-robots-range", "world -o {tmp}/w --robots -1"),
    ("world-density-range", "world -o {tmp}/w --density 5"),
    ("world-seed-text", "world -o {tmp}/w --seed abc"),
    ("world-out-unwritable", f"world -o {UNWRITABLE} --size 8"),
    ("world-out-is-file", "world -o {existing} --size 8"),
    # slam
    ("slam-bag-missing", "slam {missing} --out {tmp}/s"),
    ("slam-bag-empty", "slam {empty} --out {tmp}/s"),
    ("slam-bag-binary", "slam {binary} --out {tmp}/s"),
    ("slam-bag-text", "slam {text} --out {tmp}/s"),
    ("slam-out-is-input", "slam {bag} --out {bag}"),
    ("slam-out-unwritable", f"slam {{bag}} --out {UNWRITABLE}"),
    ("slam-alphas-nan", "slam {bag} --out {tmp}/s --alphas nan 0 0 0"),
    ("slam-particles-zero", "slam {bag} --out {tmp}/s --particles 0"),
    ("slam-no-out", "slam {bag}"),
    # merge
    ("merge-map-missing", "merge {missing} {map}"),
    ("merge-map-empty", "merge {empty} {map}"),
    ("merge-map-binary", "merge {map} {binary}"),
    ("merge-map-pgm", "merge {pgm} {map}"),
    ("merge-map-truncated", "merge {map} {cut_map}"),
    ("merge-out-is-input", "merge {map} {map} -o {map}"),
    ("merge-out-unwritable", f"merge {{map}} {{map}} -o {UNWRITABLE}/m.yaml"),
    ("merge-alpha-range", "merge {map} {map} --alpha 7"),
    # record (argument checks come before rclpy starts)
    ("record-nothing", "record -o {tmp}/r.mcap"),
    ("record-relative-topic", "record -o {tmp}/r.mcap --topics scan"),
    ("record-duration", "record -o {tmp}/r.mcap --all --duration -1"),
    ("record-out-exists", "record -o {existing} --all"),
    ("record-out-unwritable", f"record -o {UNWRITABLE}/r.mcap --all"),
    ("record-chunk-size", "record -o {tmp}/r.mcap --all --chunk-size 0"),
    # replay
    ("replay-missing", "replay {missing}"),
    ("replay-empty", "replay {empty}"),
    ("replay-binary", "replay {binary}"),
    ("replay-text", "replay {text}"),
    ("replay-rate", "replay {bag} --rate -1"),
    ("replay-delay", "replay {bag} --delay nan"),
    # bag
    ("bag-info-missing", "bag info {missing}"),
    ("bag-info-binary", "bag info {binary}"),
    ("bag-repair-binary", "bag repair {binary} {tmp}/fixed.mcap"),
    ("bag-repair-out-is-input", "bag repair {bag} {bag}"),
    ("bag-repair-out-exists", "bag repair {bag} {existing}"),
    ("bag-repair-out-unwritable", f"bag repair {{bag}} {UNWRITABLE}/x.mcap"),
    ("bag-no-action", "bag"),
    # experiment
    ("experiment-unknown", "experiment fig9_99"),
    ("experiment-jobs", "experiment fig5_9 --quick --jobs 0"),
    ("experiment-seeds", "experiment fig5_9_same_world --quick --seeds 0"),
    ("experiment-out-unwritable", f"experiment fig5_9 --quick --out {UNWRITABLE}"),
    # bench
    ("bench-unknown", "bench nothing"),
    ("bench-mission-robots", "bench mission --robots 0,x"),
    ("bench-slam-text", "bench slam --particles x"),
    ("bench-team-family", "bench team --families rubble_0.3,nowhere"),
    ("bench-team-seeds", "bench team --seeds 0"),
    ("bench-team-robots", "bench team --robots 1,x"),
    ("bench-team-time-limit", "bench team --time-limit -5"),
    ("bench-team-size", "bench team --size 1"),
    ("bench-team-strategy", "bench team --strategies percolator,bogus"),
    ("bench-team-coordination", "bench team --coordination bogus"),
    ("bench-team-jobs", "bench team --jobs 0"),
    ("bench-team-slam", "bench team --slam maybe"),
    ("bench-team-maps", "bench team --families willow_garage --maps {tmp}"),
    ("bench-team-out-unwritable", f"bench team --out {UNWRITABLE}"),
    # the dispatcher itself
    ("unknown-command", "frobnicate"),
]


@pytest.mark.parametrize(("argv",), [pytest.param(a, id=i) for i, a in CASES])
def test_bad_input_exits_2_with_one_line(argv, files, tmp_path, capfd, monkeypatch):
    # a domain may be claimed (a lock file) before the run folder is refused; no ROS starts
    monkeypatch.setenv("SAR_DOMAIN_RANGE", os.environ.get("SAR_TEST_DOMAINS", "1-100"))
    names = {**{k: str(v) for k, v in files.items()}, "missing": str(tmp_path / "nope.yaml"),
             "tmp": str(tmp_path)}
    args = argv.format(**names).split()
    monkeypatch.chdir(tmp_path)   # a default output folder would land here
    before = _digest(list(files.values()))
    capfd.readouterr()
    try:
        rc = sar(args)
    except SystemExit as e:   # argparse's usage errors end this way (./sar exits with it)
        rc = e.code
    out, err = capfd.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2, f"exit {rc}; stderr: {err!r}; stdout: {out[-500:]!r}"
    assert len(lines) == 1, f"stderr has {len(lines)} lines: {err!r}"
    assert "Traceback" not in err + out
    assert _digest(list(files.values())) == before, "an input file changed"
    assert not (tmp_path / "runs").exists(), "a run folder was left behind"


def test_world_from_open_map_keeps_robots_off_the_edge(files, tmp_path):
    """An all-free map without a boundary wall: the robots start a footprint and clearance
    inside the map, and `./sar run` accepts the scenario (the same check_scenario)."""
    from sar_sim.scenario import load_scenario

    assert sar(["world", "-o", str(tmp_path / "w"), "--from-map", str(files["all_free"])]) == 0
    sc = load_scenario(tmp_path / "w" / "scenario.yaml")
    x0, y0, x1, y1 = sc.world.extent
    for r in sc.robots:
        assert min(r.x - x0, x1 - r.x, r.y - y0, y1 - r.y) >= 0.5, (r.x, r.y)
