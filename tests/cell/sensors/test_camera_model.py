"""The realistic camera differs from the ideal one exactly as its model says."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from cell.sensors.camera_model import (IDEAL, REALISTIC, CameraModel, apply_camera, lens_warp, linear_light,
                                       required_padding_px)
from weldmap.io.camera import PinholeCamera

PINHOLE = PinholeCamera(640, 360, 500.0, 500.0, 319.5, 179.5)


def test_distortion_moves_points_where_opencv_projects_them():
    lens = REALISTIC.lens(PINHOLE)
    pad = required_padding_px(lens)
    warp = lens_warp(lens, pad)
    # a bright dot in the padded pinhole render at a known ray ...
    rays = np.array([[0.4, 0.25, 1.0], [-0.55, -0.3, 1.0], [0.6, 0.05, 1.0]])  # out where distortion shows
    for ray in rays:
        img = np.zeros((360 + 2 * pad, 640 + 2 * pad, 3), np.float32)
        u, v = PINHOLE.project(ray[None])[0] + pad
        cv2.circle(img, (int(round(u * 16)), int(round(v * 16))), 16 * 3, (1, 1, 1), -1, cv2.LINE_AA, shift=4)
        model = CameraModel(distortion=REALISTIC.distortion, vignetting=0, exposure_jitter=0, white_balance_jitter=0,
                            full_well_electrons=np.inf, read_noise_electrons=0, jpeg_quality=None)
        out = apply_camera(model, img, warp, np.random.default_rng(0)).astype(float)[..., 0]
        ys, xs = np.nonzero(out > 10)
        w = out[ys, xs]
        centroid = np.array([(xs * w).sum() / w.sum(), (ys * w).sum() / w.sum()])
        # ... lands where OpenCV's distortion model puts that ray
        expected, _ = cv2.projectPoints(ray[None], np.zeros(3), np.zeros(3), lens.K, np.asarray(lens.distortion))
        assert np.linalg.norm(centroid - expected.ravel()) < 0.3
        undistorted = PINHOLE.project(ray[None])[0]
        assert np.linalg.norm(expected.ravel() - undistorted) > 2.0  # and that is visibly not the pinhole


def test_ideal_camera_changes_nothing():
    pad = required_padding_px(IDEAL.lens(PINHOLE))
    rng = np.random.default_rng(1)
    srgb = rng.integers(0, 256, (360 + 2 * pad, 640 + 2 * pad, 3), dtype=np.uint8)
    out = apply_camera(IDEAL, linear_light(srgb), lens_warp(IDEAL.lens(PINHOLE), pad), rng)
    assert np.abs(out.astype(int) - srgb[pad:pad + 360, pad:pad + 640]).max() <= 1


@pytest.mark.parametrize("level", [0.05, 0.2, 0.6])
def test_sensor_noise_has_the_modelled_spread(level):
    model = CameraModel(distortion=(0, 0, 0, 0, 0), vignetting=0, exposure_jitter=0, white_balance_jitter=0,
                        jpeg_quality=None)
    warp = lens_warp(model.lens(PINHOLE), 0)
    flat = np.full((360, 640, 3), level, np.float32)
    out = apply_camera(model, flat, warp, np.random.default_rng(2))
    measured = linear_light(out)[..., 1].std()
    expected = np.sqrt(level * model.full_well_electrons + model.read_noise_electrons**2) / model.full_well_electrons
    assert measured == pytest.approx(expected, rel=0.15)


@pytest.mark.parametrize("expected_electrons", [3.0, 40.0, 400.0])
def test_read_electrons_have_the_shot_and_read_noise_mean_and_spread(expected_electrons):
    from cell.sensors.camera_model import sensor_noise

    read = sensor_noise(np.full(200_000, expected_electrons), 2.5, np.random.default_rng(3))
    assert read.dtype == np.float32
    assert read.mean() == pytest.approx(expected_electrons, abs=0.05)
    assert read.std() == pytest.approx(np.sqrt(expected_electrons + 2.5**2), rel=0.02)


def test_a_dark_pixel_counts_whole_electrons_by_the_poisson_law():
    from cell.sensors.camera_model import sensor_noise

    read = sensor_noise(np.full(200_000, 3.0), 0.0, np.random.default_rng(4))
    # the Gaussian limit would read below zero 4 % of the time; Poisson reads none 5 % of the time
    assert (read == np.round(read)).all() and read.min() == 0.0
    assert np.mean(read == 0) == pytest.approx(np.exp(-3.0), abs=0.003)


def test_vignetting_darkens_the_corners_by_its_amount():
    model = CameraModel(distortion=(0, 0, 0, 0, 0), vignetting=0.3, exposure_jitter=0, white_balance_jitter=0,
                        full_well_electrons=np.inf, read_noise_electrons=0, jpeg_quality=None)
    out = linear_light(apply_camera(model, np.full((360, 640, 3), 0.5, np.float32),
                                    lens_warp(model.lens(PINHOLE), 0), np.random.default_rng(0)))
    assert out[180, 320, 0] == pytest.approx(0.5, abs=0.01)
    assert out[0, 0, 0] == pytest.approx(0.5 * (1 - 0.3), abs=0.01)
