"""Multi-view fusion of lifted seam points into ordered, smoothed polylines with confidence.

1. Multi-view support: every point is projected into every view; a view that sees it (in the
   image, in front, not hidden behind a known depth) agrees when its weld mask covers the
   projection (within a few pixels of slack for pose error); one that sees the point's surface
   at a grazing angle, where a bead is a sliver, counts only where its mask covers it. A false
   weld that one view believes finds no support in the others and is dropped, and so is a
   stretch of points no other view's own lifted points come near, unless it extends one seam
   the others agree on.
2. Statistical outliers are removed (Open3D).
3. Points closer than ``link_m`` form one seam. Its course is found on nodes ``course_spacing_m``
   apart that cover its points, each the mean of the points round it: the longest path of the
   nodes' minimum spanning tree, closed when the points at its two ends come within
   ``closed_gap_m`` head-on (the gap continuing the course at both ends). Nodes, not the points
   themselves, because the views' points lie in strands side by side (each view's centreline
   lands a little to its own side of a convex bead: 4 mm apart on an outside corner), and a
   path through the points walks up one strand and back down the next. Side arms of the tree
   that reach farther than ``branch_length_m`` from the path are branches of the seam, fused as
   seams of their own.
4. The points are averaged in windows along the course, once over windows as wide as the
   nodes' spacing (a finer course where the seam bends) and then over ``window_m`` along that
   (which merges the duplicates of overlapping views), and smoothed by a spline whose residual
   is bounded by ``smoothing_tolerance_m``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.interpolate import splev, splprep
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree, shortest_path
from scipy.spatial import cKDTree

from weldmap.io.seam_map import SeamMap, SeamPolyline
from weldmap.io.views import RegisteredImage, undistort_px
from weldmap.seam.lift import DepthMap, LiftedPoints, sample_depth, squarest_normals


@dataclass(frozen=True)
class FusionOptions:
    mask_slack_px: int = 3
    min_support_views: int = 2
    """Views (the point's own included) whose masks must agree with a point."""
    min_agreement: float = 0.3
    """Fraction of the views that see a point which must agree with it."""
    min_source_views: int = 2
    """Views (the point's own included) whose lifted points lie within ``corroboration_m`` of a
    point for it to count as corroborated; a stretch of points that are not is kept only where it
    extends one seam of corroborated points. A mask is coarse evidence for a point hidden a few
    millimetres inside the part (its projection lands beside the bead from most sides); the
    other views' own lifted points are not: a centreline that one view alone runs round a web's
    end, from one fillet to the next, lifts to a line through the solid that joined the two
    fillets into one seam, and no other view's lifting comes near it. A seam's end that only one
    view lifts (a ring's flank by the table) still extends its seam."""
    corroboration_m: float = 0.003
    occlusion_tolerance_m: float = 0.004
    max_incidence_deg: float = 80.0
    """A view that sees a point's surface farther than this from square on (the normal from the
    depth map that sees it most squarely) counts for the point where its mask covers it, but not
    against it where its mask does not: there a bead is a sliver a pixel or two wide that the
    segmenter misses, and past a curved part's limb the depth maps do not hide a point within the
    occlusion tolerance. On the low flank of an 87 mm pipe's ring the views 60-70 deg off its
    normal found the bead and those at 85-110 deg did not, and the flank fell below
    ``min_agreement``: completeness 0.937 -> 0.994 (ring 12 mm longer). Of 190 saved ci episodes
    re-localized, 157 the same, every change on a pipe or a tube; 75 deg gave the same seams on
    them but one."""
    outlier_neighbors: int = 16
    outlier_std: float = 2.5
    link_m: float = 0.005
    min_seam_length_m: float = 0.02
    window_m: float = 0.003
    """Points within half this arc length of a curve sample are averaged into it."""
    spacing_m: float = 0.001
    smoothing_tolerance_m: float = 0.0003
    """RMS deviation the smoothing spline may take from the averaged samples."""
    course_spacing_m: float = 0.005
    """Least distance between the nodes the seam's course is found on: wider than the strands the
    views' points lie in side by side, finer than the seam's bends."""
    branch_length_m: float = 0.01
    """A side arm of the seam's course reaching farther than this from it is a branch (fused on
    its own); shorter ones are the strands of one bead."""
    closed_gap_m: float = 0.01
    """A seam whose ends come this close, meeting head-on, is closed (if four times as long)."""
    closing_bend_deg: float = 60.0
    """Most a loop's course may bend where it closes across the gap between its ends: ends side by
    side (two parallel seams joined at their other end) are not a loop."""


def projected_depths(points_m: np.ndarray, image: RegisteredImage, depth: DepthMap | None,
                     shape_hw: tuple[int, int], window_px: int = 1
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(px (N, 2), z (N,), inside (N,), surface_z (N,)): where the points project in the view, their
    depth along the camera's axis, whether they land in the image (shape_hw) in front of the camera,
    and the depth map's depth there (sample_depth over window_px; NaN outside, without a map or
    where it has none)."""
    px, z = image.project_px(points_m)
    h, w = shape_hw
    u, v = np.round(px[:, 0]), np.round(px[:, 1])
    inside = (z > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    surface_z = np.full(len(points_m), np.nan)
    if depth is not None and inside.any():
        surface_z[inside] = sample_depth(depth, image, px[inside], undistort_px(image.camera, px[inside]), window_px)
    return px, z, inside, surface_z


def visible_projections(points_m: np.ndarray, image: RegisteredImage, depth: DepthMap | None,
                        shape_hw: tuple[int, int], occlusion_tolerance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(px (N, 2), sees (N,)): where the points project in the view, and whether they land in the
    image in front of the camera and (with a depth map) are not hidden behind a nearer surface."""
    px, z, sees, surface_z = projected_depths(points_m, image, depth, shape_hw)
    sees &= ~(np.isfinite(surface_z) & (z > surface_z + occlusion_tolerance_m))
    return px, sees


def witness_normals(points_m: np.ndarray, views: dict[str, RegisteredImage], depths: dict[str, DepthMap],
                    max_incidence_deg: float) -> np.ndarray:
    """The points' surface normals (N, 3) that ``grazing`` judges by (squarest_normals); NaN, so
    that every view is a witness, without depth maps or for a max_incidence_deg of 90 or more."""
    if depths and max_incidence_deg < 90:
        return squarest_normals(points_m, views, depths)
    return np.full((len(points_m), 3), np.nan)


def grazing(points_m: np.ndarray, normals_m: np.ndarray, image: RegisteredImage, max_incidence_deg: float
            ) -> np.ndarray:
    """(N,) whether the view sees the points' surface (normals_m (N, 3)) farther than
    max_incidence_deg from square on, or from behind; False where the normal is unknown (NaN)."""
    to_camera = image.center_m - points_m
    cos = np.einsum("ij,ij->i", normals_m, to_camera) / np.linalg.norm(to_camera, axis=1)
    return cos < np.cos(np.radians(max_incidence_deg))


def multiview_support(points_m: np.ndarray, views: dict[str, RegisteredImage], masks: dict[str, np.ndarray],
                      depths: dict[str, DepthMap], options: FusionOptions) -> tuple[np.ndarray, np.ndarray]:
    """(support, seeing) per point: views whose (dilated) mask covers it, and views that see it; a
    view that sees it at a grazing angle (options.max_incidence_deg) counts only where it supports it."""
    normals = witness_normals(points_m, views, depths, options.max_incidence_deg)
    support = np.zeros(len(points_m), int)
    seeing = np.zeros(len(points_m), int)
    kernel = np.ones((2 * options.mask_slack_px + 1,) * 2, np.uint8)
    for name, image in views.items():
        if name not in masks:
            continue
        mask = cv2.dilate(masks[name].astype(np.uint8), kernel) > 0
        px, sees = visible_projections(points_m, image, depths.get(name), mask.shape, options.occlusion_tolerance_m)
        idx = np.flatnonzero(sees)
        covered = mask[np.round(px[idx, 1]).astype(int), np.round(px[idx, 0]).astype(int)]
        witness = covered | ~grazing(points_m[idx], normals[idx], image, options.max_incidence_deg)
        seeing[idx[witness]] += 1
        support[idx[covered]] += 1
    return support, seeing


def corroborating_views(points_m: np.ndarray, view: np.ndarray, radius_m: float) -> np.ndarray:
    """Per point, the distinct views whose points (view: (N,) source view index) lie within
    radius_m of it, its own included."""
    counts = np.ones(len(points_m), int)
    for k in np.unique(view):
        own = view == k
        nearest, _ = cKDTree(points_m[own]).query(points_m[~own], distance_upper_bound=radius_m)
        counts[np.flatnonzero(~own)[np.isfinite(nearest)]] += 1
    return counts


def corroborated_or_extending(points_m: np.ndarray, corroborated: np.ndarray, link_m: float) -> np.ndarray:
    """Which points (N, 3) to keep: the corroborated ones (N,), and each stretch of the others
    (points linked to each other within link_m) that links to the corroborated points of exactly
    one seam: a seam's end that one view alone lifts extends it, but such a stretch neither
    stands alone nor joins two seams."""
    n = len(points_m)
    if corroborated.all():
        return corroborated
    pairs = cKDTree(points_m).query_pairs(link_m, output_type="ndarray")
    ends_corroborated = corroborated[pairs]
    both, neither = ends_corroborated.all(axis=1), ~ends_corroborated.any(axis=1)

    def components(links: np.ndarray) -> np.ndarray:
        return connected_components(coo_matrix((np.ones(len(links)), (links[:, 0], links[:, 1])), shape=(n, n)),
                                    directed=False)[1]

    seam, stretch = components(pairs[both]), components(pairs[neither])
    across = pairs[~both & ~neither]
    first_fixed = corroborated[across[:, 0]]
    loose, fixed = np.where(first_fixed, across[:, 1], across[:, 0]), np.where(first_fixed, across[:, 0], across[:, 1])
    links = np.unique(np.column_stack([stretch[loose], seam[fixed]]), axis=0)
    seams_linked = np.bincount(links[:, 0], minlength=n)
    return corroborated | (seams_linked[stretch] == 1)


def _remove_statistical_outliers(points_m: np.ndarray, options: FusionOptions) -> np.ndarray:
    """Indices of the points Open3D's statistical filter keeps."""
    import open3d as o3d

    if len(points_m) <= options.outlier_neighbors:
        return np.arange(len(points_m))
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points_m))
    _, kept = cloud.remove_statistical_outlier(nb_neighbors=options.outlier_neighbors, std_ratio=options.outlier_std)
    return np.asarray(kept, int)


def _spanning_tree(points_m: np.ndarray, pairs: np.ndarray):
    """The minimum spanning tree (sparse, by distance) of the graph of points linked by pairs."""
    n = len(points_m)
    weights = np.linalg.norm(points_m[pairs[:, 0]] - points_m[pairs[:, 1]], axis=1) + 1e-12
    return minimum_spanning_tree(coo_matrix((weights, (pairs[:, 0], pairs[:, 1])), shape=(n, n)).tocsr())


def _longest_path(tree) -> np.ndarray:
    """Node indices along the longest path of a tree (two sweeps of shortest paths)."""
    if tree.shape[0] == 1:
        return np.zeros(1, int)
    first = shortest_path(tree, directed=False, indices=0)
    a = int(np.argmax(np.where(np.isfinite(first), first, -1)))
    dist, pred = shortest_path(tree, directed=False, indices=a, return_predecessors=True)
    b = int(np.argmax(np.where(np.isfinite(dist), dist, -1)))
    path = [b]
    while path[-1] != a:
        path.append(int(pred[path[-1]]))
    return np.array(path[::-1])


def _side_arms(tree, path: np.ndarray) -> list[np.ndarray]:
    """The nodes hanging off the path in the tree, arm by arm, with the path node each hangs on
    first."""
    on_path = np.zeros(tree.shape[0], bool)
    on_path[path] = True
    coo = tree.tocoo()
    # the tree without the path's own edges falls apart into one piece per path node
    keep = ~(on_path[coo.row] & on_path[coo.col])
    forest = coo_matrix((coo.data[keep], (coo.row[keep], coo.col[keep])), shape=tree.shape)
    _, piece = connected_components(forest, directed=False)
    arms = []
    for node in path:
        members = np.flatnonzero((piece == piece[node]) & ~on_path)
        if len(members):
            arms.append(np.r_[node, members])
    return arms


def _cover(points_m: np.ndarray, spacing_m: float) -> np.ndarray:
    """Indices of points no two closer than spacing_m, every point within spacing_m of one."""
    tree = cKDTree(points_m)
    covered = np.zeros(len(points_m), bool)
    seeds = []
    for i in range(len(points_m)):
        if not covered[i]:
            seeds.append(i)
            covered[tree.query_ball_point(points_m[i], spacing_m)] = True
    return np.array(seeds)


def _course(points_m: np.ndarray, pairs: np.ndarray, options: FusionOptions
            ) -> tuple[np.ndarray, bool, np.ndarray]:
    """(course, closed, on_course): the seam's course through its linked points as a polyline of
    node means (the first node repeated at its end when closed), whether it is closed, and
    which points it describes; the others lie on side arms of the nodes' tree that reach
    farther than ``branch_length_m`` from it: branches, fused on their own."""
    seeds = _cover(points_m, options.course_spacing_m)
    owner = cKDTree(points_m[seeds]).query(points_m)[1]
    # each node the mean of the points within twice the spacing, so that it lies between strands
    # side by side (seeds taken on alternate strands would zigzag between them)
    balls = cKDTree(points_m).query_ball_point(points_m[seeds], 2 * options.course_spacing_m)
    nodes = np.array([points_m[ball].mean(axis=0) for ball in balls])
    ends = np.sort(owner[pairs], axis=1)
    ends = ends[ends[:, 0] != ends[:, 1]]
    key = np.unique(ends[:, 0] * len(seeds) + ends[:, 1])  # the links between nodes, each once
    links = np.column_stack([key // len(seeds), key % len(seeds)])
    tree = _spanning_tree(nodes, links)
    path = _longest_path(tree)
    branch_nodes = [arm[1:] for arm in _side_arms(tree, path)
                    if np.linalg.norm(nodes[arm[1:]] - nodes[arm[0]], axis=1).max() > options.branch_length_m]
    on_course = ~np.isin(owner, np.concatenate(branch_nodes)) if branch_nodes else np.ones(len(points_m), bool)
    course = nodes[path]
    length = float(np.linalg.norm(np.diff(course, axis=0), axis=1).sum())
    closed = False
    if len(path) > 4 and length > 4 * options.closed_gap_m:
        # closed where the points of the path's first two nodes come near those of its last two
        head, tail = points_m[np.isin(owner, path[:2])], points_m[np.isin(owner, path[-2:])]
        closed = bool(cKDTree(tail).query(head)[0].min() < options.closed_gap_m) and _meets_head_on(course, options)
    return (np.vstack([course, course[:1]]) if closed else course), closed, on_course


def _meets_head_on(course_m: np.ndarray, options: FusionOptions) -> bool:
    """Whether the gap from the course's last node to its first continues the course at both
    ends, bending by less than closing_bend_deg from the end segments' directions."""
    gap = course_m[0] - course_m[-1]
    if np.linalg.norm(gap) < 1e-9:
        return True
    limit = np.cos(np.radians(options.closing_bend_deg))

    def bend_cos(a: np.ndarray, b: np.ndarray) -> float:
        return float(a @ b / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-12))

    return bool(bend_cos(course_m[-1] - course_m[-2], gap) > limit
                and bend_cos(gap, course_m[1] - course_m[0]) > limit)


def _along(course_m: np.ndarray, points_m: np.ndarray, closed: bool, run_on_m: float) -> np.ndarray:
    """Arc length of each point's nearest place on the course, looked for on the two segments
    beside the point's nearest vertex; an open course runs on past its ends along its end
    segments by run_on_m, so that the points beyond its end nodes (their means) keep their
    place."""
    a, seg = course_m[:-1], np.diff(course_m, axis=0)
    seg_len = np.maximum(np.linalg.norm(seg, axis=1), 1e-9)
    lo, hi = np.zeros(len(seg)), np.ones(len(seg))
    if not closed:
        lo[0], hi[-1] = -run_on_m / seg_len[0], 1.0 + run_on_m / seg_len[-1]
    vertex = cKDTree(course_m).query(points_m)[1]
    n_seg = len(seg)
    best_s, best_d = np.zeros(len(points_m)), np.full(len(points_m), np.inf)
    for k in (vertex - 1, vertex):  # the segments ending and starting at the vertex
        k = np.mod(k, n_seg) if closed else np.clip(k, 0, n_seg - 1)
        t = np.clip(np.einsum("nk,nk->n", points_m - a[k], seg[k]) / seg_len[k] ** 2, lo[k], hi[k])
        d = np.linalg.norm(points_m - a[k] - t[:, None] * seg[k], axis=1)
        better = d < best_d
        start = np.r_[0.0, np.cumsum(seg_len)][k]
        best_s[better], best_d[better] = (start + t * seg_len[k])[better], d[better]
    return best_s


def _window_means(points_m: np.ndarray, weight: np.ndarray, s: np.ndarray, first: float, last: float,
                  spacing_m: float, window_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(samples, counts): the weighted mean point every spacing_m of arc length from first to
    last, over the points within half window_m of it, and how many points each has."""
    centres = np.arange(first + 0.5 * spacing_m, last, spacing_m)
    order = np.argsort(s)
    s_sorted = s[order]
    lo, hi = np.searchsorted(s_sorted, centres - 0.5 * window_m), np.searchsorted(s_sorted, centres + 0.5 * window_m)
    filled = hi > lo
    samples = [np.average(points_m[order[a:b]], axis=0, weights=weight[order[a:b]] + 1e-6)
               for a, b in zip(lo[filled], hi[filled])]
    return np.asarray(samples).reshape(-1, 3), (hi - lo)[filled]


def _without_loose_ends(samples: np.ndarray, counts: np.ndarray, options: FusionOptions
                        ) -> tuple[np.ndarray, np.ndarray]:
    """An open seam's samples (K, 3) and their point counts without the few at either end that lie
    beyond a step longer than options.window_m. Samples options.spacing_m apart average windows of
    options.window_m that share most of their points, so no two neighbours lie that far apart
    unless their points differ: at an end, points off the seam that reach past the seam's own
    points have their places piled at the course's end (a web's end face above a fillet's end,
    the last two samples 5.5 mm up the web where the bead ended)."""
    steps = np.linalg.norm(np.diff(samples, axis=0), axis=1)
    reach = min(int(round(options.window_m / options.spacing_m)), len(steps) // 2)
    head = np.flatnonzero(steps[:reach] > options.window_m)
    tail = np.flatnonzero(steps[len(steps) - reach:] > options.window_m) + len(steps) - reach
    first = int(head[-1]) + 1 if len(head) else 0
    last = int(tail[0]) + 1 if len(tail) else len(samples)
    return samples[first:last], counts[first:last]


def _order_and_smooth(points_m: np.ndarray, weight: np.ndarray, pairs: np.ndarray, options: FusionOptions
                      ) -> tuple[np.ndarray, bool, np.ndarray] | None:
    """(curve, closed, on_course): the seam's smoothed curve, whether it is closed, and which of
    its points lie on that course (the rest belong to a branch); None for no seam."""
    course, closed, on_course = _course(points_m, pairs, options)
    if len(course) < 2:  # all within a node's reach: far shorter than a seam
        return None
    s = _along(course, points_m[on_course], closed, 2 * options.course_spacing_m)
    if closed:
        loop = float(np.linalg.norm(np.diff(course, axis=0), axis=1).sum())
        s, first, last = np.mod(s, loop), 0.0, loop
    else:
        first, last = float(s.min()), float(s.max())
    if last - first < options.min_seam_length_m:
        return None
    points_m, weight = points_m[on_course], weight[on_course]
    # once more along a finer course where the seam bends: means over windows as wide as the
    # nodes' spacing, which no strand's own wiggle survives
    coarse, _ = _window_means(points_m, weight, s, first, last, options.spacing_m, options.course_spacing_m)
    if len(coarse) < 2:
        return None
    fine = np.vstack([coarse, coarse[:1]]) if closed else coarse
    s = _along(fine, points_m, closed, 2 * options.course_spacing_m)
    if closed:
        last = float(np.linalg.norm(np.diff(fine, axis=0), axis=1).sum())
        s = np.mod(s, last)
    else:
        first, last = float(s.min()), float(s.max())
    samples, sample_w = _window_means(points_m, weight, s, first, last, options.spacing_m, options.window_m)
    if not closed:
        samples, sample_w = _without_loose_ends(samples, sample_w, options)
    if len(samples) < 4:
        return None
    # the spline's smoothing: sum of squared weighted residuals <= m * tolerance^2
    w = np.sqrt(np.asarray(sample_w, float))
    w /= w.mean()
    try:
        tck, _ = splprep(samples.T, w=w, s=len(samples) * options.smoothing_tolerance_m**2, per=int(closed), quiet=2)
    except (ValueError, TypeError):
        return samples, closed, on_course
    dense = np.column_stack(splev(np.linspace(0, 1, 20 * len(samples)), tck))
    length = float(np.linalg.norm(np.diff(dense, axis=0), axis=1).sum())
    n_out = max(int(np.ceil(length / options.spacing_m)), 2)
    cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))]
    u = np.interp(np.linspace(0, cum[-1], n_out, endpoint=not closed), cum, np.linspace(0, 1, len(dense)))
    return np.column_stack(splev(u, tck)), closed, on_course


def _links_within(members: np.ndarray, pairs: np.ndarray, n: int) -> np.ndarray:
    """The pairs (of n points) that join two of ``members`` (sorted, each once), as indices into
    members."""
    if len(members) == n:  # all of them, in order: every pair as it is
        return pairs
    remap = -np.ones(n, int)
    remap[members] = np.arange(len(members))
    links = remap[pairs]
    return links[(links >= 0).all(axis=1)]


def _linked_groups(members: np.ndarray, pairs: np.ndarray, n: int) -> list[np.ndarray]:
    """The points ``members`` split where no link joins them, largest first."""
    if not len(members):
        return []
    links = _links_within(members, pairs, n)
    _, labels = connected_components(coo_matrix((np.ones(len(links)), (links[:, 0], links[:, 1])),
                                                shape=(len(members), len(members))), directed=False)
    return [members[labels == label] for label in np.argsort(-np.bincount(labels))]


def fuse(lifted: LiftedPoints, views: dict[str, RegisteredImage], masks: dict[str, np.ndarray],
         depths: dict[str, DepthMap], options: FusionOptions = FusionOptions()) -> tuple[SeamMap, dict]:
    """Fused seam map and a diagnostics dict (counts at every step, warnings)."""
    warnings: list[str] = []
    info: dict = {"n_lifted": len(lifted)}
    if not len(lifted):
        warnings.append("no seam point could be lifted to 3D: no weld found, or no view has a partner/depth")
        return SeamMap((), lifted.method, tuple(warnings)), {**info, "warnings": warnings}
    support, seeing = multiview_support(lifted.points_m, views, masks, depths, options)
    agreement = support / np.maximum(seeing, 1)
    keep = (support >= options.min_support_views) & (agreement >= options.min_agreement)
    info["n_supported"] = int(keep.sum())
    corroborated = corroborating_views(lifted.points_m[keep], lifted.view[keep],
                                       options.corroboration_m) >= options.min_source_views
    keep[keep] = corroborated_or_extending(lifted.points_m[keep], corroborated, options.link_m)
    info["n_corroborated"] = int(keep.sum())
    if not keep.any():
        sources = sorted({lifted.views[i] for i in lifted.view})
        others = "any other view" if options.min_source_views <= 2 else f"{options.min_source_views - 1} other views"
        why = (f"is seen as weld by fewer than {options.min_support_views} views" if not info["n_supported"] else
               f"lies farther than {options.corroboration_m * 1000:.0f} mm from the lifted points of {others}")
        warnings.append(f"every lifted point {why} (weld found in {', '.join(sources)}): a seam needs at least "
                        "two views")
        return SeamMap((), lifted.method, tuple(warnings)), {**info, "warnings": warnings}
    idx = np.flatnonzero(keep)
    idx = idx[_remove_statistical_outliers(lifted.points_m[idx], options)]
    info["n_after_outlier_filter"] = int(len(idx))
    pts, wts = lifted.points_m[idx], lifted.weight[idx]
    pairs = cKDTree(pts).query_pairs(options.link_m, output_type="ndarray")
    seams = []
    groups = _linked_groups(np.arange(len(pts)), pairs, len(pts))
    while groups:
        members = groups.pop(0)
        if len(members) < 4:
            continue
        result = _order_and_smooth(pts[members], wts[members], _links_within(members, pairs, len(pts)), options)
        if result is None:
            continue
        curve, closed, on_course = result
        groups.extend(_linked_groups(members[~on_course], pairs, len(pts)))  # its branches, fused on their own
        members = members[on_course]
        # per curve point: the raw points near it give its support, agreement and spread
        near = cKDTree(pts[members]).query_ball_point(curve, 0.5 * options.window_m + options.spacing_m)
        raw_tree = cKDTree(curve)
        residual = raw_tree.query(pts[members])[0]
        sup = np.array([np.median(support[idx[members[n]]]) if n else 0 for n in near])
        agr = np.array([np.median(agreement[idx[members[n]]]) if n else 0.0 for n in near])
        spread = np.array([np.sqrt(np.mean(residual[n] ** 2)) if n else np.nan for n in near])
        seams.append(SeamPolyline(curve, closed, sup.astype(int), agr, spread))
    info["n_seams"] = len(seams)
    if not seams:
        warnings.append(f"the supported seam points form no seam longer than {options.min_seam_length_m * 1000:.0f} mm")
    info["warnings"] = warnings
    return SeamMap(tuple(seams), lifted.method, tuple(warnings)), info
