"""cell: the digital twin of the weld cell (scene, robot, camera, scanner, motion, episodes).

The entry points, each a name of the package::

    from cell import EpisodeConfig, run_episode

    metrics = run_episode(EpisodeConfig.from_preset("ci"), run_dir)  # the whole chain

``run_scan(run_dir, scene_dir)`` (the robot executes a scan path), ``load_cell(scene_dir)`` (a
scene as MuJoCo model, robot and tools) and ``generate_scene(SceneRequest(...))`` (any part into
a scene); the photo session is ``cell.capture.capture(CaptureConfig(...), out)``. Below them:
``sim``, ``motion``, ``sensors``, ``capture``, ``scan``, ``episode``, ``viz``, ``sweep`` and
``authoring``, each exporting its public names. They are imported on first use.
"""

import lazy_loader

from cell.sim.gl import select_gl_backend

# MuJoCo reads MUJOCO_GL once, when it is first imported: choose before any module imports it.
select_gl_backend()

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "episode.config": ["EpisodeConfig", "STAGES"],
    "episode.run": ["run_episode"],
    "capture.config": ["CaptureConfig"],
    "scan.run": ["run_scan"],
    "sim.scene": ["Cell", "load_cell"],
    "authoring.scene_new": ["SceneRequest", "generate_scene"],
    "errors": ["CellError", "SceneError"],
})
