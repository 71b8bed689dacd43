"""The URScript export calls only known URScript functions with valid arities; the check can fail."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from cell.scan.urscript import check_urscript, scan_program, ur_pose


def _passes() -> list:
    poses = np.tile(np.eye(4), (5, 1, 1))
    poses[:, 0, 3] = np.linspace(0, 0.004, 5)
    poses[:, :3, :3] = Rotation.from_euler("x", 180, degrees=True).as_matrix()
    up = poses[0].copy()
    up[2, 3] += 0.05
    return [(up, poses, up)]


def test_scan_program_passes_the_check_and_visits_every_pose():
    T_base_marker = np.eye(4)
    T_base_marker[:3, 3] = [0.1, 0.2, -0.8]
    text = scan_program(_passes(), T_base_marker, np.eye(4), speed_m_s=0.02)
    assert check_urscript(text) == []
    assert text.count("movel(") == 5 + 1 and text.count("movej(") == 1  # the poses and the retract
    assert ur_pose(T_base_marker @ _passes()[0][1][2]) in text  # in the base frame


def test_the_check_finds_unknown_calls_bad_arities_and_broken_poses():
    bad = "\n".join(["def prog():", "  movel(p[0, 0, 0, 0, 0, 0], 1, 2, 3, 4, 5, 6)", "  teleport(1)",
                     "  movej(p[0, 0, 0])", "  x = 3", "prog()"])
    problems = check_urscript(bad)
    assert any("movel takes" in p for p in problems)
    assert any("teleport" in p for p in problems)
    assert any("p[x, y, z, rx, ry, rz]" in p for p in problems)
    assert any("not a function call" in p for p in problems)
    assert any("balance" in p for p in problems)


def test_pose_is_a_rotation_vector():
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([0, 0, np.pi / 2]).as_matrix()
    assert ur_pose(T) == "p[0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 1.570796]"
