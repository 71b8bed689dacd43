"""Joint states logged along a simulated motion (``joint_states.csv``), as a robot controller logs them.

One row per sample: time, then every joint's position, then every joint's velocity, in the
robot description's joint order. Recordings replay the robot from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cell.errors import CellError

JOINT_LOG_PERIOD_S = 0.02
"""Sampling period of the log: 50 Hz is smooth to the eye and small on disk."""


@dataclass(frozen=True)
class JointStates:
    joints: tuple[str, ...]
    t_s: np.ndarray
    q_rad: np.ndarray
    """(n, n_joints)"""
    qd_rad_s: np.ndarray
    """(n, n_joints)"""


def write_joint_states(states: JointStates, path: Path) -> None:
    table = np.column_stack([states.t_s, states.q_rad, states.qd_rad_s])
    header = ",".join(["t_s"] + [f"{j}_rad" for j in states.joints] + [f"{j}_rad_s" for j in states.joints])
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.6f")


def read_joint_states(path: Path) -> JointStates:
    path = Path(path)
    if not path.is_file():
        raise CellError(f"{path}: no joint log (captures write joint_states.csv)")
    header = path.read_text().split("\n", 1)[0].split(",")
    n = (len(header) - 1) // 2
    if header[0] != "t_s" or len(header) != 2 * n + 1 or n == 0:
        raise CellError(f"{path}: expected the columns t_s, <joint>_rad..., <joint>_rad_s...; got {header}")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2).reshape(-1, 2 * n + 1)
    joints = tuple(name.removesuffix("_rad") for name in header[1:n + 1])
    return JointStates(joints, table[:, 0], table[:, 1:n + 1], table[:, n + 1:])
