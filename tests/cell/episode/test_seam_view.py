"""The picture of the found seam: the seam's pixels where the pipeline's pose puts them, broken
where it leaves the frame or passes behind the camera, on the view that sees most of it."""

from __future__ import annotations

import numpy as np

from cell.episode.seam_view import _polylines_px, best_view
from weldmap.io.camera import PinholeCamera
from weldmap.io.views import RegisteredImage

CAMERA = PinholeCamera(width_px=640, height_px=480, fx_px=500.0, fy_px=500.0, cx_px=319.5, cy_px=239.5)


def _view(name: str, x_m: float) -> RegisteredImage:
    T = np.eye(4)
    T[0, 3] = x_m  # looking down the marker frame's +z from x_m
    return RegisteredImage(name, T, CAMERA)


def test_the_seam_is_drawn_where_the_pose_projects_it_and_broken_outside_the_frame():
    # a line at 1 m depth from x = -0.2 to 1.0 m: inside the frame up to x = 0.32 m, then outside;
    # a stretch behind the camera after it
    x = np.linspace(-0.2, 1.0, 121)
    points = np.column_stack([x, np.zeros_like(x), np.ones_like(x)])
    points = np.vstack([points, [[0.0, 0.0, -1.0], [0.1, 0.0, -1.0]]])
    pieces = _polylines_px(points, _view("a", 0.0))
    assert len(pieces) == 1
    np.testing.assert_allclose(pieces[0][:, 1], CAMERA.cy_px)
    np.testing.assert_allclose(pieces[0][0, 0], CAMERA.cx_px - 0.2 * CAMERA.fx_px)
    assert pieces[0][:, 0].max() < CAMERA.width_px


def test_the_view_that_sees_most_of_the_seam_is_chosen():
    x = np.linspace(0.0, 0.6, 61)
    points = np.column_stack([x, np.zeros_like(x), np.ones_like(x)])
    assert best_view({"left": _view("left", -0.5), "middle": _view("middle", 0.3)}, points) == "middle"
    assert best_view({"behind": _view("behind", 0.0)}, points * [1, 1, -1]) is None
