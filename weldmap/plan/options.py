"""What the scan planner runs with, apart from the planner so that a configuration (and a
command line) can name it without loading SciPy."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ScanPlanOptions:
    standoff_m: float = 0.100
    line_length_m: float = 0.050
    speed_m_s: float = 0.02
    spacing_m: float = 0.001
    approach_m: float = 0.05
    tilt_deg: float = 0.0
    bead_half_width_m: float = 0.006
    """Half the width to cover across the seam: the bead and its toes."""
    uncertainty_sigmas: float = 3.0
    """The line is widened by this many times each point's localization spread."""
    min_uncertainty_m: float = 0.0005
    run_out_m: float = 0.016
    """An open seam's pass starts and ends this far beyond its ends, on along its direction and
    its bend: where localization stopped short (a seam fading into a corner or towards the
    table), the scan still reaches the end. Never below ``min_target_height_m`` above the table.
    On 40 unseen parts localization stopped up to 9 mm short (a pipe's ring low on its side,
    where only grazing views see it); their scans planned again from their seam maps and
    executed: 8 mm left two pipes at 97.7 and 99.1 % coverage, 12 mm one at 98.9 %, 16 mm every
    part at 99.7 % or more, for 0-14 % longer scans (docs/experiments.md)."""
    min_target_height_m: float = 0.002
    scanner_height_m: float = 0.06
    """The scanner's origin stays this high above the table (the marker frame's z = 0): where
    looking along the normal would put it lower (a seam low on a wall), the laser is tilted
    about the seam's direction towards the table's normal, up to max_tilt_deg."""
    max_tilt_deg: float = 60.0
    smoothing_m: float = 0.005
    """The seam's direction, its normals and the tilt are smoothed along it over this length:
    the reconstruction's normals vary by several degrees from one millimetre to the next, and a
    scanner turning with them at every pose asks the wrist for accelerations far past its limits."""

    def __post_init__(self) -> None:
        bad = {k: getattr(self, k) for k in ("standoff_m", "line_length_m", "speed_m_s", "spacing_m")
               if not getattr(self, k) > 0}
        bad.update({k: getattr(self, k) for k in ("approach_m", "run_out_m", "uncertainty_sigmas", "scanner_height_m",
                                                  "bead_half_width_m", "min_uncertainty_m", "smoothing_m")
                    if not getattr(self, k) >= 0})
        bad.update({k: getattr(self, k) for k in ("tilt_deg",) if not abs(getattr(self, k)) < 90.0})
        bad.update({k: getattr(self, k) for k in ("max_tilt_deg",) if not 0.0 <= getattr(self, k) < 90.0})
        if bad:
            raise ValueError("scan plan options out of range: " + ", ".join(f"{k} = {v}" for k, v in bad.items())
                             + " (lengths and the speed must be positive, margins 0 or more, tilts below 90 deg)")
