"""Rendering agrees with the scene's geometry: depth, weld mask and marker corners."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import trimesh

from cell.sim.camera_tool import FREE_CAMERA
from cell.sim.visibility import visible_points
from cell.transforms import apply, invert, look_at
from weldmap.io.ground_truth import read_seam_csv
from weldmap.io.markers import ARUCO_DICTIONARIES, MarkerLayout

from ...conftest import DEFAULT_SCENE


def _part_center_world(cell, data):
    return cell.T_world_workpiece(data)[:3, 3] + np.array([0.0, 0.0, 0.03])


def _view(cell, data, az_deg, el_deg, distance_m=0.4, target_offset=(0.0, 0.0, 0.0)):
    target = _part_center_world(cell, data) + np.asarray(target_offset)
    a, e = np.deg2rad(az_deg), np.deg2rad(el_deg)
    eye = target + distance_m * np.array([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)])
    return look_at(eye, target)


def test_intrinsics_follow_mujoco_fovy(default_cell):
    K = default_cell.camera.intrinsics().K
    fovy = np.deg2rad(default_cell.model.cam_fovy[default_cell.model.camera(default_cell.camera_name).id])
    assert K[1, 1] == pytest.approx(0.5 * 1080 / np.tan(fovy / 2))
    assert np.rad2deg(default_cell.camera.intrinsics().horizontal_fov_rad) == pytest.approx(66.0)


@pytest.mark.parametrize("distance_m", [0.15, 0.3, 0.5])
def test_depth_above_tube_top_face_equals_the_distance(default_cell, renderer, distance_m):
    data = default_cell.make_data("park")  # the arm out of the free camera's way
    # the top face height comes from the part's own mesh file, not from the renderer
    outer = trimesh.load(DEFAULT_SCENE / "assets" / "tube_a_outer.obj", process=False)
    top_z_wp = outer.vertices[:, 2].max()
    T_world_wp = default_cell.T_world_workpiece(data)
    point_on_top = apply(T_world_wp, np.array([[-0.1, 0.0, top_z_wp]]))[0]  # mid section a, away from the weld
    eye = point_on_top + np.array([0.0, 0.0, distance_m])
    frame = renderer.render(data, T_world_cam=look_at(eye, point_on_top, up_hint=np.array([0.0, 1.0, 0.0])))
    h, w = frame.depth_m.shape
    centre = frame.depth_m[h // 2 - 1:h // 2 + 1, w // 2 - 1:w // 2 + 1]
    assert np.abs(centre - distance_m).max() < 1e-4


def _visible_seam_pixels(cell, frame, data):
    truth = read_seam_csv(DEFAULT_SCENE / "seam.csv")
    points_world = apply(cell.T_world_workpiece(data), truth.points_m[~truth.hidden])
    seen, px = visible_points(frame, points_world)
    return px[seen]


@pytest.mark.parametrize("az_deg,el_deg", [(-90, 35), (0, 40), (135, 45), (-60, 80)])
def test_weld_mask_covers_the_projected_seam(default_cell, renderer, az_deg, el_deg):
    data = default_cell.make_data("park")  # the arm out of the free camera's way
    frame = renderer.render(data, T_world_cam=_view(default_cell, data, az_deg, el_deg))
    px = _visible_seam_pixels(default_cell, frame, data)
    assert len(px) > 100, "too few seam points visible to judge the mask"
    inside = frame.weld_mask[px[:, 1], px[:, 0]]
    assert inside.mean() >= 0.95, inside.mean()


def test_weld_mask_is_only_the_bead(default_cell, renderer):
    data = default_cell.make_data("park")  # the arm out of the free camera's way
    frame = renderer.render(data, T_world_cam=_view(default_cell, data, -90, 60))
    # the bead is about 8 mm wide: at 0.4 m and f = 1478 px that is 25-35 px across
    rows = np.nonzero(frame.weld_mask.any(axis=1))[0]
    widths = frame.weld_mask[rows].sum(axis=1)
    assert 15 < np.median(widths) < 60
    assert frame.weld_mask.mean() < 0.05


def test_marker_corners_match_apriltag_detection(default_cell, renderer):
    layout = MarkerLayout.from_json(DEFAULT_SCENE / "markers.json").by_id()
    data = default_cell.make_data("park")  # the arm out of the free camera's way
    T_world_wp = default_cell.T_world_workpiece(data)
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, ARUCO_DICTIONARIES["tag36h11"]))
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(dictionary, params)
    checked = 0
    for az, el, offset_y in [(-90, 60, -0.18), (90, 55, 0.18)]:
        # shadows off: an edge of shadow through a tag corner pulls the corner refinement off by ~1 px
        frame = renderer.render(data, T_world_cam=_view(default_cell, data, az, el, 0.45, (0.0, offset_y, -0.03)),
                                shadows=False)
        corners, ids, _ = detector.detectMarkers(cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2GRAY))
        assert ids is not None and len(ids) >= 10
        for tag_corners, tag_id in zip(corners, ids.ravel()):
            assert int(tag_id) in layout, f"detected tag {tag_id} is not in markers.json"
            projected = frame.intrinsics.project(apply(invert(frame.T_world_cam),
                                                       apply(T_world_wp, layout[int(tag_id)].corners_m)))
            error_px = np.linalg.norm(tag_corners.reshape(4, 2) - projected, axis=1)
            assert error_px.max() < 1.0, (tag_id, error_px)
            checked += 1
    assert checked >= 20


def test_frames_equal_mujoco_renderers_three_drawings(default_cell, renderer):
    """Colour, depth and weld mask from two drawings are the pixels mujoco.Renderer gives from three."""
    import mujoco

    data = default_cell.make_data("park")  # the arm out of the free camera's way
    T_world_cam = _view(default_cell, data, -90, 45)
    frame = renderer.render(data, T_world_cam=T_world_cam)
    h, w = frame.depth_m.shape
    reference = mujoco.Renderer(default_cell.model, h, w)
    camera = FREE_CAMERA  # where render() left it
    try:
        reference.update_scene(data, camera=camera)
        rgb = reference.render()
        reference.enable_depth_rendering()
        reference.update_scene(data, camera=camera)
        depth = reference.render()
        reference.disable_depth_rendering()
        reference.enable_segmentation_rendering()
        reference.update_scene(data, camera=camera)
        segments = reference.render()
    finally:
        reference.close()
    weld = (segments[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & np.isin(segments[..., 0], default_cell.weld_geom_ids())
    assert weld.sum() > 1000  # the bead is in view
    assert np.array_equal(frame.rgb, rgb)
    assert np.array_equal(frame.weld_mask, weld)
    seen = np.isfinite(frame.depth_m)
    assert seen.mean() > 0.5 and np.array_equal(frame.depth_m[seen], depth[seen])
