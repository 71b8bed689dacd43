"""Centrelines stay on the bead: straight, bent into an L or a U, curved into an ellipse, an S or a
branch, noisy, and on rendered masks."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from weldmap.seam.centerline import CenterlineOptions, extract_centerlines, weld_mask


def _band(points: np.ndarray, width_px: int, shape=(300, 400)) -> np.ndarray:
    mask = np.zeros(shape, np.uint8)
    cv2.polylines(mask, [np.round(points * 16).astype(np.int32)], False, 1, width_px, cv2.LINE_8, shift=4)
    return mask.astype(bool)


def _distance_to_polyline(p: np.ndarray, line: np.ndarray, extend_px: float = 6.0) -> np.ndarray:
    """Distance to the polyline, its ends extended along their direction (the drawn bead's round caps)."""
    line = line.astype(float).copy()
    for end, inner in ((0, 1), (-1, -2)):
        direction = line[end] - line[inner]
        line[end] = line[end] + extend_px * direction / np.linalg.norm(direction)
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(((p[:, None] - a) * ab).sum(-1) / (ab**2).sum(-1), 0, 1)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p[:, None] - closest, axis=-1).min(axis=1)


def _arc_length_of(p: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Arc length along the polyline of each point's nearest position on it."""
    a, b = line[:-1], line[1:]
    ab = b - a
    lengths = np.linalg.norm(ab, axis=1)
    start = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    t = np.clip(((p[:, None] - a) * ab).sum(-1) / (ab**2).sum(-1), 0, 1)
    d = np.linalg.norm(p[:, None] - (a + t[..., None] * ab), axis=-1)
    k = d.argmin(axis=1)
    return start[k] + t[np.arange(len(p)), k] * lengths[k]


def _shape_truth(shape: str) -> tuple[np.ndarray, list[np.ndarray], bool]:
    """A bead of the shape (bool mask) with its true centreline polylines (x, y) and whether it closes."""
    mask = np.zeros((300, 400), np.uint8)
    t = np.linspace(0.0, 1.0, 2000)
    if shape == "ellipse":  # a pipe's ring seen obliquely, turned 15 degrees
        a = np.radians(15)
        u, v = 150 * np.cos(2 * np.pi * t), 60 * np.sin(2 * np.pi * t)
        lines = [np.column_stack([200 + u * np.cos(a) - v * np.sin(a), 150 + u * np.sin(a) + v * np.cos(a)])]
        cv2.ellipse(mask, (200, 150), (150, 60), 15, 0, 360, 1, 11)
        return mask.astype(bool), lines, True
    if shape == "s_curve":
        lines = [np.column_stack([50 + 300 * t, 150 + 80 * np.sin(2 * np.pi * t)])]
    else:  # a branch: a seam ending on another one
        lines = [np.column_stack([40 + 320 * t, np.full_like(t, 200.0)]), np.column_stack([np.full_like(t, 200.0),
                                                                                          200 - 150 * t])]
    for line in lines:
        cv2.polylines(mask, [np.round(line * 16).astype(np.int32)], False, 1, 11, cv2.LINE_8, shift=4)
    return mask.astype(bool), lines, False


@pytest.mark.parametrize("shape", ["ellipse", "s_curve", "branch"])
def test_curved_closed_and_branching_beads_are_followed_whole(shape):
    from scipy.spatial import cKDTree

    mask, truth, closed = _shape_truth(shape)
    lines = extract_centerlines(mask)
    found = np.concatenate([line.points_px for line in lines])
    truth_pts = np.concatenate(truth)
    ends = np.array([end for line in truth for end in (line[0], line[-1])]) if not closed else np.zeros((0, 2))
    middle = found if closed else found[cKDTree(ends).query(found)[0] > 8.0]  # the drawn ends are round caps
    error = cKDTree(truth_pts).query(middle)[0]
    assert np.median(error) < 0.3 and np.percentile(error, 99) < 1.5
    # along the whole bead, a branch's arms up to the junction where they meet
    covered = np.mean(cKDTree(found).query(truth_pts)[0] < 2.0)
    assert covered > 0.97
    if shape == "branch":
        assert len(lines) == 3
        junction = np.array([200.0, 200.0])
        assert all(min(np.linalg.norm(line.points_px[[0, -1]] - junction, axis=1)) < 1.5 for line in lines)
    if closed:
        assert len(lines) == 1 and np.allclose(lines[0].points_px[0], lines[0].points_px[-1])
        # cutting into straight pieces is no way to follow a ring
        pieces = extract_centerlines(mask, CenterlineOptions(method="pieces"))
        assert cKDTree(truth_pts).query(np.concatenate([line.points_px for line in pieces]))[0].max() > 3.0


def test_straight_band_gives_its_centre_line():
    truth = np.array([[50.0, 80.0], [350.0, 200.0]])
    lines = extract_centerlines(_band(truth, 11))
    assert len(lines) == 1
    d = _distance_to_polyline(lines[0].points_px, truth)
    assert np.median(d) < 0.3 and d.max() < 2.0
    assert len(lines[0].points_px) > 250  # about one point per pixel of length


@pytest.mark.parametrize("corners", [
    np.array([[60.0, 40.0], [60.0, 240.0], [330.0, 240.0]]),               # L
    np.array([[60.0, 40.0], [60.0, 240.0], [330.0, 240.0], [330.0, 60.0]]),  # U
])
def test_bent_bands_are_split_so_the_line_stays_on_the_bead(corners):
    lines = extract_centerlines(_band(corners, 11))
    assert len(lines) == 1
    points = lines[0].points_px
    d = _distance_to_polyline(points, corners)
    # within 0.5 px of the true centre but where the corners are bridged (3-4 % of the points
    # here), and everywhere inside the 11 px bead
    assert (d < 0.5).mean() >= 0.95 and d.max() < 5.5
    # ordered: the points run along the bead from one end to the other (monotone arc length),
    # bridging each corner with one gap of a few bead widths
    s = _arc_length_of(points, corners)
    steps = np.diff(s) * np.sign(s[-1] - s[0])
    assert steps.min() > -1.0 and steps.max() < 40.0


def test_curved_band_with_a_spurious_blob_gives_the_arc_alone():
    t = np.linspace(np.radians(200), np.radians(340), 400)
    centre, radius = np.array([200.0, 60.0]), 170.0
    arc = centre + radius * np.column_stack([np.cos(t), -np.sin(t)])
    mask = _band(arc, 11)
    cv2.circle(mask.view(np.uint8), (80, 60), 14, 1, -1)  # a round blob: spatter, a reflection
    lines = extract_centerlines(mask)
    assert len(lines) == 1
    d = np.abs(np.linalg.norm(lines[0].points_px - centre, axis=1) - radius)
    assert np.median(d) < 0.5 and np.percentile(d, 95) < 1.5  # straight pieces along a curve


def test_a_short_bead_is_followed_but_an_oval_blob_is_not():
    """A short seam seen along itself (a gusset's fillet) is two to three times as long as it is
    wide; spatter or a reflection is about as long as it is wide."""
    start = np.array([100.0, 100.0])
    bead = _band(np.array([start, start + [35.0, 0.0]]), 13)  # 2.8 times as long as wide, caps included
    lines = extract_centerlines(bead)
    assert len(lines) == 1
    assert np.abs(lines[0].points_px[:, 1] - 100.0).max() < 1.0 and np.ptp(lines[0].points_px[:, 0]) > 35.0
    assert not extract_centerlines(bead, CenterlineOptions(min_elongation=3.0))
    blob = np.zeros((300, 400), np.uint8)
    cv2.ellipse(blob, (200, 150), (20, 12), 30, 0, 360, 1, -1)  # 1.5 times as long as wide
    assert not extract_centerlines(blob.astype(bool))


def test_specks_are_dropped_and_probabilities_weight_the_centre():
    truth = np.array([[40.0, 150.0], [360.0, 150.0]])
    mask = _band(truth, 9)
    rng = np.random.default_rng(0)
    noisy = mask.copy()
    for _ in range(30):
        y, x = rng.integers(0, 300), rng.integers(0, 400)
        noisy[y:y + 3, x:x + 3] = True
    prob = noisy.astype(np.float32)
    # probabilities higher on the upper half of the bead pull the centre up by a known amount
    prob[146:150][mask[146:150]] = 1.0
    prob[150:155][mask[150:155]] = 0.6
    lines = extract_centerlines(prob)
    assert len(lines) == 1
    ys = lines[0].points_px[:, 1]
    rows = np.nonzero(mask[:, 200])[0]
    w = prob[rows, 200]
    assert np.median(ys) == pytest.approx((rows * w).sum() / w.sum(), abs=0.05)
    assert abs(np.median(ys) - rows.mean()) > 0.2  # and the weighting did move it


def test_a_fading_bead_is_followed_as_long_as_it_joins_a_confident_stretch():
    """Hysteresis: a bead whose probability fades (as where it is seen at grazing incidence) is
    weld down to the low threshold; a faint region with no confident pixel stays background."""
    x = np.arange(400)
    fade = np.clip(0.9 - 0.8 * (x - 220.5) / 100, 0.1, 0.9)  # above 0.5 up to x = 270, 0.4 up to 282, 0.3 up to 295
    prob = _band(np.array([[40.0, 150.0], [360.0, 150.0]]), 9) * fade[None, :]
    prob[40:50, 50:150] = 0.45  # faint and on its own
    mask = weld_mask(prob, 0.5, 0.3)
    assert np.flatnonzero(mask[150]).max() == 295 and not mask[40:50].any()
    assert np.array_equal(weld_mask(prob, 0.5, 0.5), prob > 0.5)
    assert CenterlineOptions().low_threshold == 0.4
    followed = extract_centerlines(prob)
    cut = extract_centerlines(prob, CenterlineOptions(low_threshold=0.5))
    assert len(followed) == len(cut) == 1
    assert followed[0].points_px[:, 0].max() == pytest.approx(282, abs=1.0)
    assert cut[0].points_px[:, 0].max() == pytest.approx(270, abs=1.0)


# views square to the bead's width: seen obliquely across its width (e.g. from azimuth 135 deg)
# the 2 mm crown projects 4-5 px off the middle of the bead's silhouette, which is geometry,
# not a centreline error, and is for the multi-view lifting to resolve
@pytest.mark.parametrize("az_deg,el_deg", [(-90, 35), (90, 55), (-90, 80)])
def test_centerline_of_a_rendered_mask_follows_the_projected_seam(default_cell, renderer, az_deg, el_deg):
    from cell.sim.visibility import visible_points
    from cell.transforms import apply, look_at
    from weldmap.io.ground_truth import read_seam_csv

    from ...conftest import DEFAULT_SCENE

    data = default_cell.make_data("park")
    T_world_wp = default_cell.T_world_workpiece(data)
    target = T_world_wp[:3, 3] + [0.0, 0.0, 0.03]
    a, e = np.deg2rad(az_deg), np.deg2rad(el_deg)
    frame = renderer.render(data, T_world_cam=look_at(
        target + 0.4 * np.array([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)]), target))
    truth = read_seam_csv(DEFAULT_SCENE / "seam.csv")
    seen, _ = visible_points(frame, apply(T_world_wp, truth.points_m[~truth.hidden]))
    points_cam = apply(np.linalg.inv(frame.T_world_cam), apply(T_world_wp, truth.points_m[~truth.hidden]))
    seam_px = frame.intrinsics.project(points_cam[seen])
    lines = extract_centerlines(frame.weld_mask)
    assert len(lines) >= 1
    found = np.concatenate([line.points_px for line in lines])
    d = np.linalg.norm(found[:, None] - seam_px[None], axis=2).min(axis=1)
    assert np.median(d) < 1.0 and np.percentile(d, 90) < 2.0, (np.median(d), np.percentile(d, 90))
