"""Inverse kinematics of a tool frame with Pinocchio: damped least squares within joint limits.

Damped least squares on the SE(3) log error is enough for a 6-DoF arm reaching isolated
poses: it is a few dozen lines over Pinocchio's Jacobians, has no extra dependency, and
the damping keeps steps bounded near singularities. Several seeds are tried and the
solution closest to the reference configuration wins.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cell.kinematics import ArmKinematics


@dataclass(frozen=True)
class IKOptions:
    """Solver settings. Tolerances in m and rad; damping in the units of the error (m, rad)."""

    frame: str = "camera"
    free_roll: bool = True  # the roll about the frame's z (the optical axis) is left to the solver
    max_iterations: int = 150
    damping: float = 1e-2
    max_step_rad: float = 0.4
    position_tolerance_m: float = 1e-5
    orientation_tolerance_rad: float = 1e-4
    random_seeds: int = 12


@dataclass(frozen=True)
class IKResult:
    """q: joint angles in rad (robot.json order); errors are the residual of the task."""

    q: np.ndarray
    success: bool
    position_error_m: float
    orientation_error_rad: float
    iterations: int


def _task_error(kin: ArmKinematics, q: np.ndarray, T_world_target: np.ndarray, frame: str) -> np.ndarray:
    """Twist (linear, angular) in the current frame that moves it onto the target."""
    T_world_frame = kin.forward(q, frame)
    T_frame_target = np.linalg.inv(T_world_frame) @ T_world_target
    return pin.log6(pin.SE3(T_frame_target)).vector


def _residuals(error: np.ndarray, free_roll: bool) -> tuple[float, float]:
    angular = error[3:5] if free_roll else error[3:]
    return float(np.linalg.norm(error[:3])), float(np.linalg.norm(angular))


def solve_from(kin: ArmKinematics, T_world_target: np.ndarray, q0: np.ndarray, lower: np.ndarray,
               upper: np.ndarray, options: IKOptions) -> IKResult:
    """One damped least-squares descent from q0."""
    rows = [0, 1, 2, 3, 4] if options.free_roll else [0, 1, 2, 3, 4, 5]
    q = np.clip(np.asarray(q0, float), lower, upper)
    for iteration in range(1, options.max_iterations + 1):
        error = _task_error(kin, q, T_world_target, options.frame)
        pos_err, rot_err = _residuals(error, options.free_roll)
        if pos_err < options.position_tolerance_m and rot_err < options.orientation_tolerance_rad:
            return IKResult(q, True, pos_err, rot_err, iteration)
        J = kin.jacobian_local(q, options.frame)[rows]
        e = error[rows]
        dq = J.T @ np.linalg.solve(J @ J.T + options.damping**2 * np.eye(len(rows)), e)
        scale = np.abs(dq).max() / options.max_step_rad
        if scale > 1.0:
            dq /= scale
        q = np.clip(q + dq, lower, upper)
    error = _task_error(kin, q, T_world_target, options.frame)
    pos_err, rot_err = _residuals(error, options.free_roll)
    ok = pos_err < options.position_tolerance_m and rot_err < options.orientation_tolerance_rad
    return IKResult(q, ok, pos_err, rot_err, options.max_iterations)


def solve_ik_all(kin: ArmKinematics, T_world_target: np.ndarray, q_reference: np.ndarray, lower: np.ndarray,
                 upper: np.ndarray, rng: np.random.Generator, options: IKOptions = IKOptions()) -> list[IKResult]:
    """Every distinct converged solution from q_reference and random seeds, nearest q_reference first."""
    seeds = [np.asarray(q_reference, float)] + [rng.uniform(lower, upper) for _ in range(options.random_seeds)]
    results = [solve_from(kin, T_world_target, seed, lower, upper, options) for seed in seeds]
    distinct: list[IKResult] = []
    for r in sorted((r for r in results if r.success), key=lambda r: float(np.linalg.norm(r.q - q_reference))):
        if all(np.abs(r.q - other.q).max() > 1e-3 for other in distinct):
            distinct.append(r)
    return distinct or [min(results, key=lambda r: r.position_error_m + 0.1 * r.orientation_error_rad)]


def solve_ik(kin: ArmKinematics, T_world_target: np.ndarray, q_reference: np.ndarray, lower: np.ndarray,
             upper: np.ndarray, rng: np.random.Generator, options: IKOptions = IKOptions()) -> IKResult:
    """The converged solution nearest q_reference; if none converges, the one with the smallest
    residual, with success False."""
    return solve_ik_all(kin, T_world_target, q_reference, lower, upper, rng, options)[0]
