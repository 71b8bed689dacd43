"""IK accuracy on random targets, trajectories within every limit, view ordering."""

from __future__ import annotations

import numpy as np
import pytest

from cell.motion.ik import IKOptions, solve_ik
from cell.motion.kinematics import ArmKinematics
from cell.motion.tour import order_views, tour_cost
from cell.motion.trajectory import JointLimits, JointTrajectory, check_limits, plan_motion
from cell.sim.robot import RobotDescription
from cell.transforms import rotation_angle_rad


@pytest.fixture(scope="module")
def kin(default_cell):
    return ArmKinematics.from_cell(default_cell)


@pytest.mark.slow
def test_ik_reaches_100_random_reachable_camera_poses(default_cell, kin):
    lower, upper = default_cell.joint_limits()
    q_home = default_cell.make_data().qpos[default_cell.qpos_indices].copy()
    rng = np.random.default_rng(11)
    options = IKOptions(free_roll=False, random_seeds=16)
    worst_mm, worst_deg = 0.0, 0.0
    for _ in range(100):
        # reachable by construction: the pose of a random configuration (elbow kept inside its range)
        q_true = rng.uniform(lower * 0.9, upper * 0.9)
        T_goal = kin.forward(q_true)
        result = solve_ik(kin, T_goal, q_home, lower, upper, rng, options)
        T = kin.forward(result.q)
        worst_mm = max(worst_mm, 1000 * np.linalg.norm(T[:3, 3] - T_goal[:3, 3]))
        worst_deg = max(worst_deg, np.rad2deg(rotation_angle_rad(T[:3, :3].T @ T_goal[:3, :3])))
        assert result.success
    assert worst_mm < 0.1 and worst_deg < 0.1, (worst_mm, worst_deg)


def test_trajectory_respects_every_limit_and_arrives():
    robot = RobotDescription.by_name("ur5e")
    limits = JointLimits.of(robot, np.full(6, -2 * np.pi), np.full(6, 2 * np.pi))
    rng = np.random.default_rng(5)
    for _ in range(20):
        q0, q1 = rng.uniform(-2.5, 2.5, 6), rng.uniform(-2.5, 2.5, 6)
        v1 = rng.uniform(-0.3, 0.3, 6)
        traj = plan_motion(q0, q1, limits, v_goal=v1)
        assert check_limits(traj, limits).within()
        assert np.allclose(traj.q[-1], q1, atol=1e-9) and np.allclose(traj.qd[-1], v1, atol=1e-9)


def test_limit_check_catches_a_trajectory_run_too_fast():
    robot = RobotDescription.by_name("ur5e")
    limits = JointLimits.of(robot, np.full(6, -2 * np.pi), np.full(6, 2 * np.pi))
    traj = plan_motion(np.zeros(6), np.full(6, 2.0), limits)
    squeezed = JointTrajectory(traj.t_s * 0.8, traj.q, traj.qd, traj.qdd)  # same path in 80 % of the time
    report = check_limits(squeezed, limits)
    assert not report.within()
    assert report.velocity == pytest.approx(1 / 0.8, rel=1e-3) and report.jerk == pytest.approx(1 / 0.8**3, rel=1e-2)
    out_of_range = JointTrajectory(traj.t_s, traj.q + 5.0, traj.qd, traj.qdd)
    assert check_limits(out_of_range, limits).position > 0


def test_limit_check_covers_every_piece_of_a_joined_trajectory():
    robot = RobotDescription.by_name("ur5e")
    limits = JointLimits.of(robot, np.full(6, -2 * np.pi), np.full(6, 2 * np.pi))
    first = plan_motion(np.zeros(6), np.full(6, 0.5), limits)
    fast = plan_motion(np.full(6, 0.5), np.full(6, 1.5), limits)
    # ruckig's last step is shorter than the period, so the joined grid is not uniform
    assert not np.allclose(np.diff(first.then(fast).t_s), np.diff(first.t_s)[0])
    assert check_limits(first.then(fast), limits).within(1e-6)
    squeezed = JointTrajectory(fast.t_s * 0.8, fast.q, fast.qd, fast.qdd)
    alone, joined = check_limits(squeezed, limits), check_limits(first.then(squeezed), limits)
    assert not joined.within(1e-3) and joined.jerk == pytest.approx(alone.jerk, rel=1e-3)
    assert joined.acceleration == pytest.approx(alone.acceleration, rel=1e-3)


@pytest.mark.parametrize("delta", [[1.0, -0.5, 0.3, 2.0, -1.0, 0.1],
                                   # a move of the scan on the tube, which ruckig's phase synchronization
                                   # left by 0.085 rad (the UR5e's wrist accelerates faster than its arm)
                                   [1.19, 0.862, -1.577, 1.764, -0.058, -1.462]])
def test_rest_to_rest_motion_follows_the_straight_joint_line(delta):
    robot = RobotDescription.by_name("ur5e")
    limits = JointLimits.of(robot, np.full(6, -2 * np.pi), np.full(6, 2 * np.pi))
    q0 = np.array([-2.3, -1.5, 1.2, -0.8, -4.3, 2.0])
    q1 = q0 + np.array(delta)
    traj = plan_motion(q0, q1, limits)
    s = (traj.q - q0) @ (q1 - q0) / ((q1 - q0) @ (q1 - q0))
    assert np.abs(traj.q - (q0 + s[:, None] * (q1 - q0))).max() < 1e-9
    assert check_limits(traj, limits).within(1e-6) and np.allclose(traj.q[-1], q1, atol=1e-12)
    assert np.allclose(traj.qd[[0, -1]], 0.0, atol=1e-9)


def test_tour_is_no_longer_than_nearest_neighbour_and_orders_a_line():
    velocity = np.ones(6)
    q_views = np.array([[x, 0, 0, 0, 0, 0] for x in (3.0, 1.0, 5.0, 2.0, 4.0)])
    order = order_views(np.zeros(6), q_views, velocity)
    assert [q_views[i, 0] for i in order] == [1.0, 2.0, 3.0, 4.0, 5.0]
    rng = np.random.default_rng(0)
    q = rng.uniform(-3, 3, (25, 6))
    order = order_views(np.zeros(6), q, velocity)
    assert sorted(order) == list(range(25))
    assert tour_cost(np.zeros(6), q, velocity, order) <= tour_cost(np.zeros(6), q, velocity, list(range(25)))
