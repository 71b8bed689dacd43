"""Triangulation from posed views in normalized image coordinates (undistorted x/z, y/z).

Cameras enter as T_cam_world (world to camera, 4x4). A point seen in several views is solved
linearly (DLT) and then refined by Gauss-Newton on the normalized reprojection error with a
Huber weight, so one bad observation pulls it less than a squared cost would.
"""

from __future__ import annotations

import numpy as np


def dlt(T_cam_world: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Linear triangulation of one point from V >= 2 views: T_cam_world (V, 4, 4), xy (V, 2)."""
    P = T_cam_world[:, :3, :]
    rows = np.concatenate([xy[:, :1] * P[:, 2] - P[:, 0], xy[:, 1:2] * P[:, 2] - P[:, 1]])
    _, _, vt = np.linalg.svd(rows)
    X = vt[-1]
    return X[:3] / X[3]


def reprojection_residuals(point_m: np.ndarray, T_cam_world: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(V, 2) normalized residuals of a world point against its observations; inf behind a camera."""
    cam = np.einsum("vij,j->vi", T_cam_world[:, :3, :3], point_m) + T_cam_world[:, :3, 3]
    z = cam[:, 2:3]
    return np.where(z > 1e-9, cam[:, :2] / np.where(z > 1e-9, z, 1.0) - xy, np.inf)


def triangulate(T_cam_world: np.ndarray, xy: np.ndarray, huber_scale: float | None = None,
                iterations: int = 8) -> np.ndarray:
    """Point (3,) seen in views T_cam_world (V, 4, 4) at normalized xy (V, 2).

    huber_scale: residual (normalized units, i.e. pixels / focal length) beyond which an
    observation's weight falls off as 1/r; None for plain least squares.
    """
    X = dlt(T_cam_world, xy)
    R, t = T_cam_world[:, :3, :3], T_cam_world[:, :3, 3]
    for _ in range(iterations):
        cam = np.einsum("vij,j->vi", R, X) + t
        z = cam[:, 2]
        if np.any(z <= 1e-9):
            break
        r = (cam[:, :2] / z[:, None] - xy).ravel()
        # d(x/z)/dX = (R[0] - x R[2]) / z, likewise for y
        J = np.concatenate([(R[:, 0] - (cam[:, 0] / z)[:, None] * R[:, 2]) / z[:, None],
                            (R[:, 1] - (cam[:, 1] / z)[:, None] * R[:, 2]) / z[:, None]], axis=1).reshape(-1, 3)
        w = np.ones_like(r)
        if huber_scale is not None:
            a = np.abs(r)
            w = np.where(a <= huber_scale, 1.0, huber_scale / np.maximum(a, 1e-30))
        H = J.T @ (J * w[:, None])
        step = np.linalg.lstsq(H, -(J.T @ (w * r)), rcond=None)[0]
        X = X + step
        if np.linalg.norm(step) < 1e-12:
            break
    return X


def closest_ray_points(center_a_m: np.ndarray, dirs_a: np.ndarray, center_b_m: np.ndarray, dirs_b: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two-view triangulation of many ray pairs at once (midpoint method).

    centers (3,), dirs (N, 3) (need not be unit). Returns the ray parameters (s_a, s_b) of the
    closest points (N,) each, and the midpoints (N, 3); parallel rays give NaN.
    """
    w0 = center_a_m - center_b_m
    a = np.einsum("ij,ij->i", dirs_a, dirs_a)
    b = np.einsum("ij,ij->i", dirs_a, dirs_b)
    c = np.einsum("ij,ij->i", dirs_b, dirs_b)
    d = dirs_a @ w0
    e = dirs_b @ w0
    den = a * c - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        den = np.where(den > 1e-12 * a * c, den, np.nan)
        s_a = (b * e - c * d) / den
        s_b = (a * e - b * d) / den
    mid = 0.5 * ((center_a_m + s_a[:, None] * dirs_a) + (center_b_m + s_b[:, None] * dirs_b))
    return s_a, s_b, mid
