"""Viewpoint strategies: named, parameterized generators of camera poses looking at the part."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.transforms import apply, look_at


@dataclass(frozen=True)
class View:
    """A camera pose to photograph from: T_world_cam (OpenCV camera to world) and a label."""

    name: str
    T_world_cam: np.ndarray


@dataclass(frozen=True)
class Orbit:
    """Rings around the part, as a person with a smartphone walks around it.

    radii_m: distances from the target; elevations_deg: above the table plane;
    views_per_ring: evenly spread azimuths, the first at ``azimuth_offset_deg`` from the
    workpiece +x axis; target_wp_m: the point looked at, in the workpiece frame.
    """

    radii_m: tuple[float, ...] = (0.4,)
    elevations_deg: tuple[float, ...] = (25.0, 45.0, 65.0)
    views_per_ring: int = 16
    azimuth_offset_deg: float = 0.0
    target_wp_m: tuple[float, float, float] = (0.0, 0.0, 0.03)

    def __post_init__(self) -> None:
        if self.views_per_ring < 1 or not self.radii_m or not self.elevations_deg:
            raise ValueError("an orbit needs at least one radius, one elevation and one view per ring")
        if any(r <= 0 for r in self.radii_m) or any(not 0 < e <= 90 for e in self.elevations_deg):
            raise ValueError(f"radii must be positive and elevations in (0, 90] deg: {self.radii_m}, "
                             f"{self.elevations_deg}")

    def views(self, T_world_wp: np.ndarray) -> list[View]:
        target_wp = np.asarray(self.target_wp_m)
        target = apply(T_world_wp, target_wp[None])[0]
        out = []
        for radius in self.radii_m:
            for elevation in self.elevations_deg:
                el = np.deg2rad(elevation)
                for k in range(self.views_per_ring):
                    az = np.deg2rad(self.azimuth_offset_deg) + 2 * np.pi * k / self.views_per_ring
                    offset_wp = radius * np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
                    eye = apply(T_world_wp, (target_wp + offset_wp)[None])[0]
                    out.append(View(f"orbit_r{radius * 1000:.0f}_e{elevation:.0f}_a{np.rad2deg(az):05.1f}",
                                    look_at(eye, target, up_hint=T_world_wp[:3, 2])))
        return out
