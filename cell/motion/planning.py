"""Collision-free joint-space motions between two configurations, with OMPL's RRT-Connect.

The straight joint-space line is tried first (ruckig's phase-synchronized rest-to-rest motions
follow it); where it passes too close to the cell, RRT-Connect searches the arm's joint box
for a path whose every state keeps ``clearance_m`` from the cell (the reach checker's
``mj_geomDistance`` between collision geoms), OMPL shortens it, and each of its straight pieces
is verified again at the checker's own step before it is timed with ruckig.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.errors import CellError
from cell.motion.reachability import ReachChecker
from cell.motion.trajectory import JointLimits, JointTrajectory, plan_motion

CHECKS_PER_SEARCH = 60_000
"""About 30 s of search on 2 CPU cores (a 2 GHz Xeon): a check of the UR5e with its tools against
the cell costs 0.44 ms in the tube scene and 0.72 ms in the T-joint's (random configurations)."""


@dataclass(frozen=True)
class MotionPlanningOptions:
    clearance_m: float = 0.005
    """Smallest distance from the arm and tools to the cell along the motion."""
    max_checks: int = CHECKS_PER_SEARCH
    """State-validity checks RRT-Connect may make per attempt before it gives up (the pieces are
    then shortened and verified). A budget in checks, not seconds, so that a search explores the
    same tree on a loaded machine as on an idle one, and an episode plans the same motions."""
    step_rad: float = 0.02
    """Joint-space step at which the final pieces are verified."""
    search_step_rad: float = 0.05
    """Coarser step of the search's own edge checks: each check costs a forward kinematics and
    every geom distance (about 0.2 ms), so a fine step leaves too few edges explored."""
    range_rad: float = 1.0
    """Longest edge the search adds at once."""
    attempts: int = 3
    """Searches before giving up, when a found path fails the fine verification."""
    search_margin_m: float = 0.003
    """Added to the clearance during the search, so that the pieces pass the fine check (less
    where the start or the goal is closer to the cell than that: half of what they have over it)."""
    seed: int = 0
    """OMPL's sampler is seeded once per process, by the first planning call."""


_seeded: list[int] = []


class NoClearPath(CellError):
    """No collision-free motion was found within the search budget."""


def _ompl_path(checker: ReachChecker, q_a: np.ndarray, q_b: np.ndarray, options: MotionPlanningOptions,
               ends_m: float) -> np.ndarray | None:
    """One RRT-Connect search; ends_m: the smaller of the start's and the goal's distance to the cell."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    if not _seeded:
        # OMPL seeds once per process (later calls go on with the same sequence); it refuses 0
        ou.RNG.setSeed(options.seed + 1)
        _seeded.append(options.seed)
    dof = len(q_a)
    space = ob.RealVectorStateSpace(dof)
    bounds = ob.RealVectorBounds(dof)
    for j in range(dof):
        bounds.setLow(j, float(checker.lower[j]))
        bounds.setHigh(j, float(checker.upper[j]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    # the search keeps a margin above the clearance so that its pieces pass the finer check, but
    # never more than the ends have: RRT-Connect drops an end it finds invalid and searches nothing
    needed = min(options.clearance_m + options.search_margin_m, 0.5 * (options.clearance_m + ends_m))
    checks = [0]

    def valid(state) -> bool:
        checks[0] += 1
        # a Python bool: the bindings reject numpy's
        return bool(checker.clearance(np.array([state[j] for j in range(dof)]))[0] > needed)

    setup.setStateValidityChecker(valid)
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(options.search_step_rad / space.getMaximumExtent())
    start, goal = space.allocState(), space.allocState()
    for j in range(dof):
        start[j], goal[j] = float(q_a[j]), float(q_b[j])
    setup.setStartAndGoalStates(start, goal)
    planner = og.RRTConnect(info)
    planner.setRange(options.range_rad)
    setup.setPlanner(planner)
    solved = setup.solve(ob.PlannerTerminationCondition(lambda: checks[0] >= options.max_checks))
    if not solved or not setup.haveExactSolutionPath():
        return None
    setup.simplifySolution()
    path = setup.getSolutionPath()
    return np.array([[path.getState(i)[j] for j in range(dof)] for i in range(path.getStateCount())])


ESCAPE_M = 0.001
"""An end of a motion less than this beyond the clearance is first moved this far beyond it,
straight up the clearance's gradient (see _escaped)."""


def _escaped(checker: ReachChecker, q: np.ndarray, options: MotionPlanningOptions) -> np.ndarray:
    """Waypoints from q to a configuration ESCAPE_M beyond the clearance, along the joint-space
    direction in which the clearance grows fastest (central differences), or q alone where it
    is there already or no such move keeps the clearance. A pass may end a hair beyond the
    clearance (3.01 mm from the cell for 3 mm, the forearm beside the scanner): any line from
    there whose clearance cannot be shown to grow at once is refused, and RRT-Connect's lines,
    which leave in any direction, were (on an outside corner's scan, every way in or out after
    it, back home included)."""
    distance = checker.clearance(q)[0]
    if distance >= options.clearance_m + ESCAPE_M:
        return q[None]
    step = 1e-3
    gradient = np.array([checker.clearance(np.clip(q + step * e, checker.lower, checker.upper))[0]
                         - checker.clearance(np.clip(q - step * e, checker.lower, checker.upper))[0]
                         for e in np.eye(len(q))]) / (2 * step)
    rate = float(np.linalg.norm(gradient))
    if rate <= 0:
        return q[None]
    # twice the length the gradient's rate asks: the clearance grows slower away from q
    length = min(2 * (options.clearance_m + ESCAPE_M - distance) / rate, options.range_rad)
    q_out = np.clip(q + length * gradient / rate, checker.lower, checker.upper)
    if checker.path_clearance(q, q_out, options.step_rad, stop_below_m=options.clearance_m)[0] > options.clearance_m:
        return np.array([q, q_out])
    return q[None]


def plan_clear_path(checker: ReachChecker, q_a: np.ndarray, q_b: np.ndarray,
                    options: MotionPlanningOptions = MotionPlanningOptions()) -> np.ndarray:
    """Waypoints (n, dof) from q_a to q_b whose straight pieces all keep the clearance; an end
    that lies just beyond the clearance is left (and reached) along the clearance's gradient."""
    for q, what in ((q_a, "start"), (q_b, "goal")):
        distance, pair = checker.clearance(q)
        if distance <= options.clearance_m:
            raise NoClearPath(f"the {what} configuration is {distance * 1000:.1f} mm from the cell ({pair}), "
                              f"within the {options.clearance_m * 1000:.0f} mm clearance")
    if checker.path_clearance(q_a, q_b, options.step_rad, stop_below_m=options.clearance_m)[0] > options.clearance_m:
        return np.array([q_a, q_b])
    leave, arrive = _escaped(checker, q_a, options), _escaped(checker, q_b, options)[::-1]
    q_a, q_b = leave[-1], arrive[0]
    if (len(leave) > 1 or len(arrive) > 1) and checker.path_clearance(
            q_a, q_b, options.step_rad, stop_below_m=options.clearance_m)[0] > options.clearance_m:
        middle = np.array([q_a, q_b])
    else:
        middle = _searched(checker, q_a, q_b, options)
    return np.concatenate([leave[:-1], middle, arrive[1:]])


def _searched(checker: ReachChecker, q_a: np.ndarray, q_b: np.ndarray, options: MotionPlanningOptions) -> np.ndarray:
    """RRT-Connect's path between two clear configurations, verified at the fine step."""
    ends_m = min(checker.clearance(q_a)[0], checker.clearance(q_b)[0])
    worst, searches = "", 0
    for searches in range(1, options.attempts + 1):
        waypoints = _ompl_path(checker, q_a, q_b, options, ends_m)
        if waypoints is None:
            # a search that finds nothing within its budget is not repeated: on the ci episode's scan
            # the 16 repeats of its 8 such searches found nothing either, at 30 s each
            break
        clearances = [checker.path_clearance(a, b, options.step_rad, stop_below_m=options.clearance_m)
                      for a, b in zip(waypoints[:-1], waypoints[1:])]
        distance, pair = min(clearances)
        if distance > options.clearance_m:
            return waypoints
        worst = f"; the last found passed {distance * 1000:.1f} mm from the cell ({pair}) between its checks"
    raise NoClearPath(f"no motion keeping {options.clearance_m * 1000:.0f} mm from the cell found in "
                      f"{searches} search{'es' if searches > 1 else ''} of {options.max_checks} checks{worst}")


def timed_motion(waypoints: np.ndarray, limits: JointLimits) -> JointTrajectory:
    """Rest-to-rest ruckig motions through the waypoints (each on its straight joint-space line)."""
    trajectory = plan_motion(waypoints[0], waypoints[1], limits)
    for a, b in zip(waypoints[1:-1], waypoints[2:]):
        trajectory = trajectory.then(plan_motion(a, b, limits))
    return trajectory
