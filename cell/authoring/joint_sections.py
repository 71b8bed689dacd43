"""The joint a seam runs along, read off the part's surface: the two faces it joins, per station.

A bead fills the space between two faces that meet along the seam: a concave corner (a
fillet), two flush faces (a butt joint) or an outside corner. At every station the part is cut
by the plane normal to the seam; the cut's pieces that leave the joint line within the bead's
reach form two arms, and each arm gives a direction along its face and the face's outward
normal. Nothing here assumes a straight seam or a particular joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy import ndimage

from cell.errors import SceneError


@dataclass(frozen=True)
class SeamPath:
    """A seam polyline resampled at even spacing, metres, in the workpiece frame.

    points_m: (S, 3) stations; tangents: (S, 3) unit; closed: the last station joins the first.
    """

    points_m: np.ndarray
    tangents: np.ndarray
    closed: bool

    @property
    def arc_length_m(self) -> np.ndarray:
        """(S,) distance along the seam from the first station."""
        steps = np.linalg.norm(np.diff(self.points_m, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(steps)])

    @property
    def length_m(self) -> float:
        closing = np.linalg.norm(self.points_m[0] - self.points_m[-1]) if self.closed else 0.0
        return float(self.arc_length_m[-1] + closing)


def resample_seam(points_m: np.ndarray, spacing_m: float, closed: bool) -> SeamPath:
    """Stations every ``spacing_m`` (or a little less) along the polyline; loops stay loops."""
    pts = np.asarray(points_m, float)
    if closed:
        pts = np.concatenate([pts, pts[:1]])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    n = max(int(np.ceil(s[-1] / spacing_m)), 1)
    s_new = np.linspace(0.0, s[-1], n + 1)
    if closed:
        s_new = s_new[:-1]
    stations = np.stack([np.interp(s_new, s, pts[:, k]) for k in range(3)], axis=1)
    if closed:
        tangents = np.roll(stations, -1, axis=0) - np.roll(stations, 1, axis=0)
    else:
        tangents = np.gradient(stations, axis=0)
    tangents /= np.maximum(np.linalg.norm(tangents, axis=1, keepdims=True), 1e-12)
    return SeamPath(points_m=stations, tangents=tangents, closed=closed)


@dataclass(frozen=True)
class JointSections:
    """The two faces joined at every station, unit vectors in the workpiece frame, (S, 3) each.

    along_a, along_b: directions from the joint line along each face, normal to the seam;
    normal_a, normal_b: the faces' outward normals; opening_rad: (S,) angle between the faces
    as the air between them sees it (pi for flush faces, about pi/2 for a fillet's corner);
    joint_m: (S, 3) the joint line on the part, metres: the corner the faces meet in, or the
    seam point's foot on flush faces (a drawing's seam may lie a little off the part).
    """

    along_a: np.ndarray
    along_b: np.ndarray
    normal_a: np.ndarray
    normal_b: np.ndarray
    opening_rad: np.ndarray
    joint_m: np.ndarray
    extent_a_m: np.ndarray
    """(S,) how far face a runs from the joint line before the part turns away (a lap joint's
    upper plate edge: its thickness), out to the distance the cut was read over."""
    extent_b_m: np.ndarray

    @property
    def air_direction(self) -> np.ndarray:
        """(S, 3) unit bisector of the outward normals: where the bead bulges to."""
        m = self.normal_a + self.normal_b
        return m / np.maximum(np.linalg.norm(m, axis=1, keepdims=True), 1e-12)


CORNER_TURN_RAD = np.deg2rad(30.0)  # a cut turning more than this near the seam is the joint's corner


def _cut_through(segments: np.ndarray, start: int, foot: np.ndarray, reach_m: float
                 ) -> tuple[np.ndarray, np.ndarray, int]:
    """The connected cut around segment ``start`` as an ordered polyline (K, 3) through ``foot``
    (a point on that segment), walked up to ``reach_m`` both ways; the cut segment each step
    lies on (K - 1,); and the index of ``foot`` in the polyline."""
    ends = segments.reshape(-1, 3)
    # the cut of two neighbouring triangles meets at their shared edge: identical up to rounding
    _, node = np.unique(np.round(ends / 1e-8), axis=0, return_inverse=True)
    node = node.reshape(-1, 2)
    by_node: dict[int, list[int]] = {}
    for k, (a, b) in enumerate(node):
        by_node.setdefault(int(a), []).append(k)
        by_node.setdefault(int(b), []).append(k)

    def walk(seg: int, at: int) -> tuple[list[np.ndarray], list[int]]:
        points, segs, travelled, used = [], [], 0.0, {seg}
        while travelled < reach_m:
            nxt = [k for k in by_node[at] if k not in used]
            if not nxt:
                break
            seg = nxt[0]
            used.add(seg)
            a, b = node[seg]
            far = int(b) if a == at else int(a)
            point = ends[2 * seg + (1 if a == at else 0)]
            travelled += float(np.linalg.norm(segments[seg, 1] - segments[seg, 0]))
            points.append(point)
            segs.append(seg)
            at = far
        return points, segs

    a, b = node[start]
    back_pts, back_segs = walk(start, int(a))
    fwd_pts, fwd_segs = walk(start, int(b))
    polyline = np.array(back_pts[::-1] + [segments[start, 0], foot, segments[start, 1]] + fwd_pts)
    on_segment = np.array(back_segs[::-1] + [start, start] + fwd_segs)
    return polyline, on_segment, len(back_pts) + 1


def _arms_at(mesh: trimesh.Trimesh, point: np.ndarray, tangent: np.ndarray, reach_m: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float] | None:
    """(along_a, normal_a, along_b, normal_b, joint point, extent_a, extent_b) of the cut through
    ``point``, or None where the cut there does not leave a joint line in two arms. An arm's
    direction is read over the stretch of its face within reach_m of the joint, short of where
    the cut turns away again (the extent)."""
    segments, face_index = trimesh.intersections.mesh_plane(mesh, tangent, point, return_faces=True)
    if len(segments) == 0:
        return None
    # the cut piece nearest to the seam point; faces elsewhere in the cut (the far side of a tube) play no part
    d = segments[:, 1] - segments[:, 0]
    t = np.clip(np.einsum("ij,ij->i", point - segments[:, 0], d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-30),
                0.0, 1.0)
    foot = segments[:, 0] + t[:, None] * d
    nearest = int(np.argmin(np.linalg.norm(foot - point, axis=1)))
    polyline, on_segment, at_foot = _cut_through(segments, nearest, foot[nearest], 2.5 * reach_m)
    if len(polyline) < 3:
        return None
    # the joint line is the sharpest turn of the cut near the seam point, or the foot on flush faces
    steps = np.diff(polyline, axis=0)
    steps /= np.maximum(np.linalg.norm(steps, axis=1, keepdims=True), 1e-15)
    # a zero step (the foot on a segment's end) has no direction: it takes its neighbour's
    zero = np.linalg.norm(steps, axis=1) < 0.5
    steps[zero] = steps[np.clip(np.nonzero(zero)[0] + 1, 0, len(steps) - 1)]
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", steps[:-1], steps[1:]), -1.0, 1.0))
    close = np.linalg.norm(polyline[1:-1] - point, axis=1) < 0.5 * reach_m
    if close.any() and turn[close].max() > CORNER_TURN_RAD:
        corner = 1 + int(np.nonzero(close)[0][np.argmax(turn[close])])
        joint = polyline[corner]
    else:
        corner, joint = at_foot, foot[nearest]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(polyline, axis=0), axis=1))])
    arc -= arc[corner]
    arms, extents = [], []
    for side in (-1.0, 1.0):
        # the arm's face ends at the first vertex beyond the joint where the cut turns a corner again
        beyond = np.arange(corner + 1, len(polyline) - 1) if side > 0 else np.arange(corner - 1, 0, -1)
        turned = beyond[turn[beyond - 1] > CORNER_TURN_RAD]
        extent = abs(float(arc[turned[0]])) if len(turned) else float(arc[-1] if side > 0 else -arc[0])
        extents.append(extent)
        # samples along the arm (a cut segment may be far longer than the bead's reach)
        along = side * np.linspace(0.25, 1.0, 8) * min(reach_m, extent)
        if not (arc[0] <= along.min() and along.max() <= arc[-1]):
            return None
        samples = np.stack([np.interp(along, arc, polyline[:, k]) for k in range(3)], axis=1)
        step = np.clip(np.searchsorted(arc, along) - 1, 0, len(on_segment) - 1)
        direction = (samples - joint).mean(axis=0)
        normal = mesh.face_normals[face_index[on_segment[step]]].mean(axis=0)
        for v in (direction, normal):
            v -= tangent * (v @ tangent)
            arms.append(v / max(np.linalg.norm(v), 1e-12))
    return arms[0], arms[1], arms[2], arms[3], joint, extents[0], extents[1]


def read_joint(mesh: trimesh.Trimesh, seam: SeamPath, reach_m: float, smoothing_m: float = 0.004
               ) -> JointSections:
    """The joint at every station, smoothed along the seam over ``smoothing_m``.

    Raises SceneError naming the share of stations where the part offers no two faces within
    ``reach_m`` of the seam (the seam is not on a corner or a joint line of this mesh).
    """
    # only the faces near the seam are cut: a large part's other faces would cost time for nothing
    lo, hi = seam.points_m.min(axis=0) - 2 * reach_m, seam.points_m.max(axis=0) + 2 * reach_m
    tri = mesh.triangles
    in_box = np.all((tri.max(axis=1) >= lo) & (tri.min(axis=1) <= hi), axis=1)
    local = mesh.submesh([np.nonzero(in_box)[0]], append=True, repair=False)
    n = len(seam.points_m)
    arms = np.full((n, 4, 3), np.nan)
    extents = np.full((n, 2), np.nan)
    joint = seam.points_m.copy()
    for i, (p, t) in enumerate(zip(seam.points_m, seam.tangents)):
        found = _arms_at(local, p, t, reach_m)
        if found is not None:
            arms[i] = np.stack(found[:4])
            joint[i] = found[4]
            extents[i] = found[5:]
    ok = ~np.isnan(arms[:, 0, 0])
    if ok.mean() < 0.8:
        raise SceneError(f"the seam does not run along a joint of the part at {1 - ok.mean():.0%} of its length: "
                         f"no two faces meet within {reach_m * 1000:.1f} mm of it there; give the joint line "
                         "(the corner or the line where the faces meet) in the part's own frame and units")
    # arms are labelled per station in whichever order the cut gave: keep a and b on the same face
    for i in range(1, n):
        j = i - 1
        while j > 0 and not ok[j]:
            j -= 1
        if ok[i] and ok[j] and (arms[i, 0] @ arms[j, 0] + arms[i, 2] @ arms[j, 2]
                                < arms[i, 0] @ arms[j, 2] + arms[i, 2] @ arms[j, 0]):
            arms[i] = arms[i, [2, 3, 0, 1]]
            extents[i] = extents[i, ::-1]
    idx = np.arange(n)
    period = n if seam.closed else None
    for c in range(3):
        for k in range(4):
            arms[~ok, k, c] = np.interp(idx[~ok], idx[ok], arms[ok, k, c], period=period)
        # where no joint was read, the seam's offset from it is taken from the stations around
        offset = joint[ok, c] - seam.points_m[ok, c]
        joint[~ok, c] = seam.points_m[~ok, c] + np.interp(idx[~ok], idx[ok], offset, period=period)
    for k in range(2):
        extents[~ok, k] = np.interp(idx[~ok], idx[ok], extents[ok, k], period=period)
    spacing = seam.length_m / max(n - (0 if seam.closed else 1), 1)
    sigma = max(smoothing_m / spacing, 0.5)
    mode = "wrap" if seam.closed else "nearest"
    arms = ndimage.gaussian_filter1d(arms, sigma, axis=0, mode=mode)
    # the joint line is smoothed like the faces: the cut's corner jumps between a facet's vertices
    joint = seam.points_m + ndimage.gaussian_filter1d(joint - seam.points_m, sigma, axis=0, mode=mode)
    arms /= np.maximum(np.linalg.norm(arms, axis=2, keepdims=True), 1e-12)
    along_a, normal_a, along_b, normal_b = (arms[:, k] for k in range(4))
    opening = np.arccos(np.clip(np.einsum("ij,ij->i", along_a, along_b), -1.0, 1.0))
    # an outside corner's air lies beyond the faces, not between them
    air = normal_a + normal_b
    outside = np.einsum("ij,ij->i", air, along_a + along_b) < 0
    opening = np.where(outside, 2 * np.pi - opening, opening)
    # a face's extent is not averaged along the seam: a short face stays as short as it is anywhere near
    extents = ndimage.minimum_filter1d(extents, 2 * int(np.ceil(sigma)) + 1, axis=0, mode=mode)
    return JointSections(along_a, along_b, normal_a, normal_b, opening, joint, extents[:, 0], extents[:, 1])
