"""The camera tool: a bracket on the flange carrying a camera, attached with MjSpec."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cell.errors import CellError, NameNotFoundError
from weldmap.io.camera import PinholeCamera

TOOL_PREFIX = "camera_tool/"
CAMERA_NAME = TOOL_PREFIX + "camera"
OPTICAL_SITE = TOOL_PREFIX + "optical"
FREE_CAMERA = "free_view"  # a world camera the renderer can place anywhere
# OpenGL implementations guarantee renderbuffers of 8192 px a side (Mesa's llvmpipe allows 16384,
# but a 16k RGB+depth buffer is 2 GB); the distortion margin must fit too
MAX_IMAGE_SIDE_PX = 8192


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
        if not (0 < self.width_px <= MAX_IMAGE_SIDE_PX and 0 < self.height_px <= MAX_IMAGE_SIDE_PX):
            raise CellError(f"image size {self.width_px}x{self.height_px} px: each side must lie in "
                            f"1..{MAX_IMAGE_SIDE_PX}, the largest offscreen buffer the renderer can hold")
        if not 1.0 < self.horizontal_fov_deg < 170.0:
            raise CellError(f"horizontal field of view {self.horizontal_fov_deg} deg must lie in (1, 170)")

    @property
    def vertical_fov_deg(self) -> float:
        """MuJoCo's fovy for this image aspect (square pixels)."""
        half = np.deg2rad(self.horizontal_fov_deg) / 2
        return float(np.rad2deg(2 * np.arctan(np.tan(half) * self.height_px / self.width_px)))

    def padded(self, pad_px: int) -> CameraSpec:
        """The same camera on a canvas pad_px larger on every side, with the same focal length."""
        f = self.intrinsics().fx_px
        width = self.width_px + 2 * pad_px
        hfov = float(np.rad2deg(2 * np.arctan(0.5 * width / f)))
        return CameraSpec(width, self.height_px + 2 * pad_px, hfov, self.offset_flange_m, self.mass_kg)

    def intrinsics(self) -> PinholeCamera:
        """OpenCV intrinsics of the rendered image: f = 0.5 h / tan(fovy / 2).

        MuJoCo puts the principal point at the image centre in continuous coordinates
        (pixel centres at i + 0.5); OpenCV puts pixel centres at integers, hence the -0.5.
        """
        f = 0.5 * self.height_px / np.tan(np.deg2rad(self.vertical_fov_deg) / 2)
        return PinholeCamera(self.width_px, self.height_px, f, f, self.width_px / 2 - 0.5, self.height_px / 2 - 0.5)


def _add_camera_tool(bracket: mujoco.MjsBody, camera: CameraSpec) -> None:
    """Fill the bracket body (its frame is the flange frame) with the camera tool's parts."""
    p = TOOL_PREFIX
    ox, oy, oz = camera.offset_flange_m
    bracket.explicitinertial = True
    bracket.mass = camera.mass_kg
    bracket.ipos = [ox / 2, oy, oz / 2]
    bracket.inertia = [4e-4, 4e-4, 4e-4]
    visual = dict(contype=0, conaffinity=0, group=2)
    aluminium = [0.70, 0.71, 0.73, 1.0]
    body_black = [0.10, 0.10, 0.11, 1.0]
    # flange plate, then an arm along +x to the camera housing
    bracket.add_geom(name=p + "plate", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.032, 0.004, 0],
                     pos=[0, 0, 0.004], rgba=aluminium, **visual)
    bracket.add_geom(name=p + "arm", type=mujoco.mjtGeom.mjGEOM_BOX, size=[(ox + 0.02) / 2, 0.02, 0.004],
                     pos=[(ox - 0.01) / 2, oy, 0.012], rgba=aluminium, **visual)
    housing_center = [ox, oy, oz - 0.03]
    bracket.add_geom(name=p + "housing", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.03, 0.022],
                     pos=housing_center, rgba=body_black, **visual)
    bracket.add_geom(name=p + "lens", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.012, 0.006, 0],
                     pos=[ox, oy, oz - 0.006], rgba=body_black, **visual)
    collision = dict(group=3, rgba=[0.9, 0.2, 0.2, 0.3])
    bracket.add_geom(name=p + "collision_arm", type=mujoco.mjtGeom.mjGEOM_BOX, size=[(ox + 0.03) / 2, 0.025, 0.01],
                     pos=[(ox - 0.01) / 2, oy, 0.01], **collision)
    bracket.add_geom(name=p + "collision_housing", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.025, 0.035, 0.032],
                     pos=[ox, oy, oz - 0.024], **collision)
    # optical frame (OpenCV): z along the optical axis, y down in the image
    bracket.add_site(name=p + "optical", pos=[ox, oy, oz], size=[0.004, 0, 0], group=4)
    # MuJoCo's camera looks down its -z with +y up: half a turn about x from the optical frame
    bracket.add_camera(name=p + "camera", pos=[ox, oy, oz], quat=[0, 1, 0, 0], fovy=camera.vertical_fov_deg,
                       resolution=[camera.width_px, camera.height_px])


def attach_camera_tool(spec: mujoco.MjSpec, flange_site: str, camera: CameraSpec, where: str = "the model") -> None:
    """Attach the camera tool at the named flange site of ``spec``; its names start with ``camera_tool/``.

    The bracket becomes a child body of the flange's body at the site's pose, rather than an
    attached sub-spec: attaching wraps it in an MJCF <frame>, which Pinocchio's MJCF reader
    skips, and the kinematics must see the same tool as MuJoCo.
    """
    site = spec.site(flange_site)
    if site is None:
        raise NameNotFoundError("site", flange_site, [s.name for s in spec.sites], where=where)
    bracket = site.parent.add_body(name=TOOL_PREFIX + "bracket", pos=site.pos, quat=site.quat, gravcomp=1.0)
    _add_camera_tool(bracket, camera)


def add_free_camera(spec: mujoco.MjSpec, camera: CameraSpec) -> None:
    """A world-fixed camera with the same intrinsics; its pose is set at render time."""
    spec.worldbody.add_camera(name=FREE_CAMERA, pos=[0, 0, 2], quat=[1, 0, 0, 0], fovy=camera.vertical_fov_deg,
                              resolution=[camera.width_px, camera.height_px])
