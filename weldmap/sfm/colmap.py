"""Every pycolmap call of the pipeline, so that its changing API is met in one place.

Conventions at this boundary: COLMAP stores camera-from-world (``cam_from_world``), its
cameras look down +z with +y down (as OpenCV), and its quaternions are xyzw. Functions here
hand out T_world_cam matrices (camera to world, 4x4) so the rest of weldmap never sees them.
"""

from __future__ import annotations

import shutil
import sqlite3
from concurrent.futures import ThreadPoolExecutor
from contextlib import closing
from pathlib import Path

import numpy as np
import pycolmap

from weldmap.errors import WeldmapError
from weldmap.io.camera import PinholeCamera
from weldmap.io.views import RegisteredImage

# COLMAP puts the centre of the top-left pixel at (0.5, 0.5), OpenCV (and weldmap) at (0, 0):
# principal points cross this boundary shifted by half a pixel
COLMAP_PIXEL_OFFSET = 0.5


def _opencv_params(camera: PinholeCamera) -> str:
    k1, k2, p1, p2 = (list(camera.distortion) + [0.0] * 4)[:4]
    cx, cy = camera.cx_px + COLMAP_PIXEL_OFFSET, camera.cy_px + COLMAP_PIXEL_OFFSET
    return ",".join(f"{v:.12g}" for v in (camera.fx_px, camera.fy_px, cx, cy, k1, k2, p1, p2))


def extract_sift(database: Path, image_dir: Path, image_names: list[str], camera: PinholeCamera | None,
                 max_image_size: int = 3200, num_threads: int = -1, first_octave: int = -1) -> None:
    """SIFT features of the named images into the database; one shared camera. first_octave -1
    starts on the images upsampled twice (COLMAP's default), 0 on the images themselves.

    With a known camera the OPENCV model is set from it (k3 must be zero: COLMAP's OPENCV
    model has four distortion terms); otherwise COLMAP guesses from the image size. The images
    enter the database first, one by one in the order of their names (COLMAP sorts them):
    threaded extraction would number them in the order its threads finish, and matching and mapping follow those numbers (two
    runs on one capture put camera centres 0.14 mm apart).
    """
    reader = pycolmap.ImageReaderOptions()
    if camera is not None:
        if len(camera.distortion) > 4 and abs(camera.distortion[4]) > 0:
            raise WeldmapError(f"distortion k3 = {camera.distortion[4]} is not supported by COLMAP's OPENCV model; "
                               "calibrate with k1, k2, p1, p2 only")
        reader.camera_model = "OPENCV"
        reader.camera_params = _opencv_params(camera)
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.max_image_size = max_image_size
    extraction.sift.first_octave = first_octave
    extraction.num_threads = num_threads
    extraction.use_gpu = False
    pycolmap.Database.open(database).close()  # import_images needs the file
    pycolmap.import_images(database, image_dir, camera_mode=pycolmap.CameraMode.SINGLE, image_names=image_names,
                           options=reader)
    pycolmap.extract_features(database, image_dir, image_names=image_names, camera_mode=pycolmap.CameraMode.SINGLE,
                              reader_options=reader, extraction_options=extraction, device=pycolmap.Device.cpu)


def write_position_priors(database: Path, positions_m: dict[str, np.ndarray], sigma_m: float) -> int:
    """Robot-reported camera centres as COLMAP pose priors (for spatial matching); returns how many."""
    db = pycolmap.Database.open(database)
    try:
        written = 0
        if db.num_pose_priors() > 0:  # written by an earlier run of the stage
            return 0
        for image in db.read_all_images():
            if image.name not in positions_m:
                continue
            prior = pycolmap.PosePrior()
            prior.position = np.asarray(positions_m[image.name], float)
            prior.position_covariance = np.eye(3) * sigma_m**2
            prior.coordinate_system = pycolmap.PosePriorCoordinateSystem.CARTESIAN
            prior.corr_data_id = image.data_id
            db.write_pose_prior(prior)
            written += 1
        return written
    finally:
        db.close()


MATCHING_PARTS = 2
"""The pairs are matched by this many matchers at once, each on one thread and its own copy of the
database, the pairs dealt out in turn. COLMAP's threaded matcher verifies pairs in an order that
varies from run to run (each thread draws the RANSAC samples of the pairs it takes from its own
generator), and the mapping that follows varies with it (camera centres by 0.1-0.2 mm); a
matcher on one thread sees its pairs in the order given, so the same images give the same
matches and model on any machine. A fixed count, not one per core: the pairs a matcher gets
decide its draws."""


def image_pairs(database: Path, spatial_neighbors: int | None = None, max_distance_m: float = 1.0
                ) -> list[tuple[str, str]]:
    """The image pairs (by name) COLMAP's pairing gives: all of them, or each image with its nearest
    spatial_neighbors by pose prior within max_distance_m; each pair once, in the pairing's order."""
    db = pycolmap.Database.open(database)
    try:
        names = {image.image_id: image.name for image in db.read_all_images()}
        if spatial_neighbors is None:
            generator = pycolmap.ExhaustivePairGenerator(pycolmap.ExhaustivePairingOptions(), db)
        else:
            pairing = pycolmap.SpatialPairingOptions()
            pairing.max_num_neighbors = spatial_neighbors
            pairing.max_distance = max_distance_m
            pairing.ignore_z = False
            generator = pycolmap.SpatialPairGenerator(pairing, db)
        pairs = generator.all_pairs()
    finally:
        db.close()
    seen: set[frozenset] = set()
    unique = []
    for a, b in pairs:
        if a != b and frozenset((a, b)) not in seen:
            seen.add(frozenset((a, b)))
            unique.append((names[a], names[b]))
    return unique


def _match_listed(database: Path, pairs: list[tuple[str, str]], pairs_file: Path) -> None:
    pairs_file.write_text("".join(f"{a} {b}\n" for a, b in pairs))
    matching = pycolmap.FeatureMatchingOptions()
    matching.use_gpu = False
    matching.num_threads = 1
    listed = pycolmap.ImportedPairingOptions()
    listed.match_list_path = pairs_file
    pycolmap.match_image_pairs(database, matching_options=matching, pairing_options=listed,
                               device=pycolmap.Device.cpu)


def match(database: Path, spatial_neighbors: int | None = None, max_distance_m: float = 1.0,
          parts: int = MATCHING_PARTS) -> None:
    """SIFT matching and geometric verification of image_pairs(database, spatial_neighbors,
    max_distance_m), by `parts` matchers at once (MATCHING_PARTS); their matches and verified
    geometries are merged into the database."""
    pairs = image_pairs(database, spatial_neighbors, max_distance_m)
    if not pairs:
        raise WeldmapError(f"{database} holds no pair of images to match: it needs at least two images"
                           + ("" if spatial_neighbors is None else f" within {max_distance_m} m of each other"))
    shares = [share for share in (pairs[k::parts] for k in range(max(parts, 1))) if share]
    copies = [database.with_name(f".{database.name}.part{k}") for k in range(len(shares))]
    lists = [database.with_name(f".{database.name}.pairs{k}.txt") for k in range(len(shares))]
    try:
        for copy in copies:
            shutil.copyfile(database, copy)
        # pycolmap lets the GIL go while it matches: the matchers run at once
        with ThreadPoolExecutor(len(shares)) as pool:
            list(pool.map(_match_listed, copies, shares, lists))
        with closing(sqlite3.connect(database)) as merged:
            for copy in copies:
                merged.execute("ATTACH DATABASE ? AS part", (str(copy),))
                for table in ("matches", "two_view_geometries"):  # COLMAP's tables, keyed by pair
                    merged.execute(f"INSERT INTO {table} SELECT * FROM part.{table}")
                merged.commit()
                merged.execute("DETACH DATABASE part")
    finally:
        for path in (*copies, *lists):
            path.unlink(missing_ok=True)


MAPPING_THREADS = 1
"""On more threads the bundle adjustments sum in varying order and the model differs from run to
run in the last digits; on one the same database gives the same model to the bit (the default,
``ReconstructOptions.mapping_threads``)."""


def map_incremental(database: Path, image_dir: Path, out_dir: Path, refine_intrinsics: bool,
                    seed: int = 0, num_threads: int = MAPPING_THREADS) -> list[pycolmap.Reconstruction]:
    """Incremental mapping; the models found, largest first. num_threads -1: all cores."""
    options = pycolmap.IncrementalPipelineOptions()
    options.ba_refine_focal_length = refine_intrinsics
    options.ba_refine_principal_point = False
    options.ba_refine_extra_params = refine_intrinsics
    options.random_seed = seed
    options.num_threads = num_threads
    out_dir.mkdir(parents=True, exist_ok=True)
    models = pycolmap.incremental_mapping(database, image_dir, out_dir, options=options)
    return sorted(models.values(), key=lambda r: r.num_reg_images(), reverse=True)


def map_global(database: Path, image_dir: Path, out_dir: Path, refine_intrinsics: bool,
               seed: int = 0) -> list[pycolmap.Reconstruction]:
    """Global structure from motion (rotation averaging, global positioning, bundle adjustment)."""
    options = pycolmap.GlobalPipelineOptions()
    options.random_seed = seed
    ba = options.mapper.bundle_adjustment
    ba.refine_focal_length = refine_intrinsics
    ba.refine_principal_point = False
    ba.refine_extra_params = refine_intrinsics
    out_dir.mkdir(parents=True, exist_ok=True)
    models = pycolmap.global_mapping(database, image_dir, out_dir, options=options)
    return sorted(models.values(), key=lambda r: r.num_reg_images(), reverse=True)


KNOWN_POSE_ROUNDS = 2
"""Triangulation and adjustment alternate this often: the first triangulation (and its outlier
filter) sees the poses' errors, the second the adjusted poses; a third changed nothing on the ci
capture (the same points and seam to the digit)."""


def map_known_poses(database: Path, image_dir: Path, out_dir: Path, T_world_cam: dict[str, np.ndarray],
                    refine_intrinsics: bool, num_threads: int = MAPPING_THREADS) -> list[pycolmap.Reconstruction]:
    """The model of images whose poses are known (camera to world, OpenCV axes: a robot's, through
    its hand-eye calibration): the matches triangulated with the poses held (COLMAP's
    ``triangulate_points``, its retriangulation and point-only adjustments), then a bundle
    adjustment of poses and points, so that the images correct the poses' own errors; twice
    (KNOWN_POSE_ROUNDS). The adjustment fixes no frame (two cameras pin its gauge): the model
    keeps the poses' frame and scale only approximately, and the tags set both afterwards.
    Images without a pose are left unregistered. A list of the one model, as the mappers return
    theirs."""
    model = pycolmap.Reconstruction()
    db = pycolmap.Database.open(database)
    try:
        cameras, rigs = db.read_all_cameras(), db.read_all_rigs()
        images, frames = db.read_all_images(), db.read_all_frames()
    finally:
        db.close()
    # the database's own cameras, rigs, frames and images, so that every id agrees with it (the
    # triangulator loads the database into the model and checks them)
    for camera in cameras:
        model.add_camera(camera)
    for rig in rigs:
        model.add_rig(rig)
    by_id = {image.image_id: image for image in images}
    posed = []
    for frame in frames:
        ids = [data.id for data in frame.image_ids]
        name = by_id[ids[0]].name if len(ids) == 1 else None
        if name in T_world_cam:
            # a trivial rig (one camera, as import_images makes): the rig's pose is the camera's
            frame.rig_from_world = pycolmap.Rigid3d(np.ascontiguousarray(np.linalg.inv(T_world_cam[name])[:3, :]))
            posed.append(frame.frame_id)
        model.add_frame(frame)
    for image in images:
        model.add_image(image)
    for frame_id in posed:
        model.register_frame(frame_id)
    if len(posed) < 2:
        return []
    options = pycolmap.IncrementalPipelineOptions()
    options.num_threads = num_threads
    adjustment = pycolmap.BundleAdjustmentOptions()
    adjustment.refine_focal_length = refine_intrinsics
    adjustment.refine_principal_point = False
    adjustment.refine_extra_params = refine_intrinsics
    adjustment.print_summary = False
    adjustment.ceres.solver_options.num_threads = num_threads
    out_dir.mkdir(parents=True, exist_ok=True)
    for _ in range(KNOWN_POSE_ROUNDS):
        model = pycolmap.triangulate_points(model, database, image_dir, out_dir, clear_points=True, options=options,
                                            refine_intrinsics=False)
        pycolmap.bundle_adjustment(model, adjustment)
    return [model]


MAX_KNOWN_POSE_RESIDUAL_M = 0.005
"""The known poses carry left-out images into a model only where the similarity from the known
camera centres to the model's fits them within this (RMS, in the known poses' frame): a robot's
hand-eye error is about a millimetre; centimetres mean the poses describe another session."""


def add_known_poses(model: pycolmap.Reconstruction, database: Path, image_dir: Path, out_dir: Path,
                    T_world_cam: dict[str, np.ndarray], num_threads: int = MAPPING_THREADS
                    ) -> tuple[pycolmap.Reconstruction, list[str], float]:
    """The model with the images a mapper left out whose poses are known (camera to world, OpenCV
    axes: a robot's) registered too: their poses carried into the model's frame by the similarity
    that maps the registered images' known centres onto the model's, then the matches triangulated
    with every pose held (COLMAP's point triangulator, which adjusts points only). Held, not
    adjusted: a view tied to the rest by a few matches a neighbour drifts in a bundle adjustment,
    while a carried pose is as good as the known poses agree with the model. Returns the model,
    the names added and the similarity's RMS residual (m, in the known poses' frame; NaN where
    fewer than 3 registered images have a known pose); nothing is added where that exceeds
    MAX_KNOWN_POSE_RESIDUAL_M."""
    registered = {image.name: image for image in model.images.values() if image.has_pose}
    shared = [name for name in registered if name in T_world_cam]
    if len(shared) < 3:
        return model, [], float("nan")
    known_m = np.array([T_world_cam[name][:3, 3] for name in shared])
    model_m = np.array([registered[name].projection_center() for name in shared])
    T_model_world = fit_similarity(known_m, model_m)
    scale = float(np.cbrt(np.linalg.det(T_model_world[:3, :3])))
    residual_m = float(np.sqrt(np.mean(np.sum((known_m @ T_model_world[:3, :3].T + T_model_world[:3, 3] - model_m)
                                              ** 2, axis=1))) / scale)
    if residual_m > MAX_KNOWN_POSE_RESIDUAL_M:
        return model, [], residual_m
    db = pycolmap.Database.open(database)
    try:
        images, frames = db.read_all_images(), db.read_all_frames()
    finally:
        db.close()
    by_id = {image.image_id: image for image in images}
    R_model_world = T_model_world[:3, :3] / scale
    added = []
    for frame in frames:
        ids = [data.id for data in frame.image_ids]
        name = by_id[ids[0]].name if len(ids) == 1 else None
        if name is None or name in registered or name not in T_world_cam:
            continue
        R_model_cam = R_model_world @ T_world_cam[name][:3, :3]
        centre_model = T_model_world[:3, :3] @ T_world_cam[name][:3, 3] + T_model_world[:3, 3]
        # COLMAP keeps world-to-camera: the rig's (a trivial rig: the camera's) pose is the inverse
        rig_from_world = pycolmap.Rigid3d(np.ascontiguousarray(np.column_stack([R_model_cam.T,
                                                                                -R_model_cam.T @ centre_model])))
        if model.exists_frame(frame.frame_id):  # deregistered as weakly posed
            model.frame(frame.frame_id).rig_from_world = rig_from_world
        else:
            frame.rig_from_world = rig_from_world
            model.add_frame(frame)
            model.add_image(by_id[ids[0]])
        model.register_frame(frame.frame_id)
        added.append(name)
    if added:
        options = pycolmap.IncrementalPipelineOptions()
        options.num_threads = num_threads
        out_dir.mkdir(parents=True, exist_ok=True)
        model = pycolmap.triangulate_points(model, database, image_dir, out_dir, clear_points=False,
                                            options=options, refine_intrinsics=False)
    return model, sorted(added), residual_m


MIN_POSE_POINTS = pycolmap.IncrementalPipelineOptions().mapper.abs_pose_min_num_inliers
"""A registered image whose pose rests on fewer 3D points than this (30) is left out of the model:
the incremental mapper's own least (``abs_pose_min_num_inliers``), below which it registers none,
while the global mapper, which places every view of its view graph at once, placed one view of the
ci capture of the tube on 2 points, 425 mm from where it was (the other 27 within 0.5 mm)."""


def drop_weakly_posed(reconstruction: pycolmap.Reconstruction, min_points: int = MIN_POSE_POINTS) -> list[str]:
    """Deregister the images whose pose rests on fewer than min_points 3D points; their names."""
    weak = [image for image in reconstruction.images.values() if image.has_pose and image.num_points3D < min_points]
    for image in weak:
        reconstruction.deregister_frame(image.frame_id)
    return sorted(image.name for image in weak)


def registered_images(reconstruction: pycolmap.Reconstruction) -> dict[str, RegisteredImage]:
    out = {}
    for image in reconstruction.images.values():
        if not image.has_pose:
            continue
        cam = reconstruction.cameras[image.camera_id]
        # cam_from_world maps world to camera: invert it into T_world_cam
        T_cam_world = np.eye(4)
        T_cam_world[:3, :] = image.cam_from_world().matrix()
        T_world_cam = np.linalg.inv(T_cam_world)
        fx, fy, cx, cy, *dist = _camera_params(cam)
        out[image.name] = RegisteredImage(image.name, T_world_cam,
                                          PinholeCamera(cam.width, cam.height, fx, fy, cx, cy, tuple(dist)))
    return out


def _camera_params(cam: pycolmap.Camera) -> list[float]:
    """(fx, fy, cx, cy, k1, k2, p1, p2, k3) of a COLMAP camera, whatever its model, with the
    principal point in OpenCV's pixel convention."""
    model = cam.model.name
    p = list(cam.params)
    centre = (2, 3) if model in ("OPENCV", "PINHOLE") else (1, 2)
    for i in centre:
        p[i] -= COLMAP_PIXEL_OFFSET
    if model == "OPENCV":
        return p[:4] + p[4:8] + [0.0]
    if model == "PINHOLE":
        return p[:4] + [0.0] * 5
    if model in ("SIMPLE_PINHOLE",):
        return [p[0], p[0], p[1], p[2]] + [0.0] * 5
    if model == "SIMPLE_RADIAL":
        return [p[0], p[0], p[1], p[2], p[3]] + [0.0] * 4
    if model == "RADIAL":
        return [p[0], p[0], p[1], p[2], p[3], p[4]] + [0.0] * 3
    raise WeldmapError(f"COLMAP camera model {model} is not handled; use OPENCV, PINHOLE or a radial model")


def mean_reprojection_error_px(reconstruction: pycolmap.Reconstruction) -> float:
    return float(reconstruction.compute_mean_reprojection_error())


def points_world(reconstruction: pycolmap.Reconstruction) -> tuple[np.ndarray, np.ndarray]:
    """Sparse points (N, 3) and their colours (N, 3) uint8."""
    pts = reconstruction.points3D
    if not pts:
        return np.zeros((0, 3)), np.zeros((0, 3), np.uint8)
    xyz = np.array([p.xyz for p in pts.values()])
    rgb = np.array([p.color for p in pts.values()], dtype=np.uint8)
    return xyz, rgb


def estimate_similarity(source: np.ndarray, target: np.ndarray, max_error_m: float) -> np.ndarray:
    """Robust similarity target ~ s R source + t by LO-RANSAC; a 4x4 matrix whose rotation block carries the scale."""
    options = pycolmap.RANSACOptions()
    options.max_error = max_error_m
    # 4.2 returns a dict (tgt_from_src, num_inliers, inlier_mask), or None when nothing fits
    result = pycolmap.estimate_sim3d_robust(np.asarray(source, float), np.asarray(target, float), options)
    if result is None:
        raise WeldmapError("no similarity transform fits the tag corners; the marker file may not match the print")
    T = np.eye(4)
    T[:3, :] = result["tgt_from_src"].matrix()
    return T


def fit_similarity(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Least-squares similarity target ~ s R source + t over all points (no outlier rejection)."""
    sim = pycolmap.estimate_sim3d(np.asarray(source, float), np.asarray(target, float))
    if sim is None:
        raise WeldmapError("the similarity fit of the tag corners is degenerate (collinear corners?)")
    T = np.eye(4)
    T[:3, :] = sim.matrix()
    return T


def transform(reconstruction: pycolmap.Reconstruction, T_new_old: np.ndarray) -> None:
    """Apply a similarity (4x4, scale in the rotation block) to the whole model, in place."""
    reconstruction.transform(pycolmap.Sim3d(np.ascontiguousarray(T_new_old[:3, :])))


def write_model(reconstruction: pycolmap.Reconstruction, out_dir: Path) -> None:
    """COLMAP's binary model (cameras.bin, images.bin, points3D.bin, ...), readable by COLMAP."""
    out_dir.mkdir(parents=True, exist_ok=True)
    reconstruction.write(out_dir)


def read_model(model_dir: Path) -> pycolmap.Reconstruction:
    return pycolmap.Reconstruction(model_dir)


def has_cuda() -> bool:
    """Whether this pycolmap was built with CUDA (PatchMatch stereo needs it)."""
    return bool(pycolmap.has_cuda)


def read_dense_array(path: Path) -> np.ndarray:
    """A COLMAP dense array (depth or normal map, ``*.bin``): an ASCII header ``width&height&channels&``
    then float32 values in column-major order; (H, W) or (H, W, C)."""
    raw = Path(path).read_bytes()
    fields, end = [], 0
    for _ in range(3):
        stop = raw.index(b"&", end)
        fields.append(int(raw[end:stop]))
        end = stop + 1
    width, height, channels = fields
    values = np.frombuffer(raw, np.float32, offset=end)
    if values.size != width * height * channels:
        raise WeldmapError(f"{path} holds {values.size} values for a {width}x{height}x{channels} map: truncated")
    array = values.reshape((width, height, channels), order="F").transpose(1, 0, 2)
    return array[..., 0] if channels == 1 else array


def patch_match_depth(sparse_dir: Path, image_dir: Path, workspace: Path, image_names: list[str]
                      ) -> dict[str, tuple[np.ndarray, PinholeCamera]]:
    """COLMAP's PatchMatch stereo (CUDA only) on the model in sparse_dir: per image its
    geometric-consistency depth map (H, W) in metres (NaN where unknown) and the undistorted
    pinhole camera it is in (COLMAP's undistortion changes the intrinsics), in OpenCV's pixel
    convention. The pose of each image is the model's."""
    pycolmap.undistort_images(workspace, sparse_dir, image_dir, image_names=image_names)
    options = pycolmap.PatchMatchOptions()
    options.geom_consistency = True
    pycolmap.patch_match_stereo(workspace, options=options)
    model = pycolmap.Reconstruction(str(Path(workspace) / "sparse"))
    out = {}
    for image in model.images.values():
        path = Path(workspace) / "stereo" / "depth_maps" / f"{image.name}.geometric.bin"
        if not path.is_file():
            continue
        depth = read_dense_array(path)
        cam = model.cameras[image.camera_id]
        fx, fy, cx, cy, *_ = _camera_params(cam)
        out[image.name] = (np.where(depth > 0, depth, np.nan).astype(np.float32),
                           PinholeCamera(cam.width, cam.height, fx, fy, cx, cy))
    return out
