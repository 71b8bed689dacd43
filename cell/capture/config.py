"""Configuration of a simulated capture, with the named presets ``ci``, ``default`` and ``paper``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from cell.capture.viewpoints import DEFAULT_AIM_WP_M, Hemisphere, Orbit, SeamAware
from cell.errors import CellError
from cell.sim.paths import DEFAULT_SCENE
from weldmap.io.seam_prior import SEAM_PRIOR_FILE, SEAM_PRIOR_FORMAT, SeamPrior

MAX_VIEWS = 500  # seven times the paper's 68 photos: more is a typing error, and hours of rendering
WALL_SHARE = 0.1
"""A seam prior that runs down walls over this share of its length or more takes the orbit's
wall rings: the girth seams of the lying pipes and tubes of the part families run so over 32-50 %
of their length, every other family's seam over none of it."""


@dataclass(frozen=True)
class StrategyConfig:
    """Which viewpoint strategy, and how many views."""

    name: Literal["orbit", "hemisphere", "seam_aware"] = "orbit"
    """orbit: rings at fixed elevations; hemisphere: Fibonacci cap; seam_aware: dense along the seam prior."""
    n_views: int = 24
    """Views planned (before reachability)."""
    radius_m: float = 0.4
    """Camera distance from the part centre (orbit, hemisphere) or from the seam (seam_aware), m."""
    elevations_deg: tuple[float, ...] = (30.0, 55.0)
    """Ring elevations of the orbit, deg above the table."""
    wall_elevations_deg: tuple[float, ...] | None = None
    """The orbit's rings instead where the seam prior runs down walls (over WALL_SHARE of its
    length steeper than 45 deg to the table: a lying pipe's girth seam): a lower ring sees it
    down to the table. None: elevations_deg whatever the seam."""
    min_elevation_deg: float = 20.0
    """Lowest view of the hemisphere and seam_aware strategies, deg."""
    jitter_deg: float = 3.0
    """Seeded perturbation of orbit azimuths and elevations, deg (a hand-held photographer's)."""
    seam_prior: Path | None = None
    """Seam prior for seam_aware; default: the scene's seam_prior.json."""
    stereo_baseline_m: float = 0.0
    """When positive, every reached view gets a partner moved this far along the image x axis
    with the same orientation: pairs for dense stereo. 0: no partners."""

    def __post_init__(self) -> None:
        if not 1 <= self.n_views <= MAX_VIEWS:
            raise CellError(f"n_views must be between 1 and {MAX_VIEWS}, got {self.n_views}")
        if not self.radius_m > 0:
            raise CellError(f"radius_m must be positive, got {self.radius_m}")
        rings_given = {"elevations_deg": self.elevations_deg}
        if self.wall_elevations_deg is not None:
            rings_given["wall_elevations_deg"] = self.wall_elevations_deg
        for name, rings in rings_given.items():
            if not rings or not all(0.0 < e <= 90.0 for e in rings):
                raise CellError(f"{name} {rings}: give one or more elevations in (0, 90] deg")
        if not (self.stereo_baseline_m >= 0 and self.jitter_deg >= 0):
            raise CellError(f"stereo_baseline_m ({self.stereo_baseline_m}) and jitter_deg ({self.jitter_deg}) must "
                            "be 0 or more (0: no stereo partners, no jitter)")

    def prior(self, scene_dir: Path) -> SeamPrior | None:
        """The seam prior this strategy reads: the one named, else the scene's, if it has one
        (seam_aware cannot do without it: missing, it is an error)."""
        path = self.seam_prior or Path(scene_dir) / SEAM_PRIOR_FILE
        if self.seam_prior is None and self.name != "seam_aware" and not path.is_file():
            return None
        if not path.is_file():
            raise CellError(f"seam prior {path} does not exist; {self.name} needs one ({SEAM_PRIOR_FORMAT})")
        return SeamPrior.from_json(path)

    def ring_elevations_deg(self, prior: SeamPrior | None) -> tuple[float, ...]:
        """The orbit's rings for this seam prior (see wall_elevations_deg)."""
        if self.wall_elevations_deg is not None and prior is not None and prior.steep_share() >= WALL_SHARE:
            return self.wall_elevations_deg
        return self.elevations_deg

    def strategy(self, prior: SeamPrior | None,
                 aim_wp_m: np.ndarray = DEFAULT_AIM_WP_M) -> Orbit | Hemisphere | SeamAware:
        """The strategy's generator, its views aimed at aim_wp_m (workpiece frame; see aim_point_wp);
        prior: what `prior` read (seam_aware places its stations along it)."""
        aim = tuple(float(v) for v in aim_wp_m)
        if self.name == "orbit":
            rings = self.ring_elevations_deg(prior)
            per_ring = math.ceil(self.n_views / len(rings))
            return Orbit(radii_m=(self.radius_m,), elevations_deg=rings, views_per_ring=per_ring,
                         jitter_deg=self.jitter_deg, target_wp_m=aim)
        if self.name == "hemisphere":
            return Hemisphere(n_views=self.n_views, radius_m=self.radius_m, min_elevation_deg=self.min_elevation_deg,
                              target_wp_m=aim)
        if prior is None:
            raise CellError("seam_aware places its views along a seam prior: give one (see StrategyConfig.prior)")
        context = max(self.n_views // 3, 4)
        per_station = 2
        length = sum(float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum()) for line in prior.polylines_m)
        stations = max((self.n_views - context) // per_station, 1)
        return SeamAware(prior=prior, station_spacing_m=length / stations, views_per_station=per_station,
                         radius_m=0.75 * self.radius_m, min_elevation_deg=self.min_elevation_deg,
                         context_views=context, context_radius_m=self.radius_m * 1.1, axis_wp_m=aim)


@dataclass(frozen=True)
class CaptureConfig:
    """One simulated photo session."""

    scene: Path = DEFAULT_SCENE
    """Scene folder."""
    strategy: StrategyConfig = field(default_factory=StrategyConfig)
    width_px: int = 1920
    """Image width."""
    height_px: int = 1080
    """Image height."""
    hfov_deg: float = 66.0
    """Horizontal field of view, deg."""
    camera: Literal["realistic", "ideal"] = "realistic"
    """Camera imperfections: realistic (distortion, noise, JPEG) or ideal (pinhole, lossless)."""
    noise_scale: float = 1.0
    """Sensor noise (shot and read) relative to the chosen camera's: 2 doubles it."""
    mode: Literal["stop", "fly"] = "stop"
    """stop: settle, then expose; fly: expose while passing the view, with motion blur."""
    blur_subframes: int = 5
    """Renders averaged over the exposure in fly mode."""
    fly_speed_fraction: float = 0.15
    """Joint speed when passing a view in fly mode, as a fraction of the velocity limit."""
    settle_tolerance_rad_s: float = 2e-3
    """Stop mode exposes once every joint is slower than this (rad/s) ..."""
    max_settle_s: float = 0.5
    """... or after this long, s."""
    clearance_m: float = 0.01
    """Smallest distance between the arm or tool and anything else at a view, m."""
    motion_clearance_m: float = 0.005
    """Smallest distance along the moves between views, m."""
    max_arm_in_view: float = 0.05
    """The largest share of the image the arm or its tools may hide at a view: a branch that puts
    the forearm between the camera and the part is passed over for one that does not."""
    hand_eye_translation_m: float = 0.001
    """Standard deviation of the hand-eye calibration error per axis, m (for poses.json)."""
    hand_eye_rotation_deg: float = 0.1
    """Standard deviation of the hand-eye rotation error per axis, deg."""
    seed: int = 0
    """Seeds every random choice of the capture."""

    def __post_init__(self) -> None:
        if self.width_px < 1 or self.height_px < 1:
            raise CellError(f"the image size {self.width_px}x{self.height_px} px must be positive")
        if not 0.0 < self.hfov_deg < 180.0:
            raise CellError(f"hfov_deg must lie between 0 and 180, got {self.hfov_deg}")
        if self.seed < 0:
            raise CellError(f"seed must be 0 or more, got {self.seed}")
        nonnegative = {"noise_scale": self.noise_scale, "clearance_m": self.clearance_m,
                       "motion_clearance_m": self.motion_clearance_m, "max_settle_s": self.max_settle_s,
                       "hand_eye_translation_m": self.hand_eye_translation_m,
                       "hand_eye_rotation_deg": self.hand_eye_rotation_deg}
        negative = {k: v for k, v in nonnegative.items() if not v >= 0}
        if negative:
            raise CellError(f"{', '.join(f'{k} = {v}' for k, v in negative.items())}: must be 0 or more")
        if not 0.0 <= self.max_arm_in_view <= 1.0:
            raise CellError(f"max_arm_in_view {self.max_arm_in_view} is a share of the image: give it in [0, 1]")
        if self.blur_subframes < 1 or not 0.0 < self.fly_speed_fraction <= 1.0:
            raise CellError(f"blur_subframes ({self.blur_subframes}) must be at least 1 and fly_speed_fraction "
                            f"({self.fly_speed_fraction}) in (0, 1]")


# Every preset shoots each view twice, 40 mm apart along the image x axis: the pairs give the
# dense depth maps that lift the seam to the bead's surface (without them the seam map is the
# triangulated toe-to-toe line, a crown height low; see weldmap/seam/hybrid.py)
STEREO_BASELINE_M = 0.04

CAPTURE_PRESETS: dict[str, CaptureConfig] = {
    # small and fast: enough views for a reconstruction, at a quarter of the pixels. Where the seam
    # runs down walls, a lower ring at 25 deg sees it down to the table (at 35 deg a lying pipe's
    # last 12 mm on either side were seen by five views at 64-86 deg from the wall's normal, and
    # lost); a plate's seam is seen better from 35 deg (at 25 its camera centres lay 0.74 mm off,
    # not 0.16)
    "ci": CaptureConfig(strategy=StrategyConfig(n_views=14, elevations_deg=(35.0, 60.0),
                                                wall_elevations_deg=(25.0, 55.0),
                                                stereo_baseline_m=STEREO_BASELINE_M), width_px=960, height_px=540),
    "default": CaptureConfig(strategy=StrategyConfig(stereo_baseline_m=STEREO_BASELINE_M)),
    # the paper's 68 photos from all accessible sides, at 1920x1080
    "paper": CaptureConfig(strategy=StrategyConfig(n_views=68, elevations_deg=(20.0, 40.0, 60.0, 75.0))),
}
