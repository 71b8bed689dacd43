"""The cross-section of a rectangular hollow section: a rectangle with rounded corners."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RoundedRectangle:
    """Outer contour in the (y, z) plane, centred on the origin.

    half_width_m: half the extent along y; half_height_m: half the extent along z;
    corner_radius_m: radius of the four corner arcs. The contour is walked counter-clockwise
    seen from +x, starting at (half_width, 0), by arc length s in metres.
    """

    half_width_m: float
    half_height_m: float
    corner_radius_m: float

    def __post_init__(self) -> None:
        if not 0 < self.corner_radius_m < min(self.half_width_m, self.half_height_m):
            raise ValueError(f"corner radius {self.corner_radius_m} m must be positive and below both half extents")

    def _segments(self) -> list[tuple[str, np.ndarray, float, float]]:
        """(kind, anchor, start angle or direction angle, length) for each piece of the contour."""
        a, b, r = self.half_width_m, self.half_height_m, self.corner_radius_m
        arc = 0.5 * np.pi * r
        return [
            ("line", np.array([a, 0.0]), 0.5 * np.pi, b - r),
            ("arc", np.array([a - r, b - r]), 0.0, arc),
            ("line", np.array([a - r, b]), np.pi, 2 * (a - r)),
            ("arc", np.array([-(a - r), b - r]), 0.5 * np.pi, arc),
            ("line", np.array([-a, b - r]), 1.5 * np.pi, 2 * (b - r)),
            ("arc", np.array([-(a - r), -(b - r)]), np.pi, arc),
            ("line", np.array([-(a - r), -b]), 0.0, 2 * (a - r)),
            ("arc", np.array([a - r, -(b - r)]), 1.5 * np.pi, arc),
            ("line", np.array([a, -(b - r)]), 0.5 * np.pi, b - r),
        ]

    @property
    def perimeter_m(self) -> float:
        return float(sum(length for *_, length in self._segments()))

    def evaluate(self, s_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points (N, 2) and outward unit normals (N, 2) at arc lengths s_m (N,), wrapped to one loop."""
        s = np.mod(np.asarray(s_m, dtype=float), self.perimeter_m)
        points, normals = np.zeros((s.size, 2)), np.zeros((s.size, 2))
        start = 0.0
        for kind, anchor, angle, length in self._segments():
            inside = (s >= start) & (s <= start + length)
            t = s[inside] - start
            if kind == "line":
                direction = np.array([np.cos(angle), np.sin(angle)])
                points[inside] = anchor + t[:, None] * direction
                # counter-clockwise walk: the outward normal is the direction turned by -90 degrees
                normals[inside] = np.array([direction[1], -direction[0]])
            else:
                phi = angle + t / self.corner_radius_m
                radial = np.stack([np.cos(phi), np.sin(phi)], axis=1)
                points[inside] = anchor + self.corner_radius_m * radial
                normals[inside] = radial
            start += length
        return points, normals
