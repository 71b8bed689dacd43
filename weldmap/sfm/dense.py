"""Dense depth on a CPU: semi-global matching on rectified pairs of neighbouring views.

COLMAP's PatchMatch stereo needs CUDA (the reconstruction uses it where pycolmap has CUDA, and
``resample_depth`` carries its maps into each image's geometry); this is the path without.
Each registered image is paired with the neighbour whose baseline suits its scene depth and
which looks the same way (a capture with stereo partners gives such pairs; orbits alone are
too wide for SGM). The pair is rectified and matched with OpenCV's SGBM (four-path
aggregation, left-right checked, speckles removed) and the disparities become a depth map of
the reference image in its undistorted pinhole geometry (intrinsics K, no distortion). Two
views that chose each other are matched once: the matched surface seen from the partner is
the partner's map. Given the views' weld masks, the matching at full scale covers only the rows
and columns round the welds (``weld_band_m``): what the localization lifts and the seam's
normals come from lies there, and the rest of a view is most of SGBM's cost; the rest is matched
at half that scale (``context_scale_ratio``), for what hides what.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from weldmap.io.camera import PinholeCamera
from weldmap.io.views import RegisteredImage

DEPTH_UNIT_M = 1e-4  # depth PNGs: uint16 in 0.1 mm, 0 where unknown (as the simulation's gt/depth)
SGBM_MODES = {"hh4": cv2.STEREO_SGBM_MODE_HH4, "hh": cv2.STEREO_SGBM_MODE_HH, "3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,
              "sgbm": cv2.STEREO_SGBM_MODE_SGBM}


@dataclass(frozen=True)
class DenseOptions:
    """Stereo settings. A usable pair has a baseline between the two ratios of the scene depth
    and optical axes within max_axis_angle_deg. Matching runs at ``scale`` of full resolution;
    None upsamples images narrower than min_match_width_px to that width, because SGBM's
    smallest blocks and its smoothness flatten a bead only 15 px wide (docs/experiments.md)."""

    min_baseline_ratio: float = 0.04
    max_baseline_ratio: float = 0.25
    max_axis_angle_deg: float = 12.0
    scale: float | None = None
    min_match_width_px: int = 1920
    block_size: int = 3
    edge_jump_ratio: float = 0.02
    edge_band_px: int = 4
    """The fused cloud leaves out pixels this close to a depth jump of more than edge_jump_ratio."""
    front_tolerance_ratio: float = 0.01
    """Points within this ratio of a pixel's nearest one are averaged into its depth."""
    uniqueness_ratio: int = 10
    speckle_window: int = 100
    weld_band_m: float = 0.015
    """With weld masks, the match at full scale covers every pixel within this distance of a weld
    pixel (at the pair's middle depth): the seam's normals are fitted over 8 mm, and the bead's own
    width and a mask's misses along it come on top."""
    weld_band_probability: float = 0.4
    """Pixels above this weld probability count as weld for the band: the localizer follows a
    bead's faint ends down to its low threshold (``CenterlineOptions.low_threshold``)."""
    context_scale_ratio: float = 0.5
    """With weld masks, the rest of each view is matched too, at this ratio of the matching scale
    (an eighth of the cost): the fusion asks every view's depth where a seam point projects, to
    tell a view that misses the bead from one the part hides it from (depth round the welds
    alone cost a lying pipe a tenth of its seam), and the fused cloud keeps the whole part."""
    strip_rows_px: int = 32
    """Round the welds SGBM runs on strips of this many rectified rows, each as wide as its band
    (strips whose windows overlap enough are merged into one, when that matches fewer pixels)."""
    strip_margin_px: int = 16
    """Rows and columns matched beyond each strip's own and dropped: SGBM's paths run across the
    window, so its edges would differ from a match of the whole image."""
    aggregation: str = "hh4"
    """SGBM's cost aggregation: "hh4" (four paths: left, right, up, down), "hh" (eight), or
    OpenCV's faster "3way"/"sgbm", whose paths all come from above or beside. Smoothness along
    a one-sided path makes the disparity lag behind a slope, so those two bias every slanted
    surface by its vertical disparity gradient; "hh4" does not, at twice the matching time."""

    def __post_init__(self):
        if self.aggregation not in SGBM_MODES:
            raise ValueError(f"aggregation {self.aggregation!r} is not one of {sorted(SGBM_MODES)}")


def choose_partner(ref: str, images: dict[str, RegisteredImage], scene_depth_m: float,
                   options: DenseOptions) -> str | None:
    """The usable neighbour closest in viewing direction, or None."""
    reference = images[ref]
    best, best_angle = None, np.inf
    for name, image in images.items():
        if name == ref:
            continue
        ratio = np.linalg.norm(image.center_m - reference.center_m) / scene_depth_m
        angle = image.axis_angle_deg(reference)
        if options.min_baseline_ratio <= ratio <= options.max_baseline_ratio and angle <= options.max_axis_angle_deg \
                and angle < best_angle:
            best, best_angle = name, angle
    return best


@dataclass(frozen=True)
class StereoPair:
    """A view to be matched against its partner over the depths it sees (m)."""

    name: str
    partner: str
    depth_range_m: tuple[float, float]


def pairs_to_match(pairs: dict[str, StereoPair | str]) -> list[tuple[StereoPair, bool]]:
    """The pairs to match of each view's choice (or why it has none), each with whether it gives
    its partner's map too: two views that chose each other are matched once, from the first
    name, and their matches give both maps (half the cost of a capture of stereo pairs)."""
    chosen = {name: p.partner for name, p in pairs.items() if isinstance(p, StereoPair)}
    jobs = []
    for name, partner in chosen.items():
        mutual = chosen.get(partner) == name
        if not (mutual and partner < name):
            jobs.append((pairs[name], mutual))
    return jobs


def matching_scale(image: RegisteredImage, options: DenseOptions) -> float:
    """The resolution, as a ratio of the image's, at which a pair with this reference is matched."""
    return options.scale or max(1.0, options.min_match_width_px / image.camera.width_px)


def context_options(image: RegisteredImage, options: DenseOptions) -> DenseOptions:
    """The options of the coarser match of whole views beside the one round the welds."""
    return replace(options, scale=matching_scale(image, options) * options.context_scale_ratio)


def pair_matches(ref: RegisteredImage, options: DenseOptions,
                 weld_masks: tuple[np.ndarray, np.ndarray] | None
                 ) -> list[tuple[DenseOptions, tuple[np.ndarray, np.ndarray] | None]]:
    """The matches a pair gets, in order, each as (options, weld masks or None for the whole pair):
    without masks the whole pair; with them the whole pair at the coarser scale, then the band
    round the welds at full scale where either view has a weld pixel."""
    if weld_masks is None:
        return [(options, None)]
    band = [(options, weld_masks)] if weld_masks[0].any() or weld_masks[1].any() else []
    return [(context_options(ref, options), None), *band]


def _scaled(image: RegisteredImage, scale: float) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """K, distortion and size of the camera at a resolution scale (pixel centres stay at integers)."""
    K = image.camera.K.copy()
    K[:2, :2] *= scale
    K[:2, 2] = (K[:2, 2] + 0.5) * scale - 0.5
    size = (int(round(image.camera.width_px * scale)), int(round(image.camera.height_px * scale)))
    return K, np.asarray(image.camera.distortion), size


def stereo_depth(ref_img: np.ndarray, other_img: np.ndarray, ref: RegisteredImage, other: RegisteredImage,
                 depth_range_m: tuple[float, float], options: DenseOptions,
                 weld_masks: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Depth (H, W) float32 in metres of the reference view's undistorted pinhole image at full
    resolution (round the welds only, where the two views' weld masks are given); NaN where
    unknown."""
    return depth_map(stereo_points(ref_img, other_img, ref, other, depth_range_m, options, weld_masks), ref, options)


@dataclass(frozen=True)
class RectifiedPair:
    """A pair rectified for SGBM at matching resolution: left (reference) and right images (H, W)
    uint8 with matches along rows, the disparities to search, and how to carry disparities back
    into the reference's rectified image (turned from one above the other, mirrored) and on to 3D
    (Q, and R1 from the reference camera into its rectified frame)."""

    left: np.ndarray
    right: np.ndarray
    min_disparity: int
    num_disparities: int
    vertical: bool
    mirrored: bool
    Q: np.ndarray
    R1: np.ndarray
    band: np.ndarray | None = None
    """Where to match (bool, the left image's shape): round the welds of both views, the
    partner's carried over the disparities searched; None: everywhere."""


def rectify_pair(ref_img: np.ndarray, other_img: np.ndarray, ref: RegisteredImage, other: RegisteredImage,
                 depth_range_m: tuple[float, float], options: DenseOptions,
                 weld_masks: tuple[np.ndarray, np.ndarray] | None = None) -> RectifiedPair:
    """The two images (BGR, full resolution) rectified for matching over depth_range_m, with the
    band round the welds where weld_masks (the two views' masks, nonzero on the weld) are given;
    ValueError where that range's disparities do not fit the rectified width."""
    s = matching_scale(ref, options)
    K1, D1, size = _scaled(ref, s)
    K2, D2, _ = _scaled(other, s)
    g1 = cv2.cvtColor(ref_img, cv2.COLOR_BGR2GRAY)
    g2 = cv2.cvtColor(other_img, cv2.COLOR_BGR2GRAY)
    if s != 1.0:
        interpolation = cv2.INTER_CUBIC if s > 1.0 else cv2.INTER_AREA
        g1, g2 = (cv2.resize(g, size, interpolation=interpolation) for g in (g1, g2))
    # relative pose: the other camera from the reference camera
    T_other_ref = np.linalg.inv(other.T_world_cam) @ ref.T_world_cam
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(K1, D1, K2, D2, size, T_other_ref[:3, :3],
                                                T_other_ref[:3, 3].reshape(3, 1), alpha=0)
    maps1 = cv2.initUndistortRectifyMap(K1, D1, R1, P1, size, cv2.CV_32FC1)
    maps2 = cv2.initUndistortRectifyMap(K2, D2, R2, P2, size, cv2.CV_32FC1)
    r1 = cv2.remap(g1, *maps1, cv2.INTER_LINEAR)
    r2 = cv2.remap(g2, *maps2, cv2.INTER_LINEAR)
    baseline = float(np.linalg.norm(T_other_ref[:3, 3]))
    d_lo = P1[0, 0] * baseline / depth_range_m[1]
    d_hi = P1[0, 0] * baseline / depth_range_m[0]
    # OpenCV rectifies side by side or one above the other; SGBM matches along rows from a
    # left image to a right one, so turn and mirror the pair into that arrangement
    vertical = abs(P2[1, 3]) > abs(P2[0, 3])
    mirrored = (P2[1, 3] if vertical else P2[0, 3]) > 0  # the partner lies on the negative side

    def arranged(image: np.ndarray) -> np.ndarray:
        image = image.T if vertical else image
        return np.ascontiguousarray(image[:, ::-1] if mirrored else image)

    a, b = arranged(r1), arranged(r2)
    min_disp = max(int(np.floor(d_lo)) - 8, 0)
    num_disp = int(np.ceil((d_hi - min_disp + 8) / 16.0)) * 16
    # SGBM needs the whole search window inside the image (a window past its edge makes OpenCV
    # compute a negative buffer size)
    if num_disp >= a.shape[1] // 2 or min_disp + num_disp >= a.shape[1] - options.block_size:
        raise ValueError(f"disparity range {min_disp}-{min_disp + num_disp} px does not fit a {a.shape[1]} px wide "
                         "rectified pair: the baseline is too wide for this scene depth")
    band = None
    if weld_masks is not None:
        radius_px = int(np.ceil(options.weld_band_m * P1[0, 0] / (0.5 * sum(depth_range_m))))
        left, right = (arranged(cv2.remap(_weld_band(m, size, radius_px), *maps, cv2.INTER_NEAREST) > 0)
                       for m, maps in zip(weld_masks, (maps1, maps2)))
        band = left | _carried_left(right, min_disp, num_disp)
    return RectifiedPair(a, b, min_disp, num_disp, bool(vertical), bool(mirrored), Q, R1, band)


def _weld_band(mask: np.ndarray, size: tuple[int, int], radius_px: int) -> np.ndarray:
    """A weld mask at the matching size (width, height), grown by radius_px (uint8): every pixel
    whose centre lies within radius_px + 1/2 of a weld pixel's. A distance transform costs the
    same at any radius, where a dilation by a disc of 55 px cost a third of the dense step."""
    weld = cv2.resize((np.asarray(mask) > 0).astype(np.uint8), size, interpolation=cv2.INTER_NEAREST)
    distance_px = cv2.distanceTransform(1 - weld, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return (distance_px <= radius_px + 0.5).astype(np.uint8)


def _carried_left(right: np.ndarray, min_disparity: int, num_disparities: int) -> np.ndarray:
    """The left image's pixels that may match a pixel of ``right`` (bool): a right pixel at column
    x is the left one at x + d for the disparities d searched."""
    out = np.zeros_like(right)
    width = right.shape[1]
    # steps of a few pixels: the band is grown by far more than that
    for d in range(min_disparity, min(min_disparity + num_disparities, width), 4):
        out[:, d:] |= right[:, :width - d]
    return out


@dataclass(frozen=True)
class MatchWindow:
    """One SGBM call of a banded match: the window of the rectified pair it matches (rows, cols)
    and the part of the left image it gives disparities for (keep_rows, keep_cols)."""

    rows: slice
    cols: slice
    keep_rows: slice
    keep_cols: slice

    @property
    def area_px(self) -> int:
        return (self.rows.stop - self.rows.start) * (self.cols.stop - self.cols.start)


def match_windows(pair: RectifiedPair, options: DenseOptions) -> list[MatchWindow]:
    """The windows SGBM runs on: the whole pair without a band; else strips of rows, each as wide
    as the band in it, plus the columns its disparities reach into (SGBM gives no disparity in a
    window's first min+num columns) and a margin on every side."""
    h, w = pair.left.shape
    if pair.band is None:
        return [MatchWindow(slice(0, h), slice(0, w), slice(0, h), slice(0, w))]
    reach = pair.min_disparity + pair.num_disparities
    margin = options.strip_margin_px
    strips = []  # (first row, last row + 1, first col, last col + 1) of band, per strip
    for r0 in range(0, h, options.strip_rows_px):
        r1 = min(r0 + options.strip_rows_px, h)
        cols = np.flatnonzero(pair.band[r0:r1].any(axis=0))
        if len(cols):
            strips.append([r0, r1, int(cols[0]), int(cols[-1]) + 1])

    def area(r0: int, r1: int, c0: int, c1: int) -> int:
        return (min(r1 + margin, h) - max(r0 - margin, 0)) * (min(c1 + margin, w) - max(c0 - reach - margin, 0))

    merged: list[list[int]] = []
    for strip in strips:
        if merged and merged[-1][1] == strip[0]:
            last = merged[-1]
            union = [last[0], strip[1], min(last[2], strip[2]), max(last[3], strip[3])]
            if area(*union) <= area(*last) + area(*strip):
                merged[-1] = union
                continue
        merged.append(strip)
    return [MatchWindow(slice(max(r0 - margin, 0), min(r1 + margin, h)),
                        slice(max(c0 - reach - margin, 0), min(c1 + margin, w)), slice(r0, r1), slice(c0, c1))
            for r0, r1, c0, c1 in merged]


def match_disparity(pair: RectifiedPair, options: DenseOptions) -> np.ndarray:
    """SGBM's disparities (px, float32) of the rectified left image over its band (all of it
    without one), ``min_disparity - 1`` where none was found and outside the band."""
    matcher = sgbm_matcher(pair, options)
    disparity = np.full(pair.left.shape, pair.min_disparity - 1.0, np.float32)
    for window in match_windows(pair, options):
        found = matcher.compute(np.ascontiguousarray(pair.left[window.rows, window.cols]),
                                np.ascontiguousarray(pair.right[window.rows, window.cols]))
        rows = slice(window.keep_rows.start - window.rows.start, window.keep_rows.stop - window.rows.start)
        cols = slice(window.keep_cols.start - window.cols.start, window.keep_cols.stop - window.cols.start)
        disparity[window.keep_rows, window.keep_cols] = found[rows, cols].astype(np.float32) / 16.0
    if pair.band is not None:
        # what the windows matched beyond the band stays out: the maps hold the band, no more
        disparity[~pair.band] = pair.min_disparity - 1.0
    return disparity


def sgbm_matcher(pair: RectifiedPair, options: DenseOptions) -> cv2.StereoSGBM:
    """OpenCV's semi-global matcher for a rectified pair's disparity range."""
    return cv2.StereoSGBM_create(minDisparity=pair.min_disparity, numDisparities=pair.num_disparities,
                                 blockSize=options.block_size, P1=8 * options.block_size**2,
                                 P2=32 * options.block_size**2, disp12MaxDiff=1,
                                 uniquenessRatio=options.uniqueness_ratio, speckleWindowSize=options.speckle_window,
                                 speckleRange=2, mode=SGBM_MODES[options.aggregation])


def stereo_points(ref_img: np.ndarray, other_img: np.ndarray, ref: RegisteredImage, other: RegisteredImage,
                  depth_range_m: tuple[float, float], options: DenseOptions,
                  weld_masks: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The matched surface (N, 3) in the reference camera's frame, metres: one point per pixel of
    the rectified reference image at matching resolution whose disparity passed the checks (only
    round the welds where the two views' weld masks are given)."""
    pair = rectify_pair(ref_img, other_img, ref, other, depth_range_m, options, weld_masks)
    disparity = match_disparity(pair, options)
    valid = (disparity >= pair.min_disparity) & (disparity > 0)  # zero: a match at infinity, no surface in range
    if pair.mirrored:
        disparity, valid = -disparity[:, ::-1], valid[:, ::-1]
    if pair.vertical:
        disparity, valid = disparity.T, valid.T
    # signed disparity as Q expects it -> 3D in the rectified reference frame -> reference camera
    points = cv2.reprojectImageTo3D(np.ascontiguousarray(np.where(valid, disparity, 0.0), np.float32), pair.Q)
    pts = points[valid].reshape(-1, 3) @ pair.R1  # R1 turns the camera into the rectified frame
    z = pts[:, 2]
    keep = (z > 0.8 * depth_range_m[0]) & (z < 1.25 * depth_range_m[1])
    return pts[keep]


def depth_map(points_cam_m: np.ndarray, image: RegisteredImage, options: DenseOptions,
              source: RegisteredImage | None = None) -> np.ndarray:
    """Depth (H, W) of an image's undistorted pinhole geometry from points in the frame of
    ``source``'s camera (the image's own by default). A pair's matches hold both views' depth:
    the partner's map is the reference's points seen from the partner, less only what the
    reference cannot see (a few pixels beside occluding edges at a stereo baseline)."""
    if source is not None:
        points_cam_m = image.to_camera(source.to_world(points_cam_m))
    return splat_depth(points_cam_m, image.camera.K, (image.camera.height_px, image.camera.width_px),
                       options.front_tolerance_ratio)


def splat_depth(points_cam_m: np.ndarray, K: np.ndarray, shape_hw: tuple[int, int],
                front_tolerance_ratio: float) -> np.ndarray:
    """Depth (H, W) of camera-frame points splatted into a pinhole image, NaN where none falls.

    Each pixel takes the mean depth of the points in it that lie within front_tolerance_ratio
    of its nearest one: the nearest surface wins at an occlusion, but on a slanted surface the
    points spread evenly over the pixel, so their mean is the depth at its centre, where the
    nearest alone is half a pixel's depth change too near."""
    h, w = shape_hw
    z = points_cam_m[:, 2]
    u = np.round(K[0, 0] * points_cam_m[:, 0] / z + K[0, 2]).astype(int)
    v = np.round(K[1, 1] * points_cam_m[:, 1] / z + K[1, 2]).astype(int)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h) & (z > 0)
    pixel, z = v[inside] * w + u[inside], z[inside]
    nearest = np.full(h * w, np.inf)
    np.minimum.at(nearest, pixel, z)
    front = z <= nearest[pixel] * (1.0 + front_tolerance_ratio)
    total = np.bincount(pixel[front], weights=z[front], minlength=h * w)
    count = np.bincount(pixel[front], minlength=h * w)
    with np.errstate(invalid="ignore", divide="ignore"):
        depth = np.where(count > 0, total / count, np.nan)
    return depth.reshape(h, w).astype(np.float32)


def nearer_filled(depth_m: np.ndarray, radius_px: int) -> np.ndarray:
    """Unknown pixels take the nearest depth within radius_px (the rest unchanged): a match at a
    coarser scale than the image leaves pixels between its points that no point falls in."""
    if radius_px < 1:
        return depth_m
    known = np.isfinite(depth_m)
    # replicated at the border: OpenCV's default border value is the float's largest, a finite "depth"
    nearest = cv2.erode(np.where(known, depth_m, np.inf).astype(np.float32), np.ones((2 * radius_px + 1,) * 2, np.uint8),
                        borderType=cv2.BORDER_REPLICATE)
    return np.where(known | ~np.isfinite(nearest), depth_m, nearest).astype(np.float32)


def resample_depth(depth_m: np.ndarray, source: PinholeCamera, target: PinholeCamera) -> np.ndarray:
    """A depth map of one pose in another pinhole camera's geometry (both undistorted): e.g.
    COLMAP's PatchMatch maps, whose undistortion picks its own intrinsics, into the image's.
    The two share the camera frame, so a pixel's depth is the same in both: each target pixel
    takes the nearest source pixel's (no blending across depth edges), NaN outside the source."""
    v, u = np.mgrid[0:target.height_px, 0:target.width_px].astype(np.float32)
    map_u = (source.cx_px + source.fx_px * (u - target.cx_px) / target.fx_px).astype(np.float32)
    map_v = (source.cy_px + source.fy_px * (v - target.cy_px) / target.fy_px).astype(np.float32)
    return cv2.remap(depth_m.astype(np.float32), map_u, map_v, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT,
                     borderValue=float("nan"))


def drop_depth_edges(depth: np.ndarray, jump_ratio: float, band_px: int) -> np.ndarray:
    """Unknown within band_px of a depth jump larger than jump_ratio of the depth: block matching
    fattens the nearer surface across such an edge. The depth maps the seam is lifted with keep
    their edges (the band would cost the seam more than it gains); the fused cloud drops them."""
    filled = np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)
    kernel = np.ones((3, 3), np.uint8)
    local_max = cv2.dilate(filled, kernel)
    local_min = cv2.erode(np.where(np.isfinite(depth), depth, np.inf).astype(np.float32), kernel)
    jump = np.isfinite(local_min) & (local_max - local_min > jump_ratio * np.where(np.isfinite(depth), depth, 1.0))
    near = cv2.dilate(jump.astype(np.uint8), np.ones((2 * band_px + 1,) * 2, np.uint8)) > 0
    return np.where(near, np.nan, depth)


def write_depth_png(depth_m: np.ndarray, path: Path) -> None:
    units = np.where(np.isfinite(depth_m), np.round(depth_m / DEPTH_UNIT_M), 0).clip(0, 65535).astype(np.uint16)
    cv2.imwrite(str(path), units)


def read_depth_png(path: Path) -> np.ndarray:
    units = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    return np.where(units > 0, units.astype(np.float32) * DEPTH_UNIT_M, np.nan)


def backproject(depth_m: np.ndarray, image: RegisteredImage, spacing_m: float = 0.0) -> np.ndarray:
    """World (marker frame) points (N, 3) of the known pixels of an undistorted depth map: all of
    them, or with spacing_m only as many as keep the points that close: where two pixels' width
    (their depth over the focal length) is under spacing_m, only every other pixel of every
    other row."""
    known = np.isfinite(depth_m)
    K = image.camera.K
    if spacing_m > 0:
        off_grid = np.zeros_like(known)
        off_grid[1::2, :] = True
        off_grid[:, 1::2] = True
        with np.errstate(invalid="ignore"):
            known &= ~(off_grid & (depth_m < 0.5 * spacing_m * K[0, 0]))
    v, u = np.nonzero(known)
    z = depth_m[v, u]
    cam = np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], axis=1)
    return image.to_world(cam)
