"""Checks a generated scene must pass: it compiles and steps without warnings, the robot at home
clears the part, the seam lies on the bead, the rendered tags sit where markers.json says,
the visible seam lies inside the rendered weld mask, and reachable views cover the seam.

Each check returns a value and a verdict for the scene's README; a part that collides with
the robot at home raises, since no episode could start in such a cell.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import mujoco
import numpy as np
import open3d as o3d

from cell.authoring.layout_study import MOUNTS, study
from cell.capture.viewpoints import Orbit, _view_at
from cell.errors import SceneError
from cell.motion.reachability import ReachChecker
from cell.sim.camera_tool import CameraSpec
from cell.sim.render import CellRenderer
from cell.sim.scene import Cell, load_cell
from cell.sim.visibility import visible_points
from cell.transforms import apply, invert
from weldmap.io.ground_truth import read_seam_csv
from weldmap.io.markers import MarkerLayout
from weldmap.sfm.tags import detector_for

SEAM_ON_BEAD_TOL_M = 0.0002  # the crown line must lie on the bead's surface to this
TAG_CORNER_TOL_PX = 2.0  # rendered tag corners against markers.json's, projected
MASK_SHARE_MIN = 0.95  # of the seam points a view sees, this share must fall on weld pixels
HOME_MARGIN_M = 0.01  # the clearance ReachChecker keeps for every view
KEY_CLEARANCE_CAP_M = 0.05  # keyframe clearances are measured up to this; beyond, they are all clear
STEPS = 50  # simulation steps at home: enough for MuJoCo to warn about a bad contact or inertia
CHECK_CAMERA = CameraSpec(width_px=960, height_px=540)


def _check(value: str, passed: bool) -> dict:
    return {"value": value, "passed": bool(passed)}


def compiles_without_warnings(cell: Cell) -> dict:
    data = cell.make_data()
    for _ in range(STEPS):
        mujoco.mj_step(cell.model, data)
    warnings = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number}
    return _check(", ".join(f"{k}: {v}" for k, v in warnings.items()) or f"none in {STEPS} steps", not warnings)


def key_clearances(cell: Cell, keys: tuple[str, ...]) -> dict[str, tuple[float, str]]:
    """Clearance (m, measured up to KEY_CLEARANCE_CAP_M) of the arm and tools from the rest of the
    cell at each named keyframe, with the closest pair of geoms."""
    checker = ReachChecker(cell, margin_m=KEY_CLEARANCE_CAP_M)
    return {key: checker.clearance(cell.make_data(key).qpos[cell.qpos_indices].copy()) for key in keys}


def home_clearance(cell: Cell) -> dict:
    """The arm at home against the cell: raises SceneError where they touch, fails the check
    where they are closer than HOME_MARGIN_M (the README then says so)."""
    clearance, pair = key_clearances(cell, (cell.home_key(),))[cell.home_key()]
    if clearance <= 0:
        raise SceneError(f"the part collides with the robot at its home pose ({pair}): it is too tall or too wide "
                         "for this cell; check --units, or lay it down (--placement stable)")
    # closer than the views' own margin, the first move from home may touch the part
    return _check(f"{clearance * 1000:.0f} mm ({pair})" if np.isfinite(clearance)
                  else f"> {KEY_CLEARANCE_CAP_M * 1000:.0f} mm",
                  clearance >= HOME_MARGIN_M)


def _weld_surface_workpiece(cell: Cell, data: mujoco.MjData) -> o3d.t.geometry.RaycastingScene:
    model = cell.model
    T_wp_world = invert(cell.T_world_workpiece(data))
    scene = o3d.t.geometry.RaycastingScene()
    for g in cell.weld_geom_ids():
        mesh = model.geom_dataid[g]
        v0, nv = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        f0, nf = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        world = model.mesh_vert[v0:v0 + nv] @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
        scene.add_triangles(o3d.core.Tensor(apply(T_wp_world, world).astype(np.float32)),
                            o3d.core.Tensor(model.mesh_face[f0:f0 + nf].astype(np.uint32)))
    return scene


def seam_on_bead(cell: Cell, scene_dir: Path) -> dict:
    truth = read_seam_csv(scene_dir / "seam.csv")
    data = cell.make_data()
    dist = _weld_surface_workpiece(cell, data).compute_distance(
        o3d.core.Tensor(truth.points_m.astype(np.float32))).numpy()
    worst = float(dist.max())
    return _check(f"max {worst * 1000:.3f} mm, median {float(np.median(dist)) * 1000:.3f} mm",
                  worst <= SEAM_ON_BEAD_TOL_M)


def tags_where_listed(cell: Cell, scene_dir: Path, renderer: CellRenderer) -> dict:
    """Every sheet photographed from above: all its tags found, corners where markers.json puts them."""
    layout = MarkerLayout.from_json(scene_dir / "markers.json")
    detector = detector_for(layout.family)
    data = cell.make_parked_data()
    T_world_wp = cell.T_world_workpiece(data)
    sheets: dict[str, list] = {}
    for tag in layout.tags:
        sheets.setdefault(tag.sheet, []).append(tag)
    found, expected, worst = 0, 0, 0.0
    for tags in sheets.values():
        centre = np.mean([t.corners_m.mean(axis=0) for t in tags], axis=0)
        # from 0.35 m above, leaning out from the part so that it hides nothing; shadows off, since a
        # shadow edge through a corner pulls its refinement off by about a pixel
        outwards = np.array([centre[0], centre[1], 0.0]) / max(np.linalg.norm(centre[:2]), 1e-9)
        view = _view_at(T_world_wp, "sheet", centre + 0.08 * outwards + np.array([0.0, 0.0, 0.35]), centre)
        frame = renderer.render(data, T_world_cam=view.T_world_cam, shadows=False, weld_mask=False)
        gray = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2GRAY)
        corners, ids, _ = detector.detectMarkers(gray)
        detected = {} if ids is None else {int(i): c.reshape(4, 2) for c, i in zip(corners, ids.ravel())}
        T_cam_wp = invert(frame.T_world_cam) @ T_world_wp
        for tag in tags:
            expected += 1
            if tag.id not in detected:
                continue
            found += 1
            projected = frame.intrinsics.project(apply(T_cam_wp, tag.corners_m))
            worst = max(worst, float(np.linalg.norm(projected - detected[tag.id], axis=1).max()))
    return _check(f"{found} of {expected} tags found, corners within {worst:.2f} px",
                  found == expected and worst <= TAG_CORNER_TOL_PX)


def _seam_views(scene_dir: Path) -> tuple[Orbit, np.ndarray]:
    """Views around the seam's visible stretch, and its points (N, 3) in the workpiece frame."""
    truth = read_seam_csv(scene_dir / "seam.csv")
    visible = truth.points_m[~truth.hidden]
    target = visible.mean(axis=0) if len(visible) else truth.points_m.mean(axis=0)
    return Orbit(radii_m=(0.4,), elevations_deg=(30.0, 60.0), views_per_ring=6,
                 target_wp_m=tuple(float(v) for v in target)), visible


def seam_in_weld_mask(cell: Cell, scene_dir: Path, renderer: CellRenderer) -> dict:
    """In views around the seam, the seam points each view sees fall on rendered weld pixels."""
    data = cell.make_parked_data()
    orbit, visible = _seam_views(scene_dir)
    T_world_wp = cell.T_world_workpiece(data)
    seam_world = apply(T_world_wp, visible)
    on_weld, seen_total = 0, 0
    for view in orbit.views(T_world_wp):
        frame = renderer.render(data, T_world_cam=view.T_world_cam, colour=False)
        seen, px = visible_points(frame, seam_world)
        # one pixel of slack: the crown point rounds onto the mask's edge at grazing angles
        mask = cv2.dilate(frame.weld_mask.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
        on_weld += int(mask[px[seen, 1], px[seen, 0]].sum())
        seen_total += int(seen.sum())
    share = on_weld / max(seen_total, 1)
    return _check(f"{share:.1%} of {seen_total} seen seam points in {orbit.n_views} views",
                  seen_total > 0 and share >= MASK_SHARE_MIN)


def reachable_coverage(scene_dir: Path) -> dict:
    """The layout study's figure for the cell's own mount: the share of the visible seam that
    reachable views around the seam see (at least once, and at least twice)."""
    orbit, _ = _seam_views(scene_dir)
    orbit = Orbit(radii_m=(0.35, 0.45), elevations_deg=(20.0, 40.0, 60.0), views_per_ring=8,
                  target_wp_m=orbit.target_wp_m)
    result = study(scene_dir, MOUNTS[0], orbit)
    return _check(f"{result.n_reachable} of {result.n_views} views reachable; seam seen by >= 1 reachable view "
                  f"{result.seam_covered_1:.1%}, >= 2 {result.seam_covered_2:.1%} (of the seam any view sees: "
                  f"{result.seam_seen_by_any_view:.1%}); rejections {result.reasons}",
                  result.seam_covered_2 >= 0.9 * result.seam_seen_by_any_view)


def run_checks(scene_dir: Path) -> dict[str, dict]:
    """Every check on the scene folder, in order; the first two raise where the cell is unusable."""
    cell = load_cell(scene_dir, CHECK_CAMERA)
    checks = {"compiles and steps without warnings": compiles_without_warnings(cell),
              "robot at home clears the cell and itself": home_clearance(cell),
              "seam on the bead": seam_on_bead(cell, scene_dir)}
    with CellRenderer(cell) as renderer:
        checks["tags where markers.json puts them"] = tags_where_listed(cell, scene_dir, renderer)
        checks["visible seam inside the weld mask"] = seam_in_weld_mask(cell, scene_dir, renderer)
    checks["seam covered by reachable views"] = reachable_coverage(scene_dir)
    return checks
