"""Pinocchio and MuJoCo agree on the arm; the UR5e matches its DH table; IK reaches its targets."""

from __future__ import annotations

import numpy as np
import pytest

from cell.motion.ik import IKOptions, solve_ik
from cell.motion.kinematics import ArmKinematics
from cell.sim.render import T_world_cam_of
from cell.transforms import invert, look_at, make_T, rotation_angle_rad

# UR5e standard DH parameters (Universal Robots' published table): d, a, alpha per joint
UR5E_DH = [(0.1625, 0.0, np.pi / 2), (0.0, -0.425, 0.0), (0.0, -0.3922, 0.0),
           (0.1333, 0.0, np.pi / 2), (0.0997, 0.0, -np.pi / 2), (0.0996, 0.0, 0.0)]


def dh_forward(q: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    for theta, (d, a, alpha) in zip(q, UR5E_DH):
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        T = T @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                          [0, sa, ca, d], [0, 0, 0, 1]])
    return T


@pytest.fixture(scope="module")
def kin(default_cell):
    return ArmKinematics.from_cell(default_cell)


def _site_pose(data, name):
    site = data.site(name)
    return make_T(site.xmat.reshape(3, 3), site.xpos)


def test_pinocchio_and_mujoco_agree_on_flange_and_camera(default_cell, kin):
    data = default_cell.make_data()
    lower, upper = default_cell.joint_limits()
    rng = np.random.default_rng(42)
    worst_m, worst_rad = 0.0, 0.0
    for _ in range(200):
        q = rng.uniform(lower, upper)
        default_cell.set_joints(data, q)
        pairs = [(kin.forward(q, "flange"), _site_pose(data, default_cell.flange_site)),
                 (kin.forward(q, "camera"), _site_pose(data, default_cell.optical_site)),
                 (kin.forward(q, "camera"), T_world_cam_of(default_cell.model, data, default_cell.camera_name))]
        for T_pin, T_mj in pairs:
            worst_m = max(worst_m, np.linalg.norm(T_pin[:3, 3] - T_mj[:3, 3]))
            worst_rad = max(worst_rad, rotation_angle_rad(T_pin[:3, :3].T @ T_mj[:3, :3]))
    assert worst_m < 1e-9 and worst_rad < 1e-9, (worst_m, worst_rad)


def test_flange_follows_the_published_dh_table(default_cell, kin):
    rng = np.random.default_rng(7)
    lower, upper = default_cell.joint_limits()
    for _ in range(50):
        q = rng.uniform(lower, upper)
        T_base_flange = invert(kin.T_world_base) @ kin.forward(q, "flange")
        T_dh = dh_forward(q)
        assert np.allclose(T_base_flange[:3, 3], T_dh[:3, 3], atol=1e-9)
        assert rotation_angle_rad(T_base_flange[:3, :3].T @ T_dh[:3, :3]) < 1e-9


def test_jacobian_matches_finite_differences(default_cell, kin):
    import pinocchio as pin

    q = np.array([0.3, -1.2, 1.1, 0.4, -1.4, 0.2])
    J = kin.jacobian_local(q)
    eps = 1e-7
    T0 = kin.forward(q)
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = eps
        twist = pin.log6(pin.SE3(invert(T0) @ kin.forward(q + dq))).vector / eps
        assert np.allclose(twist, J[:, j], atol=1e-5)


def test_ik_reaches_views_around_the_part(default_cell, kin):
    data = default_cell.make_data()
    lower, upper = default_cell.joint_limits()
    q_home = data.qpos[default_cell.qpos_indices].copy()
    target = default_cell.T_world_workpiece(data)[:3, 3] + [0.0, 0.0, 0.03]
    rng = np.random.default_rng(3)
    for az, el in [(0, 30), (90, 50), (200, 40), (300, 70)]:
        a, e = np.deg2rad(az), np.deg2rad(el)
        eye = target + 0.4 * np.array([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)])
        T_goal = look_at(eye, target)
        result = solve_ik(kin, T_goal, q_home, lower, upper, rng, IKOptions(free_roll=True))
        assert result.success
        T = kin.forward(result.q)
        assert np.linalg.norm(T[:3, 3] - eye) < 1e-5
        # free roll: the optical axis is on target, the roll about it is the solver's
        assert np.arccos(np.clip(T[:3, 2] @ T_goal[:3, 2], -1, 1)) < 1e-4
        assert np.all(result.q >= lower) and np.all(result.q <= upper)


def test_ik_reports_an_unreachable_target(default_cell, kin):
    data = default_cell.make_data()
    lower, upper = default_cell.joint_limits()
    far = look_at(np.array([3.0, 0.0, 0.8]), np.array([4.0, 0.0, 0.8]))
    result = solve_ik(kin, far, data.qpos[default_cell.qpos_indices], lower, upper, np.random.default_rng(0),
                      IKOptions(random_seeds=2))
    assert not result.success and result.position_error_m > 1.0


def test_the_closed_form_gives_every_branch_of_a_pose_and_the_descent_without_it_finds_them_too(default_cell, kin):
    """Random configurations: every closed-form branch puts the camera exactly on the
    target, the configuration that made the target is among them, and an arm without a closed
    form (the same kinematics, numerical only) still finds the target from random seeds."""
    from dataclasses import replace

    from cell.motion.ik import closed_form_branches, solve_ik_all

    lower, upper = default_cell.joint_limits()
    rng = np.random.default_rng(5)
    fixed = IKOptions(free_roll=False)
    for q in rng.uniform(0.8 * lower, 0.8 * upper, (10, 6)):
        T = kin.forward(q)
        branches = closed_form_branches(kin, T, q, lower, upper, fixed)
        assert 1 <= len(branches) <= 16
        for b in branches:
            assert np.abs(kin.forward(b) - T).max() < 1e-9 and np.all((b >= lower) & (b <= upper))
        # the target's own configuration is a branch, up to whole turns of its joints
        turned = np.abs((np.array(branches) - q + np.pi) % (2 * np.pi) - np.pi).max(axis=1)
        assert turned.min() < 1e-9
        solutions = solve_ik_all(kin, T, q, lower, upper, rng, fixed)
        assert np.abs(solutions[0].q - q).max() < 1e-6  # nearest the reference first
    numeric = replace(kin, closed_form=None)
    q = np.array([0.3, -1.2, 1.4, -1.5, -1.4, 0.5])
    found = solve_ik_all(numeric, kin.forward(q), np.zeros(6), lower, upper, np.random.default_rng(0), fixed)
    assert found[0].success and np.abs(numeric.forward(found[0].q) - kin.forward(q)).max() < 1e-4


def test_a_closed_form_that_is_not_the_arms_is_refused(default_cell):
    from dataclasses import replace

    from cell.errors import SceneError

    wrong = replace(default_cell, robot=replace(default_cell.robot, closed_form_ik="ur10e"))
    with pytest.raises(SceneError, match="closed_form_ik 'ur10e' disagrees with the MJCF"):
        ArmKinematics.from_cell(wrong)
    unknown = replace(default_cell, robot=replace(default_cell.robot, closed_form_ik="ur99"))
    with pytest.raises(SceneError, match="not a model of ur_analytic_ik"):
        ArmKinematics.from_cell(unknown)


def test_the_closed_form_gives_the_branches_of_a_pose_read_back_from_seven_decimals(default_cell, kin):
    """A scan path stores its poses to seven decimals; the closed form's own check dropped every
    branch of many such poses, whose rotation is 1e-7 from orthonormal."""
    from cell.motion.ik import closed_form_branches

    lower, upper = default_cell.joint_limits()
    rng = np.random.default_rng(8)
    fixed = IKOptions(free_roll=False)
    counts = []
    for q in rng.uniform(0.8 * lower, 0.8 * upper, (20, 6)):
        T = kin.forward(q)
        rounded = closed_form_branches(kin, T.round(7), q, lower, upper, fixed)
        counts.append((len(rounded), len(closed_form_branches(kin, T, q, lower, upper, fixed))))
        for b in rounded:
            assert np.abs(kin.forward(b) - T).max() < 1e-6
    assert all(r == exact for r, exact in counts), counts


def test_following_a_path_stays_on_the_branch_the_descent_stays_on(default_cell, kin):
    """Along a path of nearby camera poses, the branch nearest the last configuration (closed
    form) and the descent from that configuration give the same joints, each holding its pose."""
    from cell.motion.ik import follow, solve_from

    lower, upper = default_cell.joint_limits()
    options = IKOptions(free_roll=False)
    q = default_cell.make_data().qpos[default_cell.qpos_indices].copy()
    rng = np.random.default_rng(7)
    direction = rng.normal(0.0, 1.0, 6)
    direction *= 0.02 / np.abs(direction).max()  # a path whose joints move 0.02 rad a pose
    for k in range(30):
        T = kin.forward(q + direction, "camera")
        followed = follow(kin, T, q, lower, upper, options)
        descended = solve_from(kin, T, q, lower, upper, options)
        assert followed.success and descended.success
        assert np.abs(followed.q - descended.q).max() < 1e-3
        assert np.abs(kin.forward(followed.q, "camera")[:3, 3] - T[:3, 3]).max() < 1e-5
        q = followed.q
