"""The end of a face measured in posed images: rendered plates with a known end."""

from __future__ import annotations

import numpy as np

from weldmap.eval.edges import face_end_m
from weldmap.io.camera import PinholeCamera

from ..planes import Plane, looking_at, render

CAMERA = PinholeCamera(640, 480, 700.0, 700.0, 319.5, 239.5)
TOP_M, END_M = 0.05, 0.2


def _plate_and_table() -> list[Plane]:
    top = Plane(TOP_M, lambda x, y: (np.abs(x) < END_M) & (np.abs(y) < 0.05), seed=1, mean=170.0, contrast=35.0)
    table = Plane(0.0, lambda x, y: np.ones_like(x, bool), seed=2, mean=90.0, contrast=40.0)
    return [top, table]


def _views_around(target_x_m: float) -> dict:
    views = {}
    for k, azimuth in enumerate(np.radians([0, 60, 120, 180, 240, 300])):
        name = f"view_{k}.png"
        centre = [target_x_m + 0.25 * np.cos(azimuth), 0.25 * np.sin(azimuth), 0.32]
        views[name] = looking_at(CAMERA, centre, [target_x_m, 0.0, TOP_M], name)
    return views


def test_the_end_of_a_plate_is_found_within_a_twentieth_of_a_millimetre():
    planes = _plate_and_table()
    for end in (END_M, -END_M):
        views = _views_around(end)
        images = {name: render(view, planes) for name, view in views.items()}
        # the search starts 2 mm off the end, as a nominal drawing or a coarse cloud would put it
        found = face_end_m(images, views, TOP_M, 0, end + 0.002, (-0.04, 0.04))
        assert found is not None and found.n_views == len(views)
        assert abs(found.position_m - end) < 5e-5, (end, found)
        # on a plane 1 mm too high the end moves as each view's rays do
        higher = face_end_m(images, views, TOP_M + 0.001, 0, end, (-0.04, 0.04))
        assert higher.spread_m > 5 * found.spread_m


def test_views_that_do_not_see_the_face_from_above_measure_nothing():
    views = {name: looking_at(CAMERA, np.array(view.center_m) * [1, 1, 0] + [0, 0, 0.02], [END_M, 0, TOP_M], name)
             for name, view in _views_around(END_M).items()}
    images = {name: np.full((480, 640), 128, np.uint8) for name in views}
    assert face_end_m(images, views, TOP_M, 0, END_M, (-0.04, 0.04)) is None
