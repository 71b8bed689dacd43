"""Posed views: an image's pose in the marker frame with its intrinsics, and reading them back.

A reconstruction folder holds ``poses.json`` (T_world_cam, OpenCV camera to the marker frame)
and ``cameras.json``; this module turns them into :class:`RegisteredImage` values. The oracle
reader builds the same values from a simulated capture's ``gt/``, for error budgets only.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from weldmap.errors import InputFileError
from weldmap.io.camera import PinholeCamera, read_cameras_json


@dataclass(frozen=True)
class RegisteredImage:
    """One posed image: T_world_cam (4, 4) maps OpenCV camera coordinates to the marker frame."""

    name: str
    T_world_cam: np.ndarray
    camera: PinholeCamera

    @property
    def center_m(self) -> np.ndarray:
        return self.T_world_cam[:3, 3]

    def axis_angle_deg(self, other: RegisteredImage) -> float:
        """Angle between this view's optical axis and another's."""
        return float(np.degrees(np.arccos(np.clip(self.T_world_cam[:3, 2] @ other.T_world_cam[:3, 2], -1.0, 1.0))))

    def to_camera(self, points_world_m: np.ndarray) -> np.ndarray:
        """(N, 3) points in this camera's frame."""
        R, t = self.T_world_cam[:3, :3], self.T_world_cam[:3, 3]
        return (points_world_m - t) @ R

    def to_world(self, points_cam_m: np.ndarray) -> np.ndarray:
        """(N, 3) points of this camera's frame in the world (marker) frame: to_camera's inverse."""
        R, t = self.T_world_cam[:3, :3], self.T_world_cam[:3, 3]
        return points_cam_m @ R.T + t

    def project_px(self, points_world_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distorted pixel coordinates (N, 2) of world points and their depth z (N,) in metres."""
        cam = self.to_camera(points_world_m)
        z = cam[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = cam[:, :2] / z[:, None]
        return distort_normalized(self.camera, xy), z


def undistort_px(camera: PinholeCamera, points_px: np.ndarray) -> np.ndarray:
    """Normalized image coordinates (N, 2) (x/z, y/z) of distorted pixel coordinates (N, 2)."""
    if len(points_px) == 0:
        return np.zeros((0, 2))
    pts = np.ascontiguousarray(points_px, np.float64).reshape(-1, 1, 2)
    # iterate to convergence: OpenCV's default of 5 iterations leaves ~0.01 px at the corners
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-12)
    return cv2.undistortPoints(pts, camera.K, np.asarray(camera.distortion, np.float64), None, None, None,
                               criteria).reshape(-1, 2)


def distort_normalized(camera: PinholeCamera, xy: np.ndarray) -> np.ndarray:
    """Distorted pixel coordinates (N, 2) of normalized image coordinates (N, 2), OpenCV model."""
    k1, k2, p1, p2, k3 = (list(camera.distortion) + [0.0] * 5)[:5]
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.column_stack([camera.fx_px * xd + camera.cx_px, camera.fy_px * yd + camera.cy_px])


def _camera_for(cameras: dict[str, PinholeCamera], name: str, source: Path) -> PinholeCamera:
    camera = cameras.get(Path(name).stem) or cameras.get("camera")
    if camera is None:
        raise InputFileError(f"{source} has no camera for image {name} (nor a shared 'camera' entry)")
    return camera


def _read_poses(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise InputFileError(f"{path} does not exist: run `weldmap reconstruct` first")
    try:
        poses = json.loads(path.read_text())["poses"]
        return {name: np.asarray(entry["T_world_cam"], float) for name, entry in poses.items()}
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise InputFileError(f"{path} must hold {{'poses': {{image: {{'T_world_cam': 4x4}}}}}} ({err})") from err


def read_views(reconstruction_dir: Path) -> dict[str, RegisteredImage]:
    """The registered images of a reconstruction folder, in the marker frame, by image name."""
    folder = Path(reconstruction_dir)
    if not folder.is_dir():
        raise InputFileError(f"{folder} does not exist: run `weldmap reconstruct CAPTURE --out {folder.parent}` first")
    cameras = read_cameras_json(folder / "cameras.json")
    return {name: RegisteredImage(name, T, _camera_for(cameras, name, folder / "cameras.json"))
            for name, T in sorted(_read_poses(folder / "poses.json").items())}


def read_oracle_views(capture_dir: Path) -> dict[str, RegisteredImage]:
    """ORACLE: the simulation's true poses carried into the workpiece (marker) frame with the true
    intrinsics of ``cameras.json``; only for error budgets, never for an estimate."""
    capture = Path(capture_dir)
    gt = capture / "gt"
    if not (gt / "scene.json").is_file():
        raise InputFileError(f"{gt / 'scene.json'} does not exist: oracle poses need a simulated capture")
    T_world_workpiece = np.asarray(json.loads((gt / "scene.json").read_text())["T_world_workpiece"], float)
    T_workpiece_world = np.linalg.inv(T_world_workpiece)
    cameras = read_cameras_json(capture / "cameras.json")
    return {name: RegisteredImage(name, T_workpiece_world @ T, _camera_for(cameras, name, capture / "cameras.json"))
            for name, T in sorted(_read_poses(gt / "poses.json").items())}
