"""Dense stereo refuses a pair whose disparity search would not fit the rectified images,
instead of handing OpenCV a window past the image edge (which it answers with a negative
allocation)."""

from __future__ import annotations

import numpy as np
import pytest

from weldmap.camera import PinholeCamera
from weldmap.dense import DenseOptions, stereo_depth
from weldmap.views import RegisteredImage


def test_a_pair_too_wide_for_the_scene_depth_is_refused():
    camera = PinholeCamera(640, 480, 600.0, 600.0, 319.5, 239.5)
    left = RegisteredImage("a.png", np.eye(4), camera)
    T = np.eye(4)
    T[0, 3] = 0.2  # 200 mm apart, looking at a scene 0.1-0.12 m away: disparities of 1000 px and more
    right = RegisteredImage("b.png", T, camera)
    image = np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8)
    with pytest.raises(ValueError, match="does not fit a .* px wide rectified pair"):
        stereo_depth(image, image, left, right, (0.10, 0.12), DenseOptions(scale=1.0))
