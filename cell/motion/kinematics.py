"""Arm kinematics with Pinocchio, built from the same MJCF and camera tool as the MuJoCo cell,
and the arm's closed-form inverse kinematics where robot.json names one."""

from __future__ import annotations

import functools
import importlib
import os
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

import mujoco
import numpy as np
import pinocchio as pin

from cell.errors import NameNotFoundError, SceneError
from cell.sim.camera_tool import OPTICAL_SITE
from cell.sim.names import id_of
from cell.sim.scanner_tool import SCANNER_SITE
from cell.sim.scene import Cell, attach_tools
from cell.transforms import make_T


def _arm_with_tool_mjcf(cell: Cell) -> str:
    """MJCF text of the robot alone with the cell's tools attached, in the robot's base frame."""
    spec = mujoco.MjSpec.from_file(str(cell.robot.mjcf))
    attach_tools(spec, cell.robot.flange_site, cell.camera, cell.scanner, where=str(cell.robot.mjcf))
    spec.compile()
    return spec.to_xml()


@dataclass
class ArmKinematics:
    """Forward kinematics and frame Jacobians of the arm in the world frame of the cell.

    Pinocchio works in the robot's base frame; T_world_base (from the compiled cell, where
    the base is welded to the world) carries results into the world frame.
    """

    model: pin.Model
    data: pin.Data
    T_world_base: np.ndarray
    q_indices: np.ndarray  # position of each of the robot's joints (robot.json order) in Pinocchio's q
    frame_ids: dict[str, int]
    closed_form: ModuleType | None = None
    """ur_analytic_ik's model of this arm (checked against the MJCF's kinematics), or None."""
    T_flange_frame: dict[str, np.ndarray] = field(default_factory=dict)
    """Every frame's fixed pose on the flange (the tools are rigid)."""

    @functools.cached_property
    def T_frame_flange(self) -> dict[str, np.ndarray]:
        """The inverses of T_flange_frame: the closed form takes the flange's pose, thousands of
        times a scan (computed once)."""
        return {key: np.linalg.inv(T) for key, T in self.T_flange_frame.items()}

    @functools.cached_property
    def T_base_world(self) -> np.ndarray:
        """The world in the robot's base frame (the base is welded: computed once)."""
        return np.linalg.inv(self.T_world_base)

    @classmethod
    def from_cell(cls, cell: Cell) -> ArmKinematics:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / f"{cell.robot.name}_with_camera_tool.xml"
            path.write_text(_arm_with_tool_mjcf(cell))
            model = pin.buildModelFromMJCF(str(path))
        data = model.createData()
        q_indices = np.array([model.joints[model.getJointId(j)].idx_q for j in cell.robot.joints])
        frames = {"flange": cell.robot.flange_site, "camera": OPTICAL_SITE}
        if cell.scanner is not None:
            frames["scanner"] = SCANNER_SITE
        frame_ids = {}
        for key, name in frames.items():
            if not model.existFrame(name):
                raise NameNotFoundError("frame", name, [f.name for f in model.frames], where="the Pinocchio model")
            frame_ids[key] = model.getFrameId(name)
        mj_data = mujoco.MjData(cell.model)
        mujoco.mj_kinematics(cell.model, mj_data)
        base = mj_data.body(id_of(cell.model, "body", cell.base_body))
        T_world_base = make_T(base.xmat.reshape(3, 3).copy(), base.xpos.copy())
        kin = cls(model=model, data=data, T_world_base=T_world_base, q_indices=q_indices, frame_ids=frame_ids)
        q_zero = np.zeros(len(q_indices))
        T_world_flange = kin.forward(q_zero, "flange")
        kin.T_flange_frame = {key: np.linalg.inv(T_world_flange) @ kin.forward(q_zero, key) for key in frame_ids}
        if cell.robot.closed_form_ik is not None:
            kin.closed_form = _checked_closed_form(kin, cell.robot.closed_form_ik, cell.robot.folder / "robot.json")
        return kin

    def closed_form_inverse(self, T_base_flange: np.ndarray) -> list[np.ndarray]:
        """Every branch (rad, each joint within half a turn of zero) that puts the flange at
        T_base_flange, from the closed form (which must exist). The library prints a line for
        every candidate its own check drops, thousands in an episode: standard output is
        silenced for the call. The rotation is made orthonormal first: the library's check drops
        every branch of a rotation 1e-7 from orthonormal (a pose read back from a scan path's
        seven decimals), and the IK was left with a descent from the reference configuration."""
        U, _, Vt = np.linalg.svd(T_base_flange[:3, :3])
        T_base_flange = T_base_flange.copy()
        T_base_flange[:3, :3] = U @ Vt
        sys.stdout.flush()
        saved = os.dup(1)
        try:
            os.dup2(_devnull(), 1)
            return self.closed_form.inverse_kinematics(np.ascontiguousarray(T_base_flange))
        finally:
            os.dup2(saved, 1)
            os.close(saved)

    def _pin_q(self, q: np.ndarray) -> np.ndarray:
        q_pin = pin.neutral(self.model)
        q_pin[self.q_indices] = q
        return q_pin

    def forward(self, q: np.ndarray, frame: str = "camera") -> np.ndarray:
        """T_world_<frame> at joint angles q (rad, robot.json order); frame is 'camera' or 'flange'.

        'camera' is the OpenCV optical frame of the tool camera.
        """
        pin.framesForwardKinematics(self.model, self.data, self._pin_q(q))
        return self.T_world_base @ self.data.oMf[self.frame_ids[frame]].homogeneous

    def jacobian_local(self, q: np.ndarray, frame: str = "camera") -> np.ndarray:
        """(6, dof) Jacobian of the frame's twist in its own frame (linear first), columns in robot.json order."""
        q_pin = self._pin_q(q)
        pin.computeJointJacobians(self.model, self.data, q_pin)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.getFrameJacobian(self.model, self.data, self.frame_ids[frame], pin.ReferenceFrame.LOCAL)
        return J[:, self.q_indices]


CLOSED_FORM_TOLERANCE_M = 1e-7


@functools.cache
def _devnull() -> int:
    return os.open(os.devnull, os.O_WRONLY)


def _checked_closed_form(kin: ArmKinematics, name: str, where: Path) -> ModuleType:
    """ur_analytic_ik's model `name`, once its flange pose agrees with the MJCF's on random
    configurations: a closed form for other link lengths or frames would send the arm elsewhere."""
    ur_analytic_ik = importlib.import_module("ur_analytic_ik")
    model = getattr(ur_analytic_ik, name, None)
    if model is None:
        known = sorted(m for m in dir(ur_analytic_ik) if m.startswith("ur"))
        raise SceneError(f"{where}: closed_form_ik {name!r} is not a model of ur_analytic_ik ({', '.join(known)}); "
                         "name one of those, or drop the key to solve IK numerically")
    rng = np.random.default_rng(0)
    T_base_world = kin.T_base_world
    for q in rng.uniform(-np.pi, np.pi, (20, len(kin.q_indices))):
        off = T_base_world @ kin.forward(q, "flange") - np.asarray(model.forward_kinematics(*q))
        if np.abs(off).max() > CLOSED_FORM_TOLERANCE_M:
            raise SceneError(f"{where}: closed_form_ik {name!r} disagrees with the MJCF's kinematics by "
                             f"{np.abs(off).max():.2e} at q = {np.round(q, 3).tolist()} rad: its base and flange must "
                             "be UR's base and tool0 frames; fix the MJCF, name the right model, or drop the key")
    return model
