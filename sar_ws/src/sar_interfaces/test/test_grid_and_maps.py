"""Grid conversions, map_server files and parameter files."""

import numpy as np
import pytest

from sar_common.grid import (
    GridMeta,
    logodds_to_occupancy,
    occupancy_to_logodds,
    occupancy_to_probability,
    probability_to_occupancy,
)
from sar_common.map_io import MapFileError, load_map, save_map
from sar_common.params import ParameterFileError, load_parameter_file


def test_occupancy_probability_roundtrip():
    occ = np.array([[-1, 0, 25], [50, 99, 100]], dtype=np.int8)
    p = occupancy_to_probability(occ)
    assert np.isnan(p[0, 0])
    np.testing.assert_array_equal(probability_to_occupancy(p), occ)


def test_logodds_roundtrip_keeps_unknown():
    occ = np.array([[-1, 0, 30], [70, 100, -1]], dtype=np.int8)
    back = logodds_to_occupancy(occupancy_to_logodds(occ))
    assert back[0, 0] == -1 and back[1, 2] == -1
    assert abs(int(back[0, 2]) - 30) <= 1 and abs(int(back[1, 0]) - 70) <= 1
    assert back[0, 1] <= 1 and back[1, 1] >= 99


def test_world_cell_roundtrip_with_rotation():
    meta = GridMeta(0.05, -3.0, 2.0, 0.3)
    rows, cols = np.array([0, 10, 57]), np.array([0, 33, 4])
    x, y = meta.cell_to_world(rows, cols)
    r2, c2 = meta.world_to_cell(x, y)
    np.testing.assert_array_equal(r2, rows)
    np.testing.assert_array_equal(c2, cols)


def test_save_load_roundtrip(tmp_path):
    occ = np.full((20, 30), -1, dtype=np.int8)
    occ[2:10, 3:20] = 0
    occ[5, 5:15] = 100
    meta = GridMeta(0.1, -1.5, 2.5, 0.0, "map")
    path = save_map(tmp_path / "m.yaml", occ, meta)
    back, meta2 = load_map(path)
    np.testing.assert_array_equal(back, occ)
    assert (meta2.resolution, meta2.origin_x, meta2.origin_y) == (0.1, -1.5, 2.5)


@pytest.mark.parametrize("name,shape", [("nav2_depot/depot.yaml", (307, 604)),
                                        ("nav2_tb3_sandbox/tb3_sandbox.yaml", (384, 384)),
                                        ("nav2_warehouse/warehouse.yaml", (1674, 1006))])
def test_real_maps_load(shared_maps, name, shape):
    occ, meta = load_map(shared_maps / name)
    assert occ.shape == shape
    assert (occ == 0).any() and (occ == 100).any() and (occ == -1).any()
    assert meta.resolution in (0.03, 0.05)


def test_map_errors_name_file_and_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: x.pgm\nresolution: abc\norigin: [0, 0, 0]\n")
    with pytest.raises(MapFileError, match=r"bad.yaml: field 'resolution'"):
        load_map(bad)
    bad.write_text("image: x.pgm\nresolution: 0.1\norigin: [0, 0]\n")
    with pytest.raises(MapFileError, match=r"field 'origin'"):
        load_map(bad)
    bad.write_text("image: missing.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(MapFileError, match="image file not found"):
        load_map(bad)
    bad.write_text("image: [unclosed\n")
    with pytest.raises(MapFileError, match="not valid YAML"):
        load_map(bad)
    (tmp_path / "junk.pgm").write_bytes(b"P5 garbage")
    bad.write_text("image: junk.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(MapFileError, match="not a readable image"):
        load_map(bad)


def test_parameter_file_precedence(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text(
        "/**:\n  ros__parameters:\n    use_sim_time: true\n    particles: 10\n"
        "slam:\n  ros__parameters:\n    particles: 20\n    motion: {alpha1: 0.1}\n"
        "/r2/slam:\n  ros__parameters:\n    particles: 30\n")
    assert load_parameter_file(f, "slam", "r1") == {
        "use_sim_time": True, "particles": 20, "motion.alpha1": 0.1}
    assert load_parameter_file(f, "slam", "/r2")["particles"] == 30
    f.write_text("slam:\n  particles: 3\n")
    with pytest.raises(ParameterFileError, match="no 'ros__parameters'"):
        load_parameter_file(f, "slam")
