"""Every scene compiles, steps quietly, and bad scene folders fail with errors that name the fault."""

from __future__ import annotations

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cell.errors import NameNotFoundError, SceneError
from cell.sim.scene import SCENE_FILES, check_scene_folder, load_cell

REPO = Path(__file__).resolve().parents[3]
SCENES = sorted(p.parent for p in (REPO / "scenes").glob("*/scene.xml"))


def test_there_is_a_scene():
    assert SCENES, "no scenes/*/scene.xml found"


@pytest.mark.parametrize("scene_dir", SCENES, ids=lambda p: p.name)
def test_scene_steps_one_second_without_warnings(scene_dir):
    cell = load_cell(scene_dir)
    data = cell.make_data()
    q_home = data.qpos[cell.qpos_indices].copy()
    for _ in range(int(round(1.0 / cell.model.opt.timestep))):
        mujoco.mj_step(cell.model, data)
    counts = {mujoco.mjtWarning(i).name: data.warning[i].number for i in range(len(data.warning))}
    assert not any(counts.values()), counts
    # the position servos hold home against gravity
    assert np.abs(data.qpos[cell.qpos_indices] - q_home).max() < 1e-3


@pytest.mark.parametrize("scene_dir", SCENES, ids=lambda p: p.name)
def test_home_pose_is_free_of_contacts_involving_the_robot(scene_dir):
    cell = load_cell(scene_dir)
    data = cell.make_data()
    robot_bodies = [i for i in range(cell.model.nbody)
                    if cell.model.body(i).name.startswith((cell.robot_prefix, "camera_tool/"))]
    touching = [(cell.model.geom(c.geom1).name, cell.model.geom(c.geom2).name) for c in data.contact[:data.ncon]
                if cell.model.geom_bodyid[c.geom1] in robot_bodies or cell.model.geom_bodyid[c.geom2] in robot_bodies]
    assert not touching


@pytest.mark.parametrize("missing", SCENE_FILES)
def test_missing_scene_file_is_named(tmp_path, missing):
    scene = tmp_path / "scene"
    shutil.copytree(REPO / "scenes" / "tube_butt_joint", scene, ignore=shutil.ignore_patterns("assets"))
    (scene / missing).unlink()
    with pytest.raises(SceneError, match=missing):
        check_scene_folder(scene)


def test_missing_scene_folder_is_named(tmp_path):
    with pytest.raises(SceneError, match="does not exist"):
        load_cell(tmp_path / "nowhere")


def _edited_scene(tmp_path: Path, old: str, new: str) -> Path:
    """A copy of the default scene (and the robots it finds at ../../robots) with one text edit."""
    scene = tmp_path / "scenes" / "tube_butt_joint"
    shutil.copytree(REPO / "scenes" / "tube_butt_joint", scene)
    shutil.copytree(REPO / "robots", tmp_path / "robots")
    text = (scene / "scene.xml").read_text()
    assert old in text
    (scene / "scene.xml").write_text(text.replace(old, new))
    return scene


@pytest.mark.parametrize("old,new,message", [
    ('<geom name="floor"', '<geom name="floor" typo="1"', r"scene\.xml does not compile"),
    ('data="ur5e"', 'data="ur99"', r"robots available: .*ur5e"),
], ids=["mjcf_does_not_compile", "unknown_robot"])
def test_broken_scene_is_reported_with_its_file_and_the_valid_choices(tmp_path, old, new, message):
    with pytest.raises(SceneError, match=message):
        load_cell(_edited_scene(tmp_path, old, new))


def test_robot_without_flange_site_lists_valid_sites(tmp_path, monkeypatch):
    robot_dir = tmp_path / "robots" / "ur5e"
    shutil.copytree(REPO / "robots" / "ur5e", robot_dir)
    (robot_dir / "robot.json").write_text((robot_dir / "robot.json").read_text()
                                          .replace('"attachment_site"', '"tool0"'))
    monkeypatch.setattr("cell.sim.scene.ROBOTS_DIR", tmp_path / "robots")
    with pytest.raises(NameNotFoundError, match=r"'ur5e/tool0'.*ur5e/attachment_site"):
        load_cell(REPO / "scenes" / "tube_butt_joint")


def test_unknown_camera_name_lists_the_cameras(default_cell, renderer):
    data = default_cell.make_data()
    with pytest.raises(NameNotFoundError, match=r"'phone'.*camera_tool/camera.*free_view"):
        renderer.render(data, camera="phone")


def test_cli_reports_bad_scene_without_traceback(tmp_path, capsys):
    from cell.cli import main

    code = main(["render", "--scene", str(tmp_path / "nowhere"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert "does not exist" in err and "Traceback" not in err



@pytest.mark.parametrize("old, new, message", [
    ('file="table_top.obj"', 'file="../../../../elsewhere/x.obj"', "outside the scene folder"),
    ('data="ur5e"', 'data="../../etc"', "names the robot '../../etc'"),
], ids=["mesh_elsewhere", "robot_as_a_path"])
def test_a_scene_reaching_outside_its_folder_is_refused(tmp_path, old, new, message):
    with pytest.raises(SceneError, match=message):
        load_cell(_edited_scene(tmp_path, old, new))


def test_a_scene_made_beside_another_checkout_takes_this_project_s_robot(tmp_path):
    """A scene made outside the project names the robot by a path into the checkout of that day;
    moved or read by another checkout, it loads this project's robot of the same name."""
    scene = _edited_scene(tmp_path, 'file="../../robots/ur5e/ur5e.xml"',
                          'file="../../../../old/checkout/robots/ur5e/ur5e.xml"')
    cell = load_cell(scene)
    assert cell.robot.name == "ur5e" and cell.model.njnt == 6
