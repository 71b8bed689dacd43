"""A laser line scanner (laser profiler) simulated by ray casting in MuJoCo.

A laser fan leaves the scanner's origin in its x-z plane and draws a line across the part; a
camera beside the laser, at the triangulation angle along the scanner's y axis, sees the line.
A profile point exists only where the laser ray hits a surface, the camera sees that spot (no
other surface in between), the surface is inside the measuring range, and the incidence is not
grazing; its depth gets the sensor's noise. Occlusion and incidence therefore matter as on a
real profiler.

Scanner frame (OpenCV-like): z along the middle laser ray towards the part, x along the line,
y towards the camera side. Defaults are those of a 50 mm class industrial profiler (public
datasheets of e.g. Micro-Epsilon scanCONTROL 30x0-50 and Keyence LJ-X8080 list standoffs of
70-100 mm, measuring ranges of 40-50 mm, 35-50 mm lines, 1024-3200 points per profile, profile
rates of a few hundred Hz to 10 kHz and z repeatability of a few micrometres).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import mujoco
import numpy as np

from cell.errors import CellError

if TYPE_CHECKING:
    from cell.sensors.ray_scene import RayScene

RAY_GROUPS = np.array([1, 1, 1, 0, 0, 0], np.uint8)  # visual groups only: collision proxies (group 3) are not surfaces


@dataclass(frozen=True)
class ScannerSpec:
    """Laser profiler geometry and performance; metres, seconds, degrees."""

    standoff_m: float = 0.100
    """From the scanner origin to the middle of the measuring range, along z."""
    range_m: float = 0.050
    """Measuring range (depth of field) around the standoff: +-25 mm by default."""
    line_length_m: float = 0.050
    """Length of the laser line at the standoff."""
    points_per_profile: int = 1280
    profile_rate_hz: float = 1000.0
    noise_m: float = 1e-5
    """Standard deviation of a point's depth."""
    triangulation_angle_deg: float = 30.0
    """Angle between the laser's middle ray and the camera's view of the standoff point."""
    max_incidence_deg: float = 80.0
    """Beyond this angle between the surface normal and the laser ray, no light returns."""

    def __post_init__(self) -> None:
        if not self.standoff_m > 0.5 * self.range_m > 0:
            raise CellError(f"scanner standoff {self.standoff_m} m must exceed half the measuring range "
                            f"({self.range_m} m) and both must be positive: the range would start behind the scanner")
        if self.line_length_m <= 0 or self.points_per_profile < 2 or self.profile_rate_hz <= 0:
            raise CellError("scanner line length and profile rate must be positive, with at least 2 points per profile")
        if not 0 < self.triangulation_angle_deg < 80:
            raise CellError(f"triangulation angle {self.triangulation_angle_deg} deg must lie in (0, 80)")

    @property
    def near_m(self) -> float:
        return self.standoff_m - 0.5 * self.range_m

    @property
    def far_m(self) -> float:
        return self.standoff_m + 0.5 * self.range_m

    def ray_directions(self) -> np.ndarray:
        """(P, 3) unit laser rays in the scanner frame, evenly spaced along the line at the standoff
        (read-only: one array per line geometry, which every profile of a scan casts)."""
        return _ray_directions(self.line_length_m, self.points_per_profile, self.standoff_m)

    def camera_position(self) -> np.ndarray:
        """The profiler camera's centre in the scanner frame."""
        return np.array([0.0, self.standoff_m * np.tan(np.radians(self.triangulation_angle_deg)), 0.0])


@functools.lru_cache(maxsize=8)
def _ray_directions(line_length_m: float, points_per_profile: int, standoff_m: float) -> np.ndarray:
    x = np.linspace(-0.5 * line_length_m, 0.5 * line_length_m, points_per_profile)
    rays = np.column_stack([x, np.zeros_like(x), np.full_like(x, standoff_m)])
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    rays.setflags(write=False)
    return rays


@dataclass(frozen=True)
class Profile:
    """One profile. points_scanner_m: (P, 3) in the scanner frame, NaN where no point;
    points_world_m: the same in the world frame; valid: (P,) bool; geom: (P,) hit geom ids (-1)."""

    points_scanner_m: np.ndarray
    points_world_m: np.ndarray
    valid: np.ndarray
    geom: np.ndarray


def _mujoco_cast(model: mujoco.MjModel, data: mujoco.MjData, origin: np.ndarray, directions: np.ndarray,
                 max_m: float, exclude_body: int, with_fixed: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(geom ids, distances, normals) of mj_multiRay's casts; with_fixed False: the moving parts alone."""
    n = len(directions)
    geom = np.full(n, -1, np.int32)
    dist = np.full(n, -1.0)
    normal = np.zeros((n, 3))
    mujoco.mj_multiRay(model, data, origin, np.ascontiguousarray(directions).ravel(), RAY_GROUPS, int(with_fixed),
                       exclude_body, geom, dist, normal.ravel(), n, max_m)
    return geom, dist, normal


def _route(scene: RayScene | None, data: mujoco.MjData, origin: np.ndarray, directions: np.ndarray, max_m: float,
           exclude_body: int) -> Literal["embree", "split", "mujoco"]:
    """How rays from one origin are cast: through the Embree scene where no moving part can be in
    the way; "split" where one can but no fixed surface that only MuJoCo holds (the fixed surfaces
    through Embree, the moving parts through MuJoCo); else, or without a scene, through MuJoCo."""
    if scene is None:
        return "mujoco"
    if not scene.may_meet_others(data, origin, directions, max_m, exclude_body):
        return "embree"
    if not scene.may_meet_others(data, origin, directions, max_m, exclude_body, fixed_only=True):
        return "split"
    return "mujoco"


def _cast(model: mujoco.MjModel, data: mujoco.MjData, origin: np.ndarray, directions: np.ndarray, max_m: float,
          exclude_body: int, scene: RayScene | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(geom ids, distances, normals) of rays from one origin, as mj_multiRay gives them, by their
    route (_route); split, the nearer hit of each ray (the arm beside the fan of a scan round a
    tall part sent every ray of most profiles through MuJoCo, 4 ms a profile)."""
    route = _route(scene, data, origin, directions, max_m, exclude_body)
    if route == "mujoco":
        return _mujoco_cast(model, data, origin, directions, max_m, exclude_body)
    geom, dist, normal = scene.cast(origin, directions, max_m)
    if route == "embree":
        return geom, dist, normal
    moving, moving_dist, moving_normal = _mujoco_cast(model, data, origin, directions, max_m, exclude_body,
                                                      with_fixed=False)
    nearer = (moving >= 0) & ((geom < 0) | (moving_dist < dist))
    return (np.where(nearer, moving, geom), np.where(nearer, moving_dist, dist),
            np.where(nearer[:, None], moving_normal, normal))


LIT_SPOT_MARGIN_M = 1e-4
"""A surface hit closer than this to a lit point is the point's own."""


def _hidden(model: mujoco.MjModel, data: mujoco.MjData, camera: np.ndarray, points: np.ndarray, exclude_body: int,
            scene: RayScene | None) -> np.ndarray:
    """(N,) bool: whether something lies between the camera (3,) and each of points (N, 3), as
    mj_multiRay's casts tell, by the rays' route (_route): Embree's occlusion test, MuJoCo's
    casts, or split, that test and MuJoCo's casts against the moving parts."""
    to_points = points - camera
    span = np.linalg.norm(to_points, axis=1)
    directions, reach = to_points / span[:, None], float(span.max()) + 1e-3
    short_of_points = to_points * ((span - LIT_SPOT_MARGIN_M) / span)[:, None]
    route = _route(scene, data, camera, directions, reach, exclude_body)
    if route == "embree":
        return scene.occluded(camera, short_of_points)
    geom, dist, _ = _mujoco_cast(model, data, camera, directions, reach, exclude_body, with_fixed=route == "mujoco")
    blocked = (geom >= 0) & (dist < span - LIT_SPOT_MARGIN_M)
    return blocked if route == "mujoco" else blocked | scene.occluded(camera, short_of_points)


def scan_profile(model: mujoco.MjModel, data: mujoco.MjData, T_world_scanner: np.ndarray, spec: ScannerSpec,
                 rng: np.random.Generator | None = None, exclude_body: int = -1,
                 scene: RayScene | None = None) -> Profile:
    """Ray-cast one profile from the scanner at T_world_scanner (4, 4).

    exclude_body: a body the rays ignore (the scanner's own housing). The noise is drawn from
    rng; None gives the noiseless profile. scene: the cell's fixed surfaces in Embree
    (``RayScene(model, data, RAY_GROUPS)``), the same profile at a fraction of the cost.
    """
    R, origin = T_world_scanner[:3, :3], T_world_scanner[:3, 3]
    rays_scanner = spec.ray_directions()
    rays_world = rays_scanner @ R.T
    along = rays_scanner[:, 2]  # a ray's depth (along the laser's axis) per metre along it
    reach = spec.far_m / np.cos(np.arctan(0.5 * spec.line_length_m / spec.standoff_m))
    geom, dist, normal = _cast(model, data, origin, rays_world, reach, exclude_body, scene)
    depth = dist * along
    valid = (geom >= 0) & (dist > 0) & (depth >= spec.near_m) & (depth <= spec.far_m)
    valid &= -np.einsum("ij,ij->i", normal, rays_world) >= np.cos(np.radians(spec.max_incidence_deg))
    # the camera must see the lit spot: nothing between it and the point
    if valid.any():
        idx = np.flatnonzero(valid)
        camera = origin + R @ spec.camera_position()
        lit = origin + dist[idx, None] * rays_world[idx]
        valid[idx[_hidden(model, data, camera, lit, exclude_body, scene)]] = False
    if rng is not None:
        dist = dist + rng.normal(0.0, spec.noise_m, len(dist)) / np.maximum(along, 1e-9)
    dist = np.where(valid, dist, np.nan)
    points_scanner = dist[:, None] * rays_scanner
    points_world = origin + dist[:, None] * rays_world
    return Profile(points_scanner, points_world, valid, np.where(valid, geom, -1))
