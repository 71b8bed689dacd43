"""Seams behind the surface every depth map sees are dropped; seams on it are kept."""

from __future__ import annotations

import numpy as np

from weldmap.io.camera import PinholeCamera
from weldmap.io.seam_map import SeamMap, SeamPolyline
from weldmap.seam.behind_surfaces import drop_hidden_seams
from weldmap.seam.lift import DepthMap

from ..planes import looking_at

CAMERA = PinholeCamera(320, 240, 300.0, 300.0, 159.5, 119.5)
TOLERANCE_M = 0.004


TOP_M = 0.02


def _views_and_depths_of_the_top():
    """Four views of a part's top, the plane z = TOP_M above the table, from 0.3 m, with their exact
    depth maps."""
    views, depths = {}, {}
    for k in range(4):
        az = np.radians(90 * k + 20)
        eye = np.array([0.2 * np.cos(az), 0.2 * np.sin(az), 0.25])
        view = looking_at(CAMERA, eye, np.array([0.0, 0.0, TOP_M]), name=f"v{k}.png")
        u, v = np.meshgrid(np.arange(CAMERA.width_px), np.arange(CAMERA.height_px))
        rays_cam = np.stack([(u - CAMERA.cx_px) / CAMERA.fx_px, (v - CAMERA.cy_px) / CAMERA.fy_px,
                             np.ones(u.shape)], -1)
        R, t = view.T_world_cam[:3, :3], view.T_world_cam[:3, 3]
        # where each ray meets the top
        depths[view.name] = DepthMap((TOP_M - t[2]) / (rays_cam @ R[2]), distorted=False)
        views[view.name] = view
    return views, depths


def _seam(points_m: np.ndarray) -> SeamPolyline:
    n = len(points_m)
    return SeamPolyline(points_m, False, np.full(n, 4), np.ones(n), np.zeros(n))


def _line(z_m: float) -> np.ndarray:
    return np.column_stack([np.linspace(-0.03, 0.03, 40), np.full(40, 0.01), np.full(40, z_m)])


def test_a_seam_inside_the_part_is_dropped_and_one_on_its_surface_kept():
    views, depths = _views_and_depths_of_the_top()
    on, inside = _seam(_line(TOP_M)), _seam(_line(TOP_M - 0.012))
    kept, hidden = drop_hidden_seams(SeamMap((on, inside), "hybrid"), views, depths, TOLERANCE_M)
    assert kept.seams == (on,)
    assert [h.seam for h in hidden] == [inside] and hidden[0].views_behind == 4 and hidden[0].views_on == 0
    assert "left out of the seam map" in kept.warnings[-1] and "60 mm" in kept.warnings[-1]
    assert hidden[0].to_json()["n_points"] == 40


def test_a_seam_partly_on_the_surface_or_without_depth_maps_is_kept():
    views, depths = _views_and_depths_of_the_top()
    # the first 30 of 40 points on the top: most of the seam was seen
    partly = _seam(np.concatenate([_line(TOP_M)[:30], _line(TOP_M - 0.012)[30:]]))
    kept, hidden = drop_hidden_seams(SeamMap((partly,), "hybrid"), views, depths, TOLERANCE_M)
    assert kept.seams == (partly,) and not hidden
    inside = SeamMap((_seam(_line(TOP_M - 0.012)),), "triangulation")
    assert drop_hidden_seams(inside, views, {}, TOLERANCE_M) == (inside, [])


def test_a_seam_under_the_table_is_dropped_without_depth_maps():
    views, _ = _views_and_depths_of_the_top()
    under = _seam(_line(-0.02))
    kept, hidden = drop_hidden_seams(SeamMap((under,), "depth"), views, {}, TOLERANCE_M)
    assert not kept.seams and hidden[0].below_table and "under the table" in kept.warnings[-1]
