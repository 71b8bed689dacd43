"""Rigid transforms as 4x4 matrices, named ``T_<to>_<from>``, and the camera-frame conventions."""

from __future__ import annotations

import numpy as np

# A MuJoCo camera looks down its -z with +y up; an OpenCV camera looks down +z with +y down.
# Both share the origin; this maps OpenCV camera coordinates to MuJoCo camera coordinates.
R_MJCAM_CVCAM = np.diag([1.0, -1.0, -1.0])


def make_T(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(4, 4) transform from a (3, 3) rotation and a (3,) translation."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def invert(T: np.ndarray) -> np.ndarray:
    R, t = T[:3, :3], T[:3, 3]
    return make_T(R.T, -R.T @ t)


def apply(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Transform points (N, 3)."""
    return points @ T[:3, :3].T + T[:3, 3]


def look_at(eye_m: np.ndarray, target_m: np.ndarray, up_hint: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """T_world_cam of an OpenCV camera at eye looking at target, image +y as close to -up_hint as possible."""
    z = np.asarray(target_m, float) - np.asarray(eye_m, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, up_hint)
    if np.linalg.norm(x) < 1e-9:  # looking along the hint: any horizontal x will do
        x = np.cross(z, np.array([0.0, 1.0, 0.0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_T(np.column_stack([x, y, z]), eye_m)


def mat_to_quat_wxyz(R: np.ndarray) -> np.ndarray:
    """MuJoCo's quaternion order (w, x, y, z) for a rotation matrix."""
    import mujoco

    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R).ravel())
    return quat


def rotation_angle_rad(R: np.ndarray) -> float:
    """Angle of a rotation matrix; atan2 keeps full precision near 0, where arccos of the trace loses it."""
    sin_part = 0.5 * np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    cos_part = 0.5 * (np.trace(R) - 1.0)
    return float(np.arctan2(sin_part, cos_part))
