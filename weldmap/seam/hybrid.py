"""The hybrid seam: where the triangulated seam lies across the bead, at the height the depth maps see there.

Triangulating the middles of a bead's silhouettes finds the middle between its toes very well
(on the ci capture: 0.0 mm mean, 0.3 mm spread across the seam) but at the height of the toes:
seen from either side, the silhouette's middle ray passes close to the toe-to-toe midpoint on
the parent surface, a crown height below the crown. So each point of the triangulated seam is
moved along the local surface normal (the depth maps' normals around it) to where the depth
maps' surface crosses that normal line.

The crossing is looked up in the depth maps themselves, not among the depth-lifted centreline
points: those lie in the middle of what each view sees of the bead, which is the crown only on
a flat parent. A bead standing on a convex edge (an outside corner) shows each view its near
flank, so the silhouettes' middles lie down the flanks and their median height was a crown
height and more below the crown (1.5-2 mm on an outside corner with 2.3 mm crowns); the crown
itself is seen by the views of both sides.

On such an edge the triangulated seam also lies beside the crown (0.35-0.75 mm, the median
across the seam, on six outside corners of two blocks: the views of either side see different
flanks, and the middles of what they see do not meet over the crown), so there each point moves
across the seam to the crown as well: the top of a parabola fitted to the depth maps' surface
heights on lines across the seam. Elsewhere a bead's cross-section is too flat, or lies in a
corner, for its top to say more than the triangulation does: the same search put the seams of one
part of each other family 0.06-0.67 mm worse.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
from scipy.ndimage import median_filter
from scipy.spatial import cKDTree

from weldmap.io.seam_map import SeamMap, SeamPolyline
from weldmap.io.views import RegisteredImage, distort_normalized
from weldmap.seam.lift import DepthMap, LiftedPoints, sample_depth

SEARCH_RADIUS_M = 0.006  # depth-lifted points of the same stretch lie within a few mm of the triangulated seam
LINE_REACH_M = 0.008
"""How far along the normal, either way, the surface is looked for: the toes' chord lies a crown
height below a flat bead's crown and up to twice that below one on a convex edge (4-4.5 mm on
outside corners with 2.3 mm crowns)."""
LINE_STEP_M = 1e-4
"""Spacing of the samples along each normal line: finer than a pixel's footprint at the working
distances (0.2-0.4 mm)."""
CROSSING_BAND_M = 5e-4
"""A depth map's surface point within this of the normal line is where the line meets the surface.
Across a bead 8 mm wide with a 2.3 mm crown the surface falls 0.04 mm this far from the crown."""


CONVEX_PROBE_M = 0.006
"""How far either side of the seam the surface is probed for a convex edge."""
CONVEX_DROP_M = 0.004
"""A seam whose surface lies this much lower CONVEX_PROBE_M to either side than on it (the median
along the seam) stands on a convex edge: a bead on a flat or curved parent falls by about its
crown height there (1.0-2.2 mm on every family's parts), one on an outside corner by 5.8-7.2 mm."""
CROWN_REACH_M = 0.0025
CROWN_STEP_M = 0.0005
"""The crown is looked for this far either side of the seam, on lines this far apart."""
CROWN_LINE_REACH_M = 0.004
"""Lines across the seam look for the surface this far either way of the seam's raised height."""


HEIGHT_OUTLIER_MADS = 4.0
HEIGHT_FLOOR_M = 5e-4
"""A point's height counts within HEIGHT_OUTLIER_MADS robust deviations of the seam's median height
(and at least HEIGHT_FLOOR_M of it); beyond, it takes its nearest neighbour's."""


def plausible_heights(height_m: np.ndarray) -> np.ndarray:
    """Which of a seam's heights (NaN: none found) to keep. A bead's height varies by some tens of
    percent along a seam; far more is a normal line that met another surface (at a seam's end by
    the table, where the depth maps' normals lean towards it: on the default capture of the tube
    the last 6 mm of the seam were raised 3-5 mm instead of 1.5 mm, 1.8-2.5 mm off the crown)."""
    known = np.isfinite(height_m)
    if not known.any():
        return known
    median = np.median(height_m[known])
    spread = 1.4826 * np.median(np.abs(height_m[known] - median))
    with np.errstate(invalid="ignore"):
        return known & (np.abs(height_m - median) <= max(HEIGHT_OUTLIER_MADS * spread, HEIGHT_FLOOR_M))


def _fill(values: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Unknown entries (along the curve) take the nearest known one."""
    idx = np.flatnonzero(known)
    nearest = idx[np.clip(np.searchsorted(idx, np.arange(len(values))), 0, len(idx) - 1)]
    before = idx[np.clip(np.searchsorted(idx, np.arange(len(values))) - 1, 0, len(idx) - 1)]
    pick = np.where(np.abs(before - np.arange(len(values))) < np.abs(nearest - np.arange(len(values))), before, nearest)
    return values[pick]


def _filled_median(values: np.ndarray, known: np.ndarray, size: int, closed: bool) -> np.ndarray:
    """Values along a seam with the unknown ones filled (``_fill``), then median-filtered over size
    samples, round the ends of a closed seam."""
    return median_filter(_fill(values, known), size=size, mode="wrap" if closed else "nearest")


def _with_normals_known(lifted: LiftedPoints) -> tuple[np.ndarray, np.ndarray, cKDTree]:
    """The depth-lifted points whose normals are known, their normals, and a tree over them."""
    good = np.all(np.isfinite(lifted.normals), axis=1)
    return lifted.points_m[good], lifted.normals[good], cKDTree(lifted.points_m[good])


def _surface_normals(points_m: np.ndarray, lifted_m: np.ndarray, lifted_normals: np.ndarray, tree: cKDTree,
                     window_m: float) -> np.ndarray:
    """Unit normals (N, 3) across the seam (points_m, in order) at its points: the mean of the
    depth-lifted points' (lifted_m, with lifted_normals; tree over lifted_m) normals in the window
    around each (their parent surface's, facing the cameras); NaN where fewer than 3."""
    tangents = np.gradient(points_m, axis=0)
    tangents /= np.maximum(np.linalg.norm(tangents, axis=1, keepdims=True), 1e-12)
    normals = np.full((len(points_m), 3), np.nan)
    for k, near in enumerate(tree.query_ball_point(points_m, SEARCH_RADIUS_M)):
        if not near:
            continue
        near = np.asarray(near)
        near = near[np.abs((lifted_m[near] - points_m[k]) @ tangents[k]) <= 0.5 * window_m]
        if len(near) < 3:
            continue
        n = lifted_normals[near].mean(axis=0)
        n -= (n @ tangents[k]) * tangents[k]  # a surface normal is across the seam's direction
        normals[k] = n / np.linalg.norm(n)
    return normals


def surface_heights(points_m: np.ndarray, normals: np.ndarray, views: dict[str, RegisteredImage],
                    depths: dict[str, DepthMap], reach_m: float = LINE_REACH_M) -> np.ndarray:
    """Signed distance (N,) along each normal from each point to where its normal line (reach_m
    either way) meets the depth maps' surface: per view, the median over the line's samples whose
    surface point lies within CROSSING_BAND_M of the line; over views, the median. NaN where no
    view sees the crossing."""
    heights_m = np.arange(-reach_m, reach_m + LINE_STEP_M / 2, LINE_STEP_M)
    samples = points_m[:, None, :] + heights_m[None, :, None] * normals[:, None, :]  # (N, S, 3)
    flat = samples.reshape(-1, 3)
    per_view = []
    for name, depth in depths.items():
        view = views[name]
        cam = view.to_camera(flat)
        z = cam[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = cam[:, :2] / z[:, None]
        ahead = np.isfinite(xy).all(axis=1) & (z > 0)
        surface_z = np.full(len(flat), np.nan)
        surface_z[ahead] = sample_depth(depth, view, distort_normalized(view.camera, xy[ahead]), xy[ahead],
                                        window_px=1)
        # the depth map's surface point on each sample's ray, in the marker frame
        surface = np.column_stack([xy * surface_z[:, None], surface_z]) @ view.T_world_cam[:3, :3].T \
            + view.T_world_cam[:3, 3]
        offset = surface.reshape(samples.shape) - points_m[:, None, :]
        along = np.einsum("nsi,ni->ns", offset, normals)
        off_line = np.linalg.norm(offset - along[..., None] * normals[:, None, :], axis=2)
        per_view.append(np.where(off_line <= CROSSING_BAND_M, along, np.nan))
    if not per_view:
        return np.full(len(points_m), np.nan)
    with warnings.catch_warnings():  # a line no view sees across is NaN, as documented
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmedian(np.stack([np.nanmedian(crossing, axis=1) for crossing in per_view]), axis=0)


def _across(points_m: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Unit vectors (N, 3) across the seam (points_m in order) in the surface: tangent x normal."""
    tangents = np.gradient(points_m, axis=0)
    across = np.cross(tangents, normals)
    return across / np.maximum(np.linalg.norm(across, axis=1, keepdims=True), 1e-12)


def on_convex_edge(surface_m: np.ndarray, normals: np.ndarray, across: np.ndarray,
                   views: dict[str, RegisteredImage], depths: dict[str, DepthMap]) -> bool:
    """Whether a seam raised to the surface (surface_m, in order, with its normals and its unit
    vectors across it, ``_across``) stands on a convex edge: the surface CONVEX_PROBE_M to either
    side lies more than CONVEX_DROP_M below it, the median over every fifth point."""
    every = slice(None, None, 5)
    points, normal, side_step = surface_m[every], normals[every], CONVEX_PROBE_M * across[every]
    with warnings.catch_warnings():  # no crossing anywhere is NaN, which is no edge
        warnings.simplefilter("ignore", RuntimeWarning)
        drops = [np.nanmedian(-surface_heights(points + side * side_step, normal, views, depths))
                 for side in (1.0, -1.0)]
    return bool(all(drop > CONVEX_DROP_M for drop in drops))


def crown_offsets(surface_m: np.ndarray, normals: np.ndarray, across: np.ndarray,
                  views: dict[str, RegisteredImage], depths: dict[str, DepthMap], smooth_samples: int,
                  closed: bool) -> np.ndarray:
    """How far along ``across`` (the unit vectors across the seam, ``_across``) from each point of
    surface_m (in order, with its normals) the crown of its bead lies: the top of a parabola
    through the surface's heights on lines CROWN_STEP_M apart, each line's heights median-filtered
    over smooth_samples along the seam (closed or not) first. NaN where the heights have no top
    within CROWN_REACH_M."""
    offsets = np.arange(-CROWN_REACH_M, CROWN_REACH_M + CROWN_STEP_M / 2, CROWN_STEP_M)
    heights = np.full((len(surface_m), len(offsets)), np.nan)
    for j, offset in enumerate(offsets):
        h = surface_heights(surface_m + offset * across, normals, views, depths, CROWN_LINE_REACH_M)
        known = np.isfinite(h)
        if known.any():
            heights[:, j] = np.where(known, _filled_median(h, known, smooth_samples, closed), np.nan)
    # per point, least squares of h = c + b s + a s^2 over its known heights
    known = np.isfinite(heights)
    A = np.where(known[..., None], offsets[None, :, None] ** np.arange(3), 0.0)  # (N, S, 3): 1, s, s^2
    fit = known.sum(axis=1) >= 5
    vertex = np.full(len(surface_m), np.nan)
    if fit.any():
        lhs = np.einsum("nsi,nsj->nij", A[fit], A[fit])
        rhs = np.einsum("nsi,ns->ni", A[fit], np.where(known[fit], heights[fit], 0.0))
        _, b, a = np.linalg.solve(lhs, rhs[..., None])[..., 0].T
        with np.errstate(divide="ignore", invalid="ignore"):
            top = np.where(a < 0, -b / (2 * a), np.nan)
        vertex[fit] = np.where(np.abs(top) <= CROWN_REACH_M, top, np.nan)
    return vertex


def with_normals(seam_map: SeamMap, lifted: LiftedPoints, window_m: float) -> SeamMap:
    """The seam map with normals on each seam that has none, as the hybrid's: the depth-lifted points'
    around it (lifted), filled along the seam where a stretch has none (a seam without any known stays
    without). A depth or triangulated seam the episode chooses then has the normals the scan's poses
    look along: without them the scanner looks down the marker frame's z, which on a web leaning 30 deg
    over its fillet left that fillet under the web, unseen by the laser."""
    if lifted.normals is None or not len(lifted):
        return seam_map
    lifted_m, lifted_normals, tree = _with_normals_known(lifted)
    if not len(lifted_m):
        return seam_map
    seams = []
    for seam in seam_map.seams:
        if seam.normals is not None or len(seam.points_m) < 2:
            seams.append(seam)
            continue
        normal = _surface_normals(seam.points_m, lifted_m, lifted_normals, tree, window_m)
        known = np.isfinite(normal).all(axis=1)
        seams.append(replace(seam, normals=_fill(normal, known)) if known.any() else seam)
    return replace(seam_map, seams=tuple(seams))


def _onto_the_crown(surface_m: np.ndarray, normals: np.ndarray, views: dict[str, RegisteredImage],
                    depths: dict[str, DepthMap], smooth_samples: int, closed: bool) -> np.ndarray:
    """A seam raised to the surface (surface_m, in order, with its normals), moved across to its
    bead's crown and then onto the surface there where it stands on a convex edge; unchanged
    elsewhere, and where the crown or the surface over it is not found."""
    across = _across(surface_m, normals)
    if not on_convex_edge(surface_m, normals, across, views, depths):
        return surface_m
    offset = crown_offsets(surface_m, normals, across, views, depths, smooth_samples, closed)
    found = np.isfinite(offset)
    if not found.any():
        return surface_m
    crown = surface_m + _filled_median(offset, found, smooth_samples, closed)[:, None] * across
    rise = surface_heights(crown, normals, views, depths, CROWN_LINE_REACH_M)
    landed = np.isfinite(rise)
    if not landed.any():
        return surface_m
    return crown + _filled_median(rise, landed, smooth_samples, closed)[:, None] * normals


def raise_to_surface(seam_map: SeamMap, lifted: LiftedPoints, views: dict[str, RegisteredImage],
                     depths: dict[str, DepthMap], window_m: float, smooth_samples: int = 7) -> SeamMap:
    """The hybrid seam map; unchanged seams (with a warning) where no depth map sees them."""
    if lifted.normals is None or not len(lifted) or not depths:
        return SeamMap(seam_map.seams, "hybrid", seam_map.warnings + ("no depth-lifted points: the hybrid seam is "
                                                                       "the triangulated one",))
    lifted_m, lifted_normals, tree = _with_normals_known(lifted)
    seams, notes = [], list(seam_map.warnings)
    for seam in seam_map.seams:
        P = seam.points_m
        normal = _surface_normals(P, lifted_m, lifted_normals, tree, window_m)
        height = np.full(len(P), np.nan)
        with_normal = np.isfinite(normal).all(axis=1)
        if with_normal.any():
            height[with_normal] = surface_heights(P[with_normal], normal[with_normal], views, depths)
        known = plausible_heights(height)
        if not known.any():
            notes.append(f"no depth map sees the {seam.length_m * 1000:.0f} mm seam's surface: left at the "
                            "triangulated height")
            seams.append(seam)
            continue
        normal = _fill(normal, known)
        surface = P + _filled_median(height, known, smooth_samples, seam.closed)[:, None] * normal
        if len(P) >= smooth_samples:
            surface = _onto_the_crown(surface, normal, views, depths, smooth_samples, seam.closed)
        seams.append(SeamPolyline(surface, seam.closed, seam.support_views, seam.agreement, seam.spread_m, normal))
    return SeamMap(tuple(seams), "hybrid", tuple(notes))
