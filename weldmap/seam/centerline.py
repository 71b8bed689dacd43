"""Seam centrelines in one image: from a weld mask (and its probabilities) to ordered 2D polylines.

Each connected weld region that is confident, large and elongated enough gives its centrelines.
By default (``method="skeleton"``) they are traced along the region's skeleton, which follows any
shape a bead shows: arcs, closed loops, S-curves, branches (weldmap.seam.skeleton). The paper's
method, kept as ``method="pieces"``: principal direction by PCA, slices across it, the centre of
each slice; a component that bends (an L or a U around a rectangular tube) is split where its
slice centres leave the straight line (recursively, like Douglas-Peucker), and every straight
piece is sliced along its own direction. Both centre the line on the probability across the
bead, so sub-pixel.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np


@dataclass(frozen=True)
class CenterlineOptions:
    """Pixel units throughout."""

    min_area_px: int = 80  # smaller components are noise or spatter
    slice_step_px: float = 1.0
    max_deviation_px: float = 2.5  # slice centres further than this from a piece's axis split it
    min_piece_length_px: float = 12.0
    threshold: float = 0.5
    low_threshold: float = 0.4
    """Pixels above this that connect to pixels above ``threshold`` are weld too (see weld_mask).
    On the segmenter's edge-refined maps (weldmap.seg.model.edge_refined) 0.4 rather than 0.3:
    the ci episode's hybrid seam 0.46 mm rather than 0.51 (max 1.75 rather than 2.26 mm,
    precision 1.000 rather than 0.995), the reconstruction and masks reused; 0.35 gave 0.51."""
    min_elongation: float = 2.0
    """Components shorter than this many widths are blobs, not beads: a blob of spatter or a
    reflection is about as long as it is wide, a short seam seen along itself two to three
    times (the 33 mm fillets of a gusset, each cut off from the long seam's region by the
    gusset: 2.4-3.1 in the ci views, 3.0 kept a quarter of them). On 64 other saved ci
    episodes 2.0 changed four seams, by 0.02 mm or less."""
    method: Literal["skeleton", "pieces"] = "skeleton"
    """skeleton: the region's medial axis traced into paths, any shape (weldmap.seam.skeleton);
    pieces: the region cut into straight pieces sliced along their axes (beads that are straight
    or bend at corners)."""
    min_mean_probability: float = 0.75
    """Components the segmenter is unsure of are dropped: on the ci capture the bead's components
    averaged 0.92-0.94, false welds (heat-tint edges beside the bead) 0.53-0.72."""


@dataclass(frozen=True)
class Centerline:
    """points_px: (N, 2) ordered (x, y) pixel positions; weight: (N,) mean probability of each slice."""

    points_px: np.ndarray
    weight: np.ndarray


def _principal_axis(xy: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mean = (xy * w[:, None]).sum(0) / w.sum()
    d = xy - mean
    cov = (d * w[:, None]).T @ d / w.sum()
    _, vectors = np.linalg.eigh(cov)
    return mean, vectors[:, -1]


def _slice_centres(xy: np.ndarray, w: np.ndarray, mean: np.ndarray, axis: np.ndarray, step: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Probability-weighted centre of every slice across the axis: (centres (M, 2), along (M,), weight (M,))."""
    t = (xy - mean) @ axis
    bins = np.floor((t - t.min()) / step).astype(int)
    n = bins.max() + 1
    sw = np.bincount(bins, w, n)
    keep = sw > 0
    cx = np.bincount(bins, w * xy[:, 0], n)[keep] / sw[keep]
    cy = np.bincount(bins, w * xy[:, 1], n)[keep] / sw[keep]
    count = np.bincount(bins, None, n)[keep]
    return np.column_stack([cx, cy]), (np.arange(n)[keep] + 0.5) * step + t.min(), sw[keep] / count


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip((p - a) @ ab / max(ab @ ab, 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def _pieces(xy: np.ndarray, w: np.ndarray, options: CenterlineOptions, min_length_px: float,
            depth: int = 0) -> list[Centerline]:
    """Straight pieces of one component, each sliced along its own axis; no piece shorter than
    min_length_px (a piece not much longer than the bead is wide has no direction)."""
    mean, axis = _principal_axis(xy, w)
    centres, along, weight = _slice_centres(xy, w, mean, axis, options.slice_step_px)
    normal = np.array([-axis[1], axis[0]])
    deviation = (centres - mean) @ normal
    length = along.max() - along.min()
    if depth < 6 and length > 2 * min_length_px:
        # the chord between the ends, not the axis, tells a bend from a straight piece
        a, b = centres[0], centres[-1]
        chord = (b - a) / max(np.linalg.norm(b - a), 1e-9)
        off = np.abs((centres - a) @ np.array([-chord[1], chord[0]]))
        if max(off.max(), np.abs(deviation).max()) > options.max_deviation_px:
            k = int(np.argmax(off)) if off.max() > options.max_deviation_px else int(np.argmax(np.abs(deviation)))
            # never cut off a stub: both legs keep at least the minimum piece length
            margin = int(np.ceil(min_length_px / options.slice_step_px))
            k = int(np.clip(k, margin, len(centres) - 1 - margin))
            corner = centres[k]
            # each pixel goes to the nearer of the two legs (ends to corner): the bisector at the
            # corner separates the arms of an L cleanly
            near_a = _segment_distance(xy, centres[0], corner) <= _segment_distance(xy, corner, centres[-1])
            sides = [near_a, ~near_a]
            out = []
            for side in sides:
                if side.sum() >= options.min_area_px // 4:
                    out += _pieces(xy[side], w[side], options, min_length_px, depth + 1)
            if out:
                return out
    return [Centerline(centres, weight)]


def _trim(piece: Centerline, start_px: float, end_px: float) -> Centerline:
    step = np.linalg.norm(np.diff(piece.points_px, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(step)])
    keep = (s >= start_px) & (s <= s[-1] - end_px)
    return Centerline(piece.points_px[keep], piece.weight[keep]) if keep.sum() >= 2 else piece


def _trim_at_bends(pieces: list[Centerline], width_px: float, min_bend_deg: float = 20.0) -> list[Centerline]:
    """Drop a bead width at every piece end that meets another piece at a bend: there the slices
    run into the other leg's corner block. Ends that continue a straight run are kept whole."""
    ends = [(p.points_px[0], p.points_px[-1]) for p in pieces]
    dirs = [(b - a) / max(np.linalg.norm(b - a), 1e-9) for a, b in ends]
    cos_bend = np.cos(np.radians(min_bend_deg))
    out = []
    for i, piece in enumerate(pieces):
        trim = [0.0, 0.0]
        for k, end in enumerate(ends[i]):
            for j in range(len(pieces)):
                if j != i and min(np.linalg.norm(end - e) for e in ends[j]) < 2.5 * width_px \
                        and abs(dirs[i] @ dirs[j]) < cos_bend:
                    trim[k] = width_px
        out.append(_trim(piece, *trim))
    return out


def _chain(pieces: list[Centerline]) -> Centerline:
    """Join pieces end to end into one ordered polyline, greedily by the nearest free end."""
    pieces = list(pieces)
    line = pieces.pop(0)
    points, weights = [line.points_px], [line.weight]
    while pieces:
        head, tail = points[0][0], points[-1][-1]
        best = None
        for i, p in enumerate(pieces):
            for at_tail in (True, False):
                for flip in (False, True):
                    end = p.points_px[-1] if flip else p.points_px[0]
                    d = np.linalg.norm(end - (tail if at_tail else head))
                    if best is None or d < best[0]:
                        best = (d, i, at_tail, flip)
        _, i, at_tail, flip = best
        p = pieces.pop(i)
        pts, wts = (p.points_px[::-1], p.weight[::-1]) if flip else (p.points_px, p.weight)
        if at_tail:
            points.append(pts)
            weights.append(wts)
        else:
            points.insert(0, pts[::-1])
            weights.insert(0, wts[::-1])
    return Centerline(np.concatenate(points), np.concatenate(weights))


def weld_mask(probability: np.ndarray, threshold: float, low_threshold: float) -> np.ndarray:
    """Hysteresis: the pixels above low_threshold whose 8-connected region has a pixel above
    threshold. Where a bead is seen at grazing incidence it narrows to a few pixels and the
    segmenter's probability fades along it (on the ci capture from 0.9 to 0.1 over the last
    10 mm before the table, where the bead runs down the tube's side), so a single cut ends the
    bead early; a weak region with no confident pixel stays background. (It adds a little at
    the bead's borders too, which is why the segment stage's masks keep the single cut.)"""
    n, labels = cv2.connectedComponents((probability > low_threshold).astype(np.uint8), connectivity=8)
    confident = np.zeros(n, bool)
    confident[labels[probability > threshold]] = True
    confident[0] = False
    return confident[labels]


def _skeleton_lines(region: np.ndarray, prob: np.ndarray, box: np.ndarray, width_px: float,
                    min_length_px: float) -> list[Centerline]:
    """The region's skeleton paths (in the crop around it, for speed), closed loops ending where they start."""
    from weldmap.seam.skeleton import skeleton_paths

    pad = int(np.ceil(width_px)) + 2
    x0, y0 = max(int(box[cv2.CC_STAT_LEFT]) - pad, 0), max(int(box[cv2.CC_STAT_TOP]) - pad, 0)
    x1 = min(int(box[cv2.CC_STAT_LEFT] + box[cv2.CC_STAT_WIDTH]) + pad, region.shape[1])
    y1 = min(int(box[cv2.CC_STAT_TOP] + box[cv2.CC_STAT_HEIGHT]) + pad, region.shape[0])
    crop = region[y0:y1, x0:x1]
    paths = skeleton_paths(crop, np.where(crop, prob[y0:y1, x0:x1], 0.0).astype(np.float32), width_px, min_length_px)
    return [Centerline(path.points_px + [x0, y0], path.weight) for path in paths]


def extract_centerlines(probability: np.ndarray, options: CenterlineOptions = CenterlineOptions(),
                        mask: np.ndarray | None = None) -> list[Centerline]:
    """Ordered centrelines of every weld region of a probability map (H, W) in [0, 1] (or a bool
    mask); mask: its weld_mask under options, when the caller has it already."""
    prob = probability.astype(np.float32)
    if mask is None:
        mask = weld_mask(prob, options.threshold, options.low_threshold)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    lines = []
    for label in range(1, n):
        if stats[label, cv2.CC_STAT_AREA] < options.min_area_px:
            continue
        ys, xs = np.nonzero(labels == label)
        if prob[ys, xs].mean() < options.min_mean_probability:
            continue
        xy = np.column_stack([xs, ys]).astype(float)
        # bead width from the distance transform: twice the largest distance to the background
        width = 2.0 * float(cv2.distanceTransform((labels == label).astype(np.uint8), cv2.DIST_L2, 5).max())
        # a bead is long and thin; a blob (spatter, a reflection) is about as long as it is wide
        length = np.sqrt(12.0 * np.linalg.eigvalsh(np.cov(xy.T))[-1])  # of a band with this spread
        if length < options.min_elongation * width:
            continue
        min_length = max(options.min_piece_length_px, 2.5 * width)
        if options.method == "skeleton":
            lines.extend(_skeleton_lines(labels == label, prob, stats[label], width, min_length))
            continue
        pieces = _pieces(xy, prob[ys, xs].astype(float), options, min_length)
        if len(pieces) > 1:
            # where two pieces meet at a bend, the slices of each run into the other's corner
            # block and bend off the bead: drop a bead width at those ends
            pieces = _trim_at_bends(pieces, width)
        lines.append(_chain([p for p in pieces if len(p.points_px) >= 2]))
    return lines
