"""The laser profiles' cost: MuJoCo's ray casting, the Embree scene, and Embree's bare cast of the
same rays, at the scanning poses of a scan path; and whether the two give the same profiles.

    python benchmarks/profile_bench.py RUN [--scene scenes/tube_butt_joint] [--every 3]

RUN holds a ``scan_path.json`` (a ci episode's). Each pose is cast with the arm parked, as
``cell validate-scan`` does. Prints seconds per profile for each path, the stage's path against
the bare cast (both rays of a profile: the laser's and the camera's), and how many rays differ.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


def bare_cast(scene, spec, T_world_scanner: np.ndarray) -> None:
    """One profile's rays cast bare through the Embree scene: the laser's, then the scanner
    camera's to where they hit (no noise, sight test or profile made of them)."""
    reach = spec.far_m / np.cos(np.arctan(0.5 * spec.line_length_m / spec.standoff_m))
    R, origin = T_world_scanner[:3, :3], T_world_scanner[:3, 3]
    rays = spec.ray_directions() @ R.T
    _, dist, _ = scene.cast(origin, rays, reach)
    hit = dist > 0
    if hit.any():
        camera = origin + R @ spec.camera_position()
        to = origin + dist[hit, None] * rays[hit] - camera
        span = np.linalg.norm(to, axis=1)
        scene.cast(camera, to / span[:, None], float(span.max()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--scene", type=Path, default=Path(__file__).resolve().parents[1] / "scenes" / "tube_butt_joint")
    parser.add_argument("--every", type=int, default=3, help="every n-th pose of the path")
    args = parser.parse_args()

    import cell  # noqa: F401  (the OpenGL backend, before MuJoCo)
    from cell.sensors.ray_scene import RayScene
    from cell.sensors.scanner import RAY_GROUPS, ScannerSpec, scan_profile
    from cell.sim.scene import load_cell
    from weldmap.scanplan import read_scan_path

    cell_ = load_cell(args.scene, scanner=ScannerSpec())
    data = cell_.make_parked_data()
    T_world_wp = cell_.T_world_workpiece(data)
    poses = [T_world_wp @ T for T in np.concatenate(read_scan_path(args.run / "scan_path.json"))[::args.every]]
    started = time.perf_counter()
    scene = RayScene(cell_.model, data, RAY_GROUPS)
    build_s = time.perf_counter() - started

    def timed(fn):
        started = time.perf_counter()
        out = [fn(T) for T in poses]
        return (time.perf_counter() - started) / len(poses), out

    spec = cell_.scanner
    mujoco_s, by_mujoco = timed(lambda T: scan_profile(cell_.model, data, T, spec))
    embree_s, by_embree = timed(lambda T: scan_profile(cell_.model, data, T, spec, scene=scene))
    bare_s, _ = timed(lambda T: bare_cast(scene, spec, T))
    differ = sum(int((a.valid != b.valid).sum()) for a, b in zip(by_mujoco, by_embree))
    worst = max((float(np.abs(a.points_world_m[a.valid & b.valid] - b.points_world_m[a.valid & b.valid]).max())
                 for a, b in zip(by_mujoco, by_embree) if (a.valid & b.valid).any()), default=0.0)
    print(f"{len(poses)} profiles of {spec.points_per_profile} rays ({args.scene.name}); Embree scene built in "
          f"{build_s:.2f} s")
    print(f"MuJoCo mj_multiRay      {mujoco_s * 1000:6.2f} ms a profile")
    print(f"Embree scene (the stage) {embree_s * 1000:6.2f} ms a profile: {mujoco_s / embree_s:.1f} times faster")
    print(f"Embree bare cast        {bare_s * 1000:6.2f} ms a profile: the stage's path {embree_s / bare_s:.2f} times it")
    print(f"rays that differ: {differ} of {sum(len(a.valid) for a in by_mujoco)}; points differ by up to "
          f"{worst * 1e6:.3f} um")


if __name__ == "__main__":
    main()
