"""``sar merge`` exit codes (0 accepted, 3 rejected, 2 bad input) and its JSON last line."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from sar_common.map_io import load_map, save_map
from sar_merge import merge_cli
from sar_merge.synthetic import demo_pair, is_correct


def run(argv, capsys):
    parser = argparse.ArgumentParser()
    merge_cli.add_arguments(parser)
    code = merge_cli.main(parser.parse_args(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def pair_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("maps")
    pr = demo_pair(31, density=0.4, overlap=0.7)
    a = save_map(d / "a.yaml", pr.occ_a, pr.meta_a)
    b = save_map(d / "b.yaml", pr.occ_b, pr.meta_b)
    far = demo_pair(32, density=0.4, overlap=0.0, window=110)
    c = save_map(d / "c.yaml", far.occ_a, far.meta_a)
    e = save_map(d / "e.yaml", far.occ_b, far.meta_b)
    return d, pr, a, b, c, e


def test_accepted_writes_fused_map_png_and_json(pair_files, capsys):
    d, pr, a, b, _, _ = pair_files
    code, out, err = run([str(a), str(b), "-o", str(d / "merged.yaml"), "--png",
                          str(d / "m.png")], capsys)
    assert code == 0, err
    last = json.loads(out.strip().splitlines()[-1])
    assert set(last) >= {"accepted", "x", "y", "theta", "confidence", "inliers", "method",
                         "seconds"}
    assert last["accepted"] is True
    assert is_correct((last["x"], last["y"], last["theta"]), pr)
    fused, meta = load_map(d / "merged.yaml")
    assert (fused >= 0).sum() > (pr.occ_a >= 0).sum()
    assert (d / "m.png").stat().st_size > 0


def test_rejected_exits_3_with_reason(pair_files, capsys):
    _, _, _, _, c, e = pair_files
    code, out, _ = run([str(c), str(e)], capsys)
    assert code == 3
    last = json.loads(out.strip().splitlines()[-1])
    assert last["accepted"] is False and last["reason"]


def test_bad_input_exits_2_with_one_line(pair_files, tmp_path, capsys):
    _, _, a, _, _, _ = pair_files
    code, out, err = run([str(a), str(tmp_path / "missing.yaml")], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "missing.yaml" in err
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: [unclosed\n")
    code, out, err = run([str(a), str(bad)], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "YAML" in err
    code, out, err = run([str(a), str(a), "--alpha", "2"], capsys)
    assert code == 2 and "alpha" in err


def test_identical_maps_align_to_identity(pair_files, capsys):
    _, _, a, _, _, _ = pair_files
    code, out, _ = run([str(a), str(a)], capsys)
    assert code == 0
    last = json.loads(out.strip().splitlines()[-1])
    assert np.hypot(last["x"], last["y"]) < 0.05 and abs(last["theta"]) < 0.01
