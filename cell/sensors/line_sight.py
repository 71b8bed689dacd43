"""Whether a scanner pose's laser line sees the seam it is aimed at, in the cell's model.

A pose that was varied to reach a stretch (turned, tilted about the seam or along it) keeps
the seam point on the line at the standoff, but the tilt can hide the bead: near the table
the laser or the profiler's camera then grazes the part or is blocked, and the stretch passes
unscanned. The check ray-casts the middle of the line, the bead and its toes with the
localization's margin, from the pose with the arm in its configuration, against the cell's
model, the same model the collision checks use.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from cell.sensors.scanner import scan_profile
from cell.sim.scanner_tool import SCANNER_BODY
from cell.sim.scene import Cell

SEAM_WINDOW_M = 0.006
"""Half the stretch of the line that must see the surface: a bead 8 mm wide and 2 mm of margin."""


class LineSight:
    """``sees(q, T_world_scanner)``: at least min_seen of the line's middle 2 * window_m yields
    profile points (hit, in range, not grazing, seen by the profiler's camera)."""

    def __init__(self, cell: Cell, window_m: float = SEAM_WINDOW_M, min_seen: float = 0.9, n_rays: int = 25):
        if cell.scanner is None:
            raise ValueError("the cell carries no scanner: load it with load_cell(..., scanner=ScannerSpec())")
        self.spec = replace(cell.scanner, line_length_m=2 * window_m, points_per_profile=n_rays)
        self.model, self.data = cell.model, cell.make_data()
        self.qpos_indices, self.min_seen = cell.qpos_indices, min_seen
        self.scanner_body = cell.model.body(SCANNER_BODY).id

    def sees(self, q: np.ndarray, T_world_scanner: np.ndarray) -> bool:
        self.data.qpos[self.qpos_indices] = q
        mujoco.mj_kinematics(self.model, self.data)  # places the arm's geoms: it may block a ray
        profile = scan_profile(self.model, self.data, T_world_scanner, self.spec, exclude_body=self.scanner_body)
        return float(profile.valid.mean()) >= self.min_seen
