"""Choice of the headless OpenGL backend MuJoCo renders with."""

from __future__ import annotations

import ctypes.util
import os

# In order of preference: EGL renders through Mesa's llvmpipe (or a GPU) without a display;
# OSMesa is the pure-software fallback.
BACKENDS = {"egl": "EGL", "osmesa": "OSMesa"}
INSTALL_HINT = "install Debian's libegl1 (EGL) or libosmesa6 (OSMesa), or set MUJOCO_GL to a backend that works"


def select_gl_backend() -> str | None:
    """Set MUJOCO_GL to the first backend whose library is present, unless the user set it."""
    if os.environ.get("MUJOCO_GL"):
        return os.environ["MUJOCO_GL"]
    for backend, library in BACKENDS.items():
        if ctypes.util.find_library(library):
            os.environ["MUJOCO_GL"] = backend
            return backend
    return None
