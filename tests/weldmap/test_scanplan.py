"""Scan poses put the line across the seam at the standoff, and the files round-trip."""

from __future__ import annotations

import numpy as np
import pytest

from weldmap.errors import InputFileError
from weldmap.io.seam_map import SeamMap, SeamPolyline
from weldmap.scanplan import (ScanPlanOptions, plan_scan, read_scan_path, read_scan_path_doc, scan_segments,
                              write_scan_path)


def _arc_seam(normals: bool = True) -> SeamMap:
    t = np.linspace(0, np.pi / 2, 200)
    points = np.column_stack([0.1 * np.cos(t), 0.1 * np.sin(t), np.full_like(t, 0.02)])  # a quarter circle
    n = len(points)
    up = np.tile([0.0, 0.0, 1.0], (n, 1)) if normals else None
    return SeamMap((SeamPolyline(points, False, np.full(n, 3), np.ones(n), np.full(n, 2e-4), up),), "hybrid")


def test_every_pose_has_the_seam_at_the_standoff_in_the_middle_of_the_line():
    options = ScanPlanOptions(spacing_m=0.002, run_out_m=0.0)
    plan = plan_scan(_arc_seam(), options)
    (segment,) = plan.segments
    seam = _arc_seam().seams[0].points_m
    for T in segment.poses[::10]:
        R, origin = T[:3, :3], T[:3, 3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) == pytest.approx(1.0)
        target = origin + options.standoff_m * R[:, 2]
        # on the seam: within half its 0.8 mm vertex spacing
        assert np.min(np.linalg.norm(seam - target, axis=1)) < 4e-4
        assert np.allclose(R[:, 2], [0, 0, -1], atol=1e-9)  # looking down the normal
        tangent = np.array([-target[1], target[0], 0.0])  # of the circle about z
        assert abs(R[:, 0] @ tangent) < 2e-2 * np.linalg.norm(tangent)  # the line across the seam (1 deg)
    # constant speed: time is arc length over speed
    assert np.allclose(np.diff(segment.time_s), options.spacing_m / options.speed_m_s)
    assert plan.duration_s == pytest.approx(0.1 * np.pi / 2 / options.speed_m_s, rel=0.01)
    assert segment.approach[2, 3] == pytest.approx(segment.poses[0, 2, 3] + options.approach_m)


def test_open_seams_are_scanned_a_run_out_beyond_their_ends():
    options = ScanPlanOptions(spacing_m=0.001, run_out_m=0.008)
    (segment,) = plan_scan(_arc_seam(), options).segments
    start = segment.poses[0, :3, 3] + options.standoff_m * segment.poses[0, :3, 2]
    # 8 mm before the seam's start, on along its circle (a straight run-out: 0.32 mm off it)
    assert np.allclose(start, [0.1 * np.cos(-0.08), 0.1 * np.sin(-0.08), 0.02], atol=5e-5)
    assert segment.arc_m[-1] == pytest.approx(0.1 * np.pi / 2 + 0.016, abs=0.002)


def test_a_seam_without_normals_is_scanned_from_above_with_a_warning():
    plan = plan_scan(_arc_seam(normals=False))
    assert any("normals" in w for w in plan.warnings)
    assert np.allclose(plan.segments[0].poses[:, :3, 2], [0, 0, -1], atol=1e-9)


def test_a_line_too_short_for_the_bead_and_uncertainty_is_reported():
    plan = plan_scan(_arc_seam(), ScanPlanOptions(line_length_m=0.01))
    assert any("too short" in w for w in plan.warnings) and (plan.segments[0].lateral_margin_m < 0).all()


def test_no_seams_is_refused_and_files_round_trip(tmp_path):
    with pytest.raises(InputFileError, match="no seams"):
        plan_scan(SeamMap((), "hybrid"))
    plan = plan_scan(_arc_seam())
    write_scan_path(plan, tmp_path / "scan_path.json", tmp_path / "scan_path.csv")
    (poses,) = read_scan_path(tmp_path / "scan_path.json")
    assert np.allclose(poses, plan.segments[0].poses, atol=1e-6)
    rows = (tmp_path / "scan_path.csv").read_text().splitlines()
    assert rows[0] == "segment,kind,time_s,x_m,y_m,z_m,qx,qy,qz,qw" and len(rows) == len(poses) + 3
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(InputFileError, match="bad.json"):
        read_scan_path(tmp_path / "bad.json")


def test_the_segments_read_back_as_planned_and_a_time_per_pose_is_required(tmp_path):
    import json

    plan = plan_scan(_arc_seam(), ScanPlanOptions(line_length_m=0.01))
    write_scan_path(plan, tmp_path / "scan_path.json", tmp_path / "scan_path.csv")
    (segment,) = scan_segments(read_scan_path_doc(tmp_path / "scan_path.json"))
    planned = plan.segments[0]
    assert segment.seam_id == planned.seam_id
    for name in ("poses", "time_s", "arc_m", "approach", "retract", "lateral_margin_m"):
        assert np.allclose(getattr(segment, name), getattr(planned, name), atol=1e-5), name
    doc = json.loads((tmp_path / "scan_path.json").read_text())
    del doc["segments"][0]["lateral_margin_m"]  # a file that holds none: unknown, not zero
    assert np.isnan(scan_segments(doc)[0].lateral_margin_m).all()
    doc["segments"][0]["time_s"] = doc["segments"][0]["time_s"][:-1]
    (tmp_path / "short.json").write_text(json.dumps(doc))
    with pytest.raises(InputFileError, match="short.json.*one finite time per pose"):
        read_scan_path_doc(tmp_path / "short.json")


def test_the_profiler_camera_stays_above_the_line_over_a_u_shaped_seam():
    # up one wall, across the top, down the other: the camera (scanner +y) must never look from below
    z = np.linspace(0.0, 0.05, 51)
    y = np.linspace(0.05, -0.05, 101)
    points = np.vstack([np.column_stack([np.zeros(51), np.full(51, 0.05), z]),
                        np.column_stack([np.zeros(101), y, np.full(101, 0.05)])[1:],
                        np.column_stack([np.zeros(51), np.full(51, -0.05), z[::-1]])[1:]])
    normals = np.vstack([np.tile([0, 1.0, 0], (51, 1)), np.tile([0, 0, 1.0], (100, 1)), np.tile([0, -1.0, 0], (50, 1))])
    n = len(points)
    seam = SeamMap((SeamPolyline(points, False, np.full(n, 3), np.ones(n), np.full(n, 2e-4), normals),), "hybrid")
    plan = plan_scan(seam, ScanPlanOptions(run_out_m=0.0))
    assert len(plan.segments) == 2 and any("2 passes" in w for w in plan.warnings)
    for segment in plan.segments:
        assert (segment.poses[:, 2, 1] > -0.3).all()  # scanner y (towards its camera) never points down
        assert np.allclose(np.linalg.det(segment.poses[:, :3, :3]), 1.0)


def test_a_seam_low_on_a_wall_is_scanned_from_above_the_table():
    # a vertical seam on a wall facing +y, from 3 mm to 50 mm above the table
    z = np.linspace(0.003, 0.05, 48)
    points = np.column_stack([np.zeros_like(z), np.full_like(z, 0.05), z])
    n = len(points)
    seam = SeamMap((SeamPolyline(points, False, np.full(n, 3), np.ones(n), np.full(n, 2e-4),
                                 np.tile([0.0, 1.0, 0.0], (n, 1))),), "hybrid")
    options = ScanPlanOptions(scanner_height_m=0.06, run_out_m=0.008)
    plan = plan_scan(seam, options)
    assert any("tilted" in w for w in plan.warnings)
    for segment in plan.segments:
        origins = segment.poses[:, :3, 3]
        targets = origins + options.standoff_m * segment.poses[:, :3, 2]
        assert (origins[:, 2] >= options.scanner_height_m - 1e-9).all()
        assert targets[:, 2].min() >= options.min_target_height_m - 1e-9  # the run-out stops above the table
        assert np.abs(targets[:, 1] - 0.05).max() < 1e-9  # still aimed at the seam on the wall


def _write_seam(run, points, closed=False) -> None:
    import json

    run.mkdir(parents=True, exist_ok=True)
    (run / "seam.json").write_text(json.dumps({"frame": "marker", "units": "m", "method": "hybrid",
                                                "seams": [{"closed": closed, "points_m": points}]}))


@pytest.mark.parametrize("points, message", [
    ([[0.0, 0.0, 0.02]], "fewer than 2 distinct points"),
    ([[0.0, 0.0, 0.02]] * 5, "fewer than 2 distinct points"),
    ([[0.0, 0.0, 0.02], [float("nan"), 0.0, 0.02], [0.02, 0.0, 0.02]], "seam 0 has 1 point.*not finite.*point 1"),
    ([[0.0, 0.0, 20.0], [150.0, 0.0, 20.0]], "spans 150.0 m.*millimetres"),
])
def test_a_seam_map_that_cannot_be_scanned_is_refused_by_the_command(tmp_path, capsys, points, message):
    from weldmap.cli import main

    _write_seam(tmp_path / "run", points)
    assert main(["plan-scan", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and __import__("re").search(message, err), err
    assert not (tmp_path / "run" / "scan_path.json").exists()


def test_repeated_seam_points_are_one_point(tmp_path):
    from weldmap.io.seam_map import read_seam_json

    line = [[x, 0.0, 0.02] for x in np.linspace(0.0, 0.05, 26)]
    _write_seam(tmp_path / "a", line)
    _write_seam(tmp_path / "b", line[:10] + [line[9]] * 3 + line[10:])
    a, b = (plan_scan(read_seam_json(tmp_path / f / "seam.json"), ScanPlanOptions(run_out_m=0.0)) for f in "ab")
    assert np.allclose(a.segments[0].poses, b.segments[0].poses)


def test_poses_along_a_noisy_seam_turn_smoothly_and_still_cross_it():
    """A localized seam's points scatter by a few tenths of a millimetre and its normals by a few
    degrees: the frames follow the seam's shape, not the scatter, so the wrist is not asked to
    turn by tens of degrees from one pose to the next."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(3)
    t = np.linspace(0, np.pi / 2, 160)  # a quarter circle of radius 0.1 m, a point every 1 mm
    truth = np.column_stack([0.1 * np.cos(t), 0.1 * np.sin(t), np.full_like(t, 0.05)])
    points = truth + rng.normal(0.0, 3e-4, truth.shape)
    normals = np.tile([0.0, 0.0, 1.0], (len(t), 1)) + rng.normal(0.0, 0.05, truth.shape)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    n = len(t)
    seam = SeamMap((SeamPolyline(points, False, np.full(n, 3), np.ones(n), np.full(n, 3e-4), normals),), "hybrid")
    options = ScanPlanOptions(run_out_m=0.0)
    (segment,) = plan_scan(seam, options).segments
    R = segment.poses[:, :3, :3]
    turn_deg = np.degrees(Rotation.from_matrix(np.einsum("kji,kjl->kil", R[:-1], R[1:])).magnitude())
    assert turn_deg.max() < 2.0  # the circle itself turns 0.57 deg per mm
    target = segment.poses[:, :3, 3] + options.standoff_m * R[:, :, 2]
    tangent = np.column_stack([-target[:, 1], target[:, 0], np.zeros(len(target))])
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    assert np.degrees(np.arcsin(np.abs(np.einsum("ki,ki->k", R[:, :, 0], tangent)))).max() < 3.0  # line across
    assert np.degrees(np.arccos(-R[:, 2, 2])).max() < 3.0  # looking down the true normal


def test_a_seam_along_a_wall_low_over_the_table_is_tilted_one_way_and_gradually():
    """Where the seam needs a tilt only over a stretch, the whole stretch tilts about one axis in
    one sense, eased in and out, instead of each pose taking whichever tilt it needs least."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(4)
    x = np.arange(0.0, 0.24, 0.001)
    z = 0.07 - 0.015 * np.exp(-((x - 0.12) / 0.06) ** 2)  # dips below the scanner's 60 mm mid-way
    points = np.column_stack([x, np.full_like(x, 0.05), z])
    normals = np.tile([0.0, 1.0, 0.0], (len(x), 1)) + rng.normal(0.0, 0.03, points.shape)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    n = len(x)
    seam = SeamMap((SeamPolyline(points, False, np.full(n, 3), np.ones(n), np.full(n, 2e-4), normals),), "hybrid")
    options = ScanPlanOptions(scanner_height_m=0.06, run_out_m=0.0)
    plan = plan_scan(seam, options)
    assert any("tilted" in w for w in plan.warnings) and len(plan.segments) == 1
    (segment,) = plan.segments
    R = segment.poses[:, :3, :3]
    assert (segment.poses[:, 2, 3] >= options.scanner_height_m - 1e-9).all()
    turn_deg = np.degrees(Rotation.from_matrix(np.einsum("kji,kjl->kil", R[:-1], R[1:])).magnitude())
    assert turn_deg.max() < 1.0


def _girth_seam(radius_m: float, axis_z_m: float, down_to_deg: float) -> SeamMap:
    """The girth seam of a pipe lying along x, its axis axis_z_m above the table, from the wall's
    top round both sides to down_to_deg from up, with the wall's true normals."""
    angle = np.linspace(np.radians(-down_to_deg), np.radians(down_to_deg), 400)
    points = np.column_stack([np.zeros_like(angle), radius_m * np.sin(angle), axis_z_m + radius_m * np.cos(angle)])
    normals = np.column_stack([np.zeros_like(angle), np.sin(angle), np.cos(angle)])
    n = len(points)
    return SeamMap((SeamPolyline(points, False, np.full(n, 3), np.ones(n), np.full(n, 2e-4), normals),), "hybrid")


def test_a_girth_seam_low_on_a_pipe_is_tilted_no_more_than_the_scanner_height_needs():
    """On a pipe of 35 mm radius whose axis is 50 mm up, the wall's normal points sideways and then
    down towards the seam's ends: the laser leans along the seam there, and by little more than
    the least lean that keeps the scanner 60 mm up (the farther it leans, the worse the profiles;
    easing the tilt in from the largest need 10 mm ahead leant it 22 deg too far)."""
    radius, axis_z = 0.035, 0.05
    options = ScanPlanOptions(scanner_height_m=0.06, run_out_m=0.0)
    plan = plan_scan(_girth_seam(radius, axis_z, 120.0), options)
    leans = np.radians(np.arange(0.0, 60.05, 0.1))
    for segment in plan.segments:
        laser, origins = segment.poses[:, :3, 2], segment.poses[:, :3, 3]
        targets = origins + options.standoff_m * laser
        wall = np.arctan2(targets[:, 1], targets[:, 2] - axis_z)
        # the least lean along the seam (towards its upward direction) that lifts the scanner 60 mm up
        rise = np.abs(np.sin(wall))[:, None] * np.sin(leans) + np.cos(wall)[:, None] * np.cos(leans)
        lifted = targets[:, 2:] + options.standoff_m * rise >= options.scanner_height_m - 1e-9
        least_deg = np.degrees(leans[np.argmax(lifted, axis=1)])
        normal = np.column_stack([np.zeros_like(wall), np.sin(wall), np.cos(wall)])
        lean_deg = np.degrees(np.arccos(np.clip(-np.einsum("ki,ki->k", laser, normal), -1.0, 1.0)))
        assert lifted.any(axis=1).all() and (origins[:, 2] >= options.scanner_height_m - 1e-6).all()
        assert (lean_deg <= least_deg + 6.0).all()
        assert lean_deg.max() > 40.0  # the ends do lean


def test_a_girth_seam_low_on_a_lying_pipe_is_scanned_from_above_where_no_tilt_is_enough():
    """A pipe of 46 mm radius lying on the table, its girth seam seen down to 11 mm above the
    table, where the wall faces 140 deg from up: there no tilt of 60 deg or less lifts the scanner
    60 mm above the table, and the tilt chosen must be the one that comes closest (the other
    sense had put the scanner under the table, looking up)."""
    radius, axis_z = 0.046, 0.046
    seam = _girth_seam(radius, axis_z, 140.0)
    options = ScanPlanOptions(scanner_height_m=0.06, run_out_m=0.0)
    plan = plan_scan(seam, options)
    for segment in plan.segments:
        laser, origins = segment.poses[:, :3, 2], segment.poses[:, :3, 3]
        assert (laser[:, 2] < 0).all()  # looking down, never up from under the table
        # at the seam's ends, 11 mm up, the laser 60 deg from the wall's normal leaves the scanner 28 mm up
        assert origins[:, 2].min() > 0.02
        targets = origins + options.standoff_m * laser
        assert np.abs(np.linalg.norm(targets[:, 1:] - [0.0, axis_z], axis=1) - radius).max() < 1e-6


def test_a_bead_dipping_into_its_end_crater_is_scanned_in_one_pass_with_its_run_outs():
    # level along x, then down 2.3 mm over the last 5 mm: steep enough for the camera-side rule,
    # too short a stretch to turn the scanner for (and its run-out bends on down with it)
    x = np.arange(0.0, 0.150, 0.001)
    z = 0.010 - 0.0023 * np.clip((x - 0.145) / 0.005, 0.0, 1.0)
    points = np.column_stack([x, np.zeros_like(x), z])
    n = len(points)
    seam = SeamMap((SeamPolyline(points, False, np.full(n, 3), np.ones(n), np.full(n, 2e-4),
                                 np.tile([0.0, 0.0, 1.0], (n, 1))),), "hybrid")
    options = ScanPlanOptions()
    plan = plan_scan(seam, options)
    assert len(plan.segments) == 1 and not any("passes" in w for w in plan.warnings)
    (segment,) = plan.segments
    assert segment.arc_m[-1] - segment.arc_m[0] > x[-1] + 1.5 * options.run_out_m
