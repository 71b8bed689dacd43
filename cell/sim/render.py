"""Headless rendering of the cell: RGB, metric depth and the weld mask, from a named camera or any pose."""

from __future__ import annotations

import os
from dataclasses import dataclass

import mujoco
import mujoco.gl_context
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
    """Renders a cell at its camera's resolution; one OpenGL context, reused for every frame.

    MuJoCo's own ``mujoco.Renderer`` draws the scene once per output: colour, depth, and the
    segmentation each. Depth and segmentation come from the same drawing (the renderer draws
    depth in segmentation colours for precision at far range), so here one drawing gives both:
    two drawings a frame instead of three, at the same pixels (tests/cell/sim/test_render.py).
    """

    def __init__(self, cell: Cell, max_geom: int = 10000):
        self.cell = cell
        self.intrinsics = cell.camera.intrinsics()
        model = cell.model
        w, h = self.intrinsics.width_px, self.intrinsics.height_px
        try:
            self._gl = mujoco.gl_context.GLContext(w, h)
            self._gl.make_current()
            self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        except Exception as err:  # backends fail with many error types; all mean the same to the user
            chosen = os.environ.get("MUJOCO_GL", "(unset)")
            raise RenderBackendError(
                f"could not create a headless OpenGL context with MUJOCO_GL={chosen} ({err}); tried "
                f"{' then '.join(BACKENDS.values())}: {INSTALL_HINT}") from err
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self._option, self._perturb, self._camera = mujoco.MjvOption(), mujoco.MjvPerturb(), mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rect = mujoco.MjrRect(0, 0, w, h)
        self._weld_ids = {int(i) for i in cell.weld_geom_ids()}
        self._free_cam = id_of(model, "camera", FREE_CAMERA)

    def close(self) -> None:
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._gl.free()
            self._context = None

    def __enter__(self) -> CellRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def render(self, data: mujoco.MjData, camera: str | None = None, T_world_cam: np.ndarray | None = None,
               shadows: bool = True, colour: bool = True, weld_mask: bool = True) -> Frame:
        """Render from the named camera (default: the tool camera) or from an OpenCV pose T_world_cam.

        shadows=False is for geometry checks, where a shadow edge would only bias a detector.
        colour=False skips the colour drawing (half the cost): what a view sees needs the depth
        alone; weld_mask=False skips decoding the mask.
        """
        if self._context is None:
            raise RuntimeError("the renderer was closed")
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
        self._gl.make_current()
        self._camera.fixedcamid = id_of(model, "camera", camera)
        scene, flags = self._scene, mujoco.mjtRndFlag
        mujoco.mjv_updateScene(model, data, self._option, self._perturb, self._camera, mujoco.mjtCatBit.mjCAT_ALL,
                               scene)
        h, w = self.intrinsics.height_px, self.intrinsics.width_px
        rgb = weld = None
        if colour:
            scene.flags[flags.mjRND_SHADOW] = shadows
            mujoco.mjr_render(self._rect, scene, self._context)
            rgb = np.empty((h, w, 3), np.uint8)
            mujoco.mjr_readPixels(rgb, None, self._rect, self._context)
            rgb = np.flipud(rgb).copy()  # OpenGL's rows run bottom up
        scene.flags[flags.mjRND_SEGMENT] = scene.flags[flags.mjRND_IDCOLOR] = True
        try:
            mujoco.mjr_render(self._rect, scene, self._context)
            ids = np.empty((h, w, 3), np.uint8)
            z = np.empty((h, w), np.float32)
            mujoco.mjr_readPixels(ids, z, self._rect, self._context)
        finally:
            scene.flags[flags.mjRND_SEGMENT] = scene.flags[flags.mjRND_IDCOLOR] = False
        depth = np.flipud(self._metric_depth(z))
        if weld_mask:
            weld = np.flipud(self._weld_of_segment_ids(ids))
        far = model.vis.map.zfar * model.stat.extent
        depth[depth >= far * 0.999] = np.inf
        return Frame(rgb=rgb, depth_m=np.ascontiguousarray(depth), weld_mask=None if weld is None else
                     np.ascontiguousarray(weld), T_world_cam=T_world_cam_of(model, data, camera),
                     intrinsics=self.intrinsics)

    def _metric_depth(self, z_buffer: np.ndarray) -> np.ndarray:
        """Distance along the optical axis (m) from MuJoCo's reversed-z depth buffer, computed as
        mujoco.Renderer does (its clip planes in float32, the inversion in float64)."""
        extent = self.cell.model.stat.extent
        near = np.float32(self.cell.model.vis.map.znear * extent)
        far = np.float32(self.cell.model.vis.map.zfar * extent)
        c = np.float32(-0.5) * (-(far + near) / (far - near)) - np.float32(0.5)
        d = np.float32(-0.5) * (-(np.float32(2) * far * near) / (far - near))
        return (d / (z_buffer.astype(np.float64) + c)).astype(np.float32)

    def _weld_of_segment_ids(self, ids_rgb: np.ndarray) -> np.ndarray:
        """Pixels whose nearest surface is a weld geom, from the segmentation colours (a drawn
        geom's segid + 1 packed into RGB; 0 the background)."""
        scene = self._scene
        is_weld = np.zeros(scene.ngeom + 1, bool)
        for geom in scene.geoms[:scene.ngeom]:
            if geom.segid != -1 and geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.objid in self._weld_ids:
                is_weld[geom.segid + 1] = True
        ids = ids_rgb.astype(np.int32)
        segid = ids[..., 0] + (ids[..., 1] << 8) + (ids[..., 2] << 16)
        return is_weld[np.minimum(segid, scene.ngeom)]
