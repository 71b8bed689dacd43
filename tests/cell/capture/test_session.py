"""`cell capture` writes a capture folder the pipeline can read, reproducibly, and fails clearly."""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from cell.capture.config import CAPTURE_PRESETS, StrategyConfig
from cell.capture.joint_log import JOINT_LOG_PERIOD_S, read_joint_states
from cell.capture.session import DEPTH_UNIT_M, CaptureSession, ViewRecord, capture
from cell.errors import CellError
from cell.motion.trajectory import check_limits
from cell.transforms import invert, rotation_angle_rad
from weldmap.io.capture import read_capture

from ...conftest import DEFAULT_SCENE


@pytest.mark.slow
def test_ci_capture_is_a_readable_capture_folder(ci_capture):
    cap = read_capture(ci_capture)
    summary = json.loads((ci_capture / "capture.json").read_text())
    assert len(cap.images) == summary["n_views_captured"] >= 10
    assert 14 < summary["n_views_planned"] <= 28  # 14 orbit views, the reached ones with their stereo partners
    camera = cap.camera_of(cap.images[0])
    assert (camera.width_px, camera.height_px) == (960, 540) and any(camera.distortion)
    for image in cap.images:
        pixels = cv2.imread(str(image))
        assert pixels.shape == (540, 960, 3) and image.suffix == ".jpg"
        assert image.name in cap.poses_world_cam
        depth = cv2.imread(str(ci_capture / "gt" / "depth" / f"{image.stem}.png"), cv2.IMREAD_UNCHANGED)
        mask = cv2.imread(str(ci_capture / "gt" / "masks" / f"{image.stem}.png"), cv2.IMREAD_UNCHANGED)
        assert depth.dtype == np.uint16 and depth.shape == (540, 960) and mask.shape == (540, 960)
        metres = depth[depth > 0] * DEPTH_UNIT_M
        assert 0.2 < np.median(metres) < 0.8  # the views look at the part from about 0.4 m
    # the scale needs tags: every captured view sees several
    assert summary["n_views_with_4_tags"] >= 0.8 * summary["n_views_captured"]
    assert summary["acquisition_time_s"] > 0 and summary["max_tracking_error_rad"] < 2e-3


@pytest.mark.slow
def test_reported_poses_are_off_by_the_hand_eye_error_only(ci_capture):
    reported = read_capture(ci_capture).poses_world_cam
    truth = json.loads((ci_capture / "gt" / "poses.json").read_text())["poses"]
    summary = json.loads((ci_capture / "capture.json").read_text())
    errors_mm, errors_deg = [], []
    for name, T_reported in reported.items():
        T_true = np.asarray(truth[name]["T_world_cam"])
        delta = invert(T_true) @ T_reported
        errors_mm.append(1000 * np.linalg.norm(delta[:3, 3]))
        errors_deg.append(np.rad2deg(rotation_angle_rad(delta[:3, :3])))
    # one fixed calibration error: the same offset in the camera frame for every view
    assert np.ptp(errors_mm) < 0.05 and np.ptp(errors_deg) < 0.01
    assert np.mean(errors_mm) == pytest.approx(summary["hand_eye_error"]["translation_mm"], abs=0.05)
    assert 0.05 < np.mean(errors_mm) < 5.0


@pytest.mark.slow
def test_the_joint_log_follows_the_views_and_is_consistent_with_its_velocities(ci_capture):
    states = read_joint_states(ci_capture / "joint_states.csv")
    summary = json.loads((ci_capture / "capture.json").read_text())
    assert states.joints == ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
                             "wrist_3_joint")
    assert np.allclose(np.diff(states.t_s), JOINT_LOG_PERIOD_S, atol=1e-6)
    assert states.t_s[-1] == pytest.approx(summary["acquisition_time_s"], abs=JOINT_LOG_PERIOD_S)
    # integrating the logged velocities gives the logged positions (both from one simulation)
    integrated = states.q_rad[0] + np.cumsum(0.5 * (states.qd_rad_s[1:] + states.qd_rad_s[:-1]), axis=0) * \
        np.diff(states.t_s)[:, None]
    assert np.abs(integrated - states.q_rad[1:]).max() < 0.01
    # every view was taken at a logged pose
    for view in summary["views"]:
        if view["status"] == "captured":
            k = np.argmin(np.abs(states.t_s - view["exposure_time_s"]))
            assert np.abs(states.q_rad[k] - view["q_rad"]).max() < 0.01


def test_a_joint_log_with_other_columns_is_refused(tmp_path):
    (tmp_path / "joint_states.csv").write_text("time,a,b\n0,1,2\n")
    with pytest.raises(CellError, match="expected the columns t_s"):
        read_joint_states(tmp_path / "joint_states.csv")


@pytest.mark.slow
def test_realistic_images_differ_from_ideal_ones_by_noise_and_distortion(tmp_path):
    small = replace(CAPTURE_PRESETS["ci"], strategy=StrategyConfig(n_views=2, elevations_deg=(60.0,)),
                    scene=DEFAULT_SCENE)
    capture(replace(small, camera="ideal"), tmp_path / "ideal")
    capture(small, tmp_path / "real")
    ideal = cv2.imread(str(tmp_path / "ideal" / "images" / "view_000.png")).astype(float)
    real = cv2.imread(str(tmp_path / "real" / "images" / "view_000.jpg")).astype(float)
    # the centre barely moves under distortion: there the difference is noise and exposure
    centre = (slice(230, 310), slice(440, 520))
    residual = real[centre] - ideal[centre]
    assert 0.5 < (residual - residual.mean()).std() < 12
    # tag corners sit where the lens model moves the ideal (pinhole) corners, which is not where they were
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11), params)
    lens = read_capture(tmp_path / "real").camera_of(Path("view_000.jpg"))
    found = []
    for image in (ideal, real):
        corners, ids, _ = detector.detectMarkers(cv2.cvtColor(image.astype(np.uint8), cv2.COLOR_BGR2GRAY))
        found.append({int(i): c.reshape(4, 2) for c, i in zip(corners, ids.ravel())})
    common = sorted(set(found[0]) & set(found[1]))
    assert len(common) >= 8
    pinhole = np.concatenate([found[0][i] for i in common])
    seen = np.concatenate([found[1][i] for i in common])
    rays = np.column_stack([(pinhole - [lens.cx_px, lens.cy_px]) / [lens.fx_px, lens.fy_px], np.ones(len(pinhole))])
    predicted, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), lens.K, np.asarray(lens.distortion))
    moved = np.linalg.norm(seen - pinhole, axis=1)
    off_model = np.linalg.norm(seen - predicted.reshape(-1, 2), axis=1)
    print(f"corner shift by the lens: median {np.median(moved):.2f} px, max {np.max(moved):.2f} px; "
          f"off the model: median {np.median(off_model):.2f} px")
    assert np.median(off_model) < 0.5 and np.max(moved) > 3.0 and np.median(off_model) < np.median(moved) / 2


def _digest(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != "capture.json"}


@pytest.mark.slow
def test_same_seed_gives_the_same_capture_byte_for_byte(tmp_path):
    from cell.cli import main

    preset = CAPTURE_PRESETS["ci"]
    small = replace(preset, strategy=replace(preset.strategy, n_views=3), scene=DEFAULT_SCENE, seed=7)
    # the command line gives the same folder as the API with the same settings
    assert main(["capture", "--preset", "ci", "--n-views", "3", "--seed", "7", "--scene", str(DEFAULT_SCENE),
                 "--out", str(tmp_path / "a")]) == 0
    capture(small, tmp_path / "b")
    capture(replace(small, seed=8), tmp_path / "c")
    assert _digest(tmp_path / "a") == _digest(tmp_path / "b")
    assert _digest(tmp_path / "a") != _digest(tmp_path / "c")


@pytest.mark.slow
def test_planned_moves_are_within_limits_and_collision_free(tmp_path):
    session = CaptureSession(replace(CAPTURE_PRESETS["ci"], scene=DEFAULT_SCENE), tmp_path / "out")
    views = session.plan_views()
    records = [ViewRecord(v.name) for v in views]
    legs = session.plan_route(session.reach(views, records), records)
    assert len(legs) >= 8
    for leg in legs:
        assert check_limits(leg.trajectory, session.limits).within()
        # densely: every second sample (4 ms, under 2 mm of travel at full speed)
        clearance = min(session._checker.clearance(q)[0] for q in leg.trajectory.q[::2])
        assert clearance > 0.0


@pytest.mark.slow
def test_fly_mode_blurs_what_stop_mode_keeps_sharp(tmp_path):
    base = replace(CAPTURE_PRESETS["ci"], strategy=StrategyConfig(n_views=4, elevations_deg=(50.0,)),
                   scene=DEFAULT_SCENE, camera="ideal")
    stop = capture(base, tmp_path / "stop")
    fly = capture(replace(base, mode="fly", fly_speed_fraction=0.4), tmp_path / "fly")
    moving = [v for v in fly["views"] if v["status"] == "captured" and v["camera_speed_m_s"] > 0.05]
    assert moving, "no view was exposed while moving"
    assert all(v["camera_speed_m_s"] < 1e-3 for v in stop["views"] if v["status"] == "captured")

    def sharpness(folder, image):
        gray = cv2.imread(str(folder / "images" / image), cv2.IMREAD_GRAYSCALE)
        return cv2.Laplacian(gray, cv2.CV_64F).var()

    for v in moving:
        twin = next(s for s in stop["views"] if s["name"] == v["name"])
        assert sharpness(tmp_path / "fly", v["image"]) < 0.9 * sharpness(tmp_path / "stop", twin["image"])


@pytest.mark.parametrize("argv, message", [
    (["--n-views", "0"], "n_views must be between 1 and 500, got 0"),
    (["--n-views", "100000"], "n_views must be between 1 and 500"),
    (["--stereo-baseline-m", "-1"], "stereo_baseline_m .* must be 0 or more"),
    (["--seed", "-3"], "seed must be 0 or more"),
])
def test_impossible_capture_settings_are_refused_before_anything_is_written(tmp_path, capsys, argv, message):
    from cell.cli import main

    assert main(["capture", "--preset", "ci", "--out", str(tmp_path / "out"), *argv]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and __import__("re").search(message, err), err
    assert not (tmp_path / "out").exists()


def test_no_reachable_view_says_what_to_change(tmp_path):
    config = replace(CAPTURE_PRESETS["ci"], strategy=StrategyConfig(n_views=3, radius_m=3.0), scene=DEFAULT_SCENE)
    with pytest.raises(CellError, match="none of the 3 views is reachable.*radius"):
        capture(config, tmp_path / "out")
    # described, and not a finished capture: an episode resuming in this folder captures again
    stopped = json.loads((tmp_path / "out" / "capture_incomplete.json").read_text())
    assert stopped["n_views_captured"] == 0 and "none of the 3 views" in stopped["stopped"]
    assert not (tmp_path / "out" / "capture.json").exists()


def _second_image_fails(monkeypatch, error: BaseException):
    """Encoding the capture's second image raises error; returns what puts the encoder back."""
    import cell.capture.session as capture_module

    real_encode = capture_module.encode
    calls = {"n": 0}

    def failing_encode(model, rgb):
        calls["n"] += 1
        if calls["n"] == 2:
            raise error
        return real_encode(model, rgb)

    monkeypatch.setattr(capture_module, "encode", failing_encode)
    return lambda: monkeypatch.setattr(capture_module, "encode", real_encode)


@pytest.mark.slow
def test_an_interrupted_capture_is_started_over_and_a_finished_one_never_written_into(tmp_path, monkeypatch):
    config = replace(CAPTURE_PRESETS["ci"], strategy=StrategyConfig(n_views=3, elevations_deg=(50.0,)),
                     scene=DEFAULT_SCENE)
    restore = _second_image_fails(monkeypatch, KeyboardInterrupt())
    with pytest.raises(KeyboardInterrupt):
        capture(config, tmp_path / "out")
    assert not (tmp_path / "out" / "capture.json").exists()
    assert "KeyboardInterrupt" in json.loads((tmp_path / "out" / "capture_incomplete.json").read_text())["stopped"]
    restore()
    summary = capture(config, tmp_path / "out")
    assert not (tmp_path / "out" / "capture_incomplete.json").exists()
    assert len(read_capture(tmp_path / "out").images) == summary["n_views_captured"] == summary["n_views_reachable"]
    with pytest.raises(CellError, match="already holds a finished capture"):
        capture(config, tmp_path / "out")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("user data")
    with pytest.raises(CellError, match="not empty and holds no capture"):
        capture(config, tmp_path / "mine")
    assert [p.name for p in (tmp_path / "mine").iterdir()] == ["notes.txt"]


def test_resolution_beyond_the_offscreen_buffer_is_refused(tmp_path):
    config = replace(CAPTURE_PRESETS["ci"], width_px=20000, scene=DEFAULT_SCENE)
    with pytest.raises(CellError, match="20000x540.*offscreen buffer"):
        capture(config, tmp_path / "out")


def test_scene_without_markers_is_refused(tmp_path):
    import shutil

    scene = tmp_path / "scenes" / "bare"
    shutil.copytree(DEFAULT_SCENE, scene)
    shutil.copytree(DEFAULT_SCENE.parent.parent / "robots", tmp_path / "robots")
    (scene / "markers.json").write_text(json.dumps({"family": "tag36h11", "frame": "workpiece", "tags": []}))
    with pytest.raises(CellError, match="lists no tags"):
        capture(replace(CAPTURE_PRESETS["ci"], scene=scene), tmp_path / "out")


@pytest.mark.slow
def test_a_view_that_fails_is_reported_and_the_others_kept(tmp_path, monkeypatch):
    _second_image_fails(monkeypatch, OSError("disk full"))
    config = replace(CAPTURE_PRESETS["ci"], strategy=StrategyConfig(n_views=4, elevations_deg=(50.0,)),
                     scene=DEFAULT_SCENE)
    summary = capture(config, tmp_path / "out")
    statuses = [v["status"] for v in summary["views"]]
    reachable = summary["n_views_reachable"]
    assert reachable >= 3
    assert statuses.count("failed") == 1 and statuses.count("captured") == reachable - 1
    failed = next(v for v in summary["views"] if v["status"] == "failed")
    assert "disk full" in failed["reason"]
    assert len(read_capture(tmp_path / "out").images) == reachable - 1
