"""A first look at a cell: the arm moves the tool camera to a few views and each is written as PNGs."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import mujoco
import numpy as np

from cell.motion.ik import IKOptions, solve_ik_all
from cell.motion.kinematics import ArmKinematics
from cell.sim.render import CellRenderer, Frame
from cell.sim.scene import Cell
from cell.transforms import look_at
from weldmap.io.camera import write_cameras_json

# (name, azimuth deg, elevation deg) around the part centre, azimuth from the workpiece +x axis
PREVIEW_VIEWS = (("top", -90.0, 75.0), ("front", -90.0, 35.0), ("side", 0.0, 35.0), ("back", 135.0, 40.0))


@dataclass(frozen=True)
class PreviewView:
    name: str
    T_world_cam: np.ndarray
    q: np.ndarray | None  # None where the arm cannot reach the view


def robot_pixel_share(cell: Cell, data, renderer: mujoco.Renderer) -> float:
    """Share of the tool camera's image covered by the robot or its tool (self-occlusion)."""
    renderer.enable_segmentation_rendering()
    renderer.update_scene(data, camera=cell.camera_name)
    seg = renderer.render()
    renderer.disable_segmentation_rendering()
    geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
    bodies = cell.model.geom_bodyid[seg[..., 0][geom]]
    names = [cell.model.body(b).name for b in np.unique(bodies)]
    own = [b for b, n in zip(np.unique(bodies), names) if n.startswith((cell.robot_prefix, "camera_tool/"))]
    return float(np.isin(bodies, own).sum() / seg[..., 0].size)


def plan_preview(cell: Cell, distance_m: float = 0.42, seed: int = 0) -> list[PreviewView]:
    """Camera poses looking at the part centre and the joint angles that put the tool camera there.

    Of the IK solutions for a view, the one in which the arm hides least of the image wins
    (checked on a small segmentation render).
    """
    data = cell.make_data()
    probe = mujoco.Renderer(cell.model, 90, 160)
    kin = ArmKinematics.from_cell(cell)
    lower, upper = cell.joint_limits()
    T_world_wp = cell.T_world_workpiece(data)
    target = T_world_wp[:3, 3] + T_world_wp[:3, 2] * 0.03  # about mid-height of the tube
    rng = np.random.default_rng(seed)
    q_ref = data.qpos[cell.qpos_indices].copy()
    views = []
    for name, az_deg, el_deg in PREVIEW_VIEWS:
        az, el = np.deg2rad(az_deg), np.deg2rad(el_deg)
        direction_wp = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
        eye = target + distance_m * (T_world_wp[:3, :3] @ direction_wp)
        T_world_cam = look_at(eye, target)
        candidates = solve_ik_all(kin, T_world_cam, q_ref, lower, upper, rng, IKOptions(free_roll=True))

        def occlusion(r) -> float:
            cell.set_joints(data, r.q)
            return robot_pixel_share(cell, data, probe)

        result = min(candidates, key=occlusion) if candidates[0].success else candidates[0]
        if result.success:
            q_ref = result.q
            T_world_cam = kin.forward(result.q)  # the roll the solver chose
        views.append(PreviewView(name, T_world_cam, result.q if result.success else None))
    probe.close()
    return views


def colour_depth(depth_m: np.ndarray) -> np.ndarray:
    """Depth as a turbo-coloured RGB image, near red to far blue over the finite range; black where empty."""
    finite = np.isfinite(depth_m)
    out = np.zeros((*depth_m.shape, 3), np.uint8)
    if not finite.any():
        return out
    lo, hi = np.percentile(depth_m[finite], [1, 99])
    scaled = np.clip((depth_m - lo) / max(hi - lo, 1e-9), 0, 1)
    bgr = cv2.applyColorMap(((1 - scaled) * 255).astype(np.uint8), cv2.COLORMAP_TURBO)
    out[finite] = bgr[..., ::-1][finite]
    return out


def overlay_mask(rgb: np.ndarray, mask: np.ndarray, colour=(255, 40, 40), alpha: float = 0.55) -> np.ndarray:
    out = rgb.astype(float)
    out[mask] = (1 - alpha) * out[mask] + alpha * np.asarray(colour, float)
    return out.astype(np.uint8)


def write_frame_pngs(frame: Frame, out_dir: Path, name: str) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    images = {"rgb": frame.rgb, "depth": colour_depth(frame.depth_m),
              "mask": (frame.weld_mask * 255).astype(np.uint8), "overlay": overlay_mask(frame.rgb, frame.weld_mask)}
    paths = []
    for kind, image in images.items():
        path = out_dir / f"{name}_{kind}.png"
        bgr = image[..., ::-1] if image.ndim == 3 else image
        if not cv2.imwrite(str(path), bgr):
            raise OSError(f"could not write {path}")
        paths.append(path)
    return paths


def render_preview(cell: Cell, out_dir: Path) -> tuple[list[PreviewView], list[Path]]:
    """Render every reachable preview view through the tool camera; also writes cameras.json."""
    views = plan_preview(cell)
    data = cell.make_data()
    written = []
    with CellRenderer(cell) as renderer:
        for view in views:
            if view.q is None:
                continue
            cell.set_joints(data, view.q)
            written += write_frame_pngs(renderer.render(data), out_dir, view.name)
    write_cameras_json({"camera": cell.camera.intrinsics()}, out_dir / "cameras.json")
    return views, written
