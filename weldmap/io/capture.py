"""Reading a capture folder: images, and what is known about the cameras and their poses.

Simulated and real captures look the same here: ``images/`` is required, ``cameras.json``
and ``poses.json`` are optional (a phone's photos have neither). ``gt/`` is never read.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from weldmap.errors import InputFileError
from weldmap.io.camera import PinholeCamera, read_cameras_json

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")


@dataclass(frozen=True)
class Capture:
    """A capture folder's contents.

    images: image paths in capture order. cameras: intrinsics by camera name (empty when
    unknown); every image uses the single camera when there is one. poses_world_cam: the
    robot-reported T_world_cam (4, 4) per image name, OpenCV camera convention; empty when
    the photos have no poses.
    """

    folder: Path
    images: tuple[Path, ...]
    cameras: dict[str, PinholeCamera]
    poses_world_cam: dict[str, np.ndarray]

    def camera_of(self, image: Path) -> PinholeCamera | None:
        if len(self.cameras) == 1:
            return next(iter(self.cameras.values()))
        return self.cameras.get(Path(image).stem)


ORTHONORMAL_TOLERANCE = 1e-4
"""How far a pose's rotation may be from orthonormal (rounding in a file written to 6-9 digits)."""


def _check_pose(T: np.ndarray, where: str) -> None:
    if not np.isfinite(T).all():
        raise InputFileError(f"{where} is not finite (NaN or infinite entries); remove the pose or the image")
    R = T[:3, :3]
    error, determinant = float(np.abs(R.T @ R - np.eye(3)).max()), float(np.linalg.det(R))
    if error > ORTHONORMAL_TOLERANCE or determinant < 0 or not np.allclose(T[3], [0, 0, 0, 1]):
        raise InputFileError(f"{where} is not a rigid transform (its rotation is off orthonormal by {error:.2g}, "
                             f"determinant {determinant:.3f}; the last row must be 0 0 0 1): write T_world_cam "
                             "as a rotation and a translation in metres")


def read_capture(folder: Path) -> Capture:
    folder = Path(folder)
    image_dir = folder / "images"
    if not image_dir.is_dir():
        raise InputFileError(f"{folder} is not a capture folder: it has no images/ (a capture folder holds "
                             "images/ and optionally cameras.json and poses.json)")
    images = tuple(sorted(p for p in image_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES))
    if not images:
        raise InputFileError(f"{image_dir} holds no .jpg or .png images")
    cameras = read_cameras_json(folder / "cameras.json") if (folder / "cameras.json").is_file() else {}
    poses: dict[str, np.ndarray] = {}
    poses_file = folder / "poses.json"
    if poses_file.is_file():
        try:
            doc = json.loads(poses_file.read_text())
            poses = {name: np.asarray(entry["T_world_cam"], float).reshape(4, 4) for name, entry in doc["poses"].items()}
        except (KeyError, ValueError, TypeError, json.JSONDecodeError) as err:
            raise InputFileError(f"{poses_file} is malformed ({err}); it needs "
                                 '{"poses": {"<image>": {"T_world_cam": 4x4}}}') from err
        for name, T in poses.items():
            _check_pose(T, f"{poses_file}: the pose of {name}")
        names = {p.name for p in images}
        unknown = sorted(set(poses) - names)
        if unknown:
            raise InputFileError(f"{poses_file} has poses for images that are not in {image_dir}: {unknown[:5]}")
    return Capture(folder, images, cameras, poses)
