"""Scenario files: roundtrip, and one-line errors naming the file and the field."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sar_common.grid import GridMeta
from sar_sim.scenario import (
    LaserSpec,
    RobotSpec,
    Scenario,
    ScenarioError,
    VictimSpec,
    load_scenario,
    save_scenario,
)
from sar_sim.world import World, save_world


@pytest.fixture
def scenario_file(tmp_path):
    occ = np.zeros((60, 80), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[20:40, 40:45] = True  # a wall block at x 4.0-4.5, y 2.0-4.0
    world = World(occ, GridMeta(0.1, 0.0, 0.0, 0.0, "world"))
    world_yaml = save_world(tmp_path / "maps" / "box.yaml", world, {"density_achieved": 0.1})
    sc = Scenario(world_yaml, (
        RobotSpec("r1", 1.0, 1.0, 0.3, laser=LaserSpec(noise_uniform_pct=10.0)),
        RobotSpec("r2", 7.0, 5.0, -2.0, radius=0.25, v_max=0.4)),
        (VictimSpec("v1", 6.0, 3.0),), {"range_m": 5.0}, seed=9, name="box")
    path = save_scenario(tmp_path / "box_scenario.yaml", sc)
    return path


def _edit(path, fn):
    doc = yaml.safe_load(path.read_text())
    fn(doc)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_roundtrip(scenario_file) -> None:
    sc = load_scenario(scenario_file)
    assert [r.id for r in sc.robots] == ["r1", "r2"]
    assert sc.robots[0].laser.noise_uniform_pct == 10.0
    assert sc.robots[1].radius == 0.25 and sc.robots[1].v_max == 0.4
    assert sc.radio == {"range_m": 5.0} and sc.seed == 9
    assert sc.world is not None and sc.world.shape == (60, 80)
    assert "maps/box.yaml" in scenario_file.read_text()  # relative world path
    again = save_scenario(scenario_file.parent / "copy.yaml", sc)
    sc2 = load_scenario(again)
    assert sc2.robots == sc.robots and sc2.victims == sc.victims


def test_laser_geometry_full_circle_has_no_duplicate_beam() -> None:
    las = LaserSpec(beams=360)
    a = las.angles()
    assert a[0] == pytest.approx(-np.pi) and a[-1] == pytest.approx(np.pi - 2 * np.pi / 360)
    half = LaserSpec(beams=181, fov=np.pi)
    assert half.angles()[-1] == pytest.approx(np.pi / 2)


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["robots"][0]["start"].update(x=4.2, y=3.0), "robots[0].start"),
    (lambda d: d["robots"][1]["start"].update(x=20.0), "robots[1].start"),
    (lambda d: d["victims"][0].update(x=-1.0), "victims[0]"),
    (lambda d: d["victims"][0].update(x=4.2, y=3.0), "victims[0]"),
    (lambda d: d.update(colour="red"), "top level.colour"),
    (lambda d: d["robots"][0].update(wheels=3), "robots[0].wheels"),
    (lambda d: d["robots"][0]["laser"].update(beams=0), "robots[0].laser.beams"),
    (lambda d: d["robots"][0]["laser"].update(noise_uniform_pct=-1), "noise_uniform_pct"),
    (lambda d: d["robots"][0]["odometry_noise"].update(alpha1="x"), "odometry_noise.alpha1"),
    (lambda d: d["robots"][1].update(id="r1"), "robots[1].id"),
    (lambda d: d["robots"][1].update(id="ground"), "robots[1].id"),
    (lambda d: d["robots"][0].pop("start"), "robots[0].start"),
    (lambda d: d.update(robots=[]), "robots"),
    (lambda d: d.update(seed=-3), "seed"),
    (lambda d: d.update(world="nowhere.yaml"), "world"),
])
def test_bad_fields_give_one_line_naming_file_and_field(scenario_file, edit, field) -> None:
    _edit(scenario_file, edit)
    with pytest.raises(ScenarioError) as e:
        load_scenario(scenario_file)
    msg = str(e.value)
    assert "\n" not in msg
    assert str(scenario_file) in msg and field in msg


def test_unreadable_and_malformed_files(tmp_path) -> None:
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "absent.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("robots: [\n  - id: r1\n")
    with pytest.raises(ScenarioError, match="not valid YAML") as e:
        load_scenario(bad)
    assert "\n" not in str(e.value)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(ScenarioError, match="top level"):
        load_scenario(bad)
    bad.write_text("world: w.yaml\nrobots: [{id: r1, start: {x: 1, y: 1}}]\n")
    (tmp_path / "w.yaml").write_text("image: w.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(ScenarioError, match="world: .*w.pgm"):
        load_scenario(bad)
