"""Reconstruction stage: SIFT, matching, incremental mapping, and the metric AprilTag frame.

``reconstruct(capture, run)`` reads a capture folder and writes ``run/reconstruction/``:
``database.db``, ``sparse/`` (COLMAP model in the marker frame, readable by COLMAP),
``points.ply``, ``cameras.json`` and ``poses.json`` (T_world_cam in the marker frame),
``tags.json`` (detections) and ``reconstruction.json`` (counts, errors, fit residual,
timings). Steps whose outputs exist are skipped unless ``overwrite``.
"""

from __future__ import annotations

import json
import os
import shutil
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from weldmap.errors import InputFileError, WeldmapError
from weldmap.io.camera import PinholeCamera, write_cameras_json
from weldmap.io.capture import Capture, read_capture
from weldmap.io.markers import MarkerLayout
from weldmap.io.masks import SEGMENT_REPORT, weld_pixels
from weldmap.io.stage_record import file_digest, is_done, stage_key, write_record
from weldmap.io.views import RegisteredImage
from weldmap.seg.data import read_image
from weldmap.sfm import colmap
from weldmap.sfm.dense import (DenseOptions, StereoPair, backproject, choose_partner, depth_map, drop_depth_edges,
                               matching_scale, nearer_filled, pair_matches, pairs_to_match, resample_depth,
                               stereo_points, write_depth_png)
from weldmap.sfm.fusion import VoxelFusion
from weldmap.sfm.metric_frame import fit_marker_frame, triangulate_tag_corners
from weldmap.sfm.tags import TagDetections, detect_tags, detector_for

MIN_IMAGES = 3


@dataclass(frozen=True)
class ReconstructOptions:
    """Settings of the reconstruction stage."""

    markers: Path | None = None
    """Marker layout file; default: the capture's markers.json."""
    use_pose_priors: bool = True
    """Match each image only with its spatial neighbours when poses.json gives robot-reported poses."""
    spatial_neighbors: int = 8
    """Neighbours per image for pose-prior matching."""
    mapper: Literal["auto", "known_poses", "incremental", "global"] = "incremental"
    """How the images are posed: "known_poses" triangulates the matches from poses.json's poses
    and adjusts poses and points together (:func:`colmap.map_known_poses`); "incremental" is
    COLMAP's incremental mapper, "global" its global one (rotation averaging and global
    positioning); "auto" takes the known poses where poses.json gives those of MIN_IMAGES images or more,
    else incremental."""
    refine_intrinsics: bool | None = None
    """Refine focal length and distortion in bundle adjustment; None: where there is no cameras.json
    (photos whose lens nobody measured: COLMAP's first guess from the image size or EXIF is
    centimetres off at the tags), and trust cameras.json where there is one."""
    max_image_size: int = 3200
    """SIFT runs on images downscaled to this longest side, px."""
    sift_min_side_px: int = 1920
    """SIFT starts an octave below the images (upsampled twice, COLMAP's default) where their
    longest side is shorter than this, else at the images themselves: native SIFT at 960 px lost
    two of the ci capture's 28 views, while at 1920 px it gave the default capture's seam as the
    upsampled images did, with half the features and 40 % of the features', matching's and
    mapping's time (docs/experiments.md)."""
    dense: bool = True
    """Depth maps by semi-global matching for every image with a close, parallel partner view."""
    dense_region: Literal["image", "welds"] = "image"
    """Where the semi-global matching runs at its full scale: over each whole image, or only round
    the welds of the run folder's masks (``weldmap segment`` first; ``DenseOptions.weld_band_m``),
    all that the localization lifts, with the rest of each view at half that scale (what hides
    what, and the fused cloud): the same seams for 60 % of the dense step's time on the ci
    capture. COLMAP's PatchMatch (CUDA) matches whole images."""
    seed: int = 0
    """Seed of COLMAP's RANSAC and mapper."""
    pose_left_out: bool = True
    """Images the mapper leaves out (or drops as weakly posed) join the model at their poses from
    poses.json, carried into its frame by the other images' (``colmap.add_known_poses``): the
    low views of lying pipes and tubes, which see the ring's flanks best, share too few features
    with any one neighbour to be registered."""
    mapping_threads: int = colmap.MAPPING_THREADS
    """Threads of the incremental mapping: on one the same images give the same model to the bit;
    on more (-1: all cores) the bundle adjustments sum in varying order, so runs differ in the
    model's last digits. On 2 cores both took the same time on the ci and default captures."""
    overwrite: bool = False
    """Recompute steps whose outputs already exist."""

    def __post_init__(self) -> None:
        if self.mapping_threads != -1 and self.mapping_threads < 1:
            raise ValueError(f"ReconstructOptions.mapping_threads {self.mapping_threads}: give 1 or more threads, "
                             "or -1 for all cores")


def check_images(capture: Capture) -> tuple[int, int]:
    """Every image readable, all of one size and camera; returns (width, height)."""
    if len(capture.images) < MIN_IMAGES:
        raise InputFileError(f"{capture.folder / 'images'} has {len(capture.images)} image(s); a reconstruction "
                             f"needs at least {MIN_IMAGES} overlapping views")
    sizes: dict[tuple[int, int], list[str]] = {}
    for path in capture.images:
        img = read_image(path)  # decoded in full: a truncated or unreadable image is named here
        sizes.setdefault((img.shape[1], img.shape[0]), []).append(path.name)
    if len(sizes) > 1:
        listing = "; ".join(f"{w}x{h}: {', '.join(names[:3])}{'...' if len(names) > 3 else ''}"
                            for (w, h), names in sizes.items())
        raise InputFileError(f"images of different sizes ({listing}): the stage reconstructs photos of one camera; "
                             "use images from one camera at one resolution")
    if len(capture.cameras) > 1:
        raise InputFileError(f"{capture.folder / 'cameras.json'} describes {len(capture.cameras)} cameras; the stage "
                             "reconstructs photos of one camera: keep one entry")
    (size,) = sizes
    camera = capture.camera_of(capture.images[0])
    if camera is not None and (camera.width_px, camera.height_px) != size:
        raise InputFileError(f"cameras.json describes {camera.width_px}x{camera.height_px} images but the images "
                             f"are {size[0]}x{size[1]}")
    return size


def _detect_all(capture: Capture, layout: MarkerLayout, out: Path, overwrite: bool) -> list[TagDetections]:
    path = out / "tags.json"
    if path.is_file() and not overwrite:
        doc = json.loads(path.read_text())
        return [TagDetections(d["image"], {int(k): np.asarray(v) for k, v in d["corners_px"].items()}) for d in doc]
    detector = detector_for(layout.family)
    detections = [detect_tags(p, detector) for p in capture.images]
    path.write_text(json.dumps([{"image": d.image, "corners_px": {str(k): v.tolist() for k, v in d.corners_px.items()}}
                                for d in detections]) + "\n")
    return detections


DATABASE = "database.db"
DATABASE_RECORD = "database.json"
"""What the features and matches in database.db were made from: the images' bytes, the camera,
the matching; the database is reused only when these agree, and it is renamed into place only
once its matching finished, so an interrupted or stale one is never trusted."""


def _first_octave(size_px: tuple[int, int], options: ReconstructOptions) -> int:
    """SIFT's first octave for images of this size (see ReconstructOptions.sift_min_side_px)."""
    return -1 if min(max(size_px), options.max_image_size) < options.sift_min_side_px else 0


def _database_key(capture: Capture, names: list[str], camera, size_px: tuple[int, int],
                  options: ReconstructOptions, use_priors: bool) -> dict:
    images = {name: file_digest(capture.folder / "images" / name) for name in names}
    priors = ({name: np.round(T[:3, 3], 6).tolist() for name, T in sorted(capture.poses_world_cam.items())}
              if use_priors else None)
    lens = json.loads(json.dumps(asdict(camera), default=str)) if camera is not None else None
    return {"images": images, "camera": lens,
            "max_image_size": options.max_image_size, "first_octave": _first_octave(size_px, options),
            "pose_priors": priors,
            "spatial_neighbors": options.spatial_neighbors if use_priors else None}


def _features_and_matches(capture: Capture, names: list[str], camera, size_px: tuple[int, int],
                          options: ReconstructOptions, use_priors: bool, out: Path, timings: dict[str, float]) -> Path:
    """SIFT features and verified matches of the images in out/database.db, made anew unless the
    database's record says it was made from the same input."""
    database, record = out / DATABASE, out / DATABASE_RECORD
    key = _database_key(capture, names, camera, size_px, options, use_priors)
    if database.is_file() and record.is_file() and json.loads(record.read_text()) == key:
        timings["features_s"] = timings["matching_s"] = 0.0
        return database
    database.unlink(missing_ok=True)
    record.unlink(missing_ok=True)
    partial = out / f".{DATABASE}.partial"
    partial.unlink(missing_ok=True)
    started = time.perf_counter()
    colmap.extract_sift(partial, capture.folder / "images", names, camera, options.max_image_size,
                        first_octave=_first_octave(size_px, options))
    timings["features_s"] = time.perf_counter() - started
    started = time.perf_counter()
    if use_priors:
        centres = {name: T[:3, 3] for name, T in capture.poses_world_cam.items()}
        # the robot's poses are good to a few mm; the prior only picks which pairs to match
        colmap.write_position_priors(partial, centres, sigma_m=0.01)
        colmap.match(partial, spatial_neighbors=min(options.spatial_neighbors, len(names) - 1), max_distance_m=10.0)
    else:
        colmap.match(partial)
    timings["matching_s"] = time.perf_counter() - started
    partial.replace(database)
    write_record(record, key)
    return database


def reconstruct(capture_dir: Path, run_dir: Path, options: ReconstructOptions = ReconstructOptions()) -> Path:
    """Run the stage; returns ``run_dir / 'reconstruction'``."""
    capture = read_capture(capture_dir)
    out = Path(run_dir) / "reconstruction"
    report_path = out / "reconstruction.json"
    marker_file = options.markers or capture.folder / "markers.json"
    if not Path(marker_file).is_file():
        raise InputFileError(f"no marker layout: {marker_file} does not exist; pass the tag family, size and layout "
                             "as a markers.json (see weldmap/io/markers.py)")
    n_posed = sum(p.name in capture.poses_world_cam for p in capture.images)
    if options.mapper == "known_poses" and n_posed < MIN_IMAGES:
        found = "does not exist" if not capture.poses_world_cam else f"gives {n_posed} of the images' poses"
        raise InputFileError(f"the known_poses mapper needs the poses of at least {MIN_IMAGES} images, and "
                             f"{capture.folder / 'poses.json'} {found}: use the incremental mapper (or auto) for "
                             "photos without poses")
    inputs = [*capture.images, Path(marker_file),
              *(p for p in (capture.folder / "cameras.json", capture.folder / "poses.json") if p.is_file())]
    mask_dir = Path(run_dir) / "masks" if options.dense and options.dense_region == "welds" else None
    if mask_dir is not None:
        # the segment stage's report carries its own key: new masks redo the depth maps
        if not (mask_dir / SEGMENT_REPORT).is_file():
            raise InputFileError(f"dense_region 'welds' matches round the weld masks, and {mask_dir / SEGMENT_REPORT} "
                                 f"does not exist: run `weldmap segment {capture.folder} --out {run_dir}` first, or "
                                 "match whole images (dense_region 'image')")
        inputs.append(mask_dir / SEGMENT_REPORT)
    key = stage_key(options, inputs)
    if is_done(report_path, key) and not options.overwrite:
        return out
    if options.overwrite and out.exists():
        shutil.rmtree(out)
    elif out.exists():  # interrupted, failed or made from other input: redone, keeping a database that still fits
        for entry in out.iterdir():
            if entry.name not in (DATABASE, DATABASE_RECORD):
                shutil.rmtree(entry) if entry.is_dir() else entry.unlink()
    out.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    size_px = check_images(capture)
    layout = MarkerLayout.from_json(marker_file)
    camera = capture.camera_of(capture.images[0])
    names = [p.name for p in capture.images]
    use_priors = options.use_pose_priors and bool(capture.poses_world_cam)
    database = _features_and_matches(capture, names, camera, size_px, options, use_priors, out, timings)

    started = time.perf_counter()
    refine = options.refine_intrinsics if options.refine_intrinsics is not None else camera is None
    mapper = options.mapper if options.mapper != "auto" else "known_poses" if n_posed >= MIN_IMAGES else "incremental"
    if mapper == "known_poses":
        models = colmap.map_known_poses(database, capture.folder / "images", out / "models", capture.poses_world_cam,
                                        refine, options.mapping_threads)
    elif mapper == "incremental":
        models = colmap.map_incremental(database, capture.folder / "images", out / "models", refine, options.seed,
                                        options.mapping_threads)
    else:
        models = colmap.map_global(database, capture.folder / "images", out / "models", refine, options.seed)
    timings["mapping_s"] = time.perf_counter() - started
    if not models:
        raise WeldmapError(f"COLMAP registered no images of {capture.folder}: the views share too little texture or "
                           "overlap; use more views or a smaller orbit step")
    model = models[0]
    weak = colmap.drop_weakly_posed(model)
    if weak:
        warnings.warn(f"left out {len(weak)} image(s) whose pose rests on fewer than {colmap.MIN_POSE_POINTS} "
                      f"points of the model: {weak}", stacklevel=2)
    photo_posed = colmap.registered_images(model)
    known_posed, known_residual_m = [], float("nan")
    if options.pose_left_out and mapper != "known_poses" and capture.poses_world_cam:
        model, known_posed, known_residual_m = colmap.add_known_poses(
            model, database, capture.folder / "images", out / "models" / "known_poses", capture.poses_world_cam,
            options.mapping_threads)
        if known_residual_m > colmap.MAX_KNOWN_POSE_RESIDUAL_M:
            warnings.warn(f"poses.json disagrees with the photos' poses by {known_residual_m * 1000:.1f} mm (RMS over "
                          "the camera centres): the images the mapper left out stay out; check that poses.json "
                          "belongs to these images", stacklevel=2)
    registered = colmap.registered_images(model)
    if len(models) > 1:
        others = [sorted(colmap.registered_images(m)) for m in models[1:]]
        warnings.warn(f"the reconstruction split into {len(models)} models; keeping the largest "
                      f"({len(registered)} images); left out: {others}", stacklevel=2)
    missing = sorted(set(names) - set(registered))
    if len(registered) < MIN_IMAGES:
        raise WeldmapError(f"only {len(registered)} of {len(names)} images registered; the views share too little "
                           "overlap; use more views or a smaller orbit step")

    started = time.perf_counter()
    detections = _detect_all(capture, layout, out, options.overwrite)
    if not any(d.corners_px for d in detections):
        raise WeldmapError(f"no AprilTag ({layout.family}) is visible in any of the {len(names)} images; the metric "
                           "frame needs the marker sheets in view")
    # the frame rests on the photos' own poses alone
    corners = triangulate_tag_corners(detections, photo_posed)
    fit = fit_marker_frame(corners, layout)
    timings["marker_frame_s"] = time.perf_counter() - started

    colmap.transform(model, fit.T_marker_model)
    colmap.write_model(model, out / "sparse")
    in_marker = colmap.registered_images(model)
    xyz, rgb = colmap.points_world(model)
    _write_ply(out / "points.ply", xyz, rgb)
    cams = {name: img.camera for name, img in in_marker.items()}
    write_cameras_json(_unique_cameras(cams), out / "cameras.json")
    (out / "poses.json").write_text(json.dumps({
        "frame": layout.frame, "convention": "T_world_cam: OpenCV camera to the marker frame, metres",
        "poses": {name: {"T_world_cam": img.T_world_cam.round(10).tolist()} for name, img in in_marker.items()}},
        indent=1) + "\n")
    dense_report = {}
    if options.dense:
        started = time.perf_counter()
        dense_report = _dense(capture, in_marker, xyz, out, mask_dir)
        timings["dense_s"] = time.perf_counter() - started
    report = {
        "n_images": len(names), "n_registered": len(registered), "unregistered": missing,
        "posed_from_poses_json": known_posed,
        "poses_json_residual_mm": None if not np.isfinite(known_residual_m) else known_residual_m * 1000,
        "n_models": len(models), "mean_reprojection_error_px": colmap.mean_reprojection_error_px(model),
        "n_points": int(len(xyz)), "matching": "spatial (pose priors)" if use_priors else "exhaustive",
        "mapper": mapper, "intrinsics": "refined" if refine else "from cameras.json",
        "marker_frame": {"frame": layout.frame, "scale": fit.scale, "residual_mm": fit.residual_mm,
                         "tags_used": list(fit.used), "tags_rejected": list(fit.rejected),
                         "unknown_tag_ids": list(fit.unknown_ids),
                         "tag_residual_mm": {str(k): v for k, v in fit.tag_residual_mm.items()}},
        "dense": dense_report,
        "options": json.loads(json.dumps(asdict(options), default=str)), "timings": timings,
    }
    write_record(report_path, report, key)
    return out


def _patch_match(capture: Capture, images: dict[str, RegisteredImage], out: Path, options: DenseOptions) -> dict:
    """Depth maps from COLMAP's PatchMatch stereo (with CUDA), in each image's own undistorted
    geometry (``depth/``), and their fused cloud."""
    maps = colmap.patch_match_depth(out / "sparse", capture.folder / "images", out / "patch_match", sorted(images))
    fusion = VoxelFusion(DENSE_VOXEL_M)
    for name, (depth, camera) in maps.items():
        _keep_depth_map(resample_depth(depth, camera, images[name].camera), images[name], out, options, fusion)
    skipped = {name: "PatchMatch gave no depth map" for name in sorted(set(images) - set(maps))}
    return {"n_depth_maps": len(maps), "skipped": skipped, "n_points": _write_dense_cloud(fusion, out),
            "method": "COLMAP PatchMatch stereo (CUDA), geometric consistency"}


DENSE_VOXEL_M = 0.001
"""The fused cloud's voxel: finer than the stereo noise."""


def _keep_depth_map(depth_m: np.ndarray, image: RegisteredImage, out: Path, options: DenseOptions,
                    fusion: VoxelFusion) -> None:
    """One view's depth map written to ``depth/`` and its points added to the fused cloud."""
    write_depth_png(depth_m, out / "depth" / f"{Path(image.name).stem}.png")
    # pixels no more than half a voxel apart, which leaves each voxel several: at 1920 px the
    # surfaces near the camera cost a quarter as much
    fusion.add(backproject(drop_depth_edges(depth_m, options.edge_jump_ratio, options.edge_band_px), image,
                           spacing_m=0.5 * DENSE_VOXEL_M))


def _write_dense_cloud(fusion: VoxelFusion, out: Path) -> int:
    """The fused cloud, its stray points left out, as ``dense.ply``; returns its size."""
    import open3d as o3d

    points, _ = fusion.points_and_counts()
    if not len(points):
        return 0
    # the voxels come ordered along the grid, which makes the filter's neighbour search two to
    # three times faster than on the same points unordered
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud, _ = cloud.remove_statistical_outlier(nb_neighbors=20, std_ratio=2.0)
    o3d.io.write_point_cloud(str(out / "dense.ply"), cloud)
    return len(cloud.points)


def _depths_in_view(points_m: np.ndarray, image: RegisteredImage) -> np.ndarray:
    """Camera depths (m) of the points in front of the camera that fall inside its image."""
    cam = image.to_camera(points_m)
    cam = cam[cam[:, 2] > 0]
    u, v = image.camera.project(cam).T
    inside = (u >= 0) & (u < image.camera.width_px) & (v >= 0) & (v < image.camera.height_px)
    return cam[inside, 2]


def _stereo_pair(name: str, images: dict[str, RegisteredImage], sparse_xyz: np.ndarray,
                 options: DenseOptions) -> StereoPair | str:
    """The pair one image's depth map comes from, or why it has none."""
    z = _depths_in_view(sparse_xyz, images[name])
    if len(z) < 20:
        return "too few sparse points in the camera's view"
    partner = choose_partner(name, images, float(np.median(z)), options)
    if partner is None:
        return "no neighbour close and parallel enough for stereo"
    # SGBM's cost grows with the disparities it searches: the depths of all the image sees, not
    # of every point in front of the camera; all of them, since the top of a tall part can be
    # the nearest hundredth of its points and out of range is matched wrong, not left unknown
    return StereoPair(name, partner, (0.95 * float(z.min()), 1.05 * float(z.max())))


def stereo_pairs(images: dict[str, RegisteredImage], sparse_xyz: np.ndarray, options: DenseOptions
                 ) -> dict[str, StereoPair | str]:
    """Every image's stereo pair (or why it has none), by image name."""
    return {name: _stereo_pair(name, images, sparse_xyz, options) for name in sorted(images)}


def _stereo_maps(capture: Capture, pair: StereoPair, both: bool, images: dict[str, RegisteredImage],
                 options: DenseOptions, welds: dict[str, np.ndarray] | None) -> dict[str, np.ndarray] | str:
    """The depth maps of a pair's view (and of its partner where ``both``), or why there are none;
    at full scale only round the welds, and the rest at the coarser scale, where ``welds`` holds
    the views' weld pixels."""
    ref, other = images[pair.name], images[pair.partner]
    folder = capture.folder / "images"
    pixels = cv2.imread(str(folder / pair.name)), cv2.imread(str(folder / pair.partner))
    weld_masks = None if welds is None else (welds[pair.name], welds[pair.partner])

    def maps_of(options: DenseOptions, masks: tuple[np.ndarray, np.ndarray] | None) -> dict[str, np.ndarray]:
        points = stereo_points(*pixels, ref, other, pair.depth_range_m, options, masks)
        maps = {pair.name: depth_map(points, ref, options)}
        if both:
            maps[pair.partner] = depth_map(points, other, options, source=ref)
        return maps

    try:
        (first, _), *band = pair_matches(ref, options, weld_masks)
        # the whole views (at the coarser scale beside weld masks, its gaps between points closed),
        # the band at full scale over them
        spread_px = 0 if weld_masks is None else int(np.ceil(1.0 / matching_scale(ref, first))) - 1
        maps = {name: nearer_filled(depth, spread_px) for name, depth in maps_of(first, None).items()}
        for fine_options, masks in band:
            for name, fine in maps_of(fine_options, masks).items():
                maps[name] = np.where(np.isfinite(fine), fine, maps[name])
        return maps
    except ValueError as err:
        return str(err)


def _dense(capture: Capture, images: dict[str, RegisteredImage], sparse_xyz: np.ndarray, out: Path,
           mask_dir: Path | None) -> dict:
    """Depth maps in ``depth/`` (uint16, 0.1 mm, undistorted geometry) and their fused cloud
    ``dense.ply``: COLMAP's PatchMatch where pycolmap has CUDA, else semi-global matching, one
    pair per core at a time (OpenCV's four-path SGBM keeps only part of a second core busy),
    round the welds of the masks in ``mask_dir`` where given."""
    options = DenseOptions()
    (out / "depth").mkdir(exist_ok=True)
    if colmap.has_cuda():
        return _patch_match(capture, images, out, options)
    welds = None if mask_dir is None else weld_pixels(mask_dir, sorted(images), options.weld_band_probability)
    pairs = stereo_pairs(images, sparse_xyz, options)
    skipped = {name: why for name, why in pairs.items() if isinstance(why, str)}
    jobs = pairs_to_match(pairs)
    fusion, n_maps = VoxelFusion(DENSE_VOXEL_M), 0
    with ThreadPoolExecutor(len(os.sched_getaffinity(0))) as pool:
        results = pool.map(lambda job: _stereo_maps(capture, *job, images, options, welds), jobs)
        for (pair, both), result in zip(jobs, results):
            if isinstance(result, str):
                skipped.update({name: result for name in ((pair.name, pair.partner) if both else (pair.name,))})
                continue
            for name, depth in result.items():
                _keep_depth_map(depth, images[name], out, options, fusion)
            n_maps += len(result)
    region = {"region": "image"} if welds is None else {"region": "welds", "weld_band_mm": options.weld_band_m * 1000,
                                                        "context_scale_ratio": options.context_scale_ratio}
    return {"n_depth_maps": n_maps, "skipped": skipped, "n_points": _write_dense_cloud(fusion, out),
            "method": f"OpenCV SGBM on rectified pairs ({options.aggregation} aggregation), each pair matched once",
            **region}


def _unique_cameras(cams: dict[str, PinholeCamera]) -> dict[str, PinholeCamera]:
    """One entry when every image shares the camera (as cameras.json holds for a capture)."""
    distinct = {c for c in cams.values()}
    return {"camera": next(iter(distinct))} if len(distinct) == 1 else {Path(n).stem: c for n, c in cams.items()}


def _write_ply(path: Path, xyz: np.ndarray, rgb: np.ndarray) -> None:
    import open3d as o3d

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))
    if len(rgb):
        cloud.colors = o3d.utility.Vector3dVector(rgb.astype(float) / 255.0)
    o3d.io.write_point_cloud(str(path), cloud)
