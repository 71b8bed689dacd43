"""Viewpoint strategies: named, parameterized, seeded generators of camera poses looking at the part.

Every strategy works in the workpiece frame and knows only what a real cell knows before
the first photo: the part's placement and, for ``seam_aware``, a seam prior the user gives
(a CAD-level guess of where welds are), never the true seam.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.errors import CellError
from cell.transforms import apply, look_at
from weldmap.io.seam_prior import SeamPrior

DEFAULT_AIM_WP_M = np.array([0.0, 0.0, 0.03])
"""Where views look when neither a seam prior nor the part's shape is known: 30 mm above the
workpiece origin, the height of a plate's weld."""


@dataclass(frozen=True)
class View:
    """A camera pose to photograph from: T_world_cam (OpenCV camera to world), a label, and the
    point it looks at and the world's up (m, world frame; None for a pose not aimed at a point)."""

    name: str
    T_world_cam: np.ndarray
    target_world_m: np.ndarray | None = None
    up_world: np.ndarray | None = None


def _view_at(T_world_wp: np.ndarray, name: str, eye_wp: np.ndarray, target_wp: np.ndarray) -> View:
    eye, target = apply(T_world_wp, np.array([eye_wp, target_wp]))
    return View(name, look_at(eye, target, up_hint=T_world_wp[:3, 2]), target, T_world_wp[:3, 2].copy())


STAND_IN_STEPS_DEG = ((0.0, -15.0), (0.0, 15.0), (15.0, 0.0), (-15.0, 0.0))
"""(azimuth, elevation) steps, deg, of the stand-ins for a view the robot cannot take, in the
order tried: as a photographer who cannot stand somewhere crouches, rises or steps aside. Lower
first: from an arm hanging over the cell, the high views are the ones whose image the arm hides."""
MIN_STAND_IN_ELEVATION_DEG = 5.0  # a stand-in never looks from below this over the target's horizon


def stand_ins(view: View) -> list[View]:
    """Views that stand in for one the robot cannot take: the same target, distance and up, the eye
    moved by STAND_IN_STEPS_DEG about the target (azimuth about the up through it, elevation over
    its horizon, kept between MIN_STAND_IN_ELEVATION_DEG and the zenith); none for a view not aimed
    at a point."""
    if view.target_world_m is None or view.up_world is None:
        return []
    up = view.up_world / np.linalg.norm(view.up_world)
    offset = view.T_world_cam[:3, 3] - view.target_world_m
    distance = float(np.linalg.norm(offset))
    level = offset - (offset @ up) * up
    if np.linalg.norm(level) < 1e-9:  # seen from straight above: no azimuth to step
        return []
    away = level / np.linalg.norm(level)  # level, from the target towards the eye
    aside = np.cross(up, away)
    elevation = np.arcsin(np.clip(offset @ up / distance, -1.0, 1.0))
    out = []
    for d_azimuth, d_elevation in STAND_IN_STEPS_DEG:
        el = elevation + np.radians(d_elevation)
        if not np.radians(MIN_STAND_IN_ELEVATION_DEG) <= el < np.pi / 2:
            continue
        az = np.radians(d_azimuth)
        direction = np.cos(el) * (np.cos(az) * away + np.sin(az) * aside) + np.sin(el) * up
        eye = view.target_world_m + distance * direction
        out.append(View(f"{view.name}_stand_in_a{d_azimuth:+.0f}_e{d_elevation:+.0f}",
                        look_at(eye, view.target_world_m, up_hint=up), view.target_world_m, view.up_world))
    return out


def _direction(azimuth_rad: float, elevation_rad: float) -> np.ndarray:
    return np.array([np.cos(azimuth_rad) * np.cos(elevation_rad), np.sin(azimuth_rad) * np.cos(elevation_rad),
                     np.sin(elevation_rad)])


@dataclass(frozen=True)
class Orbit:
    """Rings around the part, as a person with a smartphone walks around it.

    radii_m: distances from the target; elevations_deg: above the table plane;
    views_per_ring: evenly spread azimuths, the first at ``azimuth_offset_deg`` from the
    workpiece +x axis, each ring turned by half a step against the one below so views
    interleave; jitter_deg: seeded random perturbation of azimuth and elevation;
    target_wp_m: the point looked at, in the workpiece frame.
    """

    radii_m: tuple[float, ...] = (0.4,)
    elevations_deg: tuple[float, ...] = (25.0, 45.0, 65.0)
    views_per_ring: int = 16
    azimuth_offset_deg: float = 0.0
    jitter_deg: float = 0.0
    target_wp_m: tuple[float, float, float] = tuple(DEFAULT_AIM_WP_M)

    def __post_init__(self) -> None:
        if self.views_per_ring < 1 or not self.radii_m or not self.elevations_deg:
            raise CellError("an orbit needs at least one radius, one elevation and one view per ring")
        if any(r <= 0 for r in self.radii_m) or any(not 0 < e <= 90 for e in self.elevations_deg):
            raise CellError(f"orbit radii must be positive and elevations in (0, 90] deg: {self.radii_m}, "
                            f"{self.elevations_deg}")

    @property
    def n_views(self) -> int:
        return len(self.radii_m) * len(self.elevations_deg) * self.views_per_ring

    def views(self, T_world_wp: np.ndarray, rng: np.random.Generator | None = None) -> list[View]:
        rng = rng or np.random.default_rng(0)
        target = np.asarray(self.target_wp_m)
        out = []
        for radius in self.radii_m:
            for ring, elevation in enumerate(self.elevations_deg):
                for k in range(self.views_per_ring):
                    az = self.azimuth_offset_deg + 360.0 * (k + 0.5 * (ring % 2)) / self.views_per_ring
                    az_j, el_j = (rng.normal(0.0, self.jitter_deg, 2) if self.jitter_deg > 0 else (0.0, 0.0))
                    el = float(np.clip(elevation + el_j, 1.0, 90.0))
                    eye = target + radius * _direction(np.deg2rad(az + az_j), np.deg2rad(el))
                    out.append(_view_at(T_world_wp, f"orbit_r{radius * 1000:.0f}_e{elevation:.0f}_a{az % 360:05.1f}",
                                        eye, target))
        return out


@dataclass(frozen=True)
class Hemisphere:
    """Views spread evenly (a Fibonacci spiral) over a spherical cap above the part.

    n_views over elevations from min_elevation_deg to the zenith at radius_m; the seed turns
    the spiral about the vertical so different seeds give different, equally even sets.
    """

    n_views: int = 24
    radius_m: float = 0.4
    min_elevation_deg: float = 20.0
    target_wp_m: tuple[float, float, float] = tuple(DEFAULT_AIM_WP_M)

    def __post_init__(self) -> None:
        if self.n_views < 1:
            raise CellError(f"a hemisphere needs at least one view, got n_views={self.n_views}")
        if not 0 <= self.min_elevation_deg < 90 or self.radius_m <= 0:
            raise CellError("hemisphere: min_elevation_deg must lie in [0, 90) and radius_m be positive")

    def views(self, T_world_wp: np.ndarray, rng: np.random.Generator | None = None) -> list[View]:
        rng = rng or np.random.default_rng(0)
        target = np.asarray(self.target_wp_m)
        z_lo = np.sin(np.deg2rad(self.min_elevation_deg))
        golden = np.pi * (3.0 - np.sqrt(5.0))
        turn = rng.uniform(0.0, 2 * np.pi)
        out = []
        for k in range(self.n_views):
            # equal-area bands: z uniform on [z_lo, 1) gives uniform density on the cap
            z = z_lo + (1.0 - z_lo) * (k + 0.5) / self.n_views
            az = turn + golden * k
            el = np.arcsin(z)
            eye = target + self.radius_m * _direction(az, el)
            out.append(_view_at(T_world_wp, f"hemi_{k:03d}", eye, target))
        return out


@dataclass(frozen=True)
class SeamAware:
    """Dense views along the expected weld plus a sparse ring for context and overlap.

    Along every prior polyline, stations are spaced ``station_spacing_m`` apart; each gets
    ``views_per_station`` cameras at radius_m, looking at the station from directions
    tilted up to ``tilt_deg`` off the outward normal (estimated from the part's vertical
    axis through ``axis_wp_m``), never from below ``min_elevation_deg``. A context orbit of
    ``context_views`` at ``context_elevation_deg`` keeps the marker sheets and the rest of
    the part in the set so the reconstruction holds together.
    """

    prior: SeamPrior
    station_spacing_m: float = 0.06
    views_per_station: int = 3
    radius_m: float = 0.3
    tilt_deg: float = 30.0
    min_elevation_deg: float = 15.0
    context_views: int = 8
    context_radius_m: float = 0.45
    context_elevation_deg: float = 50.0
    axis_wp_m: tuple[float, float, float] = tuple(DEFAULT_AIM_WP_M)

    def views(self, T_world_wp: np.ndarray, rng: np.random.Generator | None = None) -> list[View]:
        rng = rng or np.random.default_rng(0)
        out = Orbit(radii_m=(self.context_radius_m,), elevations_deg=(self.context_elevation_deg,),
                    views_per_ring=self.context_views, azimuth_offset_deg=rng.uniform(0, 360),
                    target_wp_m=self.axis_wp_m).views(T_world_wp, rng) if self.context_views else []
        axis = np.asarray(self.axis_wp_m)
        for line_index, line in enumerate(self.prior.polylines_m):
            seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
            s = np.concatenate([[0.0], np.cumsum(seg)])
            n_stations = max(int(s[-1] / self.station_spacing_m), 1)
            offsets = rng.uniform(0, 1)
            for k in range(n_stations):
                at = (k + offsets) * s[-1] / n_stations
                station = np.array([np.interp(at, s, line[:, i]) for i in range(3)])
                normal = station - axis
                normal[0] = 0.0  # outward from the part's long axis (x in the workpiece frame)
                normal = normal / max(np.linalg.norm(normal), 1e-9)
                for j in range(self.views_per_station):
                    tilt = np.deg2rad(self.tilt_deg) * np.sqrt(rng.uniform(0, 1))
                    spin = 2 * np.pi * (j + rng.uniform(0, 1)) / self.views_per_station
                    direction = _tilted(normal, tilt, spin)
                    min_z = np.sin(np.deg2rad(self.min_elevation_deg))
                    if direction[2] < min_z:  # never look from below the table-level horizon
                        direction[2] = min_z
                        direction /= np.linalg.norm(direction)
                    eye = station + self.radius_m * direction
                    out.append(_view_at(T_world_wp, f"seam{line_index}_s{k:02d}_v{j}", eye, station))
        return out


def aim_point_wp(prior: SeamPrior | None, part_bounds_wp_m: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
    """The point the views look at (workpiece frame, m): the middle of the seam prior's bounds,
    where the welds are expected, else the middle of the part's bounds, else DEFAULT_AIM_WP_M.
    A fixed height frames a plate's weld but puts the weld of a tall part at the image's edge."""
    if prior is not None and prior.polylines_m:
        points = np.concatenate(prior.polylines_m)
        return 0.5 * (points.min(axis=0) + points.max(axis=0))
    if part_bounds_wp_m is not None:
        lo, hi = (np.asarray(b, float) for b in part_bounds_wp_m)
        return 0.5 * (lo + hi)
    return DEFAULT_AIM_WP_M.copy()


def _tilted(axis: np.ndarray, tilt_rad: float, spin_rad: float) -> np.ndarray:
    """A unit vector tilt_rad away from axis, turned spin_rad about it."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    return np.cos(tilt_rad) * axis + np.sin(tilt_rad) * (np.cos(spin_rad) * u + np.sin(spin_rad) * v)


STRATEGIES = ("orbit", "hemisphere", "seam_aware")
