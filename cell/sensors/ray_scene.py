"""The scanner's rays cast through Embree (open3d's RaycastingScene) against the cell's fixed
surfaces, with MuJoCo's own ray casting wherever a moving part could be in the way.

A profile casts a few thousand rays; MuJoCo tests each against every geom's bounding volume
and the meshes' trees one ray at a time, Embree casts them all at once. The fixed surfaces
(meshes, boxes and planes on bodies welded to the world: the part, the table, the marker
sheets) are triangles in an Embree scene built once. Every other surface the rays could meet
(the arm, the tools, a fixed primitive that is not a box or a plane) is held as its bounding
sphere. A cast (the laser's rays, or the camera's to the lit points) that passes through the
sphere of a moving part is split: the fixed surfaces through Embree, the moving parts alone
through MuJoCo (``mj_multiRay`` leaving out the geoms welded to the world), the nearer hit
kept; one that may meet a fixed primitive goes to MuJoCo whole. The geoms taken are those
``mj_multiRay`` takes: the ray groups, not transparent, not the excluded body.
"""

from __future__ import annotations

import mujoco
import numpy as np

FAR_PLANE_HALF_M = 1000.0
"""Half size of the quad standing for an infinite plane (MuJoCo's plane of size 0)."""

_BOX_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
# the 12 triangles of a box, wound outwards (corner index = 4 x + 2 y + z over the signs above)
_BOX_FACES = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                       [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], np.uint32)


def _transparent(model: mujoco.MjModel, geom: int) -> bool:
    material = model.geom_matid[geom]
    return bool((model.mat_rgba[material, 3] if material >= 0 else model.geom_rgba[geom, 3]) == 0)


def _triangles(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The geom's surface as world-frame triangles, or None for a type not taken as triangles."""
    kind = model.geom_type[geom]
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        local = model.mesh_vert[start:start + count].astype(float)
        faces = model.mesh_face[model.mesh_faceadr[mesh]:model.mesh_faceadr[mesh] + model.mesh_facenum[mesh]]
    elif kind == mujoco.mjtGeom.mjGEOM_BOX:
        local, faces = _BOX_CORNERS * model.geom_size[geom], _BOX_FACES
    elif kind == mujoco.mjtGeom.mjGEOM_PLANE:
        half = [s if s > 0 else FAR_PLANE_HALF_M for s in model.geom_size[geom, :2]]
        local = np.array([[-half[0], -half[1], 0], [half[0], -half[1], 0], [half[0], half[1], 0],
                          [-half[0], half[1], 0]], float)
        faces = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    else:
        return None
    R = data.geom_xmat[geom].reshape(3, 3)
    return local @ R.T + data.geom_xpos[geom], np.asarray(faces, np.uint32)


SPHERE_TEST_STRIDE = 32
"""One ray in this many is tested against the moving parts' bounding spheres, the spheres grown
by how far the rays left out stray from the nearest tested one (see _fan_meets_spheres)."""


def _fan_meets_spheres(origin: np.ndarray, ends: np.ndarray, centres: np.ndarray, radii: np.ndarray,
                       reach_m: float | None = None) -> bool:
    """Whether any segment from origin to one of ends (N, 3, in order along the fan) may pass
    within its radius of one of centres: conservative, never a miss. Two segments from one origin
    lie within |end_a - end_b| of each other everywhere, so testing every SPHERE_TEST_STRIDE-th
    segment against spheres grown by the largest distance of an end to its tested one misses
    no sphere that a left-out segment meets. reach_m: the longest segment, where known."""
    if reach_m is None:
        reach_m = float(np.linalg.norm(ends - origin, axis=1).max())
    near = np.linalg.norm(centres - origin, axis=1) <= reach_m + radii
    if not near.any():
        return False
    centres, radii = centres[near], radii[near]
    tested = np.arange(0, len(ends), SPHERE_TEST_STRIDE)
    off_tested = ends - ends[tested].repeat(SPHERE_TEST_STRIDE, axis=0)[:len(ends)]
    stray = float(np.sqrt(np.einsum("nk,nk->n", off_tested, off_tested).max()))
    chords = ends[tested] - origin  # (T, 3)
    t = np.clip(np.einsum("tk,sk->ts", chords, centres - origin)
                / np.maximum(np.einsum("tk,tk->t", chords, chords), 1e-18)[:, None], 0.0, 1.0)
    closest = origin + t[..., None] * chords[:, None, :]
    return bool((np.linalg.norm(closest - centres[None], axis=2) <= radii[None] + stray).any())


class RayScene:
    """The cell's fixed surfaces in Embree, from the model in the pose data holds (only bodies
    welded to the world are taken, so any pose of the arm gives the same scene). threads: Embree's
    threads a cast takes (0: its own choice, every core)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, groups: np.ndarray, threads: int = 0):
        import open3d as o3d  # here, not at the top: loading open3d costs a second

        self._o3d = o3d
        self.model = model
        self.threads = threads
        self._scene = o3d.t.geometry.RaycastingScene()
        self._geom_of_mesh: list[int] = []
        spheres: list[int] = []  # geoms checked per profile by their bounding spheres
        for geom in range(model.ngeom):
            if not groups[model.geom_group[geom]] or _transparent(model, geom):
                continue
            fixed = model.body_weldid[model.geom_bodyid[geom]] == 0
            triangles = _triangles(model, data, geom) if fixed else None
            if triangles is None:
                spheres.append(geom)
                continue
            vertices, faces = triangles
            self._scene.add_triangles(o3d.core.Tensor(vertices.astype(np.float32)), o3d.core.Tensor(faces))
            self._geom_of_mesh.append(geom)
        self._geom_of_mesh_array = np.array([*self._geom_of_mesh, -1], np.int32)  # Embree's "no hit" maps to -1
        self._sphere_geoms = np.array(spheres, int)
        self._sphere_bodies = model.geom_bodyid[self._sphere_geoms]
        # a fixed primitive Embree does not take (a cylinder, a capsule) is in neither half of a
        # split cast (cell.sensors.scanner): where a fan may meet one, MuJoCo casts all of it
        self._sphere_fixed = model.body_weldid[self._sphere_bodies] == 0

    def _rays(self, origins: np.ndarray, directions: np.ndarray):
        rays = np.empty((len(directions), 6), np.float32)
        rays[:, :3], rays[:, 3:] = origins, directions
        return self._o3d.core.Tensor(rays)

    def cast(self, origins: np.ndarray, directions: np.ndarray, max_m: float | np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(geom ids (-1: none), distances (-1: none), unit normals) of rays from origins (3,) or
        (N, 3) along unit directions (N, 3), as ``mj_multiRay`` gives them, up to max_m."""
        hits = self._scene.cast_rays(self._rays(origins, directions), nthreads=self.threads)
        t = hits["t_hit"].numpy().astype(float)
        found = np.isfinite(t) & (t <= max_m)
        index = np.where(found, hits["geometry_ids"].numpy().astype(np.int64), len(self._geom_of_mesh))
        # Embree's triangle normals are unit already (to float32's precision)
        normals = hits["primitive_normals"].numpy().astype(float)
        return self._geom_of_mesh_array[index], np.where(found, t, -1.0), np.where(found[:, None], normals, 0.0)

    def occluded(self, origin: np.ndarray, segments: np.ndarray) -> np.ndarray:
        """(N,) bool: whether a surface of the scene lies on the segment from origin (3,) to origin +
        each of segments (N, 3). Embree stops at any such hit instead of finding the nearest: a
        third of a cast's cost for the profiler camera's sight of the lit points."""
        # each ray's direction as long as its segment: Embree's far limit is one for all
        return self._scene.test_occlusions(self._rays(origin, segments), 0.0, 1.0,
                                           nthreads=self.threads).numpy().astype(bool)

    def may_meet_others(self, data: mujoco.MjData, origin: np.ndarray, directions: np.ndarray, max_m: float,
                        exclude_body: int = -1, fixed_only: bool = False) -> bool:
        """Whether a ray from origin along directions (N, 3, unit, in order along the fan), up to
        max_m, could meet a surface the Embree scene leaves out (in data's pose); fixed_only: one
        on a body welded to the world (a primitive Embree does not take)."""
        keep = self._sphere_bodies != exclude_body
        if fixed_only:
            keep &= self._sphere_fixed
        geoms = self._sphere_geoms[keep]
        if not len(geoms) or not len(directions):
            return False
        return _fan_meets_spheres(origin, origin + max_m * directions, data.geom_xpos[geoms],
                                  self.model.geom_rbound[geoms], reach_m=max_m)
