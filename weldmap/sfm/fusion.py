"""Depth maps' points fused into one cloud: the mean point of each voxel, map by map.

Each map's points are summed per voxel as the map comes (a million points fall into a few
hundred thousand voxels), and the maps' sums are merged at the end, so the fused cloud costs one
sort per map and one over the voxels, and the maps' points are never all held at once (the
default capture's maps hold 55 M). The mean of a voxel is that of all its points, whichever maps
they came from: the same cloud a voxel filter over all the points at once gives.
"""
from __future__ import annotations

import numpy as np

AXIS_BITS = 21  # three voxel indices packed in one int64 key
AXIS_BIAS = 1 << (AXIS_BITS - 1)


class VoxelFusion:
    """Mean points per voxel of ``voxel_m``, over every :meth:`add`-ed cloud."""

    def __init__(self, voxel_m: float):
        if not voxel_m > 0:
            raise ValueError(f"the voxel size must be positive, got {voxel_m} m")
        self.voxel_m = float(voxel_m)
        self._parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def add(self, points_m: np.ndarray) -> None:
        """One map's points (N x 3, m, in the cloud's frame)."""
        points_m = np.asarray(points_m, float).reshape(-1, 3)
        if len(points_m):
            self._parts.append(_voxel_sums(self._keys(points_m), points_m, np.ones(len(points_m), np.int64)))

    def points_and_counts(self) -> tuple[np.ndarray, np.ndarray]:
        """The voxels' mean points (M x 3, m, ordered by voxel) and how many points each holds."""
        if not self._parts:
            return np.empty((0, 3)), np.empty(0, np.int64)
        keys, sums, counts = (np.concatenate(column) for column in zip(*self._parts))
        self._parts = [_voxel_sums(keys, sums, counts)]
        _, sums, counts = self._parts[0]
        return sums / counts[:, None], counts

    def _keys(self, points_m: np.ndarray) -> np.ndarray:
        index = np.floor(points_m / self.voxel_m)
        if not np.isfinite(index).all() or np.abs(index).max() >= AXIS_BIAS:
            raise ValueError(f"points beyond {AXIS_BIAS * self.voxel_m:.0f} m of the origin (or not finite) "
                             f"do not fit a grid of {self.voxel_m} m voxels")
        index = index.astype(np.int64) + AXIS_BIAS
        return (index[:, 0] << (2 * AXIS_BITS)) | (index[:, 1] << AXIS_BITS) | index[:, 2]


def _voxel_sums(keys: np.ndarray, sums: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Entries of equal key summed: (unique keys, their summed points, their summed counts)."""
    order = np.argsort(keys)
    keys = keys[order]
    start = np.flatnonzero(np.concatenate(([True], keys[1:] != keys[:-1])))
    return keys[start], np.add.reduceat(sums[order], start, axis=0), np.add.reduceat(counts[order], start)
