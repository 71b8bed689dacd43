"""Every robot folder has the same shape and its MJCF matches its robot.json."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from cell.sim.names import names_of
from cell.sim.robot import ROBOTS_DIR, RobotDescription

ROBOTS = sorted(p.parent for p in ROBOTS_DIR.glob("*/robot.json"))


def test_there_is_a_robot():
    assert ROBOTS


@pytest.mark.parametrize("folder", ROBOTS, ids=lambda p: p.name)
def test_folder_layout(folder: Path):
    desc = RobotDescription.load(folder)
    assert (folder / "README.md").is_file()
    assert desc.mjcf.is_file()
    assert desc.name == folder.name  # scenes attach the robot with its folder name as prefix


@pytest.mark.parametrize("folder", ROBOTS, ids=lambda p: p.name)
def test_mjcf_matches_description(folder: Path):
    desc = RobotDescription.load(folder)
    model = mujoco.MjModel.from_xml_path(str(desc.mjcf))
    assert set(desc.joints) <= set(names_of(model, "joint"))
    assert list(desc.actuators) == [a for a in names_of(model, "actuator") if a in desc.actuators]
    assert desc.flange_site in names_of(model, "site")
    assert desc.home_key in names_of(model, "key")
    for joint in desc.joints:
        j = model.joint(joint)
        assert j.limited and j.range[0] < 0 < j.range[1]
    # visual geoms never collide; collision geoms live in group 3, hidden by default
    for i in range(model.ngeom):
        collides = model.geom_contype[i] or model.geom_conaffinity[i]
        assert (model.geom_group[i] == 3) == bool(collides), model.geom(i).name
    # one position and one velocity servo per joint, each limited in force
    for actuators in (desc.actuators, desc.velocity_actuators):
        for actuator, joint in zip(actuators, desc.joints):
            a = model.actuator(actuator)
            assert model.joint(a.trnid[0]).name == joint
            assert a.forcelimited and np.all(np.abs(a.forcerange) > 0)


def test_ur5e_limits_are_the_datasheet_values():
    desc = RobotDescription.by_name("ur5e")
    model = mujoco.MjModel.from_xml_path(str(desc.mjcf))
    ranges = np.array([model.joint(j).range for j in desc.joints])
    # UR5e: +-360 deg on every joint except the elbow, +-180 deg
    assert np.allclose(ranges[:, 1], [2 * np.pi, 2 * np.pi, np.pi, 2 * np.pi, 2 * np.pi, 2 * np.pi], atol=1e-4)
    assert np.allclose(desc.velocity_limit, np.pi, atol=1e-4)  # 180 deg/s on all joints


def test_incomplete_robot_json_is_reported(tmp_path):
    from cell.errors import SceneError

    (tmp_path / "robot.json").write_text('{"name": "x"}')
    with pytest.raises(SceneError, match="robot.json is incomplete"):
        RobotDescription.load(tmp_path)
