"""Dense stereo splats its points at the depth of the pixel centres, and refuses a pair whose
disparity search would not fit the rectified images instead of handing OpenCV a window past
the image edge (which it answers with a negative allocation)."""

from __future__ import annotations

import numpy as np
import pytest

from weldmap.io.camera import PinholeCamera
from weldmap.io.views import RegisteredImage
from weldmap.sfm.dense import DenseOptions, stereo_depth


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
    from weldmap.sfm.dense import splat_depth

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


TABLE_CAMERA = PinholeCamera(640, 480, 700.0, 700.0, 319.5, 239.5)


def _table_pair(seed: int, elevation_deg: float) -> tuple[RegisteredImage, RegisteredImage, list[np.ndarray]]:
    """Two views 40 mm apart of a textured table (z = 0) from 0.35 m at an elevation, and their images."""
    import cv2

    from ..planes import Plane, looking_at, render

    table = Plane(0.0, lambda x, y: np.ones_like(x, bool), seed=seed, mean=120.0, contrast=50.0, cell_m=0.0004)
    e = np.radians(elevation_deg)
    centre = np.array([-0.35 * np.cos(e), 0.0, 0.35 * np.sin(e)])
    ref = looking_at(TABLE_CAMERA, centre, [0.0, 0.0, 0.0], "a.png")
    other = looking_at(TABLE_CAMERA, centre + [0.0, 0.04, 0.0], [0.0, 0.04, 0.0], "b.png")
    return ref, other, [cv2.cvtColor(render(view, [table]), cv2.COLOR_GRAY2BGR) for view in (ref, other)]


def _table_depth(view: RegisteredImage) -> np.ndarray:
    """The table's depth (H, W) at every pixel centre of a view."""
    c = TABLE_CAMERA
    v, u = np.mgrid[0:c.height_px, 0:c.width_px].astype(float)
    rays = np.stack([(u - c.cx_px) / c.fx_px, (v - c.cy_px) / c.fy_px, np.ones_like(u)], -1) @ view.T_world_cam[:3, :3].T
    return -view.center_m[2] / rays[..., 2]  # the rays have unit depth, so the plane's parameter is its depth


def test_a_slanted_plane_comes_out_at_its_depth_with_four_path_aggregation():
    """A table seen at 45 deg: its depth grows up the image, the slope along which one-sided
    aggregation paths lag (OpenCV's 3-way mode puts it 0.17 mm too far here)."""
    ref, other, images = _table_pair(seed=3, elevation_deg=45.0)
    truth = _table_depth(ref)
    bias_mm = {}
    for options in (DenseOptions(scale=2.0), DenseOptions(scale=2.0, aggregation="3way")):
        depth = stereo_depth(*images, ref, other, (0.25, 0.6), options)
        known = np.isfinite(depth)
        assert known.mean() > 0.7
        bias_mm[options.aggregation] = float(np.median(depth[known] - truth[known])) * 1000
    assert abs(bias_mm["hh4"]) < 0.1, bias_mm
    assert bias_mm["3way"] > 0.12, bias_mm  # what the default avoids


def test_an_unknown_aggregation_is_refused():
    with pytest.raises(ValueError, match="aggregation 'hh8' is not one of"):
        DenseOptions(aggregation="hh8")


def _write_colmap_array(path, array: np.ndarray) -> None:
    """COLMAP's dense array format: 'width&height&channels&' then float32 in column-major order."""
    a = array if array.ndim == 3 else array[..., None]
    h, w, c = a.shape
    path.write_bytes(f"{w}&{h}&{c}&".encode() + np.asarray(a.transpose(1, 0, 2), np.float32).ravel(order="F").tobytes())


def test_colmap_depth_maps_are_read_in_image_order_and_a_truncated_one_is_named(tmp_path):
    from weldmap.errors import WeldmapError
    from weldmap.sfm.colmap import read_dense_array

    depth = np.arange(12, dtype=np.float32).reshape(3, 4)  # 3 rows, 4 columns: not square, not symmetric
    _write_colmap_array(tmp_path / "view.jpg.geometric.bin", depth)
    np.testing.assert_array_equal(read_dense_array(tmp_path / "view.jpg.geometric.bin"), depth)
    normals = np.random.default_rng(0).normal(size=(3, 4, 3)).astype(np.float32)
    _write_colmap_array(tmp_path / "n.bin", normals)
    np.testing.assert_array_equal(read_dense_array(tmp_path / "n.bin"), normals)
    (tmp_path / "cut.bin").write_bytes((tmp_path / "view.jpg.geometric.bin").read_bytes()[:-8])
    with pytest.raises(WeldmapError, match="cut.bin holds 10 values for a 4x3x1 map"):
        read_dense_array(tmp_path / "cut.bin")


def test_a_depth_map_moves_into_another_pinhole_geometry_without_blending_its_edges():
    from weldmap.sfm.dense import resample_depth

    # COLMAP's undistorted camera of a view: another focal length and principal point
    source = PinholeCamera(200, 150, 180.0, 180.0, 101.0, 74.0)
    target = PinholeCamera(200, 150, 200.0, 200.0, 99.5, 74.5)
    v, u = np.mgrid[0:150, 0:200].astype(float)
    x_source = (u - source.cx_px) / source.fx_px  # the ray's x/z
    depth = np.where(x_source < 0.05, 0.4, 0.6).astype(np.float32)  # a step at x/z = 0.05
    out = resample_depth(depth, source, target)
    x_target = (u - target.cx_px) / target.fx_px
    inside = np.isfinite(out)
    assert inside.mean() > 0.85  # the target sees a little more than the source's field
    assert set(np.unique(out[inside])) <= {np.float32(0.4), np.float32(0.6)}  # nothing blended
    clear = inside & (np.abs(x_target - 0.05) > 1.0 / 180.0)  # a source pixel away from the step
    np.testing.assert_array_equal(out[clear], np.where(x_target[clear] < 0.05, 0.4, 0.6).astype(np.float32))


def test_with_cuda_the_depth_maps_come_from_patch_match_in_each_image_geometry(tmp_path, monkeypatch):
    """The PatchMatch branch (this machine has no CUDA, so COLMAP's own run is replaced by maps
    of a known plane in COLMAP's undistorted cameras)."""
    from weldmap.io.capture import Capture
    from weldmap.reconstruction import _dense
    from weldmap.sfm import colmap
    from weldmap.sfm.dense import read_depth_png

    camera = PinholeCamera(160, 120, 150.0, 150.0, 79.5, 59.5)
    undistorted = PinholeCamera(160, 120, 140.0, 140.0, 80.0, 60.0)
    images = {f"view_{k}.jpg": RegisteredImage(f"view_{k}.jpg", np.eye(4), camera) for k in range(3)}
    plane = np.full((120, 160), 0.45, np.float32)
    monkeypatch.setattr(colmap, "has_cuda", lambda: True)
    monkeypatch.setattr(colmap, "patch_match_depth", lambda *args: {n: (plane, undistorted) for n in list(images)[:2]})
    report = _dense(Capture(tmp_path, (), {}, {}), images, np.zeros((0, 3)), tmp_path, None)
    assert report["method"].startswith("COLMAP PatchMatch") and report["n_depth_maps"] == 2
    assert report["skipped"] == {"view_2.jpg": "PatchMatch gave no depth map"}
    depth = read_depth_png(tmp_path / "depth" / "view_0.png")
    assert depth.shape == (120, 160) and np.nanmax(np.abs(depth - 0.45)) < 1e-4 and np.isfinite(depth).mean() > 0.85
    assert (tmp_path / "dense.ply").is_file()


def test_a_pair_matched_once_gives_the_partner_its_own_depth_of_the_surface():
    """The reference's matches seen from the partner are the partner's depth map: as close to
    the plane as the partner matched against the reference itself."""
    from weldmap.sfm.dense import depth_map, stereo_points

    ref, other, images = _table_pair(seed=4, elevation_deg=50.0)
    options = DenseOptions(scale=2.0)
    truth = _table_depth(other)
    derived = depth_map(stereo_points(*images, ref, other, (0.25, 0.6), options), other, options, source=ref)
    own = stereo_depth(*images[::-1], other, ref, (0.25, 0.6), options)
    for depth in (derived, own):
        assert np.isfinite(depth).mean() > 0.7
    known = np.isfinite(derived) & np.isfinite(own)
    assert known.mean() > 0.7
    error_mm = (derived[known] - truth[known]) * 1000
    own_error_mm = (own[known] - truth[known]) * 1000
    assert abs(np.median(error_mm)) < 0.1  # unbiased
    assert np.median(np.abs(error_mm)) < 1.1 * np.median(np.abs(own_error_mm))  # and no noisier (0.2 mm each)


def test_views_that_chose_each_other_are_matched_once_and_others_alone():
    from weldmap.sfm.dense import StereoPair, pairs_to_match

    pairs = {"a": StereoPair("a", "b", (0.2, 0.5)), "b": StereoPair("b", "a", (0.2, 0.5)),
             "c": StereoPair("c", "b", (0.2, 0.5)), "d": "no neighbour close and parallel enough for stereo"}
    jobs = pairs_to_match(pairs)
    assert [(pair.name, pair.partner, both) for pair, both in jobs] == [("a", "b", True), ("c", "b", False)]


def test_backprojected_points_thin_out_only_where_pixels_are_finer_than_half_the_spacing():
    from weldmap.sfm.dense import backproject

    camera = PinholeCamera(64, 48, 1000.0, 1000.0, 31.5, 23.5)
    view = RegisteredImage("v.png", np.eye(4), camera)
    depth = np.full((48, 64), 0.8)  # 0.8 mm pixels: two of them are wider than 1 mm
    depth[:, :32] = 0.3  # 0.3 mm pixels on the left half
    depth[0, 0] = np.nan
    every = backproject(depth, view)
    thinned = backproject(depth, view, spacing_m=0.001)
    assert len(every) == 48 * 64 - 1
    # the far half whole, the near half every other pixel of every other row (less the unknown one)
    assert len(thinned) == 48 * 32 + 24 * 16 - 1
    assert np.allclose(every[:, 2][every[:, 2] > 0.5], 0.8) and np.isin(thinned, every).all()
    # every point where its pixel puts it
    u, v = thinned[:, 0] / thinned[:, 2] * 1000.0 + 31.5, thinned[:, 1] / thinned[:, 2] * 1000.0 + 23.5
    near = thinned[:, 2] < 0.5
    assert np.allclose(u, np.round(u)) and np.all(np.round(u[near]) % 2 == 0) and np.all(np.round(v[near]) % 2 == 0)


def test_matching_round_the_welds_gives_the_whole_pairs_depth_there_and_nothing_far_from_them():
    """The strips round a weld come out as the whole pair's match does there (SGBM's paths cut at
    the strips' margins only), for a fraction of the pixels matched."""
    import cv2

    from weldmap.sfm.dense import match_windows, rectify_pair

    ref, other, images = _table_pair(seed=5, elevation_deg=50.0)
    options = DenseOptions(scale=2.0, weld_band_m=0.006)
    weld = np.zeros((480, 640), np.uint8)
    cv2.line(weld, (150, 120), (500, 330), 1, 5)  # a bead running across the reference view
    masks = (weld > 0, np.zeros_like(weld, bool))  # the partner's mask missed it: the band still holds it
    whole = stereo_depth(*images, ref, other, (0.25, 0.6), options)
    banded = stereo_depth(*images, ref, other, (0.25, 0.6), options, masks)
    distance_px = cv2.distanceTransform((weld == 0).astype(np.uint8), cv2.DIST_L2, 5)
    near = (distance_px < 8) & np.isfinite(whole)  # well inside the band (6 mm: about 12 px here)
    assert near.sum() > 3000
    assert np.isfinite(banded[near]).mean() > 0.97
    same = np.isfinite(banded) & near
    assert np.mean(np.abs(banded[same] - whole[same]) < 2e-5) > 0.97
    far = distance_px > 60
    assert not np.isfinite(banded[far]).any()
    pair = rectify_pair(*images, ref, other, (0.25, 0.6), options, masks)
    assert sum(w.area_px for w in match_windows(pair, options)) < 0.6 * pair.left.size


def test_the_weld_band_holds_every_pixel_within_its_radius_at_the_matching_size_and_none_beyond():
    from weldmap.sfm.dense import _weld_band

    mask = np.zeros((90, 160), bool)
    mask[30, 40:120] = True  # a bead one pixel wide, and a lone pixel
    mask[70, 20] = True
    band = _weld_band(mask, (320, 180), radius_px=9) > 0  # matched at twice the mask's resolution
    assert band.shape == (180, 320)
    weld_v, weld_u = np.nonzero(np.kron(mask, np.ones((2, 2), bool)))
    v, u = np.mgrid[0:180, 0:320]
    distance_px = np.min(np.hypot(v[..., None] - weld_v, u[..., None] - weld_u), axis=-1)
    assert band[distance_px <= 9].all()
    assert not band[distance_px > 9.5].any()


def _band_pair(band: np.ndarray | None, min_disparity: int = 40, num_disparities: int = 64):
    from weldmap.sfm.dense import RectifiedPair

    image = np.zeros((400, 900), np.uint8)
    return RectifiedPair(image, image, min_disparity, num_disparities, False, False, np.eye(4), np.eye(3), band)


def test_the_match_windows_cover_every_band_pixel_once_with_room_for_the_disparities():
    from weldmap.sfm.dense import match_windows

    options = DenseOptions(strip_rows_px=32, strip_margin_px=16)
    band = np.zeros((400, 900), bool)
    band[50:70, 300:800] = True  # a horizontal run: its strips merge
    band[70:380, 600:630] = True  # and a vertical one down from it
    pair = _band_pair(band)
    windows = match_windows(pair, options)
    kept = np.zeros(band.shape, int)
    for w in windows:
        kept[w.keep_rows, w.keep_cols] += 1
        assert w.rows.start <= w.keep_rows.start and w.keep_rows.stop <= w.rows.stop
        assert w.rows.start == max(w.keep_rows.start - 16, 0) and w.rows.stop == min(w.keep_rows.stop + 16, 400)
        # SGBM finds no disparity in a window's first min + num columns: they lie before what is kept
        assert w.cols.start == max(w.keep_cols.start - (40 + 64) - 16, 0)
    assert kept[band].min() == 1 and kept.max() == 1
    assert len(windows) < 12  # of 12 strips with band: the runs' strips merged where that matches fewer pixels
    assert sum(w.area_px for w in windows) < 0.5 * band.size
    empty = match_windows(_band_pair(np.zeros((400, 900), bool)), options)
    assert empty == []
    (whole,) = match_windows(_band_pair(None), options)
    assert whole.rows == whole.keep_rows == slice(0, 400) and whole.cols == whole.keep_cols == slice(0, 900)


def test_round_the_welds_the_depth_is_the_full_scale_match_and_elsewhere_the_coarser_one(tmp_path):
    import cv2

    from weldmap.io.capture import Capture
    from weldmap.reconstruction import _stereo_maps
    from weldmap.sfm.dense import StereoPair

    ref, other, images = _table_pair(seed=6, elevation_deg=50.0)
    (tmp_path / "images").mkdir()
    for view, image in zip((ref, other), images):
        cv2.imwrite(str(tmp_path / "images" / view.name), image)
    options = DenseOptions(scale=2.0, weld_band_m=0.006)
    weld = np.zeros((480, 640), np.uint8)
    cv2.line(weld, (150, 120), (500, 330), 1, 5)
    welds = {ref.name: weld > 0, other.name: np.zeros_like(weld, bool)}
    maps = _stereo_maps(Capture(tmp_path, (), {}, {}), StereoPair(ref.name, other.name, (0.25, 0.6)), True,
                        {ref.name: ref, other.name: other}, options, welds)
    assert set(maps) == {ref.name, other.name}
    depth = maps[ref.name]
    fine = stereo_depth(*images, ref, other, (0.25, 0.6), options)
    coarse = stereo_depth(*images, ref, other, (0.25, 0.6), DenseOptions(scale=1.0))  # half the matching scale
    assert np.isfinite(depth).mean() > 0.7  # the whole view, as the fusion's occlusion test needs it
    distance_px = cv2.distanceTransform((weld == 0).astype(np.uint8), cv2.DIST_L2, 5)
    near = (distance_px < 8) & np.isfinite(fine) & np.isfinite(depth)
    assert near.sum() > 3000 and np.mean(np.abs(depth[near] - fine[near]) < 2e-5) > 0.97
    far = (distance_px > 60) & np.isfinite(depth)
    assert far.sum() > 50000 and np.array_equal(depth[far], coarse[far])


def test_holes_between_a_coarser_matchs_points_take_the_nearer_neighbour_and_nothing_comes_from_the_border():
    from weldmap.sfm.dense import nearer_filled

    depth = np.full((6, 8), np.nan, np.float32)
    depth[::2, ::2] = 0.5
    depth[2, 2] = 0.4  # a nearer surface wins the holes beside it
    filled = nearer_filled(depth, 1)
    assert np.isfinite(filled).all() and filled.max() == np.float32(0.5)
    assert filled[1, 1] == filled[3, 3] == np.float32(0.4) and filled[5, 7] == np.float32(0.5)
    np.testing.assert_array_equal(filled[::2, ::2], depth[::2, ::2])  # known depths stay
    assert np.array_equal(nearer_filled(depth, 0), depth, equal_nan=True)
