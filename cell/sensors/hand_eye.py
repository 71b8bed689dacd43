"""The hand-eye calibration error of a real cell: the robot believes the camera sits slightly
elsewhere on the flange than it does. One fixed error per capture, since a calibration is
done once and then used for every photo."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from cell.motion.kinematics import ArmKinematics
from cell.transforms import invert, make_T


@dataclass(frozen=True)
class HandEyeError:
    """T_true_believed: the believed camera frame expressed in the true camera frame."""

    T_true_believed: np.ndarray

    @classmethod
    def sample(cls, rng: np.random.Generator, translation_std_m: float, rotation_std_rad: float) -> HandEyeError:
        rotvec = rng.normal(0.0, rotation_std_rad, 3)
        translation = rng.normal(0.0, translation_std_m, 3)
        return cls(make_T(Rotation.from_rotvec(rotvec).as_matrix(), translation))

    def T_flange_cam(self, kin: ArmKinematics, q: np.ndarray) -> np.ndarray:
        """The flange-to-camera transform the robot believes in."""
        T_flange_cam_true = invert(kin.forward(q, "flange")) @ kin.forward(q, "camera")
        return T_flange_cam_true @ self.T_true_believed

    def describe(self) -> dict:
        angle = float(np.linalg.norm(Rotation.from_matrix(self.T_true_believed[:3, :3]).as_rotvec()))
        return {"translation_mm": float(np.linalg.norm(self.T_true_believed[:3, 3]) * 1000),
                "rotation_deg": float(np.rad2deg(angle))}
