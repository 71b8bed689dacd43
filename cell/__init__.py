"""cell: the digital twin of the weld cell (scene, robot, camera, scanner, motion, episodes).

Entry points: ``cell.episode.run.run_episode(EpisodeConfig.from_preset("ci"), run_dir)`` (the
whole chain; ``cell.episode.config``), ``cell.capture.session.capture(CaptureConfig, out)``,
``cell.scan.run.run_scan(run_dir, scene_dir)`` (the robot executes a scan path),
``cell.sim.scene.load_cell(scene_dir)`` (a scene as MuJoCo model, robot and tools) and
``cell.authoring.scene_new.generate_scene(SceneRequest(...))`` (any part into a scene).
Below them: ``sim``, ``motion``, ``sensors``, ``capture``, ``scan``, ``episode``, ``viz``,
``sweep`` and ``authoring``.
"""

from cell.sim.gl import select_gl_backend

# MuJoCo reads MUJOCO_GL once, when it is first imported: choose before any module imports it.
select_gl_backend()
