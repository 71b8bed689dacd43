"""Capture costs against the raw libraries on the same input.

Reports, for one 1920x1080 view of the default cell:
- rendering: raw ``mujoco.Renderer`` RGB time, the same renderer's three drawings for RGB, depth
  and segmentation, ours (RGB, then depth and segmentation from one drawing) and the whole
  per-image chain (render, lens warp, sensor noise, JPEG), each as a ratio to the raw RGB render;
- planning per view: IK with the reach check (ratio to one Pinocchio forward kinematics call)
  and the trajectory to the next view with its limit and clearance checks (ratio to the raw
  ruckig calculation).

Run: ``MUJOCO_GL=egl python benchmarks/capture_bench.py``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from cell.capture.viewpoints import Orbit
from cell.motion.reachability import ReachChecker
from cell.motion.trajectory import JointLimits, check_limits, plan_motion
# importing any cell module chooses the OpenGL backend before MuJoCo loads
from cell.sensors.camera_model import REALISTIC, apply_camera, encode, lens_warp, linear_light, required_padding_px
from cell.sim.camera_tool import CameraSpec
from cell.sim.render import CellRenderer
from cell.sim.scene import load_cell

SCENE = Path(__file__).resolve().parent.parent / "scenes" / "tube_butt_joint"


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main() -> None:
    nominal = CameraSpec()
    lens = REALISTIC.lens(nominal.intrinsics())
    pad = required_padding_px(lens)
    cell = load_cell(SCENE, nominal.padded(pad))
    data = cell.make_data()
    views = Orbit(radii_m=(0.4,), elevations_deg=(40.0, 60.0), views_per_ring=6).views(cell.T_world_workpiece(data))
    checker = ReachChecker(cell)
    rng = np.random.default_rng(0)
    q_home = data.qpos[cell.qpos_indices].copy()
    reaches = [checker.check(v.T_world_cam, q_home, rng, q_safe=q_home) for v in views]
    q_view = next(r.q for r in reaches if r.reachable)
    cell.set_joints(data, q_view)

    spec = cell.camera
    raw = mujoco.Renderer(cell.model, spec.height_px, spec.width_px)

    def raw_rgb() -> None:
        raw.update_scene(data, camera=cell.camera_name)
        raw.render()

    def raw_three() -> None:
        raw_rgb()
        raw.enable_depth_rendering()
        raw.update_scene(data, camera=cell.camera_name)
        raw.render()
        raw.disable_depth_rendering()
        raw.enable_segmentation_rendering()
        raw.update_scene(data, camera=cell.camera_name)
        raw.render()
        raw.disable_segmentation_rendering()

    raw_rgb()
    t_raw = median_time(raw_rgb, 10)
    t_raw_three = median_time(raw_three, 10)
    raw.close()
    warp = lens_warp(lens, pad)
    with CellRenderer(cell) as renderer, tempfile.TemporaryDirectory() as tmp:
        renderer.render(data)
        t_ours = median_time(lambda: renderer.render(data), 10)

        def whole_image() -> None:
            frame = renderer.render(data)
            rgb = apply_camera(REALISTIC, linear_light(frame.rgb), warp, rng)
            payload, _ = encode(REALISTIC, rgb)
            (Path(tmp) / "view.jpg").write_bytes(payload)

        t_chain = median_time(whole_image, 5)

    kin = checker.kin
    t_fk = median_time(lambda: kin.forward(q_home), 2000)
    t_reach = median_time(lambda: checker.check(views[0].T_world_cam, q_home, np.random.default_rng(1),
                                                q_safe=q_home), 5)
    limits = JointLimits.of(cell.robot, *cell.joint_limits())
    t_ruckig = median_time(lambda: plan_motion(q_home, q_view, limits, period_s=1e9), 50)

    def planned_leg() -> None:
        traj = plan_motion(q_home, q_view, limits)
        check_limits(traj, limits)
        for q in traj.q[::5]:
            checker.clearance(q)

    t_leg = median_time(planned_leg, 5)
    print(f"{'quantity':58s} {'time':>10s} {'ratio':>8s}")
    rows = [("raw mujoco.Renderer RGB, 1920x1080 + margin", t_raw, t_raw),
            ("mujoco.Renderer: RGB, depth, segmentation (3 drawings)", t_raw_three, t_raw),
            ("CellRenderer: RGB + depth + segmentation (2 drawings)", t_ours, t_raw),
            ("per image: render, lens, noise, JPEG", t_chain, t_raw),
            ("Pinocchio forward kinematics", t_fk, t_fk),
            ("reach check per view (IK seeds, clearance, path)", t_reach, t_fk),
            ("ruckig calculation, one move", t_ruckig, t_ruckig),
            ("planned move: ruckig samples, limit and clearance checks", t_leg, t_ruckig)]
    for name, t, base in rows:
        print(f"{name:58s} {t * 1e3:9.3f}ms {t / base:8.1f}")


if __name__ == "__main__":
    main()
