"""Measure which robot mounting covers the seam: the share of the visible seam seen by reachable views.

For each candidate mount of the arm, an orbit of camera views around the part is checked
for reach (IK, joint limits, clearance) and each reachable view is rendered to find which
seam points it sees. Run ``python -m cell.authoring.layout_study scenes/tube_butt_joint``.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from cell.capture.viewpoints import Orbit
from cell.motion.reachability import ReachChecker
from cell.sim.camera_tool import CameraSpec
from cell.sim.render import CellRenderer
from cell.sim.scene import load_cell
from cell.sim.visibility import visible_points
from cell.transforms import apply
from weldmap.io.ground_truth import read_seam_csv


@dataclass(frozen=True)
class Mount:
    """Where the robot_mount frame of the scene goes: position (m) and quaternion (wxyz) in the world."""

    name: str
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]


MOUNTS = (
    Mount("overhead, inverted 0.83 m above the table", (0.0, 0.0, 1.58), (0.0, 1.0, 0.0, 0.0)),
    Mount("on the table beside the part (0.45 m)", (0.0, -0.45, 0.75), (1.0, 0.0, 0.0, 0.0)),
    Mount("pedestal beside the table, 0.2 m above it", (0.0, -0.55, 0.95), (1.0, 0.0, 0.0, 0.0)),
)


@dataclass(frozen=True)
class LayoutResult:
    mount: str
    n_views: int
    n_reachable: int
    seam_seen_by_any_view: float  # share of the not-hidden seam that some candidate view sees
    seam_covered_1: float  # share seen by at least one reachable view
    seam_covered_2: float  # ... by at least two (needed to triangulate)
    views_per_point_all: float  # median number of candidate views that see a seam point
    views_per_point_reachable: float  # ... of reachable views
    reasons: dict[str, int]


def study(scene_dir: Path, mount: Mount, orbit: Orbit, seed: int = 0) -> LayoutResult:
    def move_mount(spec: mujoco.MjSpec) -> None:
        frame = spec.frame("robot_mount")
        frame.pos, frame.quat = list(mount.pos), list(mount.quat)

    # a quarter of the resolution is enough to tell which seam points a view sees
    cell = load_cell(scene_dir, CameraSpec(width_px=480, height_px=270), edit=move_mount)
    checker = ReachChecker(cell)
    data = cell.make_parked_data()
    truth = read_seam_csv(scene_dir / "seam.csv")
    seam_world = apply(cell.T_world_workpiece(data), truth.points_m[~truth.hidden])
    views = orbit.views(cell.T_world_workpiece(data))
    rng = np.random.default_rng(seed)
    seen_any = np.zeros(len(seam_world), bool)
    seen_count = np.zeros(len(seam_world), int)
    seen_count_all = np.zeros(len(seam_world), int)
    reasons: dict[str, int] = {}
    n_reachable = 0
    q_ref = cell.make_data().qpos[cell.qpos_indices].copy()
    with CellRenderer(cell) as renderer:
        for view in views:
            # visibility without the arm in the way: the arm is parked for the free camera
            frame = renderer.render(data, T_world_cam=view.T_world_cam, colour=False, weld_mask=False)
            seen, _ = visible_points(frame, seam_world)
            seen_any |= seen
            seen_count_all += seen
            reach = checker.check(view.T_world_cam, q_ref, rng)
            if reach.reachable:
                n_reachable += 1
                q_ref = reach.q
                seen_count += seen
            else:
                kind = reach.reason.split(":")[0].split(" (")[0]
                reasons[kind] = reasons.get(kind, 0) + 1
    visible = max(len(seam_world), 1)
    return LayoutResult(mount.name, len(views), n_reachable, seen_any.sum() / visible,
                        (seen_count >= 1).sum() / visible, (seen_count >= 2).sum() / visible,
                        float(np.median(seen_count_all)), float(np.median(seen_count)), reasons)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", type=Path)
    args = parser.parse_args()
    orbit = Orbit(radii_m=(0.35, 0.45), elevations_deg=(15.0, 30.0, 45.0, 60.0, 75.0), views_per_ring=24)
    print("| mount | views | reachable | seam seen by any view | covered by >= 1 reachable | >= 2 | "
          "median views per seam point, all / reachable | rejections |")
    print("|---|---|---|---|---|---|---|---|")
    for mount in MOUNTS:
        r = study(args.scene, mount, orbit)
        print(f"| {r.mount} | {r.n_views} | {r.n_reachable} | {r.seam_seen_by_any_view:.1%} | "
              f"{r.seam_covered_1:.1%} | {r.seam_covered_2:.1%} | {r.views_per_point_all:.0f} / "
              f"{r.views_per_point_reachable:.0f} | {r.reasons} |", flush=True)


if __name__ == "__main__":
    main()
