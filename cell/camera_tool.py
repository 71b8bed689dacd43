"""The camera tool: a bracket on the flange carrying a camera, attached with MjSpec."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from weldmap.camera import PinholeCamera

TOOL_PREFIX = "camera_tool/"
CAMERA_NAME = TOOL_PREFIX + "camera"
OPTICAL_SITE = TOOL_PREFIX + "optical"
FREE_CAMERA = "free_view"  # a world camera the renderer can place anywhere


@dataclass(frozen=True)
class CameraSpec:
    """An ideal pinhole camera; the default is smartphone-like (a 1920x1080 main camera with
    a 26 mm-equivalent lens, about 66 degrees horizontal field of view).

    offset_flange_m: position of the optical centre in the flange frame. Its optical axis is
    the flange's +z and image +x the flange's +x.
    """

    width_px: int = 1920
    height_px: int = 1080
    horizontal_fov_deg: float = 66.0
    offset_flange_m: tuple[float, float, float] = (0.065, 0.0, 0.055)
    mass_kg: float = 0.35

    def __post_init__(self) -> None:
        if self.width_px <= 0 or self.height_px <= 0:
            raise ValueError(f"image size must be positive, got {self.width_px}x{self.height_px}")
        if not 1.0 < self.horizontal_fov_deg < 170.0:
            raise ValueError(f"horizontal field of view {self.horizontal_fov_deg} deg must lie in (1, 170)")

    @property
    def vertical_fov_deg(self) -> float:
        """MuJoCo's fovy for this image aspect (square pixels)."""
        half = np.deg2rad(self.horizontal_fov_deg) / 2
        return float(np.rad2deg(2 * np.arctan(np.tan(half) * self.height_px / self.width_px)))

    def intrinsics(self) -> PinholeCamera:
        """OpenCV intrinsics of the rendered image: f = 0.5 h / tan(fovy / 2).

        MuJoCo puts the principal point at the image centre in continuous coordinates
        (pixel centres at i + 0.5); OpenCV puts pixel centres at integers, hence the -0.5.
        """
        f = 0.5 * self.height_px / np.tan(np.deg2rad(self.vertical_fov_deg) / 2)
        return PinholeCamera(self.width_px, self.height_px, f, f, self.width_px / 2 - 0.5, self.height_px / 2 - 0.5)


def _camera_tool_spec(camera: CameraSpec) -> mujoco.MjSpec:
    """The bracket, camera body and lens as their own small spec, frame = the flange frame."""
    tool = mujoco.MjSpec()
    tool.compiler.degree = False
    bracket = tool.worldbody.add_body(name="bracket", gravcomp=1.0)
    ox, oy, oz = camera.offset_flange_m
    bracket.explicitinertial = True
    bracket.mass = camera.mass_kg
    bracket.ipos = [ox / 2, oy, oz / 2]
    bracket.inertia = [4e-4, 4e-4, 4e-4]
    visual = dict(contype=0, conaffinity=0, group=2)
    aluminium = [0.70, 0.71, 0.73, 1.0]
    body_black = [0.10, 0.10, 0.11, 1.0]
    # flange plate, then an arm along +x to the camera housing
    bracket.add_geom(name="plate", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.032, 0.004, 0],
                     pos=[0, 0, 0.004], rgba=aluminium, **visual)
    bracket.add_geom(name="arm", type=mujoco.mjtGeom.mjGEOM_BOX, size=[(ox + 0.02) / 2, 0.02, 0.004],
                     pos=[(ox - 0.01) / 2, oy, 0.012], rgba=aluminium, **visual)
    housing_center = [ox, oy, oz - 0.03]
    bracket.add_geom(name="housing", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.03, 0.022],
                     pos=housing_center, rgba=body_black, **visual)
    bracket.add_geom(name="lens", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.012, 0.006, 0],
                     pos=[ox, oy, oz - 0.006], rgba=body_black, **visual)
    collision = dict(group=3, rgba=[0.9, 0.2, 0.2, 0.3])
    bracket.add_geom(name="collision_arm", type=mujoco.mjtGeom.mjGEOM_BOX, size=[(ox + 0.03) / 2, 0.025, 0.01],
                     pos=[(ox - 0.01) / 2, oy, 0.01], **collision)
    bracket.add_geom(name="collision_housing", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.025, 0.035, 0.032],
                     pos=[ox, oy, oz - 0.024], **collision)
    # optical frame (OpenCV): z along the optical axis, y down in the image
    bracket.add_site(name="optical", pos=[ox, oy, oz], size=[0.004, 0, 0], group=4)
    # MuJoCo's camera looks down its -z with +y up: half a turn about x from the optical frame
    bracket.add_camera(name="camera", pos=[ox, oy, oz], quat=[0, 1, 0, 0], fovy=camera.vertical_fov_deg,
                       resolution=[camera.width_px, camera.height_px])
    return tool


def attach_camera_tool(spec: mujoco.MjSpec, flange_site: str, camera: CameraSpec) -> None:
    """Attach the camera tool at the named flange site of ``spec``; names get ``camera_tool/``."""
    site = spec.site(flange_site)
    tool = _camera_tool_spec(camera)
    site.attach_body(tool.body("bracket"), TOOL_PREFIX, "")


def add_free_camera(spec: mujoco.MjSpec, camera: CameraSpec) -> None:
    """A world-fixed camera with the same intrinsics; its pose is set at render time."""
    spec.worldbody.add_camera(name=FREE_CAMERA, pos=[0, 0, 2], quat=[1, 0, 0, 0], fovy=camera.vertical_fov_deg,
                              resolution=[camera.width_px, camera.height_px])
