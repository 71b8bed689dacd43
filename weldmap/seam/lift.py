"""Lifting 2D seam centrelines to 3D points in the marker frame, two ways.

- With depth (the paper's way): every centreline pixel is back-projected along its ray to the
  depth the reconstruction (or, as an oracle, the simulation) gives at that pixel.
- By triangulation, needing only poses and masks: a centreline point of one view and its
  epipolar line in another view meet that view's centreline where the same stretch of bead
  lies; each such crossing is a depth hypothesis along the first view's ray. The depth that the
  most other views agree on is refined over all agreeing views with a robust cost.

Both return :class:`LiftedPoints`, the input of fusion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from weldmap.io.views import RegisteredImage, undistort_px
from weldmap.seam.centerline import Centerline
from weldmap.sfm.triangulate import closest_ray_points, triangulate_many


@dataclass(frozen=True)
class LiftedPoints:
    """3D seam points before fusion.

    points_m: (N, 3) in the marker frame. view: (N,) index into ``views`` of the image whose
    centreline gave the point. weight: (N,) the centreline's probability weight. n_views: (N,)
    images whose observations fixed the point (1 for a depth lookup). normals: (N, 3) unit
    surface normals facing the camera, in the marker frame, from the depth maps (NaN where
    unknown; None for triangulated points).
    """

    points_m: np.ndarray
    view: np.ndarray
    weight: np.ndarray
    n_views: np.ndarray
    views: tuple[str, ...]
    method: str
    normals: np.ndarray | None = None

    @classmethod
    def empty(cls, views: tuple[str, ...], method: str) -> LiftedPoints:
        return cls(np.zeros((0, 3)), np.zeros(0, int), np.zeros(0), np.zeros(0, int), views, method,
                   np.zeros((0, 3)) if method == "depth" else None)

    def __len__(self) -> int:
        return len(self.points_m)


@dataclass(frozen=True)
class DepthMap:
    """Depth in metres along the camera's +z, NaN where unknown. ``distorted`` says which pixel
    geometry it has: the camera's own (the simulation's gt/depth) or the undistorted pinhole
    image with the same K (the reconstruction's depth maps)."""

    depth_m: np.ndarray
    distorted: bool


def sample_depth(depth: DepthMap, image: RegisteredImage, points_px: np.ndarray, xy_norm: np.ndarray,
                 window_px: int = 1) -> np.ndarray:
    """Depth at distorted pixels points_px (N, 2) whose normalized coordinates are xy_norm, looked
    up in the map's own geometry: the median of the known depths in a window_px window (robust
    at the bead's edges, where neighbouring pixels can belong to the surface behind)."""
    K = image.camera.K
    uv = points_px if depth.distorted else xy_norm * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
    h, w = depth.depth_m.shape
    r = window_px // 2
    u0, v0 = np.round(uv[:, 0]).astype(int), np.round(uv[:, 1]).astype(int)
    offsets = np.arange(-r, r + 1)
    uu = np.clip(u0[:, None, None] + offsets[None, None, :], 0, w - 1)
    vv = np.clip(v0[:, None, None] + offsets[None, :, None], 0, h - 1)
    window = depth.depth_m[vv, uu].reshape(len(uv), -1)
    inside = (u0 >= 0) & (u0 < w) & (v0 >= 0) & (v0 < h)
    out = np.full(len(uv), np.nan)
    known = inside & np.isfinite(window).any(axis=1)
    if known.any():
        out[known] = _nanmedian_rows(window[known])
    return out


def _nanmedian_rows(values: np.ndarray) -> np.ndarray:
    """np.nanmedian(values, axis=1) of rows (N, K) that each hold a finite value: the same values in
    a fifth of its time (the default episode's depth look-ups took 4.7 of its localization's 28 s
    under cProfile). NaN sorts last, so each row's median is that of its first count entries."""
    ordered = np.sort(values, axis=1)
    count = np.count_nonzero(np.isfinite(ordered), axis=1)
    rows = np.arange(len(ordered))
    return (ordered[rows, (count - 1) // 2] + ordered[rows, count // 2]) / 2


def _backproject(depth: DepthMap, image: RegisteredImage, px: np.ndarray, window_px: int) -> np.ndarray:
    """Camera-frame points (N, 3) at distorted pixels px (N, 2); NaN where the depth is unknown."""
    xy = undistort_px(image.camera, px)
    z = sample_depth(depth, image, px, xy, window_px)
    return np.column_stack([xy * z[:, None], z])


def _surface_normals(depth: DepthMap, image: RegisteredImage, px: np.ndarray, radius_px: np.ndarray,
                     window_px: int) -> np.ndarray:
    """Unit normals (N, 3) in the camera frame, facing the camera, from the depth map's points
    radius_px (N,) to either side of each pixel; NaN where that neighbourhood is unknown."""
    r = np.asarray(radius_px, float)[:, None]
    du, dv = r * np.array([1.0, 0.0]), r * np.array([0.0, 1.0])
    a, b = (_backproject(depth, image, px + d, window_px) - _backproject(depth, image, px - d, window_px)
            for d in (du, dv))
    normal = np.cross(a, b)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return np.where(normal[:, 2:3] > 0, -normal, normal)  # the camera looks down +z


PARENT_NORMAL_RADIUS_M = 0.008
"""The depth maps' normals span this far to either side of a point: past the toes of a bead a few
mm wide, so they are the parent surface's (see lift_with_depth)."""


def squarest_normals(points_m: np.ndarray, views: dict[str, RegisteredImage], depths: dict[str, DepthMap],
                     radius_m: float = PARENT_NORMAL_RADIUS_M, on_surface_m: float = 0.004,
                     window_px: int = 3) -> np.ndarray:
    """Unit surface normals (N, 3) in the marker frame at points_m (N, 3), each from the depth map
    of the view that sees its surface most squarely, facing that view; NaN where no depth map has
    the point's surface (within on_surface_m of it along the ray). A depth map's normals are
    poor where its view sees the surface at a grazing angle (the stereo is), so the squarest
    view's are taken. They span radius_m to either side: the parent surface's, past a bead's toes."""
    normals = np.full((len(points_m), 3), np.nan)
    best_cos = np.zeros(len(points_m))
    for name, depth in depths.items():
        image = views.get(name)
        if image is None:
            continue
        px, z = image.project_px(points_m)
        h, w = depth.depth_m.shape
        idx = np.flatnonzero((z > 0) & (px[:, 0] >= 0) & (px[:, 0] < w - 1) & (px[:, 1] >= 0) & (px[:, 1] < h - 1))
        if not len(idx):
            continue
        surface_z = sample_depth(depth, image, px[idx], undistort_px(image.camera, px[idx]), window_px)
        idx = idx[np.abs(surface_z - z[idx]) < on_surface_m]  # NaN compares False: no surface known
        if not len(idx):
            continue
        normal = _surface_normals(depth, image, px[idx], image.camera.fx_px * radius_m / z[idx], window_px)
        cam = image.to_camera(points_m[idx])
        cos = -np.einsum("ij,ij->i", normal, cam) / np.linalg.norm(cam, axis=1)
        better = np.isfinite(cos) & (cos > best_cos[idx])
        normals[idx[better]] = normal[better] @ image.T_world_cam[:3, :3].T
        best_cos[idx[better]] = cos[better]
    return normals


def lift_with_depth(lines: dict[str, list[Centerline]], views: dict[str, RegisteredImage],
                    depths: dict[str, DepthMap], window_px: int = 3, incidence_power: float = 2.0,
                    normal_radius_m: float = PARENT_NORMAL_RADIUS_M) -> LiftedPoints:
    """Back-project every centreline point of every view that has a depth map.

    A view that sees the bead obliquely puts its silhouette's middle off the crown (by about
    the crown height times the tangent of the incidence), so each point's weight is multiplied
    by cos(incidence)**incidence_power, the incidence taken from the depth map's own normals.
    Those normals span normal_radius_m to either side, past the toes of a bead a few mm wide, so
    they are the parent surface's: the bead's own normals lean towards the views that see it
    (on the default capture normals from 3 mm put the hybrid seam's sides 0.4-0.55 mm off
    along the tube, towards the cameras, and the seam RMSE at 0.50 mm; from 8 mm, 0.41 mm).
    """
    names = tuple(sorted(views))
    chunks = []
    for index, name in enumerate(names):
        if name not in depths or not lines.get(name):
            continue
        image = views[name]
        px = np.concatenate([line.points_px for line in lines[name]])
        weight = np.concatenate([line.weight for line in lines[name]])
        cam = _backproject(depths[name], image, px, window_px)
        keep = np.isfinite(cam[:, 2]) & (cam[:, 2] > 0)
        px, cam, weight = px[keep], cam[keep], weight[keep]
        radius_px = image.camera.fx_px * normal_radius_m / cam[:, 2]
        normal = _surface_normals(depths[name], image, px, radius_px, window_px)
        cos = np.abs(np.einsum("ij,ij->i", normal, cam)) / np.linalg.norm(cam, axis=1)
        weight = weight * np.where(np.isfinite(cos), cos, 1.0) ** incidence_power
        R, t = image.T_world_cam[:3, :3], image.T_world_cam[:3, 3]
        chunks.append((cam @ R.T + t, np.full(len(cam), index), weight, normal @ R.T))
    if not chunks:
        return LiftedPoints.empty(names, "depth")
    points, view, weight, normals = (np.concatenate(c) for c in zip(*chunks))
    return LiftedPoints(points, view, weight, np.ones(len(points), int), names, "depth", normals)


@dataclass(frozen=True)
class TriangulationOptions:
    """Epipolar matching and consensus.

    min_parallax_deg / max_parallax_deg: angle between two views' optical axes for them to be
    partners (too small and depth is ill-conditioned, too large and they rarely see the same
    stretch). min_crossing_deg: an epipolar line nearly along the other view's centreline
    crosses it at an ill-defined place, so such crossings are skipped. agree_m: depth hypotheses
    within this distance count as the same point. min_views: views (the reference included)
    that must agree on a point.
    """

    min_parallax_deg: float = 6.0
    max_parallax_deg: float = 75.0
    max_partners: int = 8
    min_crossing_deg: float = 25.0
    agree_m: float = 0.002
    min_views: int = 3
    huber_px: float = 1.0
    max_reprojection_px: float = 3.0
    depth_range_m: tuple[float, float] = (0.05, 5.0)


def _partners(names: tuple[str, ...], views: dict[str, RegisteredImage], ref: str,
              options: TriangulationOptions) -> list[str]:
    scored = []
    for name in names:
        if name == ref:
            continue
        angle = views[name].axis_angle_deg(views[ref])
        if options.min_parallax_deg <= angle <= options.max_parallax_deg:
            scored.append((angle, name))
    return [name for _, name in sorted(scored)[:options.max_partners]]


def _epipolar_crossings(xy_ref: np.ndarray, ref: RegisteredImage, pieces_other: list[np.ndarray],
                        other: RegisteredImage, min_crossing_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Where each reference point's epipolar line crosses the other view's centreline pieces
    (normalized coordinates). Returns (reference point index (K,), crossing xy in other (K, 2))."""
    T_other_ref = np.linalg.inv(other.T_world_cam) @ ref.T_world_cam
    R, t = T_other_ref[:3, :3], T_other_ref[:3, 3]
    E = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]]) @ R
    lines = np.column_stack([xy_ref, np.ones(len(xy_ref))]) @ E.T  # (N, 3): a x + b y + c = 0 in other
    lines /= np.linalg.norm(lines[:, :2], axis=1, keepdims=True)
    sin_min = np.sin(np.radians(min_crossing_deg))
    idx_out, xy_out = [], []
    for piece in pieces_other:
        if len(piece) < 2:
            continue
        d = lines @ np.column_stack([piece, np.ones(len(piece))]).T  # (N, M) signed distances
        i, k = np.nonzero((d[:, :-1] * d[:, 1:] < 0) | (d[:, :-1] == 0))
        if not len(i):
            continue
        s = d[i, k] / (d[i, k] - d[i, k + 1])
        seg = piece[k + 1] - piece[k]
        crossing = piece[k] + s[:, None] * seg
        seg_dir = seg / np.maximum(np.linalg.norm(seg, axis=1, keepdims=True), 1e-15)
        line_dir = np.column_stack([-lines[i, 1], lines[i, 0]])
        steep = np.abs(seg_dir[:, 0] * line_dir[:, 1] - seg_dir[:, 1] * line_dir[:, 0]) >= sin_min
        idx_out.append(i[steep])
        xy_out.append(crossing[steep])
    if not idx_out:
        return np.zeros(0, int), np.zeros((0, 2))
    return np.concatenate(idx_out), np.concatenate(xy_out)


def lift_by_triangulation(lines: dict[str, list[Centerline]], views: dict[str, RegisteredImage],
                          options: TriangulationOptions = TriangulationOptions()) -> LiftedPoints:
    """Triangulate every centreline point that enough other views' centrelines agree on."""
    names = tuple(sorted(views))
    pieces = {name: [undistort_px(views[name].camera, line.points_px) for line in lines.get(name, [])]
              for name in names}
    T_cam_world = {name: np.linalg.inv(views[name].T_world_cam) for name in names}
    huber = options.huber_px / views[names[0]].camera.fx_px if names else 1.0
    chunks = []
    for index, ref in enumerate(names):
        if not pieces[ref]:
            continue
        xy_ref = np.concatenate(pieces[ref])
        weight_ref = np.concatenate([line.weight for line in lines[ref]])
        rays_ref = np.column_stack([xy_ref, np.ones(len(xy_ref))]) @ views[ref].T_world_cam[:3, :3].T
        # hypotheses: (reference point, partner, depth along the reference ray, partner xy)
        hyp_point, hyp_view, hyp_depth, hyp_xy = [], [], [], []
        for partner in _partners(names, views, ref, options):
            i, xy_other = _epipolar_crossings(xy_ref, views[ref], pieces[partner], views[partner],
                                              options.min_crossing_deg)
            if not len(i):
                continue
            rays_other = np.column_stack([xy_other, np.ones(len(xy_other))]) @ views[partner].T_world_cam[:3, :3].T
            s_ref, s_other, _ = closest_ray_points(views[ref].center_m, rays_ref[i], views[partner].center_m,
                                                   rays_other)
            lo, hi = options.depth_range_m
            ok = np.isfinite(s_ref) & (s_ref > lo) & (s_ref < hi) & (s_other > lo) & (s_other < hi)
            hyp_point.append(i[ok])
            hyp_view.append(np.full(int(ok.sum()), names.index(partner)))
            hyp_depth.append(s_ref[ok])  # rays have unit z in the camera, so s is the depth z
            hyp_xy.append(xy_other[ok])
        if not hyp_point:
            continue
        point, view, depth, xy_h = (np.concatenate(a) for a in (hyp_point, hyp_view, hyp_depth, hyp_xy))
        order = np.argsort(point, kind="stable")
        point, view, depth, xy_h = point[order], view[order], depth[order], xy_h[order]
        starts = np.flatnonzero(np.r_[True, point[1:] != point[:-1]])
        ends = np.r_[starts[1:], len(point)]
        obs_T_all, obs_xy_all, obs_point = [], [], []
        for a, b in zip(starts, ends):
            if b - a < options.min_views - 1:
                continue
            d, v = depth[a:b], view[a:b]
            # consensus depth: the hypothesis with the most distinct partner views near it
            # (near a corner an epipolar line can cross a partner's centreline twice, close together;
            # among equally supported depths the tightest cluster is the true one)
            gap = np.abs(d[:, None] - d[None, :])
            near = gap <= options.agree_m
            # per hypothesis and partner view, the nearest agreeing hypothesis of that partner
            partner_of = np.unique(v)[:, None] == v[None, :]  # (partners, hypotheses)
            per_partner = np.where(near[:, None, :] & partner_of[None], gap[:, None, :], np.inf).min(axis=2)
            agreeing = np.isfinite(per_partner)
            votes = agreeing.sum(axis=1)
            spread = np.where(agreeing, per_partner, 0.0).sum(axis=1)
            best = int(np.lexsort((spread, -votes))[0])
            if votes[best] < options.min_views - 1:
                continue
            chosen = {}
            for k in np.flatnonzero(near[best]):  # per partner, the hypothesis closest to the consensus
                if v[k] not in chosen or gap[best, k] < gap[best, chosen[v[k]]]:
                    chosen[v[k]] = k
            ks = list(chosen.values())
            obs_T_all.append(np.stack([T_cam_world[ref]] + [T_cam_world[names[view[a + k]]] for k in ks]))
            obs_xy_all.append(np.vstack([xy_ref[point[a]]] + [xy_h[a + k] for k in ks]))
            obs_point.append(point[a])
        if not obs_point:
            continue
        # every point of this reference view at once, its observations padded to the most any has
        n_obs = np.array([len(o) for o in obs_xy_all])
        seen = np.arange(n_obs.max())[None] < n_obs[:, None]
        obs_T = np.tile(np.eye(4), (len(n_obs), n_obs.max(), 1, 1))
        obs_xy = np.zeros((len(n_obs), n_obs.max(), 2))
        obs_T[seen], obs_xy[seen] = np.concatenate(obs_T_all), np.concatenate(obs_xy_all)
        X = triangulate_many(obs_T, obs_xy, seen, huber_scale=huber)
        cam = np.einsum("nvij,nj->nvi", obs_T[:, :, :3, :3], X) + obs_T[:, :, :3, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            residual_px = np.linalg.norm(cam[..., :2] / cam[..., 2:] - obs_xy, axis=2) * views[ref].camera.fx_px
        in_front = np.where(seen, cam[..., 2] > 1e-9, True).all(axis=1)
        median_px = np.nanmedian(np.where(seen, residual_px, np.nan), axis=1)
        keep = in_front & (median_px <= options.max_reprojection_px)
        if keep.any():
            chunks.append((X[keep], np.full(int(keep.sum()), index), weight_ref[np.array(obs_point)[keep]],
                           n_obs[keep]))
    if not chunks:
        return LiftedPoints.empty(names, "triangulation")
    points, view, weight, n_views = (np.concatenate(c) for c in zip(*chunks))
    return LiftedPoints(points, view, weight, n_views, names, "triangulation")
