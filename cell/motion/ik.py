"""Inverse kinematics of a tool frame: damped least squares with Pinocchio within joint limits,
started from the arm's closed-form branches where it has them.

Damped least squares on the SE(3) log error follows a pose from a nearby configuration in a
few iterations, and the damping keeps steps bounded near singularities. Finding every branch
takes more: an arm with a closed form (robot.json's ``closed_form_ik``, UR's geometry) gives all
eight at once, about 20 us; any other arm descends from random seeds, a few ms each. The
solutions nearest the reference configuration come first.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from cell.motion.kinematics import ArmKinematics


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
    """Seeds of the descent on an arm without a closed form."""
    roll_samples: int = 12
    """With free_roll and a closed form: the rolls about the frame's z, evenly spaced, whose
    branches are the candidates (every 30 deg by default)."""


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


def closed_form_branches(kin: ArmKinematics, T_world_target: np.ndarray, q_reference: np.ndarray,
                         lower: np.ndarray, upper: np.ndarray, options: IKOptions) -> list[np.ndarray]:
    """Joint angles (rad) of every closed-form branch that puts the frame on the target (with
    free_roll, on the target turned about its z by each of options.roll_samples rolls), within the
    limits, each as given and with every joint at the whole turn nearest q_reference; [] without
    a closed form."""
    if kin.closed_form is None:
        return []
    rolls = np.linspace(0.0, 2 * np.pi, options.roll_samples, endpoint=False) if options.free_roll else [0.0]
    T_frame_flange = kin.T_frame_flange[options.frame]
    T_base_target = kin.T_base_world @ T_world_target
    branches = []
    for roll in rolls:
        turn = np.eye(4)
        turn[:2, :2] = [[np.cos(roll), -np.sin(roll)], [np.sin(roll), np.cos(roll)]]
        given = kin.closed_form_inverse(T_base_target @ turn @ T_frame_flange)
        if not given:
            continue
        # the angles as the closed form gives them (within half a turn of zero) and turned
        # nearest q_reference: the two often reach the pose turning a wrist opposite ways,
        # and which way keeps clear of the cell on the way there depends on where the arm is
        near, turnable = _nearest_turns(np.array(given), q_reference, lower, upper)
        for q, q_near, ok in zip(given, near, turnable):
            if ok:
                branches.append(q_near)
            if np.all((q >= lower) & (q <= upper)):
                branches.append(q)
    return branches  # solve_ik_all keeps each solution once


def _nearest_turns(qs: np.ndarray, q_reference: np.ndarray, lower: np.ndarray,
                   upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each row of qs (n, dof) with every joint turned by the whole turns that bring it nearest
    q_reference within [lower, upper], and whether every joint of the row has such an angle."""
    near = qs + 2 * np.pi * np.round((q_reference - qs) / (2 * np.pi))
    turns = near[:, None, :] + 2 * np.pi * np.array([0.0, -1.0, 1.0])[None, :, None]  # (n, 3, dof)
    inside = (turns >= lower) & (turns <= upper)
    gap = np.where(inside, np.abs(turns - q_reference), np.inf)
    best = np.take_along_axis(turns, np.argmin(gap, axis=1)[:, None, :], axis=1)[:, 0, :]
    return best, inside.any(axis=1).all(axis=1)


def follow(kin: ArmKinematics, T_world_target: np.ndarray, q_near: np.ndarray, lower: np.ndarray,
           upper: np.ndarray, options: IKOptions) -> IKResult:
    """The solution on q_near's branch: where the arm has a closed form, the descent from the
    branch nearest q_near (on every joint), which already holds the pose and only checks it; else
    the descent from q_near itself (about three iterations between a scan's poses). Following a
    path of nearby poses, as a scan's pass does, both land on the same branch."""
    branches = closed_form_branches(kin, T_world_target, q_near, lower, upper, options)
    if not branches:
        return solve_from(kin, T_world_target, q_near, lower, upper, _unreached(kin, options))
    start = branches[int(np.argmin(np.abs(np.array(branches) - q_near).max(axis=1)))]
    return solve_from(kin, T_world_target, start, lower, upper, options)


UNREACHED_ITERATIONS = 20
"""Iterations of the descent where the closed form has no branch within the limits: the pose is
out of reach (but at a singularity the closed form can miss, where a descent from nearby lands
in a few iterations), and the descent only measures how far; a full one, failing over its 150
iterations, was a fifth of a scan's IK."""


def _unreached(kin: ArmKinematics, options: IKOptions) -> IKOptions:
    """The options of a descent where the arm's closed form found no branch."""
    if kin.closed_form is None:
        return options
    return replace(options, max_iterations=min(options.max_iterations, UNREACHED_ITERATIONS))


def solve_ik_all(kin: ArmKinematics, T_world_target: np.ndarray, q_reference: np.ndarray, lower: np.ndarray,
                 upper: np.ndarray, rng: np.random.Generator, options: IKOptions = IKOptions()) -> list[IKResult]:
    """Every distinct converged solution, nearest q_reference first: the descent from each
    closed-form branch (kin.closed_form) and, with free_roll or where no branch is within the
    limits, from q_reference (the roll nearest it; the residual of an unreachable pose); on an
    arm without a closed form, from q_reference and options.random_seeds seeds drawn with rng."""
    q_reference = np.asarray(q_reference, float)
    seeds = closed_form_branches(kin, T_world_target, q_reference, lower, upper, options)
    if kin.closed_form is None:
        seeds = [q_reference] + [rng.uniform(lower, upper) for _ in range(options.random_seeds)]
    elif not seeds:
        return [solve_from(kin, T_world_target, q_reference, lower, upper, _unreached(kin, options))]
    elif options.free_roll:
        seeds = [q_reference, *seeds]
    results = [solve_from(kin, T_world_target, seed, lower, upper, options) for seed in seeds]
    return distinct_converged(results, q_reference) or [
        min(results, key=lambda r: r.position_error_m + 0.1 * r.orientation_error_rad)]


def distinct_converged(results: list[IKResult], q_reference: np.ndarray) -> list[IKResult]:
    """The converged results, each configuration once (1 mrad apart on some joint), nearest
    q_reference first."""
    distinct: list[IKResult] = []
    kept = np.empty((0, len(q_reference)))
    for r in sorted((r for r in results if r.success), key=lambda r: float(np.linalg.norm(r.q - q_reference))):
        if not len(kept) or np.abs(kept - r.q).max(axis=1).min() > 1e-3:
            distinct.append(r)
            kept = np.vstack([kept, r.q])
    return distinct


def solve_ik(kin: ArmKinematics, T_world_target: np.ndarray, q_reference: np.ndarray, lower: np.ndarray,
             upper: np.ndarray, rng: np.random.Generator, options: IKOptions = IKOptions()) -> IKResult:
    """The converged solution nearest q_reference; if none converges, the one with the smallest
    residual, with success False."""
    return solve_ik_all(kin, T_world_target, q_reference, lower, upper, rng, options)[0]
