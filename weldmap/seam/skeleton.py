"""Centrelines of weld regions of any shape: the region's skeleton, traced into ordered paths.

A bead in a photo can be straight, an arc of an ellipse (a pipe's ring seen obliquely), a closed
loop, an S or a branch (two seams meeting). The region's medial axis follows all of these, so no
shape is assumed: spurs the skeleton grows at bumps of the outline (shorter than about a bead
width) are pruned, the graph is cut at its junctions into paths (one per branch; a loop stays one
closed path), every path point is moved across the path to the probability-weighted centre of
the bead's cross-section (sub-pixel), and the path is smoothed over about half a bead width.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import map_coordinates, uniform_filter1d

OFFSETS = tuple((dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0))
MAX_PRUNE_ROUNDS = 3  # a spur pruned can leave a shorter one behind at a former junction


@dataclass(frozen=True)
class SkeletonPath:
    """points_px (N, 2) ordered (x, y); weight (N,) the cross-section's mean probability; closed for
    a loop (the last point joins the first)."""

    points_px: np.ndarray
    weight: np.ndarray
    closed: bool


def _graph(pixels: set[tuple[int, int]]) -> dict[tuple[int, int], list[tuple[int, int]]]:
    """8-neighbour graph of skeleton pixels without the diagonal links that a shared 4-neighbour
    already joins (a staircase step would otherwise count as a junction)."""
    graph = {}
    for r, c in pixels:
        links = []
        for dr, dc in OFFSETS:
            q = (r + dr, c + dc)
            if q not in pixels:
                continue
            if dr and dc and ((r + dr, c) in pixels or (r, c + dc) in pixels):
                continue
            links.append(q)
        graph[(r, c)] = links
    return graph


def _trace(graph: dict) -> list[tuple[list, bool, bool, bool]]:
    """Every path between nodes (pixels of degree other than 2), and every loop without a node:
    (pixels, closed, starts at a junction, ends at a junction)."""
    nodes = {p for p, links in graph.items() if len(links) != 2}
    used: set[frozenset] = set()
    paths = []
    for node in nodes:
        for first in graph[node]:
            if frozenset((node, first)) in used:
                continue
            path, prev, cur = [node, first], node, first
            used.add(frozenset((node, first)))
            while cur not in nodes:
                step = [q for q in graph[cur] if q != prev and frozenset((cur, q)) not in used]
                if not step:
                    break
                used.add(frozenset((cur, step[0])))
                path.append(step[0])
                prev, cur = cur, step[0]
            paths.append((path, False, len(graph[node]) > 2, cur in nodes and len(graph[cur]) > 2))
    seen = {p for path, *_ in paths for p in path}
    for start in graph:
        if start in seen or start in nodes:
            continue
        path, prev, cur = [start], None, start
        while True:
            step = [q for q in graph[cur] if q != prev and q not in path[-2:]]
            if not step or step[0] == start:
                break
            path.append(step[0])
            prev, cur = cur, step[0]
        seen.update(path)
        paths.append((path, True, False, False))
    return paths


def _length(path: list) -> float:
    p = np.asarray(path, float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _pruned(pixels: set, spur_px: float) -> set:
    """The skeleton without spurs: paths from an end pixel to a junction shorter than spur_px."""
    for _ in range(MAX_PRUNE_ROUNDS):
        graph = _graph(pixels)
        spurs = [path for path, closed, start_j, end_j in _trace(graph)
                 if not closed and (start_j != end_j) and _length(path) < spur_px]
        if not spurs:
            break
        for path in spurs:
            pixels -= set(path[1:] if len(graph[path[0]]) > 2 else path[:-1])
    return pixels


def _centred(points_rc: np.ndarray, probability: np.ndarray, half_width_px: float, closed: bool
             ) -> tuple[np.ndarray, np.ndarray]:
    """Each point moved along the path's normal to the probability-weighted centre of the cross-
    section within half_width_px; returns (x, y) points and the cross-section's mean probability."""
    xy = points_rc[:, ::-1].astype(float)
    window = max(int(round(half_width_px)), 2)
    smooth = uniform_filter1d(xy, size=2 * window + 1, axis=0, mode="wrap" if closed else "nearest")
    tangent = np.gradient(smooth, axis=0)
    if closed and len(xy) > 2:
        tangent[0], tangent[-1] = smooth[1] - smooth[-1], smooth[0] - smooth[-2]
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    offsets = np.arange(-np.ceil(half_width_px), np.ceil(half_width_px) + 0.5, 0.5)
    samples = xy[:, None, :] + offsets[None, :, None] * normal[:, None, :]
    prob = map_coordinates(probability, [samples[..., 1].ravel(), samples[..., 0].ravel()], order=1,
                           mode="constant", cval=0.0).reshape(samples.shape[:2])
    total = prob.sum(axis=1)
    shift = np.where(total > 0, (prob * offsets).sum(axis=1) / np.maximum(total, 1e-9), 0.0)
    inside = prob > 0
    weight = np.where(inside.any(axis=1), prob.sum(axis=1) / np.maximum(inside.sum(axis=1), 1), 0.0)
    return xy + shift[:, None] * normal, weight


def _smoothed(xy: np.ndarray, half_window: int, closed: bool) -> np.ndarray:
    """Moving average over 2 half_window + 1 points; on an open path the window narrows towards the
    ends, so the ends stay where they are (a padded filter would pull them inwards)."""
    if closed:
        return uniform_filter1d(xy, size=2 * half_window + 1, axis=0, mode="wrap")
    n = len(xy)
    cum = np.vstack([np.zeros((1, 2)), np.cumsum(xy, axis=0)])
    i = np.arange(n)
    k = np.minimum(np.minimum(i, n - 1 - i), half_window)
    return (cum[i + k + 1] - cum[i - k]) / (2 * k + 1)[:, None]


def _resampled(xy: np.ndarray, weight: np.ndarray, closed: bool, step_px: float) -> tuple[np.ndarray, np.ndarray]:
    pts = np.vstack([xy, xy[:1]]) if closed else xy
    w = np.r_[weight, weight[:1]] if closed else weight
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    if s[-1] <= 0:
        return xy[:1], weight[:1]
    at = np.arange(0.0, s[-1] + 1e-9, step_px)
    if closed:
        at = np.r_[at[at < s[-1] - 0.5 * step_px], s[-1]]  # the loop ends where it starts
    return np.column_stack([np.interp(at, s, pts[:, 0]), np.interp(at, s, pts[:, 1])]), np.interp(at, s, w)


def _extended(points_rc: np.ndarray, region: np.ndarray, reach_px: float, at_start: bool) -> np.ndarray:
    """The path continued from one free end along its end direction while it stays in the region:
    the medial axis stops about half a bead width short of the bead's end."""
    end = points_rc[0] if at_start else points_rc[-1]
    back = points_rc[min(int(reach_px), len(points_rc) - 1)] if at_start else points_rc[max(-int(reach_px) - 1,
                                                                                           -len(points_rc))]
    direction = (end - back).astype(float)
    norm = np.linalg.norm(direction)
    if norm == 0:
        return points_rc
    direction /= norm
    added = []
    for k in range(1, int(np.ceil(reach_px)) + 1):
        r, c = np.round(end + k * direction).astype(int)
        if not (0 <= r < region.shape[0] and 0 <= c < region.shape[1]) or not region[r, c]:
            break
        added.append((r, c))
    if not added:
        return points_rc
    added = np.asarray(added, int)
    return np.vstack([added[::-1], points_rc]) if at_start else np.vstack([points_rc, added])


def skeleton_paths(region: np.ndarray, probability: np.ndarray, width_px: float, min_length_px: float,
                   step_px: float = 1.0) -> list[SkeletonPath]:
    """Ordered centrelines of one weld region (bool (H, W)) whose probability map is ``probability``
    (zero outside the region), its bead ``width_px`` wide; paths shorter than min_length_px are dropped."""
    from skimage.morphology import remove_small_holes, skeletonize

    # holes much smaller than the bead's width squared are gaps in the mask, not the inside of a ring
    filled = remove_small_holes(region, max_size=int(max(4.0 * width_px**2, 16)))
    pixels = set(zip(*np.nonzero(skeletonize(filled))))
    pixels = _pruned(pixels, spur_px=max(1.5 * width_px, 4.0))
    half = max(0.75 * width_px, 2.0)
    out = []
    for path, closed, start_j, end_j in _trace(_graph(pixels)):
        points = np.asarray(path, int)
        # a bead width at a junction belongs to both branches: their cross-sections run into each
        # other, so it is not centred (below, the branch is run on to the junction instead)
        trim = int(round(width_px))
        node_start = points[0, ::-1].astype(float) if start_j and not closed else None
        node_end = points[-1, ::-1].astype(float) if end_j and not closed else None
        if node_start is not None:
            points = points[trim:]
        if node_end is not None:
            points = points[:len(points) - trim]
        if len(points) < 2:
            continue
        if not closed:
            if not start_j:
                points = _extended(points, filled, width_px, at_start=True)
            if not end_j:
                points = _extended(points, filled, width_px, at_start=False)
        if _length(points) < min_length_px:
            continue
        xy, weight = _centred(points, probability, half, closed)
        xy = _smoothed(xy, max(int(round(0.25 * width_px)), 1), closed)
        xy, weight = _resampled(xy, weight, closed, step_px)
        xy, weight = _run_on_to(node_start, xy, weight, probability, step_px, at_start=True)
        xy, weight = _run_on_to(node_end, xy, weight, probability, step_px, at_start=False)
        out.append(SkeletonPath(xy, weight, closed))
    return out


def _run_on_to(node_xy: np.ndarray | None, xy: np.ndarray, weight: np.ndarray, probability: np.ndarray,
               step_px: float, at_start: bool) -> tuple[np.ndarray, np.ndarray]:
    """The centred path continued in a straight line from its end to the junction it was trimmed
    back from (node_xy; None: the end is free), weighted by the probability there. Seams meeting
    at a node (the corner of a box: two floor fillets and the one up the walls' corner) end at the
    node; a path stopping a bead width short of it in every view left each seam 14-20 mm short."""
    if node_xy is None:
        return xy, weight
    end = xy[0] if at_start else xy[-1]
    span = float(np.linalg.norm(node_xy - end))
    if span < step_px:
        return xy, weight
    t = np.arange(1, int(span / step_px) + 1)[:, None] * (step_px / span)
    run = end + t * (node_xy - end)
    run_weight = map_coordinates(probability, [run[:, 1], run[:, 0]], order=1, mode="constant", cval=0.0)
    if at_start:
        return np.vstack([run[::-1], xy]), np.r_[run_weight[::-1], weight]
    return np.vstack([xy, run]), np.r_[weight, run_weight]
