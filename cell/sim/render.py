"""Headless rendering of the cell: RGB, metric depth and the weld mask, from a named camera or any pose."""

from __future__ import annotations

import os
from dataclasses import dataclass

import mujoco
import numpy as np

from cell.errors import NameNotFoundError, RenderBackendError
from cell.sim.camera_tool import FREE_CAMERA
from cell.sim.gl import BACKENDS, INSTALL_HINT
from cell.sim.names import id_of, names_of
from cell.sim.scene import Cell
from cell.transforms import R_MJCAM_CVCAM, make_T, mat_to_quat_wxyz
from weldmap.io.camera import PinholeCamera


@dataclass(frozen=True)
class Frame:
    """One rendered view.

    rgb: (H, W, 3) uint8. depth_m: (H, W) float32, distance along the optical axis in metres,
    inf where nothing was hit. weld_mask: (H, W) bool, pixels whose nearest surface is weld
    metal. T_world_cam: OpenCV camera to world. intrinsics: OpenCV pinhole model. rgb and
    weld_mask are None where the render skipped their passes.
    """

    rgb: np.ndarray | None
    depth_m: np.ndarray
    weld_mask: np.ndarray | None
    T_world_cam: np.ndarray
    intrinsics: PinholeCamera


def T_world_cam_of(model: mujoco.MjModel, data: mujoco.MjData, camera: str) -> np.ndarray:
    """OpenCV camera-to-world pose of a MuJoCo camera (which looks down its own -z)."""
    cam = data.camera(id_of(model, "camera", camera))
    return make_T(cam.xmat.reshape(3, 3) @ R_MJCAM_CVCAM, cam.xpos)


class CellRenderer:
    """Renders a cell at its camera's resolution; one OpenGL context, reused for every frame."""

    def __init__(self, cell: Cell):
        self.cell = cell
        self.intrinsics = cell.camera.intrinsics()
        try:
            self._renderer = mujoco.Renderer(cell.model, self.intrinsics.height_px, self.intrinsics.width_px)
        except Exception as err:  # backends fail with many error types; all mean the same to the user
            chosen = os.environ.get("MUJOCO_GL", "(unset)")
            raise RenderBackendError(
                f"could not create a headless OpenGL context with MUJOCO_GL={chosen} ({err}); tried "
                f"{' then '.join(BACKENDS.values())}: {INSTALL_HINT}") from err
        self._weld_ids = cell.weld_geom_ids()
        self._free_cam = id_of(cell.model, "camera", FREE_CAMERA)

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> CellRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def render(self, data: mujoco.MjData, camera: str | None = None, T_world_cam: np.ndarray | None = None,
               shadows: bool = True, colour: bool = True, weld_mask: bool = True) -> Frame:
        """Render from the named camera (default: the tool camera) or from an OpenCV pose T_world_cam.

        shadows=False is for geometry checks, where a shadow edge would only bias a detector.
        colour=False and weld_mask=False skip those passes (a third of the cost each): what a
        view sees needs the depth alone.
        """
        model = self.cell.model
        if T_world_cam is not None:
            # the free camera hangs in the world body, so its model pose is its world pose
            model.cam_pos[self._free_cam] = T_world_cam[:3, 3]
            model.cam_quat[self._free_cam] = mat_to_quat_wxyz(T_world_cam[:3, :3] @ R_MJCAM_CVCAM.T)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            camera = FREE_CAMERA
        camera = camera or self.cell.camera_name
        if camera not in names_of(model, "camera"):
            raise NameNotFoundError("camera", camera, names_of(model, "camera"))
        r = self._renderer
        rgb = weld = None
        if colour:
            r.update_scene(data, camera=camera)
            r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
            rgb = r.render().copy()
        r.enable_depth_rendering()
        r.update_scene(data, camera=camera)
        depth = r.render().astype(np.float32)
        r.disable_depth_rendering()
        if weld_mask:
            r.enable_segmentation_rendering()
            r.update_scene(data, camera=camera)
            seg = r.render()
            r.disable_segmentation_rendering()
            weld = (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & np.isin(seg[..., 0], self._weld_ids)
        far = model.vis.map.zfar * model.stat.extent
        depth[depth >= far * 0.999] = np.inf
        return Frame(rgb=rgb, depth_m=depth, weld_mask=weld, T_world_cam=T_world_cam_of(model, data, camera),
                     intrinsics=self.intrinsics)
