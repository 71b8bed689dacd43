"""Reconstruction of simulated captures in the metric AprilTag frame, and its bad inputs."""

from __future__ import annotations

import json
import shutil
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from weldmap.cli import main as weldmap_main
from weldmap.errors import InputFileError, WeldmapError
from weldmap.evaluate import evaluate_reconstruction, part_dimensions_m
from weldmap.io.markers import MarkerLayout, Tag
from weldmap.reconstruction import ReconstructOptions, reconstruct

from ..conftest import DEFAULT_SCENE


@pytest.fixture(scope="module")
def ci_run(ci_episode, ci_capture, tmp_path_factory) -> Path:
    """A run folder holding the ci episode's reconstruction, evaluated by `weldmap reconstruct`,
    which finds the stage done and only evaluates it."""
    run = tmp_path_factory.mktemp("rec") / "run"
    shutil.copytree(ci_episode[1] / "reconstruction", run / "reconstruction")
    shutil.copytree(ci_episode[1] / "masks", run / "masks")  # its depth maps were matched round their welds
    assert weldmap_main(["reconstruct", str(ci_capture), "--out", str(run), "--dense-region", "welds"]) == 0
    return run


@pytest.mark.slow
def test_ci_capture_registers_every_view_within_a_millimetre(ci_capture, ci_run):
    metrics = json.loads((ci_run / "metrics.json").read_text())["reconstruction"]
    n_images = len(list((ci_capture / "images").iterdir()))
    assert metrics["n_registered"] == n_images
    assert metrics["camera_center_error_mm"] <= 1.0 and metrics["camera_center_error_max_mm"] <= 2.0
    assert metrics["mean_reprojection_error_px"] < 1.0
    assert metrics["marker_fit_residual_mm"] < 1.0


@pytest.mark.slow
def test_outputs_are_a_colmap_model_in_the_marker_frame(ci_run):
    from weldmap.sfm import colmap

    folder = ci_run / "reconstruction"
    model = colmap.read_model(folder / "sparse")
    poses = json.loads((folder / "poses.json").read_text())
    assert poses["frame"] == "workpiece"
    registered = colmap.registered_images(model)
    assert set(registered) == set(poses["poses"])
    for name, image in registered.items():
        assert np.allclose(image.T_world_cam, np.asarray(poses["poses"][name]["T_world_cam"]), atol=1e-8)
        # cameras about 0.4 m from the part, above the table
        assert 0.2 < np.linalg.norm(image.T_world_cam[:3, 3] - [0, 0, 0.03]) < 0.7 and image.T_world_cam[2, 3] > 0.1
    assert (folder / "points.ply").is_file() and (folder / "cameras.json").is_file()


@pytest.mark.slow
def test_rerunning_skips_what_is_done(ci_capture, ci_run):
    report = ci_run / "reconstruction" / "reconstruction.json"
    before = report.stat().st_mtime_ns
    reconstruct(ci_capture, ci_run, ReconstructOptions(dense_region="welds"))
    assert report.stat().st_mtime_ns == before


def test_depth_round_the_welds_needs_the_masks_first(ci_capture, tmp_path):
    with pytest.raises(InputFileError, match=r"segment.json does not exist: run `weldmap segment .* first"):
        reconstruct(ci_capture, tmp_path / "run", ReconstructOptions(dense_region="welds"))


@pytest.mark.slow
def test_plain_photos_without_poses_or_intrinsics_land_in_the_marker_frame(ci_capture, tmp_path):
    photos = tmp_path / "photos"
    shutil.copytree(ci_capture / "images", photos / "images")
    markers = tmp_path / "my_sheets.json"
    shutil.copy(ci_capture / "markers.json", markers)
    # the depth maps have their own tests: here only the poses and the frame matter
    # no cameras.json: the intrinsics are refined without being asked
    folder = reconstruct(photos, tmp_path / "run", ReconstructOptions(markers=markers, dense=False))
    report = json.loads((folder / "reconstruction.json").read_text())
    assert report["intrinsics"] == "refined"
    assert report["matching"] == "exhaustive"
    assert report["n_registered"] >= 0.8 * report["n_images"]
    assert report["marker_frame"]["residual_mm"] < 2.0
    # judged against the truth only here, in the test: the frame is the markers' own
    shutil.copytree(ci_capture / "gt", photos / "gt")
    metrics = evaluate_reconstruction(photos, tmp_path / "run")
    assert metrics["camera_center_error_mm"] < 5.0


def _photos(ci_capture: Path, tmp_path: Path, n: int) -> Path:
    folder = tmp_path / "few"
    (folder / "images").mkdir(parents=True)
    for image in sorted((ci_capture / "images").iterdir())[:n]:
        shutil.copy(image, folder / "images" / image.name)
    shutil.copy(ci_capture / "markers.json", folder / "markers.json")
    return folder


@pytest.mark.slow
def test_fewer_than_three_images_is_refused(ci_capture, tmp_path):
    with pytest.raises(InputFileError, match="2 image.*at least 3"):
        reconstruct(_photos(ci_capture, tmp_path, 2), tmp_path / "run")


@pytest.mark.slow
@pytest.mark.parametrize("kept", [0.02, 0.6])  # the decoder fails, or it fills the missing rows with grey
def test_truncated_image_is_named(ci_capture, tmp_path, kept):
    folder = _photos(ci_capture, tmp_path, 4)
    victim = sorted((folder / "images").iterdir())[1]
    data = victim.read_bytes()
    victim.write_bytes(data[:int(kept * len(data))])
    with pytest.raises(InputFileError, match=rf"{victim.name}.*truncated"):
        reconstruct(folder, tmp_path / "run")


@pytest.mark.slow
def test_images_of_different_sizes_are_refused_with_their_names(ci_capture, tmp_path):
    import cv2

    folder = _photos(ci_capture, tmp_path, 4)
    victim = sorted((folder / "images").iterdir())[0]
    cv2.imwrite(str(victim), cv2.resize(cv2.imread(str(victim)), (480, 270)))
    with pytest.raises(InputFileError, match=f"different sizes.*480x270: {victim.name}"):
        reconstruct(folder, tmp_path / "run")


@pytest.mark.slow
def test_marker_file_that_disagrees_with_the_print_is_reported(ci_capture, ci_run, tmp_path):
    layout = MarkerLayout.from_json(ci_capture / "markers.json")
    # a user who typed the wrong size for one sheet: tags 15-29 at 60 mm instead of 40 mm
    wrong = tuple(Tag(t.id, t.size_m, (t.corners_m - t.center_m) * 1.5 + t.center_m if t.id >= 15 else t.corners_m,
                      t.sheet) for t in layout.tags)
    bad = tmp_path / "markers.json"
    MarkerLayout(layout.family, layout.frame, wrong).to_json(bad)
    run = tmp_path / "run"
    shutil.copytree(ci_run / "reconstruction", run / "reconstruction")
    (run / "reconstruction" / "reconstruction.json").unlink()
    folder = reconstruct(ci_capture, run, ReconstructOptions(markers=bad, dense=False))
    report = json.loads((folder / "reconstruction.json").read_text())["marker_frame"]
    # the consensus keeps the sheet that fits and names the tags that do not
    triangulated = set(map(int, report["tag_residual_mm"]))
    assert set(report["tags_rejected"]) == {t for t in triangulated if t >= 15} != set()
    assert report["residual_mm"] < 1.0


@pytest.mark.slow
def test_no_tag_in_view_is_reported(ci_capture, ci_run, tmp_path):
    layout = MarkerLayout.from_json(ci_capture / "markers.json")
    other_ids = tuple(Tag(t.id + 100, t.size_m, t.corners_m, t.sheet) for t in layout.tags)
    bad = tmp_path / "markers.json"
    MarkerLayout(layout.family, layout.frame, other_ids).to_json(bad)
    run = tmp_path / "run"
    shutil.copytree(ci_run / "reconstruction", run / "reconstruction")
    (run / "reconstruction" / "reconstruction.json").unlink()
    with pytest.raises(WeldmapError, match=r"only 0 tag.*ids \[0, 1, 2"):
        reconstruct(ci_capture, run, ReconstructOptions(markers=bad))


@pytest.mark.slow
def test_global_mapper_lands_as_well_and_what_it_could_not_pose_joins_at_its_robot_pose(ci_capture, ci_run, tmp_path):
    run = tmp_path / "run"
    (run / "reconstruction").mkdir(parents=True)
    for name in ("database.db", "database.json"):  # the features and matches, and what they were made from
        shutil.copy(ci_run / "reconstruction" / name, run / "reconstruction" / name)
    # on the wall rings' capture of the tube the global mapper places one view on 2 points, 425 mm off
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reconstruct(ci_capture, run, ReconstructOptions(mapper="global", dense=False))
    metrics = evaluate_reconstruction(ci_capture, run)
    n_images = len(list((ci_capture / "images").iterdir()))
    left_out = [str(w.message) for w in caught if "whose pose rests on fewer than" in str(w.message)]
    report = json.loads((run / "reconstruction" / "reconstruction.json").read_text())
    # what it left out joined at its robot pose: every view is in the model, none 425 mm off
    assert bool(left_out) == bool(report["posed_from_poses_json"])
    assert all(any(name in message for message in left_out) for name in report["posed_from_poses_json"])
    assert metrics["n_registered"] == n_images and report["unregistered"] == []
    assert metrics["camera_center_error_mm"] <= 1.0 and metrics["camera_center_error_max_mm"] <= 2.0


@pytest.mark.slow
def test_known_poses_triangulated_and_adjusted_land_every_view_within_a_millimetre(ci_capture, ci_run, tmp_path):
    """The robot's poses (1 mm and 0.1 deg of hand-eye error) as the start: the adjustment moves
    them to where the images put them, and the tags then set the frame."""
    run = tmp_path / "run"
    (run / "reconstruction").mkdir(parents=True)
    for name in ("database.db", "database.json"):
        shutil.copy(ci_run / "reconstruction" / name, run / "reconstruction" / name)
    folder = reconstruct(ci_capture, run, ReconstructOptions(mapper="auto", dense=False))
    report = json.loads((folder / "reconstruction.json").read_text())
    assert report["mapper"] == "known_poses" and report["timings"]["features_s"] == 0.0
    metrics = evaluate_reconstruction(ci_capture, run)
    assert metrics["n_registered"] == len(list((ci_capture / "images").iterdir()))
    assert metrics["camera_center_error_mm"] <= 0.6 and metrics["camera_center_error_max_mm"] <= 1.0
    assert report["mean_reprojection_error_px"] < 0.5


@pytest.mark.slow
def test_views_the_mapper_left_out_join_at_their_robot_poses_and_the_rest_stay(ci_capture, ci_run, tmp_path):
    """Two views taken out of the ci model come back from poses.json (1 mm and 0.1 deg of hand-eye
    error) carried into the model's frame, within that of the truth, with points of their own; the
    other views do not move. Poses of another session (20 mm off) carry nobody in."""
    from weldmap.io.capture import read_capture
    from weldmap.io.views import read_oracle_views
    from weldmap.sfm import colmap

    folder = ci_run / "reconstruction"
    capture = read_capture(ci_capture)
    truth = read_oracle_views(ci_capture)
    model = colmap.read_model(folder / "sparse")
    before = colmap.registered_images(model)
    left_out = sorted(before)[3:5]
    for image in model.images.values():
        if image.name in left_out:
            model.deregister_frame(image.frame_id)
    database = tmp_path / "database.db"
    shutil.copy(folder / "database.db", database)
    joined, added, residual_m = colmap.add_known_poses(model, database, ci_capture / "images", tmp_path / "tri",
                                                       capture.poses_world_cam)
    assert added == left_out and residual_m < 0.003
    after = colmap.registered_images(joined)
    for name in left_out:
        assert np.linalg.norm(after[name].center_m - truth[name].center_m) < 0.002
        assert next(i for i in joined.images.values() if i.name == name).num_points3D >= colmap.MIN_POSE_POINTS
    for name in set(before) - set(left_out):
        assert np.allclose(after[name].T_world_cam, before[name].T_world_cam, atol=1e-9)

    elsewhere = {name: T.copy() for name, T in capture.poses_world_cam.items()}
    for k, name in enumerate(sorted(elsewhere)):
        elsewhere[name][:3, 3] += 0.02 * np.array([np.cos(k), np.sin(k), 0.0])
    for image in joined.images.values():
        if image.name in left_out:
            joined.deregister_frame(image.frame_id)
    _, added, residual_m = colmap.add_known_poses(joined, database, ci_capture / "images", tmp_path / "tri2", elsewhere)
    assert added == [] and residual_m > colmap.MAX_KNOWN_POSE_RESIDUAL_M


def test_known_poses_without_poses_are_refused_before_any_work(tmp_path):
    import cv2

    photos = tmp_path / "photos"
    (photos / "images").mkdir(parents=True)
    for k in range(3):
        cv2.imwrite(str(photos / "images" / f"view_{k:03d}.jpg"), np.full((48, 64, 3), 40 * k, np.uint8))
    shutil.copy(DEFAULT_SCENE / "markers.json", photos / "markers.json")
    with pytest.raises(InputFileError, match="poses.json.*does not exist"):
        reconstruct(photos, tmp_path / "run", ReconstructOptions(mapper="known_poses"))
    # two posed views pin no model of three: refused as well, not left to fail as "no overlap"
    pose = {"T_world_cam": np.eye(4).tolist()}
    (photos / "poses.json").write_text(json.dumps({"poses": {"view_000.jpg": pose, "view_001.jpg": pose}}))
    with pytest.raises(InputFileError, match="poses.json gives 2 of the images' poses"):
        reconstruct(photos, tmp_path / "run", ReconstructOptions(mapper="known_poses"))
    assert not (tmp_path / "run" / "reconstruction" / "database.db").exists()


@pytest.mark.slow
def test_orbit_alone_has_no_stereo_pairs_and_says_so(tmp_path):
    from cell.capture.config import CAPTURE_PRESETS
    from cell.capture.session import capture

    preset = CAPTURE_PRESETS["ci"]
    config = replace(preset, scene=DEFAULT_SCENE,
                     strategy=replace(preset.strategy, n_views=10, elevations_deg=(45.0,), stereo_baseline_m=0.0))
    capture(config, tmp_path / "capture")
    folder = reconstruct(tmp_path / "capture", tmp_path / "run")
    dense = json.loads((folder / "reconstruction.json").read_text())["dense"]
    assert dense["n_depth_maps"] == 0
    assert dense["skipped"] and all("stereo" in reason for reason in dense["skipped"].values())


@pytest.mark.slow
def test_stereo_partners_give_depth_maps_and_dimensions_close_to_the_truth(ci_capture, ci_run):
    dense = json.loads((ci_run / "reconstruction" / "reconstruction.json").read_text())["dense"]
    assert dense["n_depth_maps"] >= 16 and (ci_run / "reconstruction" / "dense.ply").is_file()
    metrics = evaluate_reconstruction(ci_capture, ci_run)
    # 960x540 with a 40 mm baseline at about 0.4 m: 0.1 px of disparity is 0.5 mm of depth
    assert metrics["depth_error_median_mm"] < 3.0
    # the part's 400 x 100 x 50 mm within 0.5 mm (measured: +0.10, -0.28, +0.02): the length
    # between the top face's ends in the images, the width between the side faces (dense: too
    # few SIFT points on them here), the height from the sparse top face
    assert max(abs(e) for e in metrics["dimension_error_per_axis_mm"]) <= 0.5
    assert metrics["dimension_method"][0] == "top-face ends in the images (sparse top plane)"
    assert metrics["dimension_method"][2] == "top face (sparse)"


def _box_faces(box_min, box_max, offset_m: float, rng, n: int = 400, faces=("ymin", "ymax", "zmax")) -> np.ndarray:
    """Points on the named faces of a box, each face moved offset_m outwards."""
    out = []
    for face in faces:
        axis, side = "xyz".index(face[0]), face[1:]
        p = rng.uniform(box_min + 0.012, box_max - 0.012, (n, 3))
        p[:, axis] = (box_max[axis] + offset_m) if side == "max" else (box_min[axis] - offset_m)
        out.append(p)
    return np.concatenate(out)


def test_part_dimensions_take_each_face_from_the_first_cloud_that_has_it():
    rng = np.random.default_rng(0)
    lo, hi = np.array([-0.2, -0.05, 0.0]), np.array([0.2, 0.05, 0.05])
    sparse = _box_faces(lo, hi, 0.0001, rng, faces=("zmax",))
    dense = _box_faces(lo, hi, 0.001, rng)
    top = rng.uniform([-0.2, -0.05, 0.05], [0.2, 0.05, 0.05], (20000, 3))  # fills the top face to its edges
    dims, how = part_dimensions_m({"sparse": sparse, "dense": np.concatenate([dense, top])}, lo, hi)
    np.testing.assert_allclose(dims[1], 0.102, atol=1e-6)  # both side faces 1 mm out, from the dense cloud
    np.testing.assert_allclose(dims[2], 0.0501, atol=1e-6)  # the top face from the sparse points
    np.testing.assert_allclose(dims[0], 0.4, atol=0.002)  # the top face's extent
    assert how == ["top-face extent (dense)", "faces (dense, dense)", "top face (sparse)"]
    # without points on the side faces, the width is the top face's extent only where the top spans the part
    measurable = {"xmin", "xmax", "ymin", "ymax", "zmax", "top spans x"}
    dims, how = part_dimensions_m({"sparse": sparse}, lo, hi, measurable=measurable)
    assert np.isfinite(dims[0]) and np.isnan(dims[1]) and how[1].startswith("too few points on the faces")


@pytest.mark.slow
def test_ci_seam_from_true_masks_is_within_a_millimetre(ci_capture, ci_run, tmp_path):
    """Estimated poses and depth, the simulation's masks: what reconstruction and lifting cost."""
    import shutil

    from weldmap.eval.seam_eval import evaluate_seam_files
    from weldmap.localization import localize
    from weldmap.segmentation import SegmentOptions, segment

    run = tmp_path / "run"
    shutil.copytree(ci_run / "reconstruction", run / "reconstruction")
    segment(ci_capture, run, SegmentOptions(segmenter="oracle"))
    result = localize(run)
    assert result.chosen == "hybrid"
    metrics = evaluate_seam_files(ci_capture, result.seam_maps["hybrid"])
    assert metrics["rmse_mm"] < 1.0 and metrics["completeness"] > 0.95 and metrics["precision"] > 0.95


@pytest.mark.slow
def test_features_and_matches_are_reused_only_for_the_same_images(ci_capture, tmp_path):
    from weldmap.io.capture import read_capture
    from weldmap.reconstruction import _features_and_matches

    folder = _photos(ci_capture, tmp_path, 3)
    out = tmp_path / "run" / "reconstruction"
    out.mkdir(parents=True)
    # an interrupted extraction leaves only its partial file: it is never taken for a database
    (out / ".database.db.partial").write_bytes(b"half a database")

    def made(capture) -> dict:
        timings: dict = {}
        names = [p.name for p in capture.images]
        _features_and_matches(capture, names, capture.camera_of(capture.images[0]), (960, 540), ReconstructOptions(),
                              False, out, timings)
        return timings

    capture = read_capture(folder)
    assert made(capture)["features_s"] > 0 and (out / "database.db").is_file()
    assert not (out / ".database.db.partial").exists()
    assert made(capture)["features_s"] == 0.0  # the same images: reused
    images = sorted((folder / "images").iterdir())
    shutil.copy(sorted((ci_capture / "images").iterdir())[5], images[1])  # the user replaced a photo
    assert made(read_capture(folder))["features_s"] > 0


@pytest.mark.slow
def test_images_are_numbered_in_the_order_of_their_names_whatever_thread_finishes_first(ci_capture, tmp_path):
    import pycolmap

    from weldmap.sfm.colmap import extract_sift

    folder = _photos(ci_capture, tmp_path, 6)
    names = sorted(p.name for p in (folder / "images").iterdir())[::-1]
    database = tmp_path / "database.db"
    extract_sift(database, folder / "images", names, camera=None, num_threads=4)
    db = pycolmap.Database.open(database)
    try:
        images = sorted(db.read_all_images(), key=lambda image: image.image_id)
        assert [image.name for image in images] == sorted(names)
        assert all(db.num_keypoints_for_image(image.image_id) > 100 for image in images)
    finally:
        db.close()


@pytest.mark.slow
def test_matching_in_parts_gives_the_same_database_every_time(ci_capture, tmp_path):
    import sqlite3

    from weldmap.sfm.colmap import extract_sift, image_pairs, match

    folder = _photos(ci_capture, tmp_path, 5)
    names = sorted(p.name for p in (folder / "images").iterdir())
    features = tmp_path / "features.db"
    extract_sift(features, folder / "images", names, camera=None)
    pairs = image_pairs(features)
    assert len(pairs) == 10 and len({frozenset(p) for p in pairs}) == 10 and {n for p in pairs for n in p} == set(names)

    def tables(parts: int, name: str) -> dict[str, list]:
        database = tmp_path / name
        shutil.copyfile(features, database)
        match(database, parts=parts)
        with sqlite3.connect(database) as db:
            return {table: db.execute(f"SELECT pair_id, rows, data FROM {table} ORDER BY pair_id").fetchall()
                    for table in ("matches", "two_view_geometries")}

    one, two, again = tables(1, "one.db"), tables(2, "two.db"), tables(2, "again.db")
    assert two == again  # the same verified pairs to the bit, whatever order the threads ran in
    assert len(one["matches"]) == 10 and two["matches"] == one["matches"]  # matching draws nothing
    assert len(two["two_view_geometries"]) == 10 and sum(rows for _, rows, _ in two["two_view_geometries"]) > 100
    assert not list(tmp_path.glob(".two.db.*"))  # the parts' copies and pair lists are gone


def test_sift_upsamples_only_images_below_the_resolution_it_needs():
    from weldmap.reconstruction import _first_octave

    options = ReconstructOptions()
    assert _first_octave((960, 540), options) == -1 and _first_octave((1280, 720), options) == -1
    assert _first_octave((1920, 1080), options) == 0 and _first_octave((1080, 1920), options) == 0
    # downscaled to max_image_size first: a 6000 px photo is matched at 3200 px, natively
    assert _first_octave((6000, 4000), options) == 0
    assert _first_octave((6000, 4000), replace(options, max_image_size=1600)) == -1
