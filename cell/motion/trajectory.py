"""Jerk-limited time-optimal joint trajectories with ruckig, and their checks against limits."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Trajectory

from cell.errors import CellError
from cell.sim.robot import RobotDescription

SAMPLE_PERIOD_S = 0.002  # the simulation's time step: the servo targets are sampled at this rate


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits: position (rad), velocity (rad/s), acceleration (rad/s^2), jerk (rad/s^3)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    @classmethod
    def of(cls, robot: RobotDescription, lower: np.ndarray, upper: np.ndarray) -> JointLimits:
        return cls(lower, upper, robot.velocity_limit, robot.acceleration_limit, robot.jerk_limit)


@dataclass(frozen=True)
class JointTrajectory:
    """Samples of a joint-space motion at a fixed period.

    t_s: (T,) times from the start; q: (T, dof) rad; qd: (T, dof) rad/s; qdd: (T, dof) rad/s^2.
    """

    t_s: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1])

    def then(self, other: JointTrajectory) -> JointTrajectory:
        """This trajectory followed by another that starts where this one ends."""
        later = other.t_s[1:] - other.t_s[0] + self.t_s[-1]
        return JointTrajectory(np.concatenate([self.t_s, later]), np.vstack([self.q, other.q[1:]]),
                               np.vstack([self.qd, other.qd[1:]]), np.vstack([self.qdd, other.qdd[1:]]))


def _ruckig(inp: InputParameter, dof: int, period_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, position, velocity, acceleration) samples of ruckig's trajectory for inp."""
    trajectory = Trajectory(dof)
    result = Ruckig(dof).calculate(inp, trajectory)
    if result not in (Result.Working, Result.Finished):
        raise CellError(f"ruckig could not plan the motion ({result}); the target state may violate the limits")
    n = int(np.ceil(trajectory.duration / period_s)) + 1
    t = np.minimum(np.arange(n) * period_s, trajectory.duration)
    samples = [trajectory.at_time(float(ti)) for ti in t]
    return t, *(np.array([sample[i] for sample in samples]).reshape(n, dof) for i in range(3))


def plan_motion(q_start: np.ndarray, q_goal: np.ndarray, limits: JointLimits,
                v_start: np.ndarray | None = None, v_goal: np.ndarray | None = None,
                period_s: float = SAMPLE_PERIOD_S) -> JointTrajectory:
    """Time-optimal, jerk-limited motion from (q_start, v_start) to (q_goal, v_goal), all joints
    synchronized; None velocities mean at rest.

    Rest to rest, the motion follows the straight joint-space line, the path the reach checks
    clear: one profile of the line's parameter, its limits the tightest of the joints' over
    their share of the move. (Ruckig's phase synchronization falls back to time
    synchronization when the joints' limits differ, and a motion of the tube's scan left its
    line by 0.085 rad and passed 2.4 mm into the table.)"""
    dof = len(q_start)
    if v_start is None and v_goal is None:
        delta = np.asarray(q_goal, float) - np.asarray(q_start, float)
        moving = np.abs(delta) > 1e-12
        if not moving.any():
            z = np.zeros((1, dof))
            return JointTrajectory(np.zeros(1), np.asarray(q_start, float)[None], z, z)
        share = np.abs(delta[moving])
        inp = InputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [1.0], [0.0], [0.0]
        inp.max_velocity = [float(np.min(limits.velocity[moving] / share))]
        inp.max_acceleration = [float(np.min(limits.acceleration[moving] / share))]
        inp.max_jerk = [float(np.min(limits.jerk[moving] / share))]
        t, s, sd, sdd = _ruckig(inp, 1, period_s)
        return JointTrajectory(t, q_start + s * delta, sd * delta, sdd * delta)
    inp = InputParameter(dof)
    inp.current_position = list(map(float, q_start))
    inp.current_velocity = list(map(float, v_start if v_start is not None else np.zeros(dof)))
    inp.current_acceleration = [0.0] * dof
    inp.target_position = list(map(float, q_goal))
    inp.target_velocity = list(map(float, v_goal if v_goal is not None else np.zeros(dof)))
    inp.target_acceleration = [0.0] * dof
    inp.max_velocity = list(map(float, limits.velocity))
    inp.max_acceleration = list(map(float, limits.acceleration))
    inp.max_jerk = list(map(float, limits.jerk))
    return JointTrajectory(*_ruckig(inp, dof, period_s))


@dataclass(frozen=True)
class LimitReport:
    """Largest value over the samples divided by its limit, per quantity (1.0 = at the limit)."""

    position: float
    velocity: float
    acceleration: float
    jerk: float

    def within(self, tolerance: float = 1e-6) -> bool:
        return max(self.velocity, self.acceleration, self.jerk) <= 1.0 + tolerance and self.position <= 0.0


def check_limits(traj: JointTrajectory, limits: JointLimits) -> LimitReport:
    """Limits checked from the sampled positions alone, by divided differences.

    k! times a divided difference of order k equals the k-th derivative somewhere within its
    points, so a trajectory within its limits passes on any grid: the whole trajectory is
    checked, its joins and shorter final steps included. Samples closer than half a period to
    the last kept one are left out (dividing by a vanishing step would only amplify rounding;
    a subset of the samples is checked just as exactly). The sampled derivatives of ruckig are
    not trusted here. position is the largest excursion beyond the range in rad (<= 0 when
    inside).
    """
    q, t = np.asarray(traj.q, float), np.asarray(traj.t_s, float)
    position = float(np.max(np.maximum(limits.lower - q, q - limits.upper)))
    keep = _spaced(t, 0.5 * float(np.median(np.diff(t))) if len(t) > 1 else 0.0)
    q, t = q[keep], t[keep]
    ratios = [0.0, 0.0, 0.0]
    difference = q
    for order, bound in enumerate((limits.velocity, limits.acceleration, limits.jerk), start=1):
        if len(difference) < 2:
            break
        difference = np.diff(difference, axis=0) / (t[order:] - t[:-order])[:, None]
        ratios[order - 1] = float(np.max(np.abs(difference) * math.factorial(order) / bound))
    return LimitReport(position, *ratios)


def _spaced(t: np.ndarray, min_step_s: float) -> np.ndarray:
    """Indices of samples at least min_step_s apart, the first and the last always among them."""
    keep = [0]
    for i in range(1, len(t)):
        if t[i] - t[keep[-1]] >= min_step_s:
            keep.append(i)
    if len(t) > 1 and keep[-1] != len(t) - 1:
        keep[-1] = len(t) - 1
    return np.asarray(keep)
