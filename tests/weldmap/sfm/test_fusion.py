"""Voxel fusion of depth maps' points: the same cloud whether the points come at once or map by map."""

from __future__ import annotations

import numpy as np
import pytest

from weldmap.sfm.fusion import VoxelFusion


def _brute_force_means(points_m: np.ndarray, voxel_m: float) -> dict[tuple, tuple[np.ndarray, int]]:
    cells: dict[tuple, list[np.ndarray]] = {}
    for p in points_m:
        cells.setdefault(tuple(np.floor(p / voxel_m).astype(int)), []).append(p)
    return {key: (np.mean(ps, axis=0), len(ps)) for key, ps in cells.items()}


def test_fused_map_by_map_equals_each_voxels_mean_of_all_points():
    rng = np.random.default_rng(3)
    # three overlapping "maps" of a slanted plane with stereo noise, around and across the origin
    maps = []
    for shift in (-0.004, 0.0, 0.003):
        xy = rng.uniform(-0.01, 0.01, (400, 2)) + shift
        maps.append(np.column_stack([xy, 0.3 * xy[:, 0] + rng.normal(0, 2e-4, len(xy))]))
    fusion = VoxelFusion(0.001)
    for points in maps:
        fusion.add(points)
    fused, counts = fusion.points_and_counts()
    truth = _brute_force_means(np.concatenate(maps), 0.001)
    assert len(fused) == len(truth) and counts.sum() == sum(len(m) for m in maps)
    for point, count in zip(fused, counts):
        mean, n = truth[tuple(np.floor(point / 0.001).astype(int))]
        assert n == count and np.allclose(point, mean, atol=1e-12)
    # asking again (or after more maps) merges what is held, without counting anything twice
    again, again_counts = fusion.points_and_counts()
    assert np.array_equal(again, fused) and np.array_equal(again_counts, counts)


def test_nothing_added_gives_an_empty_cloud_and_bad_input_is_refused():
    points, counts = VoxelFusion(0.001).points_and_counts()
    assert points.shape == (0, 3) and counts.shape == (0,)
    with pytest.raises(ValueError, match="positive"):
        VoxelFusion(0.0)
    with pytest.raises(ValueError, match="do not fit"):
        VoxelFusion(0.001).add(np.array([[0.0, 0.0, 5000.0]]))
    with pytest.raises(ValueError, match="not finite"):
        VoxelFusion(0.001).add(np.array([[0.0, np.nan, 0.1]]))
