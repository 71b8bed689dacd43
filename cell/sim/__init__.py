"""The simulated cell: the scene's MJCF, the robot, the tools on its flange, the marker sheets,
rendering and visibility."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "scene": ["Cell", "load_cell"],
    "render": ["CellRenderer", "Frame"],
    "robot": ["RobotDescription"],
    "markers": ["MarkerSheet"],
    "camera_tool": ["CameraSpec"],
    "paths": ["DEFAULT_SCENE", "KNOWN_SCENES"],
    "gl": ["select_gl_backend"],
    "visibility": ["visible_points"],
})
