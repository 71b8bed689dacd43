"""The scan executed by the simulated robot: collision-free transitions around obstacles, and
a stretch of the true seam scanned without touching the cell, within the joint limits."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from cell.motion.planning import MotionPlanningOptions, NoClearPath, plan_clear_path
from cell.motion.trajectory import SAMPLE_PERIOD_S, JointLimits, check_limits, plan_motion
from cell.scan.execute import (STEEP_HANDOVER_POSES, ScanExecutionOptions, Variant, _taken_whatever_follows,
                               _timed_pass, _variants, choose_run, varied)
from cell.scan.run import run_scan
from cell.sim.robot import RobotDescription
from weldmap.io.ground_truth import read_seam_csv
from weldmap.io.seam_map import SeamMap, SeamPolyline
from weldmap.scanplan import plan_scan, write_scan_path

from ...conftest import DEFAULT_SCENE


class WallChecker:
    """A 2-joint 'arm' in [-1, 1]^2 with a wall at |x| < 0.2, y < 0.8: the straight line from
    (-0.5, 0) to (0.5, 0) runs through it, the way round goes over its top."""

    lower, upper = np.array([-1.0, -1.0]), np.array([1.0, 1.0])

    def clearance(self, q: np.ndarray) -> tuple[float, str]:
        dx, dy = abs(q[0]) - 0.2, q[1] - 0.8
        outside = np.hypot(max(dx, 0.0), max(dy, 0.0))
        return (outside if (dx > 0 or dy > 0) else max(dx, dy)), "wall"

    def path_clearance(self, a: np.ndarray, b: np.ndarray, max_step_rad: float = 0.03,
                       stop_below_m: float = 0.0) -> tuple[float, str]:
        n = max(int(np.ceil(np.abs(b - a).max() / max_step_rad)), 1)
        return min(self.clearance(a + s * (b - a))[0] for s in np.linspace(0, 1, n + 1)), "wall"


def test_the_planner_goes_round_an_obstacle_the_straight_line_crosses():
    checker = WallChecker()
    a, b = np.array([-0.5, 0.0]), np.array([0.5, 0.0])
    assert checker.path_clearance(a, b)[0] < 0
    # the search checks its edges as finely as the verification: this wall is a distance field of
    # slope 1, so between the default 0.05 rad search checks a path could pass 35 mm closer
    waypoints = plan_clear_path(checker, a, b, MotionPlanningOptions(clearance_m=0.02, step_rad=0.01,
                                                                    search_step_rad=0.01))
    assert np.allclose(waypoints[0], a) and np.allclose(waypoints[-1], b) and len(waypoints) >= 3
    for p, q in zip(waypoints[:-1], waypoints[1:]):
        assert checker.path_clearance(p, q, 0.005)[0] > 0.02 - 0.005  # the checked step leaves a little slack
    assert waypoints[:, 1].max() > 0.8  # over the wall's top


def test_a_start_within_the_search_margin_but_clear_of_the_wall_is_planned_from():
    # 21 mm from the wall: outside the 20 mm clearance, inside the search's 3 mm margin above it
    a, b = np.array([-0.221, 0.0]), np.array([0.5, 0.0])
    options = MotionPlanningOptions(clearance_m=0.02, step_rad=0.01, search_step_rad=0.01)
    waypoints = plan_clear_path(WallChecker(), a, b, options)
    assert np.allclose(waypoints[0], a) and np.allclose(waypoints[-1], b) and waypoints[:, 1].max() > 0.8
    for p, q in zip(waypoints[:-1], waypoints[1:]):
        assert WallChecker().path_clearance(p, q, 0.005)[0] > 0.02 - 0.005


def test_a_start_inside_the_obstacle_is_refused():
    with pytest.raises(NoClearPath, match="start configuration"):
        plan_clear_path(WallChecker(), np.array([0.0, 0.0]), np.array([0.5, 0.0]))


class SplitChecker(WallChecker):
    """A wall across the whole joint box at |x| < 0.2: nothing joins its two sides."""

    def clearance(self, q: np.ndarray) -> tuple[float, str]:
        return abs(q[0]) - 0.2, "wall"


def test_a_search_that_finds_nothing_fails_at_once_instead_of_being_repeated():
    options = MotionPlanningOptions(clearance_m=0.02, max_checks=2000, attempts=3)
    with pytest.raises(NoClearPath, match="found in 1 search of"):
        plan_clear_path(SplitChecker(), np.array([-0.5, 0.0]), np.array([0.5, 0.0]), options)


class CountingSplitChecker(SplitChecker):
    def __init__(self) -> None:
        self.checks = 0

    def clearance(self, q: np.ndarray) -> tuple[float, str]:
        self.checks += 1
        return super().clearance(q)


@pytest.mark.parametrize("budget", [500, 4000])
def test_a_search_that_finds_nothing_stops_at_its_budget_of_checks(budget):
    checker = CountingSplitChecker()
    a, b = np.array([-0.5, 0.0]), np.array([0.5, 0.0])
    before = 2 + int(np.ceil(1.0 / 0.02)) + 1  # the ends, then the straight line at step_rad
    with pytest.raises(NoClearPath, match=f"1 search of {budget} checks"):
        plan_clear_path(checker, a, b, MotionPlanningOptions(clearance_m=0.02, max_checks=budget))
    # RRT-Connect asks for its termination between its extensions, each a handful of checks
    assert budget <= checker.checks - before <= budget + 50


def _joints(n_poses: int) -> np.ndarray:
    return np.zeros((n_poses, 6))


def test_a_tilted_variant_that_goes_further_gives_way_to_a_gentler_one_that_goes_far_enough():
    options = ScanExecutionOptions()
    gentle, steep = Variant(True, 35.0, 0.0), Variant(True, 35.0, -20.0)
    assert gentle.tilt_deg == pytest.approx(35.0) and steep.tilt_deg == pytest.approx(39.66, abs=0.01)
    assert steep.tilt_deg > options.refining_tilt_deg >= gentle.tilt_deg
    # the gentle one covers enough of the pass to be worth a split
    assert choose_run([(_joints(47), gentle), (_joints(146), steep)], 146, options)[1] == gentle
    # a shorter stretch within the refining tilt still comes before one leaning past it: the
    # steep one's profiles the refined seam would leave out
    assert choose_run([(_joints(STEEP_HANDOVER_POSES), gentle), (_joints(146), steep)], 146, options)[1] == gentle
    # a stretch too short to be worth its split: the steep one goes on
    assert choose_run([(_joints(STEEP_HANDOVER_POSES - 1), gentle), (_joints(146), steep)], 146, options)[1] == steep
    # and among runs within the refining tilt the gentlest long one, before a shorter gentler one
    mild = Variant(False, 10.0, 0.0)
    assert choose_run([(_joints(STEEP_HANDOVER_POSES), Variant()), (_joints(30), mild)], 146, options)[1] == mild
    # ... unless that stretch is the rest of the pass
    assert choose_run([(_joints(5), gentle), (_joints(5), steep)], 5, options)[1] == gentle
    # among runs long enough, the gentlest: the plan over a variant that goes further
    assert choose_run([(_joints(30), Variant()), (_joints(47), gentle)], 146, options)[1] == Variant()
    assert choose_run([(_joints(30), Variant(True)), (_joints(30), Variant())], 146, options)[1] == Variant(True)
    # none long enough: the longest, the first of equals
    assert choose_run([(_joints(8), Variant()), (_joints(12), gentle), (_joints(12), steep)], 146,
                      options)[1] == gentle
    assert choose_run([], 10, options) is None


def test_the_search_of_variants_stops_only_where_no_later_one_could_change_the_choice():
    options = ScanExecutionOptions()
    variants = _variants(options)
    rng = np.random.default_rng(3)
    stopped = 0
    for _ in range(300):
        remaining = int(rng.integers(5, 60))
        lengths = rng.integers(1, remaining + 1, len(variants))
        runs = [(_joints(int(n)), v) for n, v in zip(lengths, variants)]
        # where the search would stop after the first `seen` variants, the rest could not change the run taken
        for seen in range(1, len(variants)):
            if _taken_whatever_follows(runs[:seen], min(v.tilt_deg for v in variants[seen:]), remaining, options):
                stopped += 1
                assert choose_run(runs[:seen], remaining, options)[1] == choose_run(runs, remaining, options)[1]
                break
    assert stopped > 100  # the property was tried, not skipped


def _carrying(T: np.ndarray, variant_index: int) -> np.ndarray:
    """A stub's varied pose: T with the variant's index in its y (the stubs read it back)."""
    out = T.copy()
    out[1, 3] = variant_index
    return out


@pytest.mark.parametrize("gentle_from_pose", [12, None])
def test_a_pass_only_a_steep_variant_starts_hands_over_to_a_gentle_one_where_one_goes_on(monkeypatch,
                                                                                        gentle_from_pose):
    """60 poses: every steep variant reaches all of them, the gentle ones (the plan included) only
    from pose 12 on (or nowhere). The steep run ends at the first probed pose from which a gentle
    variant goes on (pose 15, probed every 5), and the gentle one scans the rest."""
    from types import SimpleNamespace

    from cell.scan import execute as scan_execution

    options = ScanExecutionOptions()
    n = 60

    def gentle_here(variant, k):
        return variant.tilt_deg > options.refining_tilt_deg or (gentle_from_pose is not None and k >= gentle_from_pose)

    variants = scan_execution._variants(options)

    def usable(checker, sight, T, q_near, options, rng):
        k = int(round(T[0, 3]))  # the test's poses carry their index in x, their variant's in y
        return [SimpleNamespace(q=np.full(6, k, float), success=True)] if gentle_here(variants[int(T[1, 3])], k) else []

    def goes_on(checker, sight, targets, k, q0, variant, options, standoff_m):
        length = len(targets) - k if gentle_here(variant, k) else 1
        return np.tile(q0, (length, 1))

    monkeypatch.setattr(scan_execution, "_usable_solutions", usable)
    monkeypatch.setattr(scan_execution, "_continue", goes_on)
    monkeypatch.setattr(scan_execution, "varied", lambda T, standoff_m, variant: _carrying(T, variants.index(variant)))
    targets = np.tile(np.eye(4), (n, 1, 1))
    targets[:, 0, 3] = np.arange(n)
    runs = scan_execution._solve_pass(None, None, targets, np.zeros(6), options, 0.1, np.random.default_rng(0))
    spans = [(run.first, run.last, run.variant.tilt_deg <= options.refining_tilt_deg) for run in runs]
    if gentle_from_pose is None:
        assert spans == [(0, n - 1, False)]  # no way back: the steep variant scans the whole pass
    else:
        assert spans == [(0, 14, False), (15, n - 1, True)]
        assert runs[1].variant == Variant()  # the plan itself, the gentlest


def test_runs_that_meet_within_a_pose_step_are_one_pass_and_the_others_split_it():
    from collections import deque

    from cell.scan.execute import PassRun, _joinable

    options = ScanExecutionOptions()
    step = options.max_joint_step_rad

    def run(first, last, start, end):
        q = np.linspace(np.full(6, start), np.full(6, end), last - first + 1)
        return PassRun(first, last, q, Variant(True, 10.0, 0.0))

    head = run(0, 9, 0.0, 0.5)
    runs = deque([run(10, 19, 0.5 + 0.9 * step, 1.0), run(20, 29, 1.0 + 1.1 * step, 2.0), run(30, 39, 2.0, 2.5)])
    joined = _joinable(runs, head, options, apart=set())
    assert [r.first for r in joined] == [10] and [r.first for r in runs] == [20, 30]  # a step too far ends the pass
    runs = deque([run(11, 19, 0.5, 1.0)])
    assert _joinable(runs, head, options, apart=set()) == [] and len(runs) == 1  # a pose left out between
    runs = deque([run(10, 19, 0.5, 1.0)])
    assert _joinable(runs, head, options, apart={10}) == []  # its joined pass touched the cell before


def test_a_pass_coming_under_the_clearance_by_a_join_is_split_there_and_only_there():
    """Three runs joined into one pass (poses 0-29): where the timed spline comes nearest the cell
    within JOIN_BOW_POSES of a join, the pass stops before that join; away from every join (or in a
    pass of one run) splitting would not take the spline off the cell."""
    from cell.scan.execute import JOIN_BOW_POSES, PassRun, _bowing_join

    joined = [PassRun(a, a + 9, None, Variant()) for a in (0, 10, 20)]
    q = np.linspace(np.zeros(6), np.ones(6), 30)
    between = 0.5 * (q[19] + q[20])  # the stretch from the second run into the third
    assert _bowing_join(joined, q, between) == 20
    assert _bowing_join(joined, q, q[9]) == 10 and _bowing_join(joined, q, q[10 + JOIN_BOW_POSES]) == 10
    assert _bowing_join(joined, q, q[10 + JOIN_BOW_POSES + 1]) is None  # mid-run: no join to blame
    assert _bowing_join(joined[:1], q[:10], q[9]) is None


def test_a_run_tilted_to_start_a_pass_hands_over_to_the_plan_where_the_plan_goes_on(monkeypatch):
    """40 poses: a variant tilted by 10 deg reaches them all, the plan only from pose 7 on; the
    tilted run gives way at the first probe after (pose 10), and the plan's run found there is the
    one that scans on (the search there is not asked again)."""
    from types import SimpleNamespace

    from cell.scan import execute as scan_execution

    options = ScanExecutionOptions()
    n, tilted = 40, Variant(False, 10.0, 0.0)
    searched_at = []

    def reaches(variant, k):
        return variant == tilted or (variant == Variant() and k >= 7)

    variants = [Variant(), tilted]

    def usable(checker, sight, T, q_near, options, rng):
        k = int(round(T[0, 3]))
        searched_at.append(k)
        return [SimpleNamespace(q=np.full(6, k, float), success=True)] if reaches(variants[int(T[1, 3])], k) else []

    def goes_on(checker, sight, targets, k, q0, variant, options, standoff_m):
        return np.tile(q0, (len(targets) - k if reaches(variant, k) else 1, 1))

    monkeypatch.setattr(scan_execution, "_usable_solutions", usable)
    monkeypatch.setattr(scan_execution, "_continue", goes_on)
    monkeypatch.setattr(scan_execution, "varied", lambda T, standoff_m, variant: _carrying(T, variants.index(variant)))
    monkeypatch.setattr(scan_execution, "_variants", lambda options: variants)
    targets = np.tile(np.eye(4), (n, 1, 1))
    targets[:, 0, 3] = np.arange(n)
    runs = scan_execution._solve_pass(None, None, targets, np.zeros(6), options, 0.1, np.random.default_rng(0))
    assert [(r.first, r.last, r.variant) for r in runs] == [(0, 9, tilted), (10, n - 1, Variant())]
    assert searched_at.count(10) == 1  # the probe's find at pose 10 was handed over, not searched for again


def test_a_variant_keeps_the_seam_point_and_leans_the_laser_by_its_tilt():
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.2, 0.3]
    seam_point = T[:3, 3] + 0.1 * T[:3, 2]
    for variant in (Variant(False, 20.0, 0.0), Variant(True, 35.0, -20.0), Variant(True, -35.0, 35.0)):
        V = varied(T, 0.1, variant)
        assert np.allclose(V[:3, 3] + 0.1 * V[:3, 2], seam_point)
        assert np.degrees(np.arccos(V[:3, 2] @ T[:3, 2])) == pytest.approx(variant.tilt_deg)


def _first_stretch(n_poses: int = 40):
    """(plan, its first pass cut to n_poses, retracting 50 mm back along the laser from the last)
    planned from the true seam of the tube."""
    truth = read_seam_csv(DEFAULT_SCENE / "seam.csv")
    points = truth.seam(0)
    # the butt joint's seam is a circle round the tube: its normals point away from the circle's centre
    centre = points.mean(axis=0)
    axis = np.linalg.svd(points - centre)[2][2]
    radial = (points - centre) - np.outer((points - centre) @ axis, axis)
    normals = radial / np.linalg.norm(radial, axis=1, keepdims=True)
    n = len(points)
    seam = SeamMap((SeamPolyline(points, True, np.full(n, 4), np.ones(n), np.full(n, 3e-4), normals),), "truth")
    plan = plan_scan(seam)
    first = plan.segments[0]
    retract = first.poses[n_poses - 1].copy()
    retract[:3, 3] -= 0.05 * retract[:3, 2]
    short = replace(first, poses=first.poses[:n_poses], time_s=first.time_s[:n_poses], arc_m=first.arc_m[:n_poses],
                    retract=retract, lateral_margin_m=first.lateral_margin_m[:n_poses])
    return plan, short


@pytest.mark.parametrize("n_poses", [2, 5, 60])
def test_a_timed_pass_keeps_every_limit_and_joins_the_moves_at_rest(n_poses):
    """Poses 50 ms apart that the plan's times would drive far past the arm's acceleration and
    jerk: the pass slows down, still meets every pose, and joined to ruckig's moves from and back
    to home the whole trajectory keeps within the limits."""
    robot = RobotDescription.by_name("ur5e")
    limits = JointLimits.of(robot, np.full(6, -2 * np.pi), np.full(6, 2 * np.pi))
    rng = np.random.default_rng(n_poses)
    q = 0.5 + np.cumsum(rng.normal(0.0, 0.04, (n_poses, 6)), axis=0)
    t = np.arange(n_poses) * 0.05
    timed, slowdown = _timed_pass(q, t, limits)
    assert slowdown > 1.0 and np.allclose(np.diff(timed.t_s), SAMPLE_PERIOD_S)
    on_pose = [np.abs(timed.q - qk).max(axis=1).min() for qk in q]
    assert max(on_pose) < 0.02 and np.abs(timed.q[[0, -1]] - q[[0, -1]]).max() < 1e-12
    assert np.abs(timed.qd[[0, -1]]).max() < 1e-9 and np.abs(timed.qdd[[0, -1]]).max() < 1e-9
    home = np.zeros(6)
    whole = plan_motion(home, q[0], limits).then(timed).then(plan_motion(q[-1], home, limits))
    report = check_limits(whole, limits)
    assert report.within(1e-3) and report.acceleration > 0.5  # slowed to the limits, not far beyond


@pytest.mark.slow
def test_a_stretch_of_the_true_seam_is_scanned_by_the_robot_without_collision(tmp_path):
    truth = read_seam_csv(DEFAULT_SCENE / "seam.csv")
    plan, short = _first_stretch()
    first = plan.segments[0]
    write_scan_path(replace(plan, segments=(short,)), tmp_path / "scan_path.json", tmp_path / "scan_path.csv")
    report = run_scan(tmp_path, DEFAULT_SCENE, max_segments=1)
    assert not report["collision"] and report["min_clearance_mm"] > 0 and report["within_joint_limits"]
    assert report["max_tracking_error_rad"] < 0.02 and report["n_profiles"] > 100
    # the stretch under the passes is covered: profile points within 0.8 mm of the true seam there
    scanned = np.load(tmp_path / "scan_execution" / "scan_profiles.npz")["points_workpiece_m"]
    stretch = truth.seam(0)[np.linalg.norm(truth.seam(0)[:, None] - (first.poses[5:35, :3, 3] + 0.1 *
                                                                     first.poses[5:35, :3, 2])[None], axis=2).min(1)
                            < 0.002]
    from scipy.spatial import cKDTree

    assert len(stretch) > 10
    assert np.mean(cKDTree(scanned).query(stretch)[0] <= 0.0008) >= 0.99
    exported = np.loadtxt(tmp_path / "scan_execution" / "joint_trajectory.csv", delimiter=",", skiprows=1)
    assert exported.shape[1] == 13 and np.all(np.diff(exported[:, 0]) > 0)
    assert json.loads((tmp_path / "scan_execution" / "executed_scan.json").read_text())["segments_executed"] == 1


@pytest.mark.slow
def test_poses_out_of_reach_are_listed_and_the_rest_is_scanned(tmp_path):
    plan, short = _first_stretch(24)
    poses = short.poses.copy()
    # three poses 3 m above the part: past the reach of the arm hanging over it (1.5 m above, the
    # scanner looking down from beside its base, is within it)
    poses[10:13, 2, 3] += 3.0
    write_scan_path(replace(plan, segments=(replace(short, poses=poses),)), tmp_path / "scan_path.json",
                    tmp_path / "scan_path.csv")
    report = run_scan(tmp_path, DEFAULT_SCENE, max_segments=1)
    skipped = [issue for issue in report["issues"] if "no collision-free IK solution" in issue]
    assert len(skipped) == 1 and skipped[0].startswith("segment 0, poses 10-12: ")  # a stretch, in one line
    assert skipped[0].endswith(f"({1000 * (short.arc_m[12] - short.arc_m[10]):.1f} mm of the pass)")
    assert any("split before pose 13" in issue for issue in report["issues"])
    assert not report["collision"] and report["within_joint_limits"] and report["n_profiles"] > 50


def test_a_line_leaving_a_configuration_just_beyond_the_clearance_is_shown_to_keep_it(default_cell):
    """From 3.04 mm off the cell (where a scan's pass can end), a bound taken from each sample
    alone, its samples at least a twentieth of the clearance apart, kept 2.9 mm at best: no
    motion from there could be shown to keep 3 mm. The line back the way it came moves away."""
    from cell.motion.reachability import ReachChecker

    checker = ReachChecker(default_cell, margin_m=0.05)
    q_home = default_cell.make_data().qpos[default_cell.qpos_indices].copy()
    rng = np.random.default_rng(3)
    q_far = next(q for q in (q_home + rng.uniform(-1.5, 1.5, 6) for _ in range(200)) if checker.clearance(q)[0] <= 0)
    lo, hi = 0.0, 1.0  # along home -> q_far: clear at lo, touching at hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if checker.clearance(q_home + mid * (q_far - q_home))[0] > 0.00304 else (lo, mid)
    q_near = q_home + lo * (q_far - q_home)
    assert checker.clearance(q_near)[0] == pytest.approx(0.00304, abs=2e-5)
    bound, _ = checker.path_clearance(q_near, q_home, stop_below_m=0.003)
    fine = min(checker.clearance(q_near + s * (q_home - q_near))[0] for s in np.linspace(0.0, 1.0, 601))
    assert 0.003 < bound <= fine + 1e-9
    # on into the cell the bound falls below the clearance, as the line does
    assert checker.path_clearance(q_near, q_far, stop_below_m=0.003)[0] < 0.003



def test_a_motion_from_a_hair_beyond_the_clearance_leaves_up_the_clearances_gradient(default_cell):
    """3.003 mm from the cell (a pass can end so, for a clearance of 3 mm): the way out first
    moves where the clearance grows fastest, then on; every piece keeps the clearance."""
    from cell.motion.planning import ESCAPE_M, MotionPlanningOptions, _escaped, plan_clear_path
    from cell.motion.reachability import ReachChecker

    checker = ReachChecker(default_cell, margin_m=0.05)
    q_home = default_cell.make_data().qpos[default_cell.qpos_indices].copy()
    rng = np.random.default_rng(3)
    q_far = next(q for q in (q_home + rng.uniform(-1.5, 1.5, 6) for _ in range(200)) if checker.clearance(q)[0] <= 0)
    lo, hi = 0.0, 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if checker.clearance(q_home + mid * (q_far - q_home))[0] > 0.003003 else (lo, mid)
    q_near = q_home + lo * (q_far - q_home)
    options = MotionPlanningOptions(clearance_m=0.003)
    out = _escaped(checker, q_near, options)
    assert len(out) == 2 and np.array_equal(out[0], q_near)
    assert checker.clearance(out[1])[0] >= 0.003 + ESCAPE_M and np.abs(out[1] - q_near).max() < 0.1
    assert len(_escaped(checker, q_home, options)) == 1  # far from the cell: nothing to leave
    waypoints = plan_clear_path(checker, q_near, q_home, options)
    assert np.array_equal(waypoints[0], q_near) and np.array_equal(waypoints[-1], q_home)
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        assert min(checker.clearance(a + s * (b - a))[0] for s in np.linspace(0.0, 1.0, 201)) > 0.003

def test_path_clearance_is_a_lower_bound_between_its_samples(default_cell):
    from cell.motion.reachability import ReachChecker

    checker = ReachChecker(default_cell, margin_m=0.05)
    q_home = default_cell.make_data().qpos[default_cell.qpos_indices].copy()
    rng = np.random.default_rng(1)
    near = 0
    for _ in range(8):
        q_a, q_b = q_home + rng.uniform(-0.8, 0.8, 6), q_home + rng.uniform(-0.8, 0.8, 6)
        bound, _ = checker.path_clearance(q_a, q_b, max_step_rad=0.05)
        fine = min(checker.clearance(q_a + s * (q_b - q_a))[0] for s in np.linspace(0.0, 1.0, 1201))
        if bound > 1e-4:
            assert bound <= fine + 1e-9, (bound, fine)
            near += fine < 0.03
        else:  # it found the line touching (a depth is not what it measures): so does the fine sampling
            assert fine < 0.002, (bound, fine)
    assert near >= 2  # some clear lines pass close to the cell, where the bound matters


def _verdicts_from_home(checker, q_home: np.ndarray, monkeypatch) -> tuple[list[bool], int]:
    """Whether each of 12 lines from home to random configurations (many into the cell) keeps
    5 mm, and the clearance queries that took."""
    rng = np.random.default_rng(7)
    ends = [q_home + rng.uniform(-1.5, 1.5, 6) for _ in range(12)]
    queries = []
    clearance = checker.clearance
    monkeypatch.setattr(checker, "clearance", lambda *a: queries.append(1) or clearance(*a))
    verdicts = [checker.path_clearance(q_home, q, stop_below_m=0.005)[0] >= 0.005 for q in ends]
    monkeypatch.setattr(checker, "clearance", clearance)
    return verdicts, len(queries)


def test_looking_ahead_ends_a_line_into_the_cell_sooner_with_the_same_answer(default_cell, monkeypatch):
    """Whether each line keeps 5 mm is the same with the look-ahead as with the bounds alone, for
    fewer clearance queries."""
    import cell.motion.reachability as reachability

    checker = reachability.ReachChecker(default_cell, margin_m=0.05)
    q_home = default_cell.make_data().qpos[default_cell.qpos_indices].copy()
    ahead, n_ahead = _verdicts_from_home(checker, q_home, monkeypatch)
    monkeypatch.setattr(reachability, "PROBE_WITHIN", 0.0)
    alone, n_alone = _verdicts_from_home(checker, q_home, monkeypatch)
    assert ahead == alone and 2 <= ahead.count(False) <= 10
    assert n_ahead < 0.8 * n_alone


def test_longer_steps_far_from_the_cell_give_the_same_answer(default_cell, monkeypatch):
    """Samples farther apart where the arm is far from the cell (FAR_MOVE_SHARE) leave every
    verdict as it was with the short steps throughout, for fewer clearance queries."""
    import cell.motion.reachability as reachability

    checker = reachability.ReachChecker(default_cell, margin_m=0.05)
    q_home = default_cell.make_data().qpos[default_cell.qpos_indices].copy()
    far, n_far = _verdicts_from_home(checker, q_home, monkeypatch)
    monkeypatch.setattr(reachability, "FAR_MOVE_SHARE", 0.25)
    short, n_short = _verdicts_from_home(checker, q_home, monkeypatch)
    assert far == short and far.count(True) >= 2
    assert n_far < 0.9 * n_short


def test_clearance_is_the_smallest_distance_over_every_pair(default_cell):
    """Leaving out the pairs whose bounding boxes lie beyond the horizon changes no answer: the
    same distance as measuring every pair, near the cell, in it and away from it."""
    import mujoco

    from cell.motion.reachability import ReachChecker

    checker = ReachChecker(default_cell)
    model, data = default_cell.model, checker.data
    q_home = default_cell.make_data().qpos[default_cell.qpos_indices].copy()
    rng = np.random.default_rng(5)
    distances = []
    for q in [q_home + rng.uniform(-1.5, 1.5, 6) for _ in range(150)]:
        for horizon in (0.01, 0.1):
            got = checker.clearance(q, horizon)[0]
            every = min(mujoco.mj_geomDistance(model, data, a, b, horizon, np.zeros(6)) for a, b in checker._pairs)
            assert got == every
            distances.append(got)
    distances = np.array(distances)
    assert (distances < 0).sum() >= 5 and ((distances > 0) & (distances < 0.01)).sum() >= 5


def test_a_planned_pose_whose_line_is_shadowed_is_passed_over_as_a_varied_one_is(monkeypatch):
    """The plan knows the seam, not the part round it: where the next rib shadows the bead from
    the planned pose, its IK solutions are not usable, and the variants are tried."""
    from types import SimpleNamespace

    from cell.scan import execute as scan_execution

    monkeypatch.setattr(scan_execution, "solve_ik_all", lambda *args: [SimpleNamespace(q=np.zeros(6), success=True)])
    checker = SimpleNamespace(kin=None, lower=None, upper=None, clearance=lambda q: (1.0, ""))

    class Sight:
        def __init__(self, clear: bool):
            self.clear = clear

        def sees(self, q: np.ndarray, T_world_scanner: np.ndarray) -> bool:
            return self.clear

    for variant in (Variant(), Variant(True, 10.0, 0.0)):
        for clear in (False, True):
            usable = scan_execution._usable_solutions(checker, Sight(clear), varied(np.eye(4), 0.1, variant),
                                                      np.zeros(6), ScanExecutionOptions(), None)
            assert len(usable) == int(clear)
