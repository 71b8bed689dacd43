"""Robot descriptions: a folder under robots/ with an MJCF file and a robot.json of names and limits."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cell.errors import SceneError

ROBOTS_DIR = Path(__file__).resolve().parents[2] / "robots"


@dataclass(frozen=True)
class RobotDescription:
    """What the twin needs to know about a robot beyond its MJCF.

    Names are as written in the robot's own MJCF (without the prefix a scene attaches it
    with). Limits are per joint, in the order of ``joints``: rad/s, rad/s^2, rad/s^3.
    """

    name: str
    folder: Path
    mjcf: Path
    base_body: str
    flange_site: str
    home_key: str
    joints: tuple[str, ...]
    actuators: tuple[str, ...]  # position servos, one per joint
    velocity_actuators: tuple[str, ...]  # velocity (damping) servos, one per joint; empty if none
    velocity_limit: np.ndarray
    acceleration_limit: np.ndarray
    jerk_limit: np.ndarray
    reach_m: float
    closed_form_ik: str | None = None
    """The arm's model in ur_analytic_ik (e.g. "ur5e") when its MJCF has that model's kinematics
    (base frame and flange as UR's base and tool0); None: numerical IK only."""

    @property
    def dof(self) -> int:
        return len(self.joints)

    @classmethod
    def load(cls, folder: Path) -> RobotDescription:
        folder = Path(folder)
        meta = folder / "robot.json"
        if not meta.is_file():
            known = sorted(p.name for p in ROBOTS_DIR.iterdir() if (p / "robot.json").is_file())
            raise SceneError(f"robot folder {folder} has no robot.json; robots available: {', '.join(known)}")
        try:
            doc = json.loads(meta.read_text())
            joints = tuple(doc["joints"])
            desc = cls(
                name=str(doc["name"]), folder=folder, mjcf=folder / doc["mjcf"],
                base_body=str(doc["base_body"]), flange_site=str(doc["flange_site"]),
                home_key=str(doc["home_key"]), joints=joints, actuators=tuple(doc["actuators"]),
                velocity_actuators=tuple(doc.get("velocity_actuators", ())),
                velocity_limit=np.asarray(doc["velocity_limit_rad_s"], float),
                acceleration_limit=np.asarray(doc["acceleration_limit_rad_s2"], float),
                jerk_limit=np.asarray(doc["jerk_limit_rad_s3"], float), reach_m=float(doc["reach_m"]),
                closed_form_ik=doc.get("closed_form_ik"))
        except (KeyError, ValueError, TypeError, json.JSONDecodeError) as err:
            raise SceneError(f"{meta} is incomplete or malformed: {err!r}") from err
        for field_name in ("velocity_limit", "acceleration_limit", "jerk_limit"):
            limits = getattr(desc, field_name)
            if limits.shape != (len(joints),) or np.any(limits <= 0):
                raise SceneError(f"{meta}: {field_name} needs {len(joints)} positive values, got {limits.tolist()}")
        if len(desc.actuators) != len(joints) or len(desc.velocity_actuators) not in (0, len(joints)):
            raise SceneError(f"{meta}: {len(desc.actuators)} position and {len(desc.velocity_actuators)} velocity "
                             f"actuators for {len(joints)} joints; give one of each per joint")
        if not desc.mjcf.is_file():
            raise SceneError(f"{meta} names MJCF file {desc.mjcf}, which does not exist")
        return desc

    @classmethod
    def by_name(cls, name: str) -> RobotDescription:
        return cls.load(ROBOTS_DIR / name)
