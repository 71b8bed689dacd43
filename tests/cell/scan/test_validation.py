"""A scan path from the true seam covers it; one shifted sideways loses it as the line length predicts."""

from __future__ import annotations

import numpy as np
import pytest

from cell.scan.validation import validate_scan
from cell.sensors.scanner import ScannerSpec
from cell.sim.scene import load_cell
from weldmap.io.ground_truth import read_seam_csv
from weldmap.io.seam_map import SeamMap, SeamPolyline
from weldmap.scanplan import ScanPlanOptions, plan_scan

from ...conftest import REPO

SCENE = REPO / "scenes" / "t_joint_fillet"
NORMAL = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)  # seam 0 lies in the +y corner: the bisector faces +y, +z


@pytest.fixture(scope="module")
def t_joint():
    return load_cell(SCENE)


def _seam(shift_m: float, step: int = 4) -> SeamMap:
    points = read_seam_csv(SCENE / "seam.csv").seam(0)[::step]
    tangent = points[-1] - points[0]
    tangent /= np.linalg.norm(tangent)
    across = np.cross(NORMAL, tangent)  # the scanner's x: along the laser line
    n = len(points)
    return SeamMap((SeamPolyline(points + shift_m * across, False, np.full(n, 4), np.ones(n), np.full(n, 3e-4),
                                 np.tile(NORMAL, (n, 1))),), "hybrid")


def _coverage(cell, seam_map: SeamMap, spec: ScannerSpec) -> float:
    options = ScanPlanOptions(standoff_m=spec.standoff_m, line_length_m=spec.line_length_m, spacing_m=0.001,
                              bead_half_width_m=0.0)
    plan = plan_scan(seam_map, options)
    return validate_scan(cell, SCENE, [s.poses for s in plan.segments], spec, tolerance_m=0.0006).coverage


@pytest.mark.slow
def test_a_path_from_the_true_seam_covers_it(t_joint):
    spec = ScannerSpec(points_per_profile=640)
    truth = read_seam_csv(SCENE / "seam.csv")
    covered = validate_scan(t_joint, SCENE, [s.poses for s in plan_scan(_seam(0.0), ScanPlanOptions(
        spacing_m=0.002)).segments], spec, tolerance_m=0.0012).covered
    seam0 = truth.seam_id[~truth.hidden] == 0
    assert covered[seam0].mean() > 0.99


@pytest.mark.slow
@pytest.mark.parametrize("shift_mm, covered", [(3.5, True), (5.5, False)])
def test_a_sideways_shift_loses_the_seam_once_it_leaves_the_line(t_joint, shift_mm, covered):
    # the line reaches 4 mm either side of the planned seam and a true point counts within
    # 0.6 mm of a profile point: the seam is seen up to a shift of about 4.6 mm
    spec = ScannerSpec(line_length_m=0.008, points_per_profile=400)
    truth = read_seam_csv(SCENE / "seam.csv")
    share_of_seam0 = (truth.seam_id[~truth.hidden] == 0).mean()
    coverage = _coverage(t_joint, _seam(shift_mm * 1e-3), spec) / share_of_seam0
    assert (coverage > 0.95) if covered else (coverage < 0.05)


def test_coverage_counts_the_visible_seam_points_with_a_scanned_point_within_the_tolerance():
    from cell.scan.validation import seam_coverage
    from weldmap.io.ground_truth import SeamTruth

    t = np.linspace(0.0, 2 * np.pi, 200, endpoint=False)
    ring = np.stack([0.05 * np.cos(t), 0.05 * np.sin(t), np.zeros_like(t)], axis=1)  # a loop, 50 mm radius
    hidden = t > 1.5 * np.pi  # a quarter lies on the table: it counts neither way
    truth = SeamTruth(np.zeros(len(t), int), ring, hidden)
    rng = np.random.default_rng(0)
    a = rng.uniform(0.0, 2 * np.pi, len(t))  # offsets square to the seam: its next points lie 1.6 mm away
    offsets = np.cos(a)[:, None] * ring / 0.05 + np.sin(a)[:, None] * [0.0, 0.0, 1.0]
    # a point 0.7 mm from each of the first 75 seam points, 0.9 mm from the next 75, and a far cloud
    scanned = np.concatenate([ring[:75] + 0.0007 * offsets[:75], ring[75:150] + 0.0009 * offsets[75:150],
                              rng.uniform(-0.5, 0.5, (20000, 3)) + [0.0, 0.0, 0.3]])
    share, covered = seam_coverage(scanned, truth, tolerance_m=0.0008)
    assert covered.shape == (int((~hidden).sum()),)
    assert covered[:75].all() and not covered[75:].any()
    assert share == pytest.approx(75 / (~hidden).sum())
    assert seam_coverage(scanned[75:], truth)[0] == 0.0  # nothing near the seam's first points
    assert seam_coverage(np.zeros((0, 3)), truth)[0] == 0.0
