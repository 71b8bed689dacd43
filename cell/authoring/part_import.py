"""A user's part and seam read from their files, checked, and placed on the table.

The part comes as a triangle mesh in the user's CAD frame and units (anything trimesh reads,
or STEP where build123d is installed, which states its own units); the seam as the weld
drawing's joint line, a CSV of ``seam_id,x,y,z`` in the same frame and units. Both are brought into metres and into the
workpiece frame: origin on the table top, z up, the part resting on the table and centred.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import open3d as o3d
import trimesh

from cell.errors import SceneError

UNIT_M = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "in": 0.0254}
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb", ".gltf")
STEP_SUFFIXES = (".step", ".stp")
STEP_TOLERANCE_M = 1e-4  # chordal deviation allowed when a STEP solid is tessellated
MIN_PART_SIZE_M = 0.010  # smaller than this, the units are probably wrong
MAX_SEAM_OFFSET_M = 0.002  # a seam farther than this from the surface is not on this part
SEAM_SPACING_M = 0.0005  # stations of generated beads and of seam.csv


@dataclass(frozen=True)
class Placement:
    """How the part goes onto the table.

    mode: ``as_drawn`` keeps the CAD frame's orientation (z up); ``stable`` turns the part onto
    the face it most probably rests on. Then a turn of yaw_deg about the vertical, and the
    part is lowered onto the table and centred there, shifted by offset_xy_m.
    """

    mode: Literal["as_drawn", "stable"] = "as_drawn"
    yaw_deg: float = 0.0
    offset_xy_m: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class UserSeam:
    """The joint lines, metres, in the workpiece frame: one (N, 3) polyline per seam id, and
    whether each closes on itself."""

    polylines_m: tuple[np.ndarray, ...]
    closed: tuple[bool, ...]
    ids: tuple[int, ...]


def _load_step(path: Path) -> trimesh.Trimesh:
    try:
        from build123d import import_step
    except ImportError as err:
        raise SceneError(f"{path} is a STEP file: reading it needs build123d (pip install 'weld-twin[step]'), "
                         "or export the part as STL, OBJ or PLY") from err
    shape = import_step(str(path))
    # OpenCASCADE reads every STEP file into millimetres, whatever units the file was written in
    vertices, triangles = shape.tessellate(STEP_TOLERANCE_M * 1000.0)
    return trimesh.Trimesh(np.array([tuple(v) for v in vertices]) * UNIT_M["mm"], np.asarray(triangles))


def load_part(path: Path, units: str) -> trimesh.Trimesh:
    """The part as one closed triangle mesh in metres (still in the CAD frame)."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"part file {path} does not exist")
    if units not in UNIT_M:
        raise SceneError(f"unknown units {units!r}; use one of {', '.join(UNIT_M)}")
    suffix = path.suffix.lower()
    if suffix in STEP_SUFFIXES:
        mesh = _load_step(path)
    elif suffix in MESH_SUFFIXES:
        try:
            loaded = trimesh.load(path, force="mesh", process=True)
        except Exception as err:  # trimesh raises many kinds for broken files
            raise SceneError(f"{path} could not be read as a mesh: {err}") from err
        mesh = loaded
    else:
        raise SceneError(f"{path}: unsupported part format {suffix!r}; use one of "
                         f"{', '.join(MESH_SUFFIXES + STEP_SUFFIXES)}")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise SceneError(f"{path} holds no triangles")
    mesh = mesh.copy()
    if suffix not in STEP_SUFFIXES:  # a STEP solid arrives in metres already
        mesh.apply_scale(UNIT_M[units])
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces(height=1e-9))
    mesh.remove_unreferenced_vertices()
    if not mesh.is_watertight:
        open_edges = len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))
        raise SceneError(f"{path} is not a closed surface ({open_edges} edges border a single triangle): the bead, "
                         "the collision proxies and the rendered masks need a solid. Export it as a closed solid, "
                         "or close it (e.g. trimesh.repair.fill_holes, or MeshLab's 'close holes')")
    if not mesh.is_winding_consistent:
        raise SceneError(f"{path} has triangles facing inconsistent ways (non-manifold or flipped faces); "
                         "repair it (e.g. trimesh.repair.fix_winding) and export it again")
    if mesh.volume < 0:
        mesh.invert()
    size = mesh.extents
    if size.max() < MIN_PART_SIZE_M:
        raise SceneError(f"{path} is {size.max() * 1000:.3g} mm across in {units}: smaller than "
                         f"{MIN_PART_SIZE_M * 1000:.0f} mm; are the units right (--units)?")
    return mesh


def placement_transform(mesh: trimesh.Trimesh, placement: Placement) -> np.ndarray:
    """T_workpiece_cad (4, 4): the part resting on z = 0, centred in x and y."""
    T = np.eye(4)
    if placement.mode == "stable":
        poses, probabilities = trimesh.poses.compute_stable_poses(mesh, n_samples=1)
        T = poses[int(np.argmax(probabilities))]
    yaw = np.deg2rad(placement.yaw_deg)
    Rz = np.eye(4)
    Rz[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    T = Rz @ T
    v = trimesh.transform_points(mesh.vertices, T)
    lo, hi = v.min(axis=0), v.max(axis=0)
    shift = np.eye(4)
    shift[:3, 3] = [-(lo[0] + hi[0]) / 2 + placement.offset_xy_m[0], -(lo[1] + hi[1]) / 2 + placement.offset_xy_m[1],
                    -lo[2]]
    return shift @ T


def write_user_seam(polylines: tuple[np.ndarray, ...], path: Path) -> None:
    """A seam CSV as ``read_user_seam`` reads it: ``seam_id,x,y,z``, seam k being polylines[k]."""
    rows = [f"{k},{x:.7f},{y:.7f},{z:.7f}" for k, line in enumerate(polylines) for x, y, z in line]
    Path(path).write_text("seam_id,x,y,z\n" + "\n".join(rows) + "\n")


def read_user_seam(path: Path, units: str, T_workpiece_cad: np.ndarray) -> UserSeam:
    """The seam CSV (``seam_id,x,y,z``, CAD frame and units) in the workpiece frame, metres."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"seam file {path} does not exist")
    lines = [line for line in path.read_text().splitlines() if line.strip()]
    header = [h.strip() for h in lines[0].split(",")] if lines else []
    if header[:4] != ["seam_id", "x", "y", "z"]:
        raise SceneError(f"{path} must start with the header seam_id,x,y,z (found {lines[0] if lines else 'nothing'})")
    try:
        table = np.array([[float(v) for v in line.split(",")[:4]] for line in lines[1:]], float).reshape(-1, 4)
    except ValueError as err:
        raise SceneError(f"{path} has a row that is not four numbers: {err}") from err
    if not np.isfinite(table).all():
        raise SceneError(f"{path} has NaN or infinite coordinates")
    ids, polylines, closed = [], [], []
    for seam_id in dict.fromkeys(table[:, 0].astype(int)):
        pts = table[table[:, 0].astype(int) == seam_id, 1:] * UNIT_M[units]
        pts = trimesh.transform_points(pts, T_workpiece_cad)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
        pts = pts[keep]
        length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        if len(pts) < 2 or length < 0.005:
            raise SceneError(f"{path}: seam {seam_id} has {len(pts)} distinct points over {length * 1000:.1f} mm; "
                             "a seam needs at least two points 5 mm apart")
        gap = float(np.linalg.norm(pts[0] - pts[-1]))
        is_loop = gap < 0.05 * length and gap < 0.01
        if is_loop and gap < 1e-9:
            pts = pts[:-1]
        ids.append(int(seam_id))
        polylines.append(pts)
        closed.append(bool(is_loop))
    return UserSeam(tuple(polylines), tuple(closed), tuple(ids))


def raycasting_scene(mesh: trimesh.Trimesh) -> o3d.t.geometry.RaycastingScene:
    """Open3D's ray casting and distance queries over the mesh (float32, as Open3D keeps them)."""
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                        o3d.core.Tensor(mesh.faces.astype(np.uint32)))
    return scene


def distance_to_surface_m(mesh: trimesh.Trimesh, points_m: np.ndarray) -> np.ndarray:
    """Unsigned distance (N,) from points to the mesh surface."""
    query = o3d.core.Tensor(points_m.astype(np.float32))
    return raycasting_scene(mesh).compute_distance(query).numpy().astype(float)


def check_seam_on_part(mesh: trimesh.Trimesh, seam: UserSeam, seam_path: Path) -> None:
    """SceneError where a seam point lies farther than MAX_SEAM_OFFSET_M from the part."""
    scene = raycasting_scene(mesh)
    for seam_id, pts in zip(seam.ids, seam.polylines_m):
        dist = scene.compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy().astype(float)
        worst = int(np.argmax(dist))
        if dist[worst] > MAX_SEAM_OFFSET_M:
            raise SceneError(f"{seam_path}: seam {seam_id} runs {dist[worst] * 1000:.1f} mm from the part's surface "
                             f"at its point {worst} (at most {MAX_SEAM_OFFSET_M * 1000:.0f} mm): is it in the part's "
                             "frame and units, and is the placement the one it was drawn for?")
