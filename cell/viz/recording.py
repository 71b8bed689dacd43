"""An episode's rerun recording (``episode.rrd``), written from its run folder.

Everything on one timeline, ``sim_time``: the robot moves along the capture's joint log, each
view appears at its exposure, then along the scan's joint trajectory with the scanner's
profiles (or, for a scan checked with the robot parked, the scanner alone at every pose). Entity paths mirror the frame tree: the cell's bodies
under ``world``, and the pipeline's results (in the marker frame it estimates) below the
workpiece body, next to the true seam:

    world/.../workpiece/weldmap/cameras/<view>   pose, pinhole, image, mask, depth, tags, centreline
    world/.../workpiece/weldmap/sparse|dense     reconstruction points
    world/.../workpiece/weldmap/seam             fused seam, coloured by its error against the truth
    world/.../workpiece/truth/seam               the true seam
    world/.../workpiece/weldmap/scan/...         scan path, scanner and laser line, profiles, refined seam
    robot/joints/{position,velocity}/<joint>     time series
    metrics                                      metrics.json as a table
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from cell.capture.joint_log import read_joint_states
from cell.episode.metrics import flatten_metrics
from cell.errors import CellError
from cell.sensors.scanner import ScannerSpec
from cell.sim.scene import WORKPIECE_BODY, load_cell
from cell.viz.entities import CellEntities, log_cell, log_robot_motion
from weldmap.eval.seam_eval import distance_to_truth_m
from weldmap.io.ground_truth import read_seam_csv
from weldmap.io.seam_map import read_seam_json
from weldmap.io.views import read_views
from weldmap.sfm.dense import DEPTH_UNIT_M

TIMELINE = "sim_time"
ERROR_COLOUR_RANGE_MM = 2.0  # the colour map spans 0 (blue) to this seam error (red)
MASK_BGRA = (30, 60, 255, 140)
DENSE_VOXEL_M = 0.002
MAX_PROFILE_POINTS = 400  # per logged profile: enough to see the bead's shape
MAX_LOGGED_PROFILES = 800  # evenly through the scan: the viewer shows one at a time anyway


def _pose(T: np.ndarray) -> rr.Transform3D:
    from scipy.spatial.transform import Rotation

    return rr.Transform3D(translation=T[:3, 3], quaternion=rr.Quaternion(xyzw=Rotation.from_matrix(T[:3, :3]).as_quat()))


def _error_colours(error_mm: np.ndarray) -> np.ndarray:
    import matplotlib

    return (matplotlib.colormaps["turbo"](np.clip(error_mm / ERROR_COLOUR_RANGE_MM, 0, 1))[:, :3] * 255).astype(np.uint8)


def _read_ply(path: Path, voxel_m: float = 0.0) -> tuple[np.ndarray, np.ndarray | None]:
    import open3d as o3d

    cloud = o3d.io.read_point_cloud(str(path))
    if voxel_m > 0:
        cloud = cloud.voxel_down_sample(voxel_m)
    colours = np.asarray(cloud.colors) if cloud.has_colors() else None
    return np.asarray(cloud.points), None if colours is None else (colours * 255).astype(np.uint8)


def _mask_overlay_png(weld: np.ndarray) -> bytes:
    """The weld mask as a PNG overlay: translucent red on the weld, transparent elsewhere (a
    compressed image: raw masks of a default capture would be most of the recording)."""
    bgra = np.zeros((*weld.shape, 4), np.uint8)
    bgra[weld] = MASK_BGRA
    ok, png = cv2.imencode(".png", bgra)
    return png.tobytes()


def _log_views(rec: rr.RecordingStream, run: Path, root: str) -> str | None:
    """Every registered view at its exposure time; returns the first view's entity path."""
    capture, rec_dir = run / "capture", run / "reconstruction"
    if not (rec_dir / "poses.json").is_file():
        return None
    views = read_views(rec_dir)
    summary = json.loads((capture / "capture.json").read_text()) if (capture / "capture.json").is_file() else {}
    exposure = {v["image"]: v["exposure_time_s"] for v in summary.get("views", []) if v.get("image")}
    tags = {d["image"]: d["corners_px"] for d in json.loads((rec_dir / "tags.json").read_text())} \
        if (rec_dir / "tags.json").is_file() else {}
    lines = json.loads((run / "localize" / "centerlines.json").read_text()) \
        if (run / "localize" / "centerlines.json").is_file() else {}
    first = None
    for name, view in views.items():
        stem = Path(name).stem
        path = f"{root}/cameras/{rr.escape_entity_path_part(stem)}"
        first = first or path
        rec.set_time(TIMELINE, duration=float(exposure.get(name, 0.0)))
        cam = view.camera
        rec.log(path, _pose(view.T_world_cam))
        rec.log(path, rr.Pinhole(image_from_camera=cam.K, resolution=[cam.width_px, cam.height_px],
                                 camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.05))
        if (capture / "images" / name).is_file():
            rec.log(f"{path}/image", rr.EncodedImage(path=capture / "images" / name))
        mask = cv2.imread(str(run / "masks" / f"{stem}.png"), cv2.IMREAD_GRAYSCALE)
        if mask is not None:
            rec.log(f"{path}/mask", rr.EncodedImage(contents=_mask_overlay_png(mask > 127), media_type="image/png"))
        depth_png = rec_dir / "depth" / f"{stem}.png"
        if depth_png.is_file():  # the stored 16-bit PNG as it is: a tenth of the raw size
            rec.log(f"{path}/depth", rr.EncodedDepthImage(depth_png.read_bytes(), media_type="image/png",
                                                          meter=1.0 / DEPTH_UNIT_M))
        if name in tags:
            corners = [np.vstack([c, c[:1]]) for c in map(np.asarray, tags[name].values())]
            rec.log(f"{path}/tags", rr.LineStrips2D(corners, labels=[f"tag {i}" for i in tags[name]],
                                                    colors=[(40, 220, 60)]))
        pieces = [np.asarray(p["points_px"]) for p in lines.get(name, []) if len(p["points_px"]) > 1]
        if pieces:
            rec.log(f"{path}/centerline", rr.LineStrips2D(pieces, colors=[(255, 230, 0)], radii=[1.5]))
    return first


def _log_reconstruction(rec: rr.RecordingStream, run: Path, root: str) -> None:
    # the dense cloud thinned to one point per DENSE_VOXEL_M cube: millions of points add size, not insight
    for name, file, radius, voxel in (("sparse", "points.ply", 0.0012, 0.0), ("dense", "dense.ply", 0.0005, DENSE_VOXEL_M)):
        path = run / "reconstruction" / file
        if path.is_file():
            points, colours = _read_ply(path, voxel)
            rec.log(f"{root}/{name}", rr.Points3D(points, colors=colours, radii=radius), static=True)


def _log_seams(rec: rr.RecordingStream, run: Path, root: str, truth_root: str) -> None:
    truth_csv = run / "capture" / "gt" / "seam.csv"
    truth = read_seam_csv(truth_csv) if truth_csv.is_file() else None
    if truth is not None:
        strips = [truth.seam(i) for i in np.unique(truth.seam_id)]
        rec.log(f"{truth_root}/seam", rr.LineStrips3D(strips, colors=[(40, 220, 60)], radii=0.0004), static=True)
    if not (run / "seam.json").is_file():
        return
    seam_map = read_seam_json(run / "seam.json")
    for k, seam in enumerate(seam_map.seams):
        points = seam.points_m
        strip = np.vstack([points, points[:1]]) if seam.closed else points
        rec.log(f"{root}/seam/{k}", rr.LineStrips3D([strip], colors=[(255, 255, 255)], radii=0.0002), static=True)
        if truth is not None:
            error_mm = distance_to_truth_m(points, truth) * 1000
            rec.log(f"{root}/seam/{k}/error", rr.Points3D(points, colors=_error_colours(error_mm), radii=0.0007,
                                                          labels=[f"{e:.2f} mm" for e in error_mm]), static=True)


def _log_scan(rec: rr.RecordingStream, run: Path, root: str, t0_s: float, spec: ScannerSpec) -> None:
    if not (run / "scan_path.json").is_file():
        return
    doc = json.loads((run / "scan_path.json").read_text())
    from weldmap.scanplan import read_scan_path

    segments = read_scan_path(run / "scan_path.json")
    rec.log(f"{root}/scan/path", rr.LineStrips3D([s[:, :3, 3] for s in segments], colors=[(0, 200, 255)],
                                                  radii=0.0003), static=True)
    half = 0.5 * spec.line_length_m
    rec.log(f"{root}/scan/scanner/laser", rr.LineStrips3D([[[0, 0, 0], [-half, 0, spec.standoff_m]],
                                                           [[0, 0, 0], [half, 0, spec.standoff_m]],
                                                           [[-half, 0, spec.standoff_m], [half, 0, spec.standoff_m]]],
                                                          colors=[(255, 0, 0)], radii=0.0002), static=True)
    scan_dir = run / "scan_execution"
    if (scan_dir / "scan_profiles.npz").is_file():
        stored = np.load(scan_dir / "scan_profiles.npz")
        poses, points, owner = stored["poses_marker_scanner"], stored["points_workpiece_m"], stored["profile_of_point"]
        times = stored["profile_times_s"] if "profile_times_s" in stored else None
    else:
        poses, points, owner, times = np.concatenate(segments), np.zeros((0, 3)), np.zeros(0, int), None
    if times is None:  # the scanner placed pose by pose: at the plan's constant speed
        times = np.arange(len(poses)) * float(doc["duration_s"]) / max(len(poses), 1)
    order = np.argsort(owner, kind="stable")
    starts = np.searchsorted(owner[order], np.arange(len(poses) + 1))
    for n in np.unique(np.linspace(0, len(poses) - 1, min(len(poses), MAX_LOGGED_PROFILES)).astype(int)):
        rec.set_time(TIMELINE, duration=t0_s + float(times[n]))
        rec.log(f"{root}/scan/scanner", _pose(poses[n]))
        profile = points[order[starts[n]:starts[n + 1]]]
        if len(profile) > MAX_PROFILE_POINTS:
            profile = profile[np.linspace(0, len(profile) - 1, MAX_PROFILE_POINTS).astype(int)]
        rec.log(f"{root}/scan/profile", rr.Points3D(profile, colors=[(255, 40, 40)], radii=0.0002))
    if (scan_dir / "refined_seam.csv").is_file():
        refined = np.loadtxt(scan_dir / "refined_seam.csv", delimiter=",", skiprows=1, ndmin=2)
        rec.log(f"{root}/scan/refined_seam", rr.Points3D(refined, colors=[(255, 0, 255)], radii=0.0003), static=True)


def _metrics_markdown(metrics: dict) -> str:
    rows = [f"| {k} | {v:.4g} |" if isinstance(v, float) else f"| {k} | {v} |"
            for k, v in flatten_metrics(metrics).items()]
    return "| metric | value |\n|---|---|\n" + "\n".join(rows)


def write_recording(run: Path, scene_dir: Path, out: Path | None = None) -> Path:
    """Write ``run/episode.rrd`` (or ``out``) from what the run folder holds; missing stages are
    left out of the recording, not invented."""
    run = Path(run)
    out = Path(out) if out is not None else run / "episode.rrd"
    if not run.is_dir():
        raise CellError(f"run folder {run} does not exist")
    spec = ScannerSpec()
    cell = load_cell(scene_dir, scanner=spec)
    rec = rr.RecordingStream("weld_twin", recording_id=run.resolve().as_posix())
    partial = out.with_name(out.name + ".part")  # a recording cut short never takes the final name
    rec.save(partial)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    entities: CellEntities = log_cell(rec, cell, cell.make_data(), TIMELINE)
    workpiece = entities.path_of(cell.model, WORKPIECE_BODY)
    root, truth_root = f"{workpiece}/weldmap", f"{workpiece}/truth"
    t_end = 0.0
    if (run / "capture" / "joint_states.csv").is_file():
        states = read_joint_states(run / "capture" / "joint_states.csv")
        log_robot_motion(rec, cell, entities, states, TIMELINE)
        t_end = float(states.t_s[-1]) if len(states.t_s) else 0.0
    first_view = _log_views(rec, run, root)
    _log_reconstruction(rec, run, root)
    _log_seams(rec, run, root, truth_root)
    t_scan = t_end + 1.0
    if (run / "scan_execution" / "joint_trajectory.csv").is_file():  # the robot ran the scan
        log_robot_motion(rec, cell, entities, read_joint_states(run / "scan_execution" / "joint_trajectory.csv"),
                         TIMELINE, t_offset_s=t_scan)
    _log_scan(rec, run, root, t_scan, spec)
    if (run / "metrics.json").is_file():
        rec.log("metrics", rr.TextDocument(_metrics_markdown(json.loads((run / "metrics.json").read_text())),
                                           media_type=rr.MediaType.MARKDOWN), static=True)
    blueprint_views = [rrb.Spatial2DView(origin=first_view, name="first view")] if first_view else []
    blueprint = rrb.Blueprint(
        rrb.Horizontal(rrb.Spatial3DView(origin="world", name="cell"),
                       rrb.Vertical(*blueprint_views, rrb.TimeSeriesView(origin="robot/joints/position", name="joints"),
                                    rrb.TextDocumentView(origin="metrics", name="metrics")),
                       column_shares=[3, 2]),
        collapse_panels=True)
    rec.send_blueprint(blueprint)
    rec.flush()
    rec.disconnect()
    partial.replace(out)
    return out
