"""cell: the digital twin of the weld cell (scene, robot, camera, scanner, motion, episodes)."""

from cell.sim.gl import select_gl_backend

# MuJoCo reads MUJOCO_GL once, when it is first imported: choose before any module imports it.
select_gl_backend()
