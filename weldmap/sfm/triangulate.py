"""Triangulation from posed views in normalized image coordinates (undistorted x/z, y/z).

Cameras enter as T_cam_world (world to camera, 4x4). A point seen in several views is solved
linearly (DLT) and then refined by Gauss-Newton on the normalized reprojection error with a
Huber weight, so one bad observation pulls it less than a squared cost would.
"""

from __future__ import annotations

import numpy as np


def dlt(T_cam_world: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Linear triangulation of one point from V >= 2 views: T_cam_world (V, 4, 4), xy (V, 2)."""
    return dlt_many(T_cam_world[None], xy[None], np.ones((1, len(xy)), bool))[0]


def dlt_many(T_cam_world: np.ndarray, xy: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """Linear triangulation of N points at once: T_cam_world (N, V, 4, 4), xy (N, V, 2), seen
    (N, V) the observations that count (at least two per point); (N, 3)."""
    P = T_cam_world[:, :, :3, :] * seen[:, :, None, None]  # an unseen view's rows are zero: no constraint
    rows = np.concatenate([xy[:, :, :1] * P[:, :, 2] - P[:, :, 0], xy[:, :, 1:2] * P[:, :, 2] - P[:, :, 1]], axis=1)
    _, _, vt = np.linalg.svd(rows)
    X = vt[:, -1]
    return X[:, :3] / X[:, 3:]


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
    return triangulate_many(T_cam_world[None], xy[None], np.ones((1, len(xy)), bool), huber_scale, iterations)[0]


def triangulate_many(T_cam_world: np.ndarray, xy: np.ndarray, seen: np.ndarray, huber_scale: float | None = None,
                     iterations: int = 8) -> np.ndarray:
    """N points (N, 3) at once, as triangulate does each: T_cam_world (N, V, 4, 4), xy (N, V, 2),
    seen (N, V) the observations that count. A point stops where one of its cameras would see
    it from behind."""
    X = dlt_many(T_cam_world, xy, seen)
    R, t = T_cam_world[:, :, :3, :3], T_cam_world[:, :, :3, 3]
    active = np.ones(len(X), bool)
    for _ in range(iterations):
        cam = np.einsum("nvij,nj->nvi", R, X) + t
        z = cam[..., 2]
        active &= ~np.any(seen & (z <= 1e-9), axis=1)
        if not active.any():
            break
        z = np.where(seen, z, 1.0)
        ratio = cam[..., :2] / z[..., None]
        r = ratio - xy  # (N, V, 2)
        # d(x/z)/dX = (R[0] - x R[2]) / z, likewise for y: (N, V, 2, 3)
        J = (R[:, :, :2, :] - ratio[..., None] * R[:, :, 2:3, :]) / z[..., None, None]
        w = np.broadcast_to(seen[..., None], r.shape).astype(float)
        if huber_scale is not None:
            a = np.abs(r)
            w = w * np.where(a <= huber_scale, 1.0, huber_scale / np.maximum(a, 1e-30))
        H = np.einsum("nvki,nvk,nvkj->nij", J, w, J)
        g = np.einsum("nvki,nvk,nvk->ni", J, w, r)
        step = -np.einsum("nij,nj->ni", np.linalg.pinv(H), g)
        X = X + np.where(active[:, None], step, 0.0)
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
