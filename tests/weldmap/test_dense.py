"""Dense stereo splats its points at the depth of the pixel centres, and refuses a pair whose
disparity search would not fit the rectified images instead of handing OpenCV a window past
the image edge (which it answers with a negative allocation)."""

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


def test_splatted_depth_is_the_surface_at_the_pixel_centre_and_the_front_one_at_an_occlusion():
    from weldmap.dense import splat_depth

    K = np.array([[500.0, 0, 50.0], [0, 500.0, 40.0], [0, 0, 1]])
    # a plane slanted 70 deg about the image x axis, sampled 16 times per pixel as a
    # matcher at four times the resolution would
    step = 0.25
    u, v = np.meshgrid(np.arange(-0.5 + step / 2, 100 - 0.5, step), np.arange(-0.5 + step / 2, 80 - 0.5, step))
    rays = np.stack([(u - 50.0) / 500.0, (v - 40.0) / 500.0, np.ones_like(u)], -1).reshape(-1, 3)
    normal, d = np.array([0.0, np.sin(np.radians(70)), -np.cos(np.radians(70))]), -0.4 * np.cos(np.radians(70))
    points = rays * (d / (rays @ normal))[:, None]
    depth = splat_depth(points, K, (80, 100), front_tolerance_ratio=0.01)
    vc, uc = np.mgrid[0:80, 0:100]
    centre_rays = np.stack([(uc - 50.0) / 500.0, (vc - 40.0) / 500.0, np.ones_like(uc, float)], -1)
    truth = d / (centre_rays @ normal)
    # a pixel's depth changes by about 2.2 mm across it here: the nearest sample would be ~1 mm off
    assert np.nanmax(np.abs(depth - truth)) < 1e-4
    # a farther surface behind the same pixels does not pull the depth back
    behind = points * 1.5
    both = splat_depth(np.concatenate([points, behind]), K, (80, 100), front_tolerance_ratio=0.01)
    np.testing.assert_allclose(both, depth, rtol=1e-6)
