"""Executing a scan path on the simulated robot, with the laser scanner profiling along the way.

Every pose of a pass is solved by inverse kinematics for the scanner frame (the line's
direction fixed, so no free roll), the first from several seeds and each next one from its
predecessor, which keeps the arm on one branch; a joint step larger than ``max_joint_step_rad``
between neighbouring poses (a wrist flip) or a pose without a solution ends the pass there and
the rest is solved afresh, and both are reported. The pass is timed at the plan's constant
speed (slowed, and reported, where a joint would pass its velocity, acceleration or jerk
limit), interpolated with a quintic spline at rest at its ends, and joined to the others and to
the home pose by ruckig motions through the approach and retract poses, around the cell where
the straight joint-space line is not clear (``cell.motion.planning``). MuJoCo then simulates the
servos along the whole trajectory; every ``profile_every_steps`` simulation steps of a pass, the
scanner ray-casts a profile from where the simulated arm actually holds it (the pose its joint
encoders report).
"""

from __future__ import annotations

import functools
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np
from scipy.interpolate import BSpline, make_interp_spline
from scipy.spatial.transform import Rotation

from cell.errors import CellError
from cell.motion.ik import IKOptions, IKResult, follow, solve_ik_all
from cell.motion.planning import MotionPlanningOptions, NoClearPath, plan_clear_path, timed_motion
from cell.motion.reachability import ReachChecker
from cell.motion.trajectory import SAMPLE_PERIOD_S, JointLimits, JointTrajectory, check_limits
from cell.sensors.line_sight import LineSight
from cell.sensors.ray_scene import RayScene
from cell.sensors.scanner import RAY_GROUPS, scan_profile
from cell.sim.scanner_tool import SCANNER_BODY, SCANNER_SITE
from cell.sim.scene import Cell
from weldmap.scanplan import ScanSegment
from weldmap.seam.profiles import MAX_INCIDENCE_DEG

SCANNER_IK = IKOptions(frame="scanner", free_roll=False)  # the scanner frame, its roll about the laser held
CLEARANCE_HORIZON_M = 0.05
"""Clearances to the cell are measured out to this distance; beyond it a pose counts as clear."""


@dataclass(frozen=True)
class ScanExecutionOptions:
    max_joint_step_rad: float = 0.35
    """Largest joint step between neighbouring poses on one branch: a wrist flip or a change of
    elbow moves a joint by far more (around pi); the plan's poses turn quickly about the seam
    where it runs near the table, which takes steps of 0.1 rad and more."""
    clearance_m: float = 0.003
    """The arm and tools must keep this distance from the cell during the whole scan."""
    profile_every_steps: int = 2
    """Profiles every this many 2 ms simulation steps while scanning (250 Hz by default)."""
    min_profile_spacing_m: float = 5e-5
    """A profile is taken only once the middle of the laser line (standoff_m ahead of the scanner)
    has moved this far since the last one: where a pass starts or ends at rest, or slows down, the
    scanner would profile the same spot again and again, and the refined seam would count that
    spot many times over. At the plan's 20 mm/s two steps move it 80 um."""
    check_every_steps: int = 10
    side_tilts_deg: tuple[float, ...] = (10.0, -10.0, 20.0, -20.0, 35.0, -35.0)
    lead_tilts_deg: tuple[float, ...] = (10.0, -10.0, 20.0, -20.0, 35.0, -35.0)
    """Where the planned pose has no clear IK solution (a seam right below the base of an
    overhead arm lies inside the cylinder its wrist cannot enter; a tool would touch the table),
    the poses are turned about the laser and tilted about the seam and along it by these angles
    (see :class:`Variant`), and the stretch is reported. The tilts add to the laser's incidence
    on the bead, which the refined seam limits, so the steps are fine where tilts are small:
    where 10 deg is enough, 20 would leave out the profiles of a stretch whose plan already
    leans near that limit (by the table)."""
    refining_tilt_deg: float = MAX_INCIDENCE_DEG - 4.0
    """A variant that leans the laser further than this from the plan (tilted 35 deg about the
    seam and 20 along it: 39.7 deg) covers the seam, but the refined seam drops most of its
    profiles (weldmap/seam/profiles.py keeps those within MAX_INCIDENCE_DEG of the surface normal; this
    sits a margin under that limit, so it follows when the limit changes). A pass takes
    one only where no variant within this reaches min_refining_poses, nor STEEP_HANDOVER_POSES (see
    choose_run): a split costs less than a pass whose profiles the refinement leaves out."""
    min_refining_poses: int = 20
    """Consecutive poses (1 mm apart in the plan) worth a split of the pass for a variant within
    refining_tilt_deg, rather than going on with a steeper one."""
    variant_retries: int = 2
    """A stretch with no clear way in or out is solved again this many times, each time without
    the variants that failed at its start."""
    seed: int = 0
    """Seeds the IK restarts and the motion planner."""


@dataclass
class ExecutedScan:
    """What the simulated scan did. profiles: (points_scanner (P, 3), T_marker_scanner) in time order."""

    trajectory: JointTrajectory
    profiles: list = field(default_factory=list)
    profile_times_s: list = field(default_factory=list)
    """Simulated time of every profile, from the trajectory's start."""
    profile_segments: list = field(default_factory=list)
    """The segment (its index in the segments executed) every profile was taken on."""
    issues: list = field(default_factory=list)
    min_clearance_m: float = np.inf
    clearance_pair: str = ""
    max_tracking_error_rad: float = 0.0
    within_limits: bool = True
    scan_time_s: float = 0.0


@dataclass(frozen=True)
class Variant:
    """A change of a planned pose that keeps the laser line across the seam at the standoff:
    turned half a turn about the laser (the line reversed, the tools on the other side), tilted
    about the seam's direction (the bead seen from one side) and about the line (leading or
    lagging along the seam), all through the seam point."""

    flip: bool = False
    side_deg: float = 0.0
    lead_deg: float = 0.0

    @property
    def tilt_deg(self) -> float:
        """How far the laser leans from the planned one."""
        return float(np.degrees(np.arccos(np.clip(_turn(self)[2, 2], -1.0, 1.0))))

    def __str__(self) -> str:
        parts = (["turned half a turn about the laser"] if self.flip else []) + \
            ([f"tilted {self.side_deg:+.0f} deg about the seam"] if self.side_deg else []) + \
            ([f"leading {self.lead_deg:+.0f} deg along it"] if self.lead_deg else [])
        return ", ".join(parts) or "as planned"


@functools.cache
def _turn(variant: Variant) -> np.ndarray:
    """The variant's rotation about the scanner's own axes (read-only: one array per variant, which
    every pose solved with it turns by, thousands in a scan)."""
    R = Rotation.from_euler("ZYX", [180.0 if variant.flip else 0.0, variant.side_deg, variant.lead_deg],
                            degrees=True).as_matrix()
    R.setflags(write=False)
    return R


def varied(T_world_scanner: np.ndarray, standoff_m: float, variant: Variant) -> np.ndarray:
    if variant == Variant():
        return T_world_scanner
    seam_point = T_world_scanner[:3, 3] + standoff_m * T_world_scanner[:3, 2]
    R = T_world_scanner[:3, :3] @ _turn(variant)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, seam_point - standoff_m * R[:, 2]
    return T


def _variants(options: ScanExecutionOptions) -> list[Variant]:
    """As planned first, then by how far they lean the laser from the plan (not turned before
    turned, for equal leans)."""
    all_ = [Variant(flip, side, lead) for side in (0.0, *options.side_tilts_deg)
            for lead in (0.0, *options.lead_tilts_deg) for flip in (False, True)]
    return sorted(all_, key=lambda v: (round(v.tilt_deg, 6), v.flip))


def _continue(checker: ReachChecker, sight: LineSight, targets: np.ndarray, k: int, q0: np.ndarray,
              variant: Variant, options: ScanExecutionOptions, standoff_m: float) -> np.ndarray:
    """Joint positions (n, dof) for poses k, k+1, ... as long as each follows from the previous
    one on the same branch, keeps the clearance and sees the seam (LineSight)."""
    qs = [q0]
    for j in range(k + 1, len(targets)):
        T = varied(targets[j], standoff_m, variant)
        r = follow(checker.kin, T, qs[-1], checker.lower, checker.upper, SCANNER_IK)
        if not r.success or np.abs(r.q - qs[-1]).max() > options.max_joint_step_rad or \
                checker.clearance(r.q)[0] <= options.clearance_m or not sight.sees(r.q, T):
            break
        qs.append(r.q)
    return np.array(qs)


STEEP_HANDOVER_POSES = 5
"""A run leaning within ScanExecutionOptions.refining_tilt_deg this long (or to the end of the pass)
is taken before a longer one leaning past it, whose profiles the refined seam would mostly leave
out. Round the 8 mm corners of rectangular tubes lying on the table the plan's poses were out of
reach and only a variant tilted 35 deg about the seam and 20 along it went on for 20 poses; the
refined seams of four such tubes described 87-96 % of their seams, with shorter gentle runs
96-98 % (the executed scans of 40 parts no training saw replayed: one pipe's 94.3 -> 95.1 %, the
other 35 the same)."""


def choose_run(candidates: list[tuple[np.ndarray, Variant]], remaining: int, options: ScanExecutionOptions
               ) -> tuple[np.ndarray, Variant] | None:
    """Of the (q (n, dof), variant) runs that start at the same pose, with remaining poses left in
    the pass: the gentlest of those that cover options.min_refining_poses or the rest of the
    pass (the first of equals: the plan before its variants) where it leans within
    options.refining_tilt_deg; else the longest of the runs within it that cover
    STEEP_HANDOVER_POSES; else the gentlest long one; else the longest. A tilt costs the
    profiles incidence, a run too short to be worth its split a stop and a turn, and a run
    leaning past refining_tilt_deg the refined seam along all of it."""
    if not candidates:
        return None

    def covering(runs: list[tuple[np.ndarray, Variant]], poses: int) -> list[tuple[np.ndarray, Variant]]:
        return [c for c in runs if len(c[0]) >= min(poses, remaining)]

    long_enough = covering(candidates, options.min_refining_poses)
    gentlest = min(long_enough, key=lambda c: c[1].tilt_deg, default=None)
    if gentlest is not None and gentlest[1].tilt_deg <= options.refining_tilt_deg:
        return gentlest
    refining = covering([c for c in candidates if c[1].tilt_deg <= options.refining_tilt_deg], STEEP_HANDOVER_POSES)
    if refining:
        return max(refining, key=lambda c: len(c[0]))
    return gentlest if gentlest is not None else max(candidates, key=lambda c: len(c[0]))


def _taken_whatever_follows(candidates: list[tuple[np.ndarray, Variant]], least_lean_deg: float, remaining: int,
                            options: ScanExecutionOptions) -> bool:
    """Whether choose_run takes one of candidates whatever runs of variants leaning least_lean_deg
    or more are added: one leaning within options.refining_tilt_deg and no more than those covers
    options.min_refining_poses or the rest of the pass, and choose_run takes the gentlest such
    run, the first of equals. A pass whose planned poses are out of reach was solved for every
    variant at each pose where one of its runs ended, most of them leaning far more than the one
    taken."""
    return any(len(qs) >= min(options.min_refining_poses, remaining)
               and variant.tilt_deg <= min(options.refining_tilt_deg, least_lean_deg) for qs, variant in candidates)


@dataclass(frozen=True)
class PassRun:
    """Poses first..last (indices into the pass) reached on one branch with one variant: q (n, dof)
    the joint positions of each, None where no variant has a collision-free solution that sees
    the seam (then first == last)."""

    first: int
    last: int
    q: np.ndarray | None
    variant: Variant


def _joinable(runs: deque[PassRun], run: PassRun, options: ScanExecutionOptions, apart: set[int]) -> list[PassRun]:
    """The runs at the head of runs that go on from run without a stop, taken off it: each starts
    at the pose after the one before ends, and its first joint positions are within a pose step
    (options.max_joint_step_rad) of those; runs starting at a pose in apart are not joined. The
    variant then changes in the pass, as the joints move between two poses of one run; a stop, a
    retract and a new approach would cost more time and, near the cell, a way in or out that may
    not be found."""
    joined: list[PassRun] = []
    previous = run
    while runs and runs[0].q is not None and runs[0].first == previous.last + 1 and runs[0].first not in apart and \
            np.abs(runs[0].q[0] - previous.q[-1]).max() <= options.max_joint_step_rad:
        previous = runs.popleft()
        joined.append(previous)
    return joined


JOIN_BOW_POSES = 3
"""Where two runs join in a pass, the joints turn by up to a pose step over one stretch of the timed
spline, which bows there and settles within a few poses: a quintic interpolant's response to a kink
falls below a tenth three knots on. A pass coming under the clearance this near a join is split
there (on an S-shaped web's scan, 1 mm from the join of two variants: 2.19 mm from the table,
against 3.22 mm at the nearest pose)."""


def _bowing_join(joined: Sequence[PassRun], q: np.ndarray, q_closest: np.ndarray) -> int | None:
    """The first pose of the run in joined (one pass, its poses' joint positions q (n, dof)) that
    the pass should stop before, its timed spline coming nearest the cell at q_closest: the join
    nearest the pose closest to q_closest, where it lies within JOIN_BOW_POSES; None otherwise."""
    if len(joined) < 2:
        return None
    nearest_pose = joined[0].first + int(np.argmin(np.abs(q - q_closest).max(axis=1)))
    join = min((r.first for r in joined[1:]), key=lambda first: abs(first - nearest_pose))
    # the stretch that bows runs from the pose before the join to the join's first pose
    return join if min(abs(nearest_pose - join), abs(nearest_pose - (join - 1))) <= JOIN_BOW_POSES else None


def _solve_pass(checker: ReachChecker, sight: LineSight, targets: np.ndarray, q_start: np.ndarray,
                options: ScanExecutionOptions, standoff_m: float, rng: np.random.Generator, first_index: int = 0,
                exclude_first: frozenset[Variant] = frozenset()) -> list[PassRun]:
    """The runs of consecutive poses on one branch each that cover the pass; indices count from
    first_index. At the start of a run every such variant (the first run: but those in
    exclude_first) is followed as far as it goes, and choose_run keeps one; a tilted run ends
    where _gentler_from finds a gentler one going on, which is then among the next choices."""
    runs, k = [], 0
    handed_over: list[tuple[np.ndarray, Variant]] = []  # the gentler run that ended the last one
    variants = _variants(options)
    # the least lean of the variants from each one on (sorted by rounded lean: not quite monotonic)
    least_lean_after = np.minimum.accumulate([v.tilt_deg for v in variants][::-1])[::-1]
    while k < len(targets):
        candidates, handed_over = handed_over, []
        for variant, least_lean in zip(variants, least_lean_after):
            if any(k + len(qs) == len(targets) for qs, _ in candidates):
                break  # the rest of the pass on one branch: nothing can do better
            if _taken_whatever_follows(candidates, least_lean, len(targets) - k, options):
                break
            if k == 0 and variant in exclude_first:
                continue
            T = varied(targets[k], standoff_m, variant)
            solutions = _usable_solutions(checker, sight, T, q_start, options, rng)
            candidates += [(_continue(checker, sight, targets, k, solution.q, variant, options, standoff_m), variant)
                           for solution in solutions[:2]]
        best = choose_run(candidates, len(targets) - k, options)
        if best is None:
            runs.append(PassRun(first_index + k, first_index + k, None, Variant()))
            k += 1
            continue
        qs, variant = best
        if variant.tilt_deg > 0.0:
            gentler = _gentler_from(checker, sight, targets, k, qs, variant, options, standoff_m, rng)
            if gentler is not None:
                qs, handed_over = qs[:gentler[0] - k], [gentler[1]]
        runs.append(PassRun(first_index + k, first_index + k + len(qs) - 1, qs, variant))
        q_start, k = qs[-1], k + len(qs)
    return runs


GENTLE_PROBE_POSES = 5
"""A tilted run is probed for a way back to a gentler variant every this many poses."""
GENTLER_BY_DEG = 10.0
"""A tilted run hands over to a variant that leans the laser at least this much less: where the two
runs' joints do not meet within a pose step the hand-over splits the pass (a stop, a retract and
an approach), which a few degrees are not worth."""


def _gentler_from(checker: ReachChecker, sight: LineSight, targets: np.ndarray, k: int, qs: np.ndarray,
                  variant: Variant, options: ScanExecutionOptions, standoff_m: float, rng: np.random.Generator
                  ) -> tuple[int, tuple[np.ndarray, Variant]] | None:
    """Where a run of a tilted variant (poses k .. k + len(qs) - 1) should end, and the run that
    takes over there: the first probed pose from which a gentler variant within
    options.refining_tilt_deg (the plan itself first) goes on for options.min_refining_poses
    poses (STEEP_HANDOVER_POSES where the run leans past refining_tilt_deg), or to the end of the
    pass; None where none does. A tilt is a way round an obstacle, not a better pose: without
    this a variant needed for a pass's first poses would keep its tilt all along, the laser
    further from the surface normal than planned (near the table, past what the refined seam
    keeps) or a fillet's bead seen from one side. The run found is handed over as it is, since IK
    restarts are random and a new search from that pose might not find it again."""
    gentle = [v for v in _variants(options)
              if round(variant.tilt_deg - v.tilt_deg, 6) >= GENTLER_BY_DEG and v.tilt_deg <= options.refining_tilt_deg]
    worth = options.min_refining_poses if variant.tilt_deg <= options.refining_tilt_deg else STEEP_HANDOVER_POSES
    for j in range(k + GENTLE_PROBE_POSES, k + len(qs), GENTLE_PROBE_POSES):
        needed = min(worth, len(targets) - j)
        for gentler in gentle:
            T = varied(targets[j], standoff_m, gentler)
            for r in _usable_solutions(checker, sight, T, qs[j - k], options, rng)[:2]:
                run = _continue(checker, sight, targets, j, r.q, gentler, options, standoff_m)
                if len(run) >= needed:
                    return j, (run, gentler)
    return None


def _usable_solutions(checker: ReachChecker, sight: LineSight, T: np.ndarray, q_near: np.ndarray,
                      options: ScanExecutionOptions, rng: np.random.Generator) -> list[IKResult]:
    """The IK solutions for the scanner pose T, nearest q_near first, that keep the clearance and
    see the seam: the planned pose too, for the plan knows the seam, not the part round it
    (between ribs 40 mm tall and 50 mm apart, the fillet's normal put the laser where the next
    rib shadowed the bead, and a pass scanned a quarter of its seam)."""
    return [r for r in solve_ik_all(checker.kin, T, q_near, checker.lower, checker.upper, rng, SCANNER_IK)
            if r.success and checker.clearance(r.q)[0] > options.clearance_m and sight.sees(r.q, T)]


BACK_OFF_M = 0.03


def _backed_off(T: np.ndarray, distance_m: float) -> np.ndarray:
    out = T.copy()
    out[:3, 3] -= distance_m * T[:3, 2]
    return out


def _clear_solution(checker: ReachChecker, T: np.ndarray, q_near: np.ndarray, options: ScanExecutionOptions,
                    max_step_rad: float) -> np.ndarray | None:
    """The configuration for T reached from q_near within max_step_rad on every joint and with
    the clearance; None where there is none."""
    r = follow(checker.kin, T, q_near, checker.lower, checker.upper, SCANNER_IK)
    if r.success and np.abs(r.q - q_near).max() < max_step_rad and checker.clearance(r.q)[0] > options.clearance_m:
        return r.q
    return None


def _solve_near(checker: ReachChecker, T: np.ndarray, q_near: np.ndarray, options: ScanExecutionOptions) -> np.ndarray:
    """The configuration for T reached from q_near, or q_near itself where none is clear."""
    q = _clear_solution(checker, T, q_near, options, max_step_rad=0.5)
    return q_near if q is None else q


LIFT_M = 0.15


def _lifted(checker: ReachChecker, q: np.ndarray, options: ScanExecutionOptions) -> np.ndarray | None:
    """The configuration holding the scanner LIFT_M higher (world z) in the same orientation,
    reached from q; None where there is none with the clearance."""
    T = checker.kin.forward(q, "scanner")
    T[2, 3] += LIFT_M
    return _clear_solution(checker, T, q, options, max_step_rad=1.0)


def _transition(checker: ReachChecker, q_a: np.ndarray, q_b: np.ndarray, limits: JointLimits,
                options: ScanExecutionOptions, issues: list[str], what: str) -> JointTrajectory | None:
    """A collision-free motion from rest at q_a to rest at q_b, or None, reported, where none was
    found: the arm never moves through the cell. Tried in order: the straight joint line, the
    way over the part (lift the scanner LIFT_M, cross above, lower it: near the part a direct
    search often finds no way between two tool orientations), and a search between the two."""
    planning = MotionPlanningOptions(clearance_m=options.clearance_m, seed=options.seed)
    if checker.path_clearance(q_a, q_b, planning.step_rad, stop_below_m=options.clearance_m)[0] > options.clearance_m:
        return timed_motion(np.array([q_a, q_b]), limits)
    up_a, up_b = _lifted(checker, q_a, options), _lifted(checker, q_b, options)
    if up_a is not None and up_b is not None:
        try:
            # one short search per leg: the legs mostly run straight, and a failed way over
            # must not cost much before the direct search
            quick = replace(planning, attempts=1, max_checks=planning.max_checks // 3)
            legs = [plan_clear_path(checker, a, b, quick) for a, b in ((q_a, up_a), (up_a, up_b), (up_b, q_b))]
            return timed_motion(np.concatenate([legs[0], legs[1][1:], legs[2][1:]]), limits)
        except NoClearPath:
            pass
    try:
        return timed_motion(plan_clear_path(checker, q_a, q_b, planning), limits)
    except NoClearPath as err:
        issues.append(f"{what}: {err}")
        return None


LIMIT_SHARE = 0.95
"""The timed pass keeps every joint within this share of its velocity, acceleration and jerk
limits: the spline is sampled every simulation step, and between the samples it may rise a
little above them."""

TIMING_ROUNDS = 20
"""Rounds of local slowdown before what is left over slows the whole pass uniformly."""


def _timed_pass(q: np.ndarray, t: np.ndarray, limits: JointLimits) -> tuple[JointTrajectory, float]:
    """The pass through the poses at the plan's times, slowed down only between the poses where a
    joint would pass LIMIT_SHARE of its velocity, acceleration or jerk limit; (trajectory
    sampled every simulation step, the largest slowdown).

    A quintic spline at rest at both ends, its acceleration zero there too: it joins the
    rest-to-rest ruckig moves with continuous acceleration, which a jerk limit needs. Slowing
    a stretch by s divides its velocity by s, its acceleration by s^2 and its jerk by s^3; the
    spline's shape shifts when only some stretches slow down, so the rounds repeat, and a
    uniform slowdown of the whole pass, which is exact, settles what is left."""
    if len(q) < 2:
        z = np.zeros((1, q.shape[1]))
        return JointTrajectory(np.zeros(1), q[:1], z, z), 1.0
    dt = np.diff(t)
    stretch = np.ones(len(dt))
    for round_ in range(TIMING_ROUNDS + 1):
        spline, knots, ts = _rest_spline(q, dt * stretch)
        need = _needed_slowdown(spline, knots, ts, limits)
        if need.max() <= 1.0:
            break
        stretch *= need.max() if round_ == TIMING_ROUNDS else np.maximum(need, 1.0)
    else:
        # the last round's uniform slowdown is exact but not yet fitted
        spline, _, ts = _rest_spline(q, dt * stretch)
    return JointTrajectory(ts, spline(ts), spline(ts, 1), spline(ts, 2)), float(stretch.max())


def _rest_spline(q: np.ndarray, dt: np.ndarray) -> tuple[BSpline, np.ndarray, np.ndarray]:
    """(quintic spline through q at rest at both ends, its knot times, its samples' times): the
    duration rounded up to whole simulation steps, so that every sample lies a period apart."""
    knots = np.concatenate([[0.0], np.cumsum(dt)])
    steps = max(1, int(np.ceil(knots[-1] / SAMPLE_PERIOD_S - 1e-9)))
    knots = knots * (steps * SAMPLE_PERIOD_S / knots[-1])
    rest = [(1, np.zeros(q.shape[1])), (2, np.zeros(q.shape[1]))]
    spline = make_interp_spline(knots, q, k=5, bc_type=(rest, rest))
    return spline, knots, np.arange(steps + 1) * SAMPLE_PERIOD_S


def _needed_slowdown(spline: BSpline, knots: np.ndarray, ts: np.ndarray, limits: JointLimits) -> np.ndarray:
    """Per stretch between poses, the slowdown that brings its worst sample within LIMIT_SHARE of
    every limit (<= 1 where it is within already)."""
    ratio = np.max(np.maximum.reduce([np.abs(spline(ts, 1)) / (LIMIT_SHARE * limits.velocity),
                                      np.sqrt(np.abs(spline(ts, 2)) / (LIMIT_SHARE * limits.acceleration)),
                                      np.cbrt(np.abs(spline(ts, 3)) / (LIMIT_SHARE * limits.jerk))]), axis=1)
    stretch_of = np.clip(np.searchsorted(knots, ts, side="right") - 1, 0, len(knots) - 2)
    need = np.zeros(len(knots) - 1)
    np.maximum.at(need, stretch_of, ratio)
    return need


def execute_scan(cell: Cell, segments: Sequence[ScanSegment],
                 options: ScanExecutionOptions = ScanExecutionOptions(),
                 rng: np.random.Generator | None = None,
                 on_profile: Callable[[np.ndarray], None] | None = None) -> ExecutedScan:
    """Plan and simulate the scan of the planned segments (their poses T_marker_scanner in the
    workpiece's marker frame). on_profile: called with each profile's points in the scanner's
    frame as the simulation takes it (work on the profiles can start before the scan ends)."""
    if cell.scanner is None:
        raise ValueError("the cell carries no scanner: load it with load_cell(..., scanner=ScannerSpec())")
    rng = rng or np.random.default_rng(0)
    checker = ReachChecker(cell, margin_m=CLEARANCE_HORIZON_M)
    sight = LineSight(cell)
    limits = JointLimits.of(cell.robot, checker.lower, checker.upper)
    data = cell.make_data()
    T_world_wp = cell.T_world_workpiece(data)
    q_home = data.qpos[cell.qpos_indices].copy()
    issues: list[str] = []
    pieces: list[tuple[JointTrajectory, int]] = []  # with the segment a pass scans, -1 for a move
    q_now = q_home
    for s, seg in enumerate(segments):
        targets = np.einsum("ij,kjl->kil", T_world_wp, seg.poses)
        n_poses = len(targets)
        runs = deque(_solve_pass(checker, sight, targets, q_now, options, cell.scanner.standoff_m, rng))
        failed_at: dict[int, set[Variant]] = {}
        apart: set[int] = set()  # first poses of runs whose joined pass came under the clearance
        while runs:
            run = runs.popleft()
            if run.q is None:
                # one line for a stretch: the poses out of reach near the table come by the dozen
                last = run.last
                while runs and runs[0].q is None and runs[0].first == last + 1:
                    last = runs.popleft().last
                where = f"pose {run.first}" if last == run.first else f"poses {run.first}-{last}"
                length_mm = 1000.0 * float(seg.arc_m[last] - seg.arc_m[run.first])
                issues.append(f"segment {s}, {where}: no collision-free IK solution that sees the seam, skipped"
                              + (f" ({length_mm:.1f} mm of the pass)" if last > run.first else ""))
                continue
            reported = len(issues)
            joined = [run, *_joinable(runs, run, options, apart)]
            first, last, variant = run.first, joined[-1].last, run.variant
            q = np.concatenate([r.q for r in joined])
            for r in joined:
                if r.variant != Variant():
                    issues.append(f"segment {s}, poses {r.first}-{r.last}: {r.variant} to reach them")
            if first > 0:
                issues.append(f"segment {s}: the pass is split before pose {first} (a new branch or variant)")
            standoff = cell.scanner.standoff_m
            # in and out along the laser: the segment's own approach and retract at its ends, a
            # 30 mm back-off where a split pass stops and starts again
            # the plan's approach and retract lie out along the laser from the end poses: the
            # variant turns them about the same seam point
            approach_m = float(np.linalg.norm(seg.approach[:3, 3] - seg.poses[0][:3, 3]))
            retract_m = float(np.linalg.norm(seg.retract[:3, 3] - seg.poses[-1][:3, 3]))
            enter = varied(T_world_wp @ seg.approach, standoff + approach_m, variant) if first == 0 else \
                _backed_off(varied(targets[first], standoff, variant), BACK_OFF_M)
            leave = varied(T_world_wp @ seg.retract, standoff + retract_m, joined[-1].variant) \
                if last == n_poses - 1 else _backed_off(varied(targets[last], standoff, joined[-1].variant), BACK_OFF_M)
            q_enter = _solve_near(checker, enter, q[0], options)
            q_leave = _solve_near(checker, leave, q[-1], options)
            moves = [_transition(checker, q_now, q_enter, limits, options, issues,
                                 f"segment {s}, to the approach of pose {first}")]
            if q_enter is not q[0]:
                moves.append(_transition(checker, q_enter, q[0], limits, options, issues,
                                         f"segment {s}, approaching pose {first}"))
            exit_move = _transition(checker, q[-1], q_leave, limits, options, issues,
                                    f"segment {s}, retracting after pose {last}") if q_leave is not q[-1] else None
            if any(m is None for m in moves) or (q_leave is not q[-1] and exit_move is None):
                failed = failed_at.setdefault(first, set())
                failed.add(variant)
                if len(failed) <= options.variant_retries:
                    again = _solve_pass(checker, sight, targets[first:last + 1], q_now, options,
                                        cell.scanner.standoff_m, rng, first_index=first, exclude_first=frozenset(failed))
                    if again and again[0].q is not None:
                        issues.append(f"segment {s}, poses {first}-{last}: no clear way in or out with this variant, "
                                      "solved again without it")
                        runs.extendleft(reversed(again))
                        continue
                issues.append(f"segment {s}, poses {first}-{last}: not scanned (no clear way in or out)")
                continue
            times = seg.time_s[first:last + 1]
            timed, slowdown = _timed_pass(q, times, limits)
            # the spline between the poses is checked too: it may bow towards the cell
            checked = timed.q[::options.check_every_steps]
            clearances = np.array([checker.clearance(qk)[0] for qk in checked])
            between = float(clearances.min())
            split = _bowing_join(joined, q, checked[int(np.argmin(clearances))]) \
                if between < options.clearance_m else None
            if split is not None or (len(joined) > 1 and between <= 0):
                # the joints' way from one variant to the next bows towards the cell: stop between
                # them (all of them where the pass touches the cell away from every join)
                apart.update([split] if split is not None else [r.first for r in joined[1:]])
                runs.extendleft(reversed(joined))
                del issues[reported:]
                continue
            if between <= 0:
                issues.append(f"segment {s}, poses {first}-{last}: not scanned (the timed pass touches the cell)")
                continue
            if slowdown > 1.0:
                issues.append(f"segment {s}, poses {first}-{last}: scanned up to {slowdown:.2f} times slower than planned "
                              "to keep the joints within their limits")
            if between < options.clearance_m:
                issues.append(f"segment {s}, poses {first}-{last}: the pass comes {between * 1000:.1f} mm from the cell")
            pieces.extend((m, -1) for m in moves)
            pieces.append((timed, s))
            if exit_move is not None:
                pieces.append((exit_move, -1))
            q_now = q_leave
    home = _transition(checker, q_now, q_home, limits, options, issues, "back home")
    if home is not None:
        pieces.append((home, -1))
    if not pieces:
        raise CellError("no pass of the scan path could be executed: " + "; ".join(issues[-3:]))
    trajectory, segment_of_sample = pieces[0][0], np.full(len(pieces[0][0].t_s), pieces[0][1])
    for piece, segment in pieces[1:]:
        trajectory = trajectory.then(piece)
        segment_of_sample = np.concatenate([segment_of_sample, np.full(len(piece.t_s) - 1, segment)])
    result = ExecutedScan(trajectory, issues=issues)
    result.within_limits = check_limits(trajectory, limits).within(1e-3)
    _simulate(cell, checker, trajectory, segment_of_sample, options, rng, result, on_profile)
    return result


def _simulate(cell: Cell, checker: ReachChecker, traj: JointTrajectory, segment_of_sample: np.ndarray,
              options: ScanExecutionOptions, rng: np.random.Generator, result: ExecutedScan,
              on_profile: Callable[[np.ndarray], None] | None) -> None:
    """The trajectory stepped by MuJoCo's servos, profiles taken where segment_of_sample (T,) names the
    segment a pass scans (-1 on the moves between)."""
    model = cell.model
    data = cell.make_data()
    data.qpos[cell.qpos_indices] = traj.q[0]
    mujoco.mj_forward(model, data)
    T_wp_world = np.linalg.inv(cell.T_world_workpiece(data))
    site = model.site(SCANNER_SITE).id
    scanner_body = model.body(SCANNER_BODY).id
    # one thread: the other core finds the beads of the profiles (cell.scan.side_beads)
    scene = RayScene(model, data, RAY_GROUPS, threads=1)
    scan_steps = 0
    last_middle = None  # where the last profile's line crossed the seam (world frame)
    for k in range(len(traj.t_s) - 1):
        cell.command(data, traj.q[k], traj.qd[k], traj.qdd[k])
        mujoco.mj_step(model, data)
        q = data.qpos[cell.qpos_indices]
        result.max_tracking_error_rad = max(result.max_tracking_error_rad, float(np.abs(q - traj.q[k + 1]).max()))
        if k % options.check_every_steps == 0:
            distance, pair = checker.clearance(q.copy())
            if distance < result.min_clearance_m:
                result.min_clearance_m, result.clearance_pair = distance, pair
        if segment_of_sample[k + 1] >= 0:
            scan_steps += 1
            if scan_steps % options.profile_every_steps == 0:
                T_world_scanner = np.eye(4)
                T_world_scanner[:3, :3] = data.site_xmat[site].reshape(3, 3)
                T_world_scanner[:3, 3] = data.site_xpos[site]
                line_middle = T_world_scanner[:3, 3] + cell.scanner.standoff_m * T_world_scanner[:3, 2]
                if last_middle is not None and np.linalg.norm(line_middle - last_middle) < options.min_profile_spacing_m:
                    continue
                last_middle = line_middle
                profile = scan_profile(model, data, T_world_scanner, cell.scanner, rng, scanner_body, scene)
                result.profiles.append((profile.points_scanner_m, T_wp_world @ T_world_scanner))
                result.profile_times_s.append(float(data.time))
                result.profile_segments.append(int(segment_of_sample[k + 1]))
                if on_profile is not None:
                    on_profile(profile.points_scanner_m)
    result.scan_time_s = scan_steps * model.opt.timestep
