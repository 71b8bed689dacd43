"""Images of textured horizontal planes rendered by ray casting, for tests with known geometry."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.ndimage import gaussian_filter, map_coordinates

from weldmap.io.camera import PinholeCamera
from weldmap.io.views import RegisteredImage


@dataclass(frozen=True)
class Plane:
    """z = height_m where inside(x, y); brightness from a smooth random texture of cell_m cells."""

    height_m: float
    inside: Callable[[np.ndarray, np.ndarray], np.ndarray]
    seed: int
    mean: float = 128.0
    contrast: float = 60.0
    cell_m: float = 0.0005

    @cached_property
    def _texture(self) -> np.ndarray:
        noise = gaussian_filter(np.random.default_rng(self.seed).normal(size=(1200, 1200)), 1.5)
        return noise * (self.contrast / noise.std())

    def brightness(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        # the texture's cells cover 0.6 m around the origin, wrapping beyond
        return self.mean + map_coordinates(self._texture, [y / self.cell_m + 600, x / self.cell_m + 600], order=1,
                                           mode="grid-wrap")


def T_world_cam_looking_at(eye_m, target_m) -> np.ndarray:
    """T_world_cam of an OpenCV camera at eye_m looking at target_m, image rows downwards (world z up)."""
    eye, target = np.asarray(eye_m, float), np.asarray(target_m, float)
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = eye
    return T


def looking_at(camera: PinholeCamera, centre_m, target_m, name: str = "view.png") -> RegisteredImage:
    """A view from centre_m with its optical axis through target_m."""
    return RegisteredImage(name, T_world_cam_looking_at(centre_m, target_m), camera)


def render(view: RegisteredImage, planes: list[Plane], supersample: int = 3) -> np.ndarray:
    """Grey uint8 image (H, W): each sample takes the nearest plane it hits inside; 0 where none."""
    cam = view.camera
    offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
    v, u = np.mgrid[0:cam.height_px, 0:cam.width_px].astype(float)
    total = np.zeros(u.shape)
    R, c = view.T_world_cam[:3, :3], view.center_m
    for du in offsets:
        for dv in offsets:
            rays = np.stack([(u + du - cam.cx_px) / cam.fx_px, (v + dv - cam.cy_px) / cam.fy_px, np.ones_like(u)], -1)
            rays = rays @ R.T
            best_t, value = np.full(u.shape, np.inf), np.zeros(u.shape)
            for plane in planes:
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (plane.height_m - c[2]) / rays[..., 2]
                x, y = c[0] + t * rays[..., 0], c[1] + t * rays[..., 1]
                hit = (t > 0) & (t < best_t) & plane.inside(x, y)
                best_t = np.where(hit, t, best_t)
                value = np.where(hit, plane.brightness(x, y), value)
            total += value
    return np.clip(total / supersample**2, 0, 255).astype(np.uint8)
