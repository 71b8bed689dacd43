"""The MuJoCo cell as rerun entities: one entity per body, nested as the body tree, with its
visual geoms (meshes and primitives) below it; the moving bodies' transforms along a joint log.

Entity paths mirror the frame tree (``world/robot_frame/base/shoulder_link/...``), each body's
transform is relative to its parent, so anything logged below a body (the pipeline's results
below the workpiece) moves with it. Textured materials are drawn in their texture's mean colour.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import rerun as rr

from cell.capture.joint_log import JointStates
from cell.sim.scene import Cell

VISIBLE_GROUPS = (0, 1, 2)  # MuJoCo's viewer shows these by default; group 3 holds collision proxies


@dataclass(frozen=True)
class CellEntities:
    body_paths: dict[int, str]
    """Entity path of every body id (world is ``world``)."""

    def path_of(self, model: mujoco.MjModel, body_name: str) -> str:
        return self.body_paths[model.body(body_name).id]


def body_entity_paths(model: mujoco.MjModel, root: str = "world") -> dict[int, str]:
    paths = {0: root}
    for b in range(1, model.nbody):
        parent = paths[int(model.body_parentid[b])]
        # the last part of a prefixed name (ur5e/base -> base): the nesting already says whose it is
        part = rr.escape_entity_path_part(model.body(b).name.split("/")[-1] or f"body_{b}")
        path = f"{parent}/{part}"
        paths[b] = path if path not in paths.values() else f"{path}_{b}"
    return paths


def _pose(pos: np.ndarray, quat_wxyz: np.ndarray) -> rr.Transform3D:
    return rr.Transform3D(translation=pos, quaternion=rr.Quaternion(xyzw=np.roll(quat_wxyz, -1)))


def _rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    mat = model.geom_matid[g]
    if mat < 0:
        return model.geom_rgba[g]
    rgba = model.mat_rgba[mat].copy()
    tex = model.mat_texid[mat].max()  # any role's texture
    if tex >= 0:
        w, h, nc = model.tex_width[tex], model.tex_height[tex], model.tex_nchannel[tex]
        pixels = model.tex_data[model.tex_adr[tex]:model.tex_adr[tex] + w * h * nc].reshape(-1, nc)
        rgba[:3] *= pixels[:, :3].mean(axis=0) / 255.0
    return rgba


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    face_normals = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]])
    normals = np.zeros_like(vertices)
    for i in range(3):  # area-weighted: the cross product's length is twice the face's area
        np.add.at(normals, faces[:, i], face_normals)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def _geom_archetype(model: mujoco.MjModel, g: int) -> rr.AsComponents | None:
    kind, size = model.geom_type[g], model.geom_size[g]
    colour = (np.clip(_rgba(model, g), 0, 1) * 255).astype(np.uint8)
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        m = model.geom_dataid[g]
        vertices = model.mesh_vert[model.mesh_vertadr[m]:model.mesh_vertadr[m] + model.mesh_vertnum[m]]
        faces = model.mesh_face[model.mesh_faceadr[m]:model.mesh_faceadr[m] + model.mesh_facenum[m]]
        return rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces,
                         vertex_normals=_vertex_normals(vertices, faces), albedo_factor=colour)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[colour], fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_PLANE:
        half = [s if s > 0 else 2.0 for s in size[:2]]  # an infinite plane is drawn 4 m wide
        return rr.Boxes3D(half_sizes=[[half[0], half[1], 1e-4]], colors=[colour], fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[colour], fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]],
                             colors=[colour])
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[colour], fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[colour], fill_mode="solid")
    return None  # height fields and signed distance fields are not drawn


def _relative_poses(model: mujoco.MjModel, data: mujoco.MjData, bodies: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Translation (n, 3) and quaternion wxyz (n, 4) of each body in its parent's frame."""
    pos, quat = np.zeros((len(bodies), 3)), np.zeros((len(bodies), 4))
    for i, b in enumerate(bodies):
        p = model.body_parentid[b]
        R_parent = data.xmat[p].reshape(3, 3)
        pos[i] = R_parent.T @ (data.xpos[b] - data.xpos[p])
        parent_inv = np.zeros(4)
        mujoco.mju_negQuat(parent_inv, data.xquat[p])
        mujoco.mju_mulQuat(quat[i], parent_inv, data.xquat[b])
    return pos, quat


def log_cell(rec: rr.RecordingStream, cell: Cell, data: mujoco.MjData, timeline: str = "sim_time") -> CellEntities:
    """The bodies at ``data``'s pose and their visual geoms. Bodies with joints get their pose at
    time 0 of ``timeline`` (static data would shadow their motion), the rest are static."""
    model = cell.model
    paths = body_entity_paths(model)
    mujoco.mj_kinematics(model, data)
    bodies = list(range(1, model.nbody))
    pos, quat = _relative_poses(model, data, bodies)
    for i, b in enumerate(bodies):
        moving = model.body_jntnum[b] > 0
        if moving:
            rec.set_time(timeline, duration=0.0)
        rec.log(paths[b], _pose(pos[i], quat[i]), static=not moving)
    for g in range(model.ngeom):
        if model.geom_group[g] not in VISIBLE_GROUPS or model.geom_rgba[g][3] == 0:
            continue
        archetype = _geom_archetype(model, g)
        if archetype is None:
            continue
        name = model.geom(g).name.split("/")[-1]
        # geom ids keep the names unique (a body's geoms need not be named)
        part = f"{rr.escape_entity_path_part(name)}_{g}" if name else f"geom_{g}"
        path = f"{paths[int(model.geom_bodyid[g])]}/geoms/{part}"
        rec.log(path, _pose(model.geom_pos[g], model.geom_quat[g]), archetype, static=True)
    return CellEntities(paths)


def log_robot_motion(rec: rr.RecordingStream, cell: Cell, entities: CellEntities, states: JointStates,
                     timeline: str = "sim_time", t_offset_s: float = 0.0) -> None:
    """The moving bodies' transforms at every sample of the joint log, and the joints as series
    under ``robot/joints``."""
    model = cell.model
    data = cell.make_data()
    moving = [b for b in range(1, model.nbody) if model.body_jntnum[b] > 0]
    pos = np.zeros((len(states.t_s), len(moving), 3))
    quat = np.zeros((len(states.t_s), len(moving), 4))
    for k, q in enumerate(states.q_rad):
        cell.set_joints(data, q)
        mujoco.mj_kinematics(model, data)
        pos[k], quat[k] = _relative_poses(model, data, moving)
    times = rr.TimeColumn(timeline, duration=states.t_s + t_offset_s)
    for i, b in enumerate(moving):
        rec.send_columns(entities.body_paths[b], indexes=[times],
                         columns=rr.Transform3D.columns(translation=pos[:, i],
                                                        quaternion=np.roll(quat[:, i], -1, axis=1)))
    for j, joint in enumerate(states.joints):
        rec.log(f"robot/joints/position/{joint}", rr.SeriesLines(names=f"{joint} [rad]"), static=True)
        rec.send_columns(f"robot/joints/position/{joint}", indexes=[times],
                         columns=rr.Scalars.columns(scalars=states.q_rad[:, j]))
        rec.log(f"robot/joints/velocity/{joint}", rr.SeriesLines(names=f"{joint} [rad/s]"), static=True)
        rec.send_columns(f"robot/joints/velocity/{joint}", indexes=[times],
                         columns=rr.Scalars.columns(scalars=states.qd_rad_s[:, j]))
