"""The laser scanner as a second tool on the flange, beside the camera, attached with MjSpec.

The housing sits on the flange's -x side (the camera bracket reaches along +x). The scanner
frame (site ``scanner_tool/laser``, the laser's exit) has z along the flange's z, x (the line)
along the flange's y and y (towards the profiler's camera, inside the housing) along the
flange's -x, so the line is square to the bracket's arm.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cell.errors import NameNotFoundError
from cell.sensors.scanner import ScannerSpec

SCANNER_PREFIX = "scanner_tool/"
SCANNER_SITE = SCANNER_PREFIX + "laser"
SCANNER_BODY = SCANNER_PREFIX + "body"


@dataclass(frozen=True)
class ScannerMount:
    """Where the laser exits, in the flange frame, and the tool's mass."""

    offset_flange_m: tuple[float, float, float] = (-0.06, 0.0, 0.075)
    mass_kg: float = 0.45


def attach_scanner_tool(spec: mujoco.MjSpec, flange_site: str, scanner: ScannerSpec,
                        mount: ScannerMount = ScannerMount(), where: str = "the model") -> None:
    """Add the scanner as a child body of the flange's body (not an attached sub-spec, which
    Pinocchio's MJCF reader would skip, as for the camera tool)."""
    site = spec.site(flange_site)
    if site is None:
        raise NameNotFoundError("site", flange_site, [s.name for s in spec.sites], where=where)
    body = site.parent.add_body(name=SCANNER_BODY, pos=site.pos, quat=site.quat, gravcomp=1.0)
    ox, oy, oz = mount.offset_flange_m
    baseline = float(scanner.camera_position()[1])  # laser to profiler camera, along the flange's -x
    body.explicitinertial = True
    body.mass = mount.mass_kg
    body.ipos = [ox - baseline / 2, oy, oz / 2]
    body.inertia = [6e-4, 6e-4, 6e-4]
    visual = dict(contype=0, conaffinity=0, group=2)
    housing = [0.18, 0.19, 0.21, 1.0]
    body.add_geom(name=SCANNER_PREFIX + "stem", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.015, (oz - 0.01) / 2],
                  pos=[ox / 2, oy, (oz - 0.01) / 2 + 0.004], rgba=[0.70, 0.71, 0.73, 1.0], **visual)
    body.add_geom(name=SCANNER_PREFIX + "housing", type=mujoco.mjtGeom.mjGEOM_BOX,
                  size=[baseline / 2 + 0.012, 0.03, 0.02], pos=[ox - baseline / 2, oy, oz - 0.02], rgba=housing,
                  **visual)
    body.add_geom(name=SCANNER_PREFIX + "collision", type=mujoco.mjtGeom.mjGEOM_BOX,
                  size=[baseline / 2 + 0.018, 0.036, oz / 2], pos=[ox - baseline / 2, oy, oz / 2], group=3,
                  rgba=[0.9, 0.2, 0.2, 0.3])
    # scanner frame: x = flange y, y = flange -x, z = flange z
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.ravel())
    body.add_site(name=SCANNER_SITE, pos=[ox, oy, oz], quat=quat, size=[0.004, 0, 0], group=4)
