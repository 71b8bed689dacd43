"""Pinhole camera intrinsics in the OpenCV convention, and the ``cameras.json`` file."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from weldmap.errors import InputFileError


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics of one camera, OpenCV convention: +z forward, +y down, pixel centres at integers.

    width_px, height_px: image size. fx_px, fy_px: focal lengths in pixels. cx_px, cy_px:
    principal point in pixels. distortion: OpenCV coefficients (k1, k2, p1, p2, k3), zero for
    an ideal pinhole.
    """

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    distortion: tuple[float, ...] = field(default=(0.0, 0.0, 0.0, 0.0, 0.0))

    @property
    def K(self) -> np.ndarray:
        """(3, 3) camera matrix."""
        return np.array([[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]])

    @property
    def horizontal_fov_rad(self) -> float:
        return float(2.0 * np.arctan(0.5 * self.width_px / self.fx_px))

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Pixel coordinates (N, 2) of points (N, 3) in the camera frame; no distortion applied."""
        z = points_cam[:, 2:3]
        return (points_cam[:, :2] / z) * np.array([self.fx_px, self.fy_px]) + np.array([self.cx_px, self.cy_px])

    def to_dict(self) -> dict:
        return {"model": "OPENCV", "width": self.width_px, "height": self.height_px,
                "fx": self.fx_px, "fy": self.fy_px, "cx": self.cx_px, "cy": self.cy_px,
                "distortion": list(self.distortion)}

    @classmethod
    def from_dict(cls, doc: dict, where: str = "camera") -> PinholeCamera:
        try:
            camera = cls(width_px=int(doc["width"]), height_px=int(doc["height"]), fx_px=float(doc["fx"]),
                       fy_px=float(doc["fy"]), cx_px=float(doc["cx"]), cy_px=float(doc["cy"]),
                       distortion=tuple(float(k) for k in doc.get("distortion", (0.0,) * 5)))
        except (KeyError, ValueError, TypeError) as err:
            raise InputFileError(f"{where} needs width, height, fx, fy, cx, cy ({err})") from err
        values = {"width": camera.width_px, "height": camera.height_px, "fx": camera.fx_px, "fy": camera.fy_px}
        bad = {k: v for k, v in values.items() if not (np.isfinite(v) and v > 0)}
        if bad or not np.isfinite([camera.cx_px, camera.cy_px, *camera.distortion]).all():
            raise InputFileError(f"{where}: " + (", ".join(f"{k} = {v}" for k, v in bad.items()) + " must be positive"
                                                 if bad else "cx, cy and the distortion must be finite numbers")
                                 + "; calibrate the camera again, or remove the file to have the intrinsics estimated")
        return camera


def write_cameras_json(cameras: dict[str, PinholeCamera], path: Path) -> None:
    path.write_text(json.dumps({name: cam.to_dict() for name, cam in cameras.items()}, indent=1) + "\n")


def read_cameras_json(path: Path) -> dict[str, PinholeCamera]:
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"camera file {path} does not exist")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise InputFileError(f"{path} is not valid JSON: {err}") from err
    return {name: PinholeCamera.from_dict(entry, where=f"{path}: camera {name!r}") for name, entry in doc.items()}
