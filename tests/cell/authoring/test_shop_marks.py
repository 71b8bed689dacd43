"""Shop marks painted on a flat plate beside a straight joint line: where each kind lies, that none
touches the bead, and that the seed alone decides them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from cell.authoring.shop_marks import KINDS, MIN_GAP_M, SQUARE_TOLERANCE_M, paint_shop_marks

TEXELS_PER_M = 2000.0
STEEL = 0.3


@pytest.fixture(scope="module")
def plate():
    """Texels of a 300 x 200 mm plate's top (z = 10 mm), a joint line along x over +-120 mm and the
    bead's toes 4 mm to either side."""
    xs, ys = np.arange(-0.15, 0.15, 1 / TEXELS_PER_M), np.arange(-0.1, 0.1, 1 / TEXELS_PER_M)
    x, y = np.meshgrid(xs, ys)
    pts = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 0.01)])
    normals = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    line = np.column_stack([np.arange(-0.12, 0.12, 0.0005), np.zeros(480), np.full(480, 0.01)])
    toes = np.concatenate([line + [0, side, 0] for side in (-0.004, 0.004)])
    return pts, normals, line, toes


def _painted(plate, count: int, seed: int, kinds: tuple[str, ...] = KINDS):
    pts, normals, line, toes = plate
    rgb = np.full((len(pts), 3), STEEL)
    out, marks = paint_shop_marks(rgb, pts, normals, toes, [line], count, TEXELS_PER_M, seed, kinds)
    return out, marks, np.any(out != STEEL, axis=1)


def test_every_kind_is_painted_in_turn_and_none_touches_the_bead(plate):
    pts, _, _, toes = plate
    for seed in range(4):
        _, marks, changed = _painted(plate, 6, seed)
        assert len(marks) == 6 and all(sum(m.kind == kind for m in marks) == 2 for kind in KINDS)
        assert cKDTree(toes).query(pts[changed])[0].min() >= MIN_GAP_M


def test_a_guide_line_runs_beside_the_joint_at_its_distance_and_stops_at_its_stretch(plate):
    pts, _, line, _ = plate
    for seed in range(3):
        out, (mark,), changed = _painted(plate, 1, seed, ("guide line",))
        on = pts[changed]
        # square to the joint: the same distance from it along the whole stretch, on both plates
        offsets = np.abs(on[:, 1])
        assert offsets.max() - offsets.min() <= mark.width_m + 2 / TEXELS_PER_M
        assert 0.012 - mark.width_m <= np.median(offsets) <= 0.035 + mark.width_m
        assert np.any(on[:, 1] > 0) and np.any(on[:, 1] < 0)
        assert np.ptp(on[:, 0]) <= mark.length_m + 2 * SQUARE_TOLERANCE_M + 1 / TEXELS_PER_M
        assert on[:, 0].min() >= line[0, 0] - 0.001 and on[:, 0].max() <= line[-1, 0] + 0.001
        # pale, as soapstone on steel
        assert out[changed].mean() > STEEL + 0.3


def test_a_label_is_a_pale_rectangle_with_dark_text_of_its_stated_size(plate):
    pts, _, _, _ = plate
    for seed in range(3):
        out, (mark,), changed = _painted(plate, 1, seed, ("label",))
        area = changed.sum() / TEXELS_PER_M ** 2
        assert 0.7 * mark.length_m * mark.width_m <= area <= 1.05 * mark.length_m * mark.width_m
        colours = out[changed].mean(axis=1)
        assert np.mean(colours < STEEL) > 0.1 and np.mean(colours > STEEL + 0.2) > 0.3  # text and ground
        centre = np.asarray(mark.centre_m)
        assert np.linalg.norm(pts[changed] - centre, axis=1).max() <= np.hypot(mark.length_m, mark.width_m) / 2 + 0.001


def test_the_seed_decides_the_marks_and_no_marks_leave_the_colours_as_they_were(plate):
    first, marks, _ = _painted(plate, 3, 5)
    again, marks_again, _ = _painted(plate, 3, 5)
    other, other_marks, _ = _painted(plate, 3, 6)
    assert np.array_equal(first, again) and marks == marks_again
    assert marks != other_marks and not np.array_equal(first, other)
    untouched, none, _ = _painted(plate, 0, 5)
    assert not none and np.all(untouched == STEEL)
    with pytest.raises(ValueError, match="teapot"):
        _painted(plate, 1, 5, ("label", "teapot"))


def test_a_part_without_room_for_a_label_leaves_it_out(plate):
    pts, normals, line, toes = plate
    # only a 24 mm strip along the bead: no label of 15 mm or more across fits outside the 6 mm gap
    strip = (np.abs(pts[:, 1]) < 0.012) & (np.abs(pts[:, 0]) < 0.12)
    rgb = np.full((strip.sum(), 3), STEEL)
    for seed in range(4):
        _, marks = paint_shop_marks(rgb, pts[strip], normals[strip], toes, [line], 3, TEXELS_PER_M, seed)
        assert "label" not in {m.kind for m in marks}
