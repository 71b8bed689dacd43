"""Look-ups by name in a compiled MuJoCo model that fail with the list of valid names."""

from __future__ import annotations

import mujoco

from cell.errors import NameNotFoundError

_KINDS = {
    "body": (mujoco.mjtObj.mjOBJ_BODY, "nbody"),
    "joint": (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
    "geom": (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"),
    "site": (mujoco.mjtObj.mjOBJ_SITE, "nsite"),
    "camera": (mujoco.mjtObj.mjOBJ_CAMERA, "ncam"),
    "actuator": (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu"),
    "key": (mujoco.mjtObj.mjOBJ_KEY, "nkey"),
}


def names_of(model: mujoco.MjModel, kind: str) -> list[str]:
    obj, count = _KINDS[kind]
    return [mujoco.mj_id2name(model, obj, i) or "" for i in range(getattr(model, count))]


def id_of(model: mujoco.MjModel, kind: str, name: str) -> int:
    """Index of the named element; raises NameNotFoundError listing the valid names."""
    obj, _ = _KINDS[kind]
    index = mujoco.mj_name2id(model, obj, name)
    if index < 0:
        raise NameNotFoundError(kind, name, names_of(model, kind))
    return index
