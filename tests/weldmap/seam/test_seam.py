"""Seam localization on known geometry: triangulation, both liftings, fusion, the stage and its files."""

from __future__ import annotations

import json
from dataclasses import replace

import cv2
import numpy as np
import pytest

from weldmap.eval.seam_eval import densify, evaluate_seam
from weldmap.io.camera import PinholeCamera, write_cameras_json
from weldmap.io.ground_truth import SeamTruth
from weldmap.io.seam_map import SeamMap, SeamPolyline, read_seam_json, write_seam_json
from weldmap.io.views import RegisteredImage
from weldmap.localization import LocalizeOptions, localize
from weldmap.seam.centerline import Centerline
from weldmap.seam.fuse import FusionOptions, fuse, multiview_support
from weldmap.seam.lift import DepthMap, LiftedPoints, lift_by_triangulation, lift_with_depth, squarest_normals
from weldmap.sfm.triangulate import triangulate

from ..planes import T_world_cam_looking_at

CAMERA = PinholeCamera(640, 480, 600.0, 600.0, 319.5, 239.5)
# a U-shaped seam over a 100 x 50 mm box section: straight legs and a top, in metres
U_SEAM = np.array([[0.0, 0.05, 0.0], [0.0, 0.05, 0.05], [0.0, -0.05, 0.05], [0.0, -0.05, 0.0]])


def _look_at(eye: np.ndarray, target=np.array([0.0, 0.0, 0.03])) -> np.ndarray:
    return T_world_cam_looking_at(eye, target)


def _views(n: int = 6, radius: float = 0.35) -> dict[str, RegisteredImage]:
    views = {}
    for k in range(n):
        az = np.radians(-40 + 80 * k / max(n - 1, 1))  # all on the +x side, facing the seam plane x = 0
        el = np.radians(20 if k % 2 else 40)
        eye = radius * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]) + [0, 0, 0.03]
        views[f"v{k}.png"] = RegisteredImage(f"v{k}.png", _look_at(eye), CAMERA)
    return views


def _projected_lines(views, curve=U_SEAM, step_m=0.0005) -> dict[str, list[Centerline]]:
    dense = densify(curve, closed=False, step_m=step_m)
    out = {}
    for name, view in views.items():
        px, z = view.project_px(dense)
        out[name] = [Centerline(px, np.ones(len(px)))]
    return out


def _masks(views, curve=U_SEAM, width_px=9, extra: dict | None = None) -> dict[str, np.ndarray]:
    dense = densify(curve, closed=False, step_m=0.0005)
    masks = {}
    for name, view in views.items():
        mask = np.zeros((CAMERA.height_px, CAMERA.width_px), np.uint8)
        px, _ = view.project_px(dense)
        cv2.polylines(mask, [np.round(px * 16).astype(np.int32)], False, 1, width_px, cv2.LINE_8, shift=4)
        if extra and name in extra:
            p, _ = view.project_px(extra[name])
            for u, v in np.round(p).astype(int):
                cv2.circle(mask, (int(u), int(v)), 6, 1, -1)
        masks[name] = mask.astype(bool)
    return masks


def test_triangulation_of_exact_projections_is_exact():
    rng = np.random.default_rng(1)
    views = list(_views(5).values())
    T = np.stack([np.linalg.inv(v.T_world_cam) for v in views])
    for point in rng.uniform(-0.05, 0.05, (20, 3)):
        cam = np.einsum("vij,j->vi", T[:, :3, :3], point) + T[:, :3, 3]
        assert np.linalg.norm(triangulate(T, cam[:, :2] / cam[:, 2:]) - point) < 1e-9


def test_robust_triangulation_resists_one_bad_view():
    views = list(_views(6).values())
    T = np.stack([np.linalg.inv(v.T_world_cam) for v in views])
    point = np.array([0.01, -0.02, 0.04])
    cam = np.einsum("vij,j->vi", T[:, :3, :3], point) + T[:, :3, 3]
    xy = cam[:, :2] / cam[:, 2:]
    xy[0] += 20 / CAMERA.fx_px  # 20 px off in one view
    plain = np.linalg.norm(triangulate(T, xy) - point)
    robust = np.linalg.norm(triangulate(T, xy, huber_scale=1 / CAMERA.fx_px) - point)
    assert robust < 0.5 * plain


def test_epipolar_triangulation_recovers_the_curve_from_its_projections():
    views = _views()
    lifted = lift_by_triangulation(_projected_lines(views), views)
    truth = densify(U_SEAM, closed=False, step_m=1e-5)
    d = np.min(np.linalg.norm(lifted.points_m[:, None] - truth[None], axis=2), axis=1)
    assert len(lifted) > 0.5 * sum(len(line.points_px) for lines in _projected_lines(views).values()
                                   for line in lines)
    # exact wherever the epipolar line crosses the partners' centrelines steeply; next to a corner
    # it can meet the wrong leg, which lands a fraction of a millimetre off
    assert np.mean(d < 1e-6) > 0.95 and np.percentile(d, 99) < 1e-3
    assert lifted.n_views.min() >= 3


def test_depth_lifting_lands_on_a_known_plane():
    view = _views(1)["v0.png"]
    depth = np.full((CAMERA.height_px, CAMERA.width_px), 0.3)
    lines = {"v0.png": [Centerline(np.array([[100.0, 200.0], [320.5, 240.25], [500.0, 50.0]]), np.ones(3))]}
    lifted = lift_with_depth(lines, {"v0.png": view}, {"v0.png": DepthMap(depth, distorted=False)})
    cam = view.to_camera(lifted.points_m)
    assert np.allclose(cam[:, 2], 0.3, atol=1e-9)
    px, _ = view.project_px(lifted.points_m)
    assert np.allclose(px, lines["v0.png"][0].points_px, atol=1e-6)


def _noisy_lifted(views, rng, outliers: np.ndarray) -> LiftedPoints:
    truth = densify(U_SEAM, closed=False, step_m=0.001)
    names = tuple(sorted(views))
    chunks = [truth + rng.normal(0, 0.0002, truth.shape) for _ in names[:3]]
    points = np.concatenate(chunks + [outliers])
    view = np.concatenate([np.full(len(c), i) for i, c in enumerate(chunks)] + [np.zeros(len(outliers), int)])
    return LiftedPoints(points, view, np.ones(len(points)), np.ones(len(points), int), names, "depth")


def test_fusion_drops_a_false_weld_one_view_believes_and_keeps_the_curve():
    rng = np.random.default_rng(0)
    views = _views()
    false_weld = np.column_stack([np.full(30, 0.03), np.linspace(-0.02, 0.01, 30), np.full(30, 0.05)])
    scattered = rng.uniform(-0.06, 0.06, (15, 3))
    lifted = _noisy_lifted(views, rng, np.vstack([false_weld, scattered]))
    masks = _masks(views, extra={"v0.png": false_weld})  # only view 0 sees the false weld in its mask
    seam_map, info = fuse(lifted, views, masks, {})
    # the false weld's points that its own mask and a neighbour's dilated one cover: no other
    # view's lifted points come near them
    assert info["n_supported"] - info["n_corroborated"] >= 8
    assert len(seam_map.seams) == 1
    seam = seam_map.seams[0]
    truth = SeamTruth(np.zeros(len(U_SEAM), int), densify(U_SEAM, False, 0.0005), np.zeros(0, bool))
    truth = SeamTruth(np.zeros(len(truth.points_m), int), truth.points_m, np.zeros(len(truth.points_m), bool))
    metrics = evaluate_seam(seam_map, truth)
    # the averaging window rounds the sharp corners of the U by about a millimetre
    assert metrics["max_error_mm"] < 1.1 and metrics["rmse_mm"] < 0.25
    assert metrics["completeness"] > 0.97 and metrics["precision"] == 1.0
    assert not seam.closed and seam.support_views.min() >= 2
    assert 0.19 < seam.length_m < 0.205


def test_a_closed_seam_is_closed():
    loop = np.array([[0.0, 0.05, 0.0], [0.0, 0.05, 0.05], [0.0, -0.05, 0.05], [0.0, -0.05, 0.0], [0.0, 0.05, 0.0]])
    points = densify(loop, closed=False, step_m=0.0005)
    lifted = LiftedPoints(points, np.zeros(len(points), int), np.ones(len(points)), np.ones(len(points), int),
                          ("v0.png",), "triangulation")
    views = {"v0.png": RegisteredImage("v0.png", _look_at(np.array([0.4, 0.0, 0.03])), CAMERA)}
    options = FusionOptions(min_support_views=1, min_source_views=1)
    seam_map, _ = fuse(lifted, views, _masks(views, loop), {}, options)
    assert len(seam_map.seams) == 1 and seam_map.seams[0].closed
    assert seam_map.seams[0].length_m == pytest.approx(0.3, abs=0.01)


def _parallel_fillets(gap_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Two beads 100 mm long either side of a web, gap_m apart, every 0.5 mm, and a line joining
    their ends at y = 0.05 that runs round the web's end 3 mm down inside the part, as densely as
    a close view's centreline gives it."""
    left = np.array([[-0.5 * gap_m, 0.05, 0.05], [-0.5 * gap_m, -0.05, 0.05]])
    right = left + [gap_m, 0.0, 0.0]
    join = np.array([[-0.5 * gap_m, 0.05, 0.05], [0.0, 0.052, 0.047], [0.5 * gap_m, 0.05, 0.05]])
    return np.vstack([densify(left, False, 0.0005), densify(right, False, 0.0005)]), densify(join, False, 0.0001)


def _parallel_fillet_masks(views, beads: np.ndarray, join: np.ndarray) -> dict[str, np.ndarray]:
    """Every view's mask of the two beads (drawn apart) and of the line joining them."""
    left_masks, right_masks, join_masks = _masks(views, beads[:201]), _masks(views, beads[201:]), \
        _masks(views, join, width_px=15)
    return {n: left_masks[n] | right_masks[n] | join_masks[n] for n in views}


def test_parallel_seams_joined_by_one_views_line_through_the_part_stay_apart():
    """One view's centreline runs round a web's end from one fillet to the next; its partners'
    masks cover the line's projection, but no other view lifts a point near it."""
    views = _views()
    beads, join = _parallel_fillets(0.01)
    lifted = _lifted_from([np.vstack([beads, join])] + [beads] * 3, views, np.random.default_rng(4))
    seam_map, _ = fuse(lifted, views, _parallel_fillet_masks(views, beads, join), {})
    assert len(seam_map.seams) == 2 and not any(seam.closed for seam in seam_map.seams)
    for seam in seam_map.seams:
        assert abs(seam.length_m - 0.1) < 0.004 and np.ptp(seam.points_m[:, 0]) < 0.001


def test_a_seams_end_that_one_view_alone_lifts_extends_it():
    """The last 20 mm of a bead lifted by one view only (the others' centrelines stop short, as
    on a ring's flank by the table): a stretch that extends one seam the others agree on."""
    views = _views()
    ends = np.array([[0.0, 0.05, 0.05], [0.0, -0.05, 0.05]])
    line = densify(ends, False, 0.0005)
    short = line[line[:, 1] > -0.03]
    near = densify(ends, False, 0.000125)  # the one view close by: its points as dense as the others' together
    lifted = _lifted_from([near[near[:, 1] <= -0.03], *[short] * 4], views, np.random.default_rng(6))
    seam_map, info = fuse(lifted, views, _masks(views, line[[0, -1]]), {})
    assert info["n_corroborated"] == info["n_supported"]
    assert len(seam_map.seams) == 1 and abs(seam_map.seams[0].length_m - 0.1) < 0.003


def test_a_seam_one_view_alone_lifts_is_no_seam_and_says_why():
    views = _views()
    line = np.array([[0.0, 0.05, 0.05], [0.0, -0.05, 0.05]])
    lifted = _lifted_from([densify(line, False, 0.0005)], views, np.random.default_rng(7))
    seam_map, info = fuse(lifted, views, _masks(views, line), {})
    assert info["n_supported"] == len(lifted) and info["n_corroborated"] == 0
    assert seam_map.seams == () and "3 mm from the lifted points of any other view" in seam_map.warnings[0]


def test_the_ends_of_two_seams_side_by_side_are_not_a_loop():
    """Beads either side of a web, joined at one end by points every view lifts: one U-shaped
    seam whose two ends lie 10 mm apart side by side, not a loop closed across the web."""
    views = _views()
    beads, join = _parallel_fillets(0.01)
    lifted = _lifted_from([np.vstack([beads, join])] * 4, views, np.random.default_rng(5))
    seam_map, _ = fuse(lifted, views, _parallel_fillet_masks(views, beads, join), {})
    assert len(seam_map.seams) == 1
    seam = seam_map.seams[0]
    assert not seam.closed and abs(seam.length_m - 0.21) < 0.006
    assert np.abs(np.sort(seam.points_m[[0, -1], 0]) - [-0.005, 0.005]).max() < 0.0015


def _table_views_and_depths(elevations_deg) -> tuple[dict[str, RegisteredImage], dict[str, DepthMap]]:
    """Views 0.3 m from the origin at the given elevations (azimuths spread round it), with their
    depth maps of the table z = 0."""
    camera = PinholeCamera(320, 240, 300.0, 300.0, 159.5, 119.5)
    u, v = np.meshgrid(np.arange(camera.width_px), np.arange(camera.height_px))
    rays_cam = np.stack([(u - camera.cx_px) / camera.fx_px, (v - camera.cy_px) / camera.fy_px, np.ones(u.shape)], -1)
    views, depths = {}, {}
    for k, elevation in enumerate(np.radians(elevations_deg)):
        az = np.radians(35.0 * k)
        eye = 0.3 * np.array([np.cos(elevation) * np.cos(az), np.cos(elevation) * np.sin(az), np.sin(elevation)])
        view = RegisteredImage(f"v{k}.png", _look_at(eye, np.zeros(3)), camera)
        with np.errstate(divide="ignore"):
            depth = -eye[2] / (rays_cam @ view.T_world_cam[2, :3])
        views[view.name], depths[view.name] = view, DepthMap(np.where(depth > 0, depth, np.nan), distorted=False)
    return views, depths


def test_views_that_see_a_bead_at_a_grazing_angle_count_for_it_but_not_against_it():
    """A bead on the table that the two views above it find and five views 6 deg over the table
    (84 deg from its normal) miss, as the segmenter misses a ring's flank seen past its limb."""
    views, depths = _table_views_and_depths([80, 80, 6, 6, 6, 6, 6])
    bead = densify(np.array([[0.0, -0.02, 0.0], [0.0, 0.02, 0.0]]), False, 0.001)
    normals = squarest_normals(bead, views, depths)
    assert np.allclose(normals, [0.0, 0.0, 1.0], atol=0.005)  # depths read at whole pixels
    masks = _masks(views, bead[[0, -1]])
    masks = {name: mask if name in ("v0.png", "v1.png") else np.zeros_like(mask) for name, mask in masks.items()}
    support, seeing = multiview_support(bead, views, masks, depths, FusionOptions())
    assert np.all(support == 2) and np.all(seeing == 2)
    support, seeing = multiview_support(bead, views, masks, depths, FusionOptions(max_incidence_deg=90.0))
    assert np.all(support == 2) and np.median(seeing) >= 6  # against it (a grazing depth read hides some)
    masks["v2.png"] = _masks(views, bead[[0, -1]])["v2.png"]  # a grazing view that finds it
    support, seeing = multiview_support(bead, views, masks, depths, FusionOptions())
    assert np.median(support) == 3 and np.all(support == seeing)


def _lifted_from(curves_per_view: list[np.ndarray], views, rng) -> LiftedPoints:
    """Each view's lifted points: its curve, sampled every 0.5 mm, with 0.2 mm of noise."""
    chunks = [c + rng.normal(0, 0.0002, c.shape) for c in curves_per_view]
    points = np.concatenate(chunks)
    return LiftedPoints(points, np.concatenate([np.full(len(c), k) for k, c in enumerate(chunks)]),
                        np.ones(len(points)), np.ones(len(points), int), tuple(sorted(views)), "depth")


def _reversals(points_m: np.ndarray) -> int:
    step = np.diff(points_m, axis=0)
    step /= np.linalg.norm(step, axis=1)[:, None]
    return int((np.einsum("ij,ij->i", step[:-1], step[1:]) < -0.5).sum())


def test_strands_side_by_side_fuse_into_one_open_seam_between_them():
    """Each view's centreline lands on its own side of a convex bead: strands 4 mm apart, which
    a path through the points walked up one and back down the other, closing a loop."""
    line = np.array([[0.0, 0.05, 0.05], [0.0, -0.05, 0.05]])
    truth = densify(line, closed=False, step_m=0.0005)
    views = _views()
    lifted = _lifted_from([truth + [0.002 * (-1) ** k, 0.0, 0.0] for k in range(len(views))], views,
                          np.random.default_rng(1))
    seam_map, _ = fuse(lifted, views, _masks(views, line), {})
    assert len(seam_map.seams) == 1
    seam = seam_map.seams[0]
    assert not seam.closed and _reversals(seam.points_m) == 0
    assert np.abs(seam.points_m[:, 0]).max() < 0.0006  # between the strands, not on either
    assert 0.097 < seam.length_m < 0.1005
    assert np.abs(np.sort(seam.points_m[[0, -1], 1]) - [-0.05, 0.05]).max() < 0.002


def test_points_off_the_seam_past_its_end_do_not_bend_its_end():
    """A few points 4 mm up from where the bead ends (a web's end face above a fillet's end):
    linked to the seam's end, their places pile up at its course's end, beyond its own points."""
    line = np.array([[0.0, 0.05, 0.05], [0.0, -0.05, 0.05]])
    off = np.array([[0.0, -0.051, 0.054], [0.0, -0.053, 0.054]])
    views = _views()
    seam_points = densify(line, closed=False, step_m=0.0005)
    lifted = _lifted_from([np.vstack([seam_points, densify(off, False, 0.0005)])] * len(views), views,
                          np.random.default_rng(3))
    line_masks, off_masks = _masks(views, line), _masks(views, off)
    seam_map, _ = fuse(lifted, views, {n: line_masks[n] | off_masks[n] for n in views}, {})
    assert len(seam_map.seams) == 1
    points = seam_map.seams[0].points_m
    assert np.abs(points[:, 2] - 0.05).max() < 0.0008 and points[:, 1].min() > -0.0515


def test_a_branch_of_the_seam_is_fused_as_a_seam_of_its_own():
    """A T: a weld running down from the middle of another. One longest path would drop an arm."""
    main, branch = np.array([[0.0, 0.05, 0.05], [0.0, -0.05, 0.05]]), np.array([[0.0, 0.0, 0.05], [0.0, 0.0, 0.0]])
    views = _views()
    both = np.vstack([densify(main, False, 0.0005), densify(branch, False, 0.0005)])
    lifted = _lifted_from([both] * 3, views, np.random.default_rng(2))
    main_masks, branch_masks = _masks(views, main), _masks(views, branch)
    seam_map, _ = fuse(lifted, views, {n: main_masks[n] | branch_masks[n] for n in views}, {})
    assert len(seam_map.seams) == 2
    across, down = sorted(seam_map.seams, key=lambda seam: -np.ptp(seam.points_m[:, 1]))
    assert abs(across.length_m - 0.1) < 0.004 and abs(down.length_m - 0.045) < 0.008
    # the bead across keeps its line but where the branch joins it
    away = np.abs(across.points_m[:, 1]) > 0.005
    assert np.abs(across.points_m[away, 2] - 0.05).max() < 0.0005 and across.points_m[:, 2].min() > 0.044
    assert np.abs(down.points_m[:, 1]).max() < 0.0005 and down.points_m[:, 2].min() < 0.002


def test_seam_metrics_of_a_shifted_and_a_partial_estimate():
    truth_pts = densify(U_SEAM, closed=False, step_m=0.0005)
    hidden = truth_pts[:, 2] < 0.01  # the bottom ends touch the table
    truth = SeamTruth(np.zeros(len(truth_pts), int), truth_pts, hidden)
    shifted = SeamMap((SeamPolyline(truth_pts + [0.001, 0, 0], False, *np.ones((3, len(truth_pts)))),), "depth")
    m = evaluate_seam(shifted, truth)
    assert m["rmse_mm"] == pytest.approx(1.0, abs=1e-3) and m["precision"] == 1.0 and m["completeness"] == 1.0
    top = truth_pts[truth_pts[:, 2] > 0.049]
    partial = evaluate_seam(SeamMap((SeamPolyline(top, False, *np.ones((3, len(top)))),), "depth"), truth)
    visible = (~hidden).sum() * 0.0005
    # the top and the 2 mm of each leg within the tolerance of its ends
    assert partial["completeness"] == pytest.approx(0.104 / visible, abs=0.01)
    assert partial["hidden_length_m"] == pytest.approx(0.02, abs=0.002)


def test_seam_json_round_trip(tmp_path):
    seam = SeamPolyline(U_SEAM, False, np.array([2, 3, 4, 5]), np.array([0.5, 1, 1, 0.75]), np.full(4, 1e-4))
    write_seam_json(SeamMap((seam,), "triangulation", ("a warning",)), tmp_path / "seam.json")
    back = read_seam_json(tmp_path / "seam.json")
    assert back.method == "triangulation" and back.warnings == ("a warning",)
    assert np.allclose(back.seams[0].points_m, U_SEAM) and list(back.seams[0].support_views) == [2, 3, 4, 5]
    (tmp_path / "bad.json").write_text('{"seams": [{"points_m": 3}]}')
    with pytest.raises(Exception, match="bad.json"):
        read_seam_json(tmp_path / "bad.json")


def _write_run(tmp_path, views, masks) -> None:
    rec = tmp_path / "reconstruction"
    rec.mkdir(parents=True)
    write_cameras_json({"camera": CAMERA}, rec / "cameras.json")
    poses = {name: {"T_world_cam": v.T_world_cam.tolist()} for name, v in views.items()}
    (rec / "poses.json").write_text(json.dumps({"frame": "marker", "poses": poses}))
    (tmp_path / "masks").mkdir()
    for name, mask in masks.items():
        cv2.imwrite(str(tmp_path / "masks" / name.replace(".png", ".png")), mask.astype(np.uint8) * 255)


def test_localize_stage_writes_a_seam_map_from_poses_and_masks(tmp_path):
    views = _views()
    masks = _masks(views)
    masks["unregistered.png"] = masks["v0.png"]
    _write_run(tmp_path, views, masks)
    result = localize(tmp_path)
    assert result.chosen == "triangulation"  # no depth maps in this run
    seam_map = read_seam_json(tmp_path / "seam.json")
    truth_pts = densify(U_SEAM, closed=False, step_m=0.0005)
    metrics = evaluate_seam(seam_map, SeamTruth(np.zeros(len(truth_pts), int), truth_pts,
                                                np.zeros(len(truth_pts), bool)))
    # the masks are 9 px bands drawn around the exact projection: along the straight stretches
    # the seam is found to a fraction of a millimetre; the centrelines' corners cost the rest
    assert metrics["median_error_mm"] < 0.3 and metrics["rmse_mm"] < 1.5
    assert metrics["completeness"] > 0.85 and metrics["precision"] > 0.85
    assert all(seam.confidence.trusted for seam in seam_map.seams) and metrics["confident_wrong_seams"] == 0
    assert (tmp_path / "seam.ply").is_file()
    assert any("unregistered.png" in w for w in result.report["warnings"])
    assert localize(tmp_path) is None  # re-running skips the done stage
    # new masks (their stage's report changed) make the seam stale: the stage runs again, once
    (tmp_path / "masks" / "segment.json").write_text('{"made_from": "other masks"}\n')
    assert localize(tmp_path) is not None and localize(tmp_path) is None


def test_no_weld_anywhere_gives_an_empty_valid_seam_map(tmp_path):
    views = _views(3)
    _write_run(tmp_path, views, {n: np.zeros((CAMERA.height_px, CAMERA.width_px), bool) for n in views})
    result = localize(tmp_path, LocalizeOptions())
    seam_map = read_seam_json(tmp_path / "seam.json")
    assert seam_map.seams == () and any("no weld" in w for w in seam_map.warnings)
    assert result.report["n_views_with_weld"] == 0


def test_a_seam_seen_by_one_view_only_is_reported(tmp_path):
    views = _views(3)
    masks = {n: np.zeros((CAMERA.height_px, CAMERA.width_px), bool) for n in views}
    masks["v1.png"] = _masks(views)["v1.png"]
    _write_run(tmp_path, views, masks)
    localize(tmp_path)
    seam_map = read_seam_json(tmp_path / "seam.json")
    assert seam_map.seams == () and seam_map.warnings


def test_oracle_switches_need_a_capture(tmp_path):
    views = _views(3)
    _write_run(tmp_path, views, _masks(views))
    with pytest.raises(Exception, match="capture"):
        localize(tmp_path, LocalizeOptions(poses="oracle"))


def _ridge_height_m(x_m: np.ndarray) -> np.ndarray:
    """A bead on a convex 90 deg edge along y: the roof z = -|x| under a dome 1.5 mm above the ridge
    whose toes lie 3 mm to either side (and 3 mm down)."""
    return np.maximum(-np.abs(x_m), 0.0015 - 500.0 * x_m**2)


def _butt_height_m(x_m: np.ndarray) -> np.ndarray:
    """A bead on a flat plate along y: the same dome's top 1.5 mm high, toes 1.7 mm to either side."""
    return np.maximum(0.0, 0.0015 - 500.0 * x_m**2)


def _bead_depth(view: RegisteredImage, height_m=_ridge_height_m) -> DepthMap:
    """The view's depth map of the surface z = height_m(x), ray cast: marched in 1 mm steps, then
    bisected."""
    cam = view.camera
    u, v = np.meshgrid(np.arange(cam.width_px), np.arange(cam.height_px))
    rays = np.column_stack([(u.ravel() - cam.cx_px) / cam.fx_px, (v.ravel() - cam.cy_px) / cam.fy_px,
                            np.ones(u.size)]) @ view.T_world_cam[:3, :3].T

    def inside(s: np.ndarray, k: np.ndarray) -> np.ndarray:
        p = view.center_m + s[:, None] * rays[k]
        return p[:, 2] <= height_m(p[:, 0])

    everyone = np.arange(len(rays))
    hit = np.full(len(rays), np.nan)
    for s in np.arange(0.15, 0.26, 0.001):  # the cameras stand 0.2 m from the ridge
        new = np.isnan(hit) & inside(np.full(len(rays), s), everyone)
        hit[new] = s
    found = np.flatnonzero(np.isfinite(hit))
    lo, hi = hit[found] - 0.001, hit[found]
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        under = inside(mid, found)
        lo, hi = np.where(under, lo, mid), np.where(under, mid, hi)
    depth = np.full(len(rays), np.nan)
    depth[found] = hi  # the rays have unit z in the camera: their parameter is the depth
    return DepthMap(depth.reshape(u.shape), distorted=False)


def _bead_views() -> dict[str, RegisteredImage]:
    """Two views from each flank's side of a bead along y, 45 and 60 deg up."""
    camera = PinholeCamera(320, 240, 900.0, 900.0, 159.5, 119.5)
    views = {}
    for k, (side, elevation) in enumerate([(1, 45), (-1, 45), (1, 60), (-1, 60)]):
        el = np.radians(elevation)
        eye = 0.2 * np.array([side * np.cos(el), 0.02 * k, np.sin(el)])
        views[f"v{k}.png"] = RegisteredImage(f"v{k}.png", T_world_cam_looking_at(eye, np.zeros(3)), camera)
    return views


def _hybrid_of(chord_x_m: float, height_m, views, depths) -> tuple[SeamMap, SeamMap, LiftedPoints]:
    """(hybrid, triangulated, depth-lifted): the hybrid seam map of a triangulated seam along y at
    x = chord_x_m, 3 mm down, and the depth-lifted centreline points beside it: the middles of each
    side's view of the bead, 2 mm to either side, their normals leaning to their side as a convex
    edge's flanks do."""
    from weldmap.seam.hybrid import raise_to_surface

    y = np.arange(-0.01, 0.0101, 0.0005)
    chord = np.column_stack([np.full_like(y, chord_x_m), y, np.full_like(y, -0.003)])
    triangulated = SeamMap((SeamPolyline(chord, False, np.full(len(y), 4), np.ones(len(y)), np.zeros(len(y))),),
                           "triangulation")
    ys = np.repeat(y, 2)
    xs = np.tile([0.002, -0.002], len(y))
    leaning = np.column_stack([np.sign(xs) * 0.5, np.zeros_like(xs), np.ones_like(xs)])
    lifted = LiftedPoints(np.column_stack([xs, ys, height_m(xs)]), np.zeros(len(ys), int), np.ones(len(ys)),
                          np.ones(len(ys), int), tuple(views), "depth",
                          leaning / np.linalg.norm(leaning, axis=1, keepdims=True))
    return raise_to_surface(triangulated, lifted, views, depths, window_m=0.003), triangulated, lifted


@pytest.fixture(scope="module")
def convex_edge() -> tuple[dict[str, RegisteredImage], dict[str, DepthMap]]:
    """Views of a bead on a convex edge and their depth maps (ray cast once for the module)."""
    views = _bead_views()
    return views, {name: _bead_depth(view) for name, view in views.items()}


def test_hybrid_raises_the_seam_to_the_crown_of_a_bead_on_a_convex_edge(convex_edge):
    from weldmap.seam.hybrid import raise_to_surface

    views, depths = convex_edge
    # the depth-lifted points lie 2 mm down either flank (0.5 mm below the ridge, 2 mm below the crown)
    hybrid, triangulated, lifted = _hybrid_of(0.0, _ridge_height_m, views, depths)
    toe_chord, raised = triangulated.seams[0].points_m, hybrid.seams[0].points_m
    assert hybrid.method == "hybrid"
    assert np.allclose(raised[:, 2], 0.0015, atol=5e-5)  # the crown, not the flanks' -0.5 mm
    assert np.allclose(raised[:, 1], toe_chord[:, 1], atol=1e-9) and np.abs(raised[:, 0]).max() < 5e-5
    assert np.allclose(hybrid.seams[0].normals, [0.0, 0.0, 1.0], atol=1e-9)
    # no depth map: the triangulated seam, said so
    unchanged = raise_to_surface(triangulated, lifted, views, {}, window_m=0.003)
    assert np.array_equal(unchanged.seams[0].points_m, toe_chord) and unchanged.warnings


def test_a_seam_beside_the_crown_of_a_convex_edge_moves_onto_it_and_one_on_a_plate_does_not(convex_edge):
    """The triangulated seam 0.6 mm beside the crown (each side's views see their own flank): on
    the convex edge it moves across onto the crown; on a flat plate it keeps its place across the
    seam (a flat bead's top says no more than the triangulation)."""
    views, edge = convex_edge
    on_edge = _hybrid_of(0.0006, _ridge_height_m, views, edge)[0].seams[0].points_m
    # the crossings on lines across a dome this sharp (1 mm radius) read it up to 0.05 mm low
    assert np.abs(on_edge[:, 0]).max() < 1e-4 and np.allclose(on_edge[:, 2], 0.0015, atol=1e-4)
    plate = {name: _bead_depth(view, _butt_height_m) for name, view in views.items()}
    on_plate = _hybrid_of(0.0006, _butt_height_m, views, plate)[0].seams[0].points_m
    assert np.allclose(on_plate[:, 0], 0.0006, atol=1e-9)
    assert np.allclose(on_plate[:, 2], _butt_height_m(np.array([0.0006])), atol=1e-4)


def test_a_seam_without_normals_takes_the_depth_lifted_points_normals_across_it():
    """A depth or triangulated seam gets the normals the hybrid's have, so that the scan looks along
    them: here the fillet's face leans 60 deg from the table (a web leaning over it), the lifted
    points' normals lean along the seam too, which a seam's normal leaves out; where no lifted point
    lies near (the seam's last 5 mm) the nearest known normal is carried on."""
    from weldmap.seam.hybrid import with_normals

    x = np.arange(-0.02, 0.0201, 0.0005)
    seam = SeamPolyline(np.column_stack([x, np.zeros_like(x), np.zeros_like(x)]), False, np.full(len(x), 4),
                        np.ones(len(x)), np.zeros(len(x)))
    near = x < 0.015
    face = np.array([0.0, -np.sin(np.radians(60)), np.cos(np.radians(60))])
    lifted_normals = np.tile(face + [0.3, 0.0, 0.0], (near.sum(), 1))
    lifted_normals /= np.linalg.norm(lifted_normals, axis=1, keepdims=True)
    lifted = LiftedPoints(seam.points_m[near] + [0.0, 0.0005, 0.0], np.zeros(near.sum(), int), np.ones(near.sum()),
                          np.ones(near.sum(), int), ("v0.png",), "depth", lifted_normals)
    out = with_normals(SeamMap((seam,), "depth"), lifted, window_m=0.003)
    assert np.allclose(out.seams[0].normals, face, atol=1e-9)
    assert with_normals(SeamMap((seam,), "depth"), replace(lifted, normals=None), 0.003).seams[0].normals is None


def test_a_height_far_beyond_the_seams_own_is_not_taken():
    from weldmap.seam.hybrid import plausible_heights

    rng = np.random.default_rng(0)
    tube = np.r_[0.0015 + rng.normal(0, 1e-4, 60), [0.003, 0.004, 0.005, np.nan]]  # a line that met the table
    assert np.array_equal(plausible_heights(tube), np.r_[np.ones(60, bool), [False] * 4])
    corner = np.full(50, 0.004) + rng.normal(0, 2e-4, 50)  # a crown 4 mm above the toes' chord all along
    assert plausible_heights(corner).all()
    assert not plausible_heights(np.full(3, np.nan)).any()
