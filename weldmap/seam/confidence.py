"""How sure the seam map is, per point and per seam, from what the pipeline itself sees.

No ground truth enters: every figure comes from the views, the masks, the centrelines and the
other lifting methods. Per point:

- ``mask_probability``: the segmenter's weld probability where the point projects, averaged over
  the views that see it (a seam on a faint or doubtful bead scores low everywhere), a view that
  sees its surface at a grazing angle only where its mask holds the point;
- ``reprojection_px``: how far the point projects from the nearest centreline of the views whose
  masks support it, the median over those views (a point the views place differently, or one the
  fusion smoothed away from every centreline, lies far);
- ``lifting_offset_m``: distance to the nearest point another lifting method put on a seam (the
  depth maps and the triangulation reach the seam by different evidence; where they part, at
  least one is wrong).

Per seam, the medians of these and of the fused support and agreement, checked against
``TrustOptions``: a seam failing any gate is not trustworthy, and its reasons say which. Where
the user gives the drawing's weld lines (``seam_prior.json``), the photos' seams are first cut
where they leave those lines, then a seam lying farther from them than their stated uncertainty
(median), or beside another seam that follows the same stretch of a line nearer it, is not
trusted either: the photos alone cannot tell the weld asked for from a tack, an old repair bead,
a second fillet or a look-alike beside it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from scipy.ndimage import maximum_filter1d, median_filter
from scipy.spatial import cKDTree

from weldmap.io.seam_map import SeamConfidence, SeamMap, SeamPolyline
from weldmap.io.seam_prior import SAMPLE_SPACING_M, SeamPrior

REFERENCE_WIDTH_PX = 960


@dataclass(frozen=True)
class TrustOptions:
    """The gates a seam must pass to be trusted (medians over its points)."""

    min_support_views: float = 3.0
    """Views whose masks agree with the point."""
    min_agreement: float = 0.5
    """Of the views that see the point, the share that agree."""
    min_mask_probability: float = 0.5
    max_reprojection_px: float = 5.0
    """In pixels of an image REFERENCE_WIDTH_PX wide (distances in other images are scaled by their
    width: the raised hybrid seam lies a bead height's projection off the silhouette's middle,
    about 2 px at 960 px and twice that at 1920 px). A bead on a convex edge (an outside corner)
    stands further off its mask's middle: the hybrid seams of nine such parts (five 20-part ci
    blocks) projected 1.8-4.1 px from the centrelines and lay 0.57-0.98 mm from the truth; at 4 px
    the one at 4.1 px was flagged and `auto` took its depth-lifted seam, 1.79 mm off. Of every
    lifting's seams in those blocks (314) and in five more ci episodes, the ones off the weld
    projected 24-29 px away or failed other gates too: 5 px changes no other seam's trust."""
    lifting_tolerance_m: float = 0.003
    min_lifting_agreement: float = 0.5
    """Share of the seam's points within lifting_tolerance_m of another lifting's seam; waived when
    no other lifting has a seam to compare with (one method alone gives no second opinion)."""
    silent_beyond_m: float = 0.008
    """Where a second opinion that can miss a bead (``assess(absent_is_silent=True)``) has no point
    within this distance of a seam's point, it says nothing about that point: the point is left
    out of the lifting agreement rather than counted against it. On a panel of three ribs 50 mm
    apart, the triangulation (and so the hybrid) matched 27 of one fillet's 155 mm, the depth
    lifting found all of it (0.63 mm off the truth), and its agreement of 0.16 left it out of the
    scan; its points with a hybrid point within 8 mm agreed at 0.71 (the nearest other fillet lay
    11-13 mm away)."""
    mask_slack_px: int = 3
    """The probability is read as the largest within this many pixels (pose error)."""


@dataclass(frozen=True)
class Evidence:
    """What localize saw, per view (names as keys): probability maps, centrelines, visibility."""

    views: dict
    """name: RegisteredImage"""
    probabilities: dict[str, np.ndarray]
    masks: dict[str, np.ndarray]
    centerlines_px: dict[str, np.ndarray]
    """name: (M, 2) every centreline point of the view"""
    depths: dict
    """name: DepthMap"""
    occlusion_tolerance_m: float
    max_incidence_deg: float | None = None
    """A view that sees a point's surface farther than this from square on reads its probability
    only where its mask holds the point; None: the fusion's limit
    (weldmap.seam.fuse.FusionOptions.max_incidence_deg), 90 to read every view alike."""
    _slack: dict = field(default_factory=dict, repr=False, compare=False)
    """(name, slack) -> the view's maps dilated by it, made once for every seam and lifting"""

    def within_slack(self, name: str, slack_px: int) -> tuple[np.ndarray, np.ndarray]:
        """(the largest probability, whether the mask holds) within slack_px pixels of each pixel of
        the view: what a point projected with a pose error of that size may read."""
        key = (name, slack_px)
        if key not in self._slack:
            kernel = np.ones((2 * slack_px + 1,) * 2, np.uint8)
            self._slack[key] = (cv2.dilate(self.probabilities[name], kernel),
                                cv2.dilate(self.masks[name].astype(np.uint8), kernel) > 0)
        return self._slack[key]


def _per_point(points_m: np.ndarray, evidence: Evidence, options: TrustOptions
               ) -> tuple[np.ndarray, np.ndarray]:
    """(mask_probability, reprojection_px) per point; NaN where no view sees (or supports) it."""
    from weldmap.seam.fuse import FusionOptions, grazing, visible_projections, witness_normals

    max_incidence_deg = FusionOptions.max_incidence_deg if evidence.max_incidence_deg is None \
        else evidence.max_incidence_deg
    normals = witness_normals(points_m, evidence.views, evidence.depths, max_incidence_deg)
    prob_sum, seen = np.zeros(len(points_m)), np.zeros(len(points_m), int)
    distances = [[] for _ in range(len(points_m))]
    for name, image in evidence.views.items():
        if name not in evidence.probabilities:
            continue
        prob, mask = evidence.within_slack(name, options.mask_slack_px)
        px, sees = visible_projections(points_m, image, evidence.depths.get(name), prob.shape,
                                       evidence.occlusion_tolerance_m)
        idx = np.flatnonzero(sees)
        if not len(idx):
            continue
        u, v = np.round(px[idx, 0]).astype(int), np.round(px[idx, 1]).astype(int)
        witness = mask[v, u] | ~grazing(points_m[idx], normals[idx], image, max_incidence_deg)
        prob_sum[idx[witness]] += prob[v[witness], u[witness]]
        seen[idx[witness]] += 1
        line = evidence.centerlines_px.get(name)
        supported = idx[mask[v, u]]
        if line is None or not len(line) or not len(supported):
            continue
        d, _ = cKDTree(line).query(px[supported])
        d = d * REFERENCE_WIDTH_PX / image.camera.width_px
        for i, di in zip(supported, d):
            distances[i].append(di)
    with np.errstate(invalid="ignore", divide="ignore"):
        probability = np.where(seen > 0, prob_sum / np.maximum(seen, 1), np.nan)
    reprojection = np.array([np.median(d) if d else np.nan for d in distances])
    return probability, reprojection


def _median(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if len(finite) else float("nan")


def _share_within(offsets_m: np.ndarray, tolerance_m: float) -> float:
    """Of the points compared (a finite offset), the share within tolerance_m; NaN where none was."""
    compared = offsets_m[np.isfinite(offsets_m)]
    return float(np.mean(compared <= tolerance_m)) if len(compared) else float("nan")


def judge(seam: SeamPolyline, options: TrustOptions, drawing: SeamPrior | None = None) -> SeamConfidence:
    """The seam's medians and the gates it fails; with the drawing's weld lines, whether it lies on
    them. The lifting agreement is over the points with a lifting offset (NaN: not compared)."""
    figures = {"support_views": _median(seam.support_views.astype(float)), "agreement": _median(seam.agreement),
               "mask_probability": _median(seam.mask_probability), "reprojection_px": _median(seam.reprojection_px),
               "lifting_agreement": _share_within(seam.lifting_offset_m, options.lifting_tolerance_m)
                                    if seam.lifting_offset_m is not None else float("nan"),
               "drawing_offset_m": (float(np.median(drawing.distance_m(seam.points_m))) if drawing is not None
                                    else float("nan"))}
    reasons = []
    if not figures["support_views"] >= options.min_support_views:
        reasons.append(f"{figures['support_views']:.0f} views support it (at least {options.min_support_views:.0f})")
    if not figures["agreement"] >= options.min_agreement:
        reasons.append(f"{figures['agreement']:.2f} of the views that see it agree (at least {options.min_agreement})")
    if not figures["mask_probability"] >= options.min_mask_probability:
        reasons.append(f"the segmenter's probability along it is {figures['mask_probability']:.2f} (at least "
                       f"{options.min_mask_probability})")
    if not figures["reprojection_px"] <= options.max_reprojection_px:
        reasons.append(f"it projects {figures['reprojection_px']:.1f} px from the views' centrelines (at most "
                       f"{options.max_reprojection_px})")
    if np.isfinite(figures["lifting_agreement"]) and not figures["lifting_agreement"] >= options.min_lifting_agreement:
        reasons.append(f"{figures['lifting_agreement']:.2f} of it lies within "
                       f"{options.lifting_tolerance_m * 1000:.0f} mm of another lifting's seam (at least "
                       f"{options.min_lifting_agreement})")
    if drawing is not None and not figures["drawing_offset_m"] <= drawing.uncertainty_m:
        reasons.append(f"it lies {figures['drawing_offset_m'] * 1000:.0f} mm from the drawing's weld lines "
                       f"(seam_prior.json; at most their uncertainty, {drawing.uncertainty_m * 1000:.0f} mm): a weld "
                       "the drawing does not ask for, or not a weld")
    return SeamConfidence(trusted=not reasons, reasons=tuple(reasons), **figures)


def assess(seam_map: SeamMap, others: list[SeamMap], evidence: Evidence, options: TrustOptions = TrustOptions(),
           drawing: SeamPrior | None = None, absent_is_silent: bool = False) -> SeamMap:
    """The seam map with every seam's per-point evidence and its verdict; ``others`` are the seam
    maps of the other lifting methods, the second opinions; ``drawing`` the weld lines asked for.
    absent_is_silent: the second opinions can miss a bead, so a point with none of their points
    within ``options.silent_beyond_m`` is not compared (its lifting offset NaN); else every
    point is, and a stretch they have no seam along counts against the seam."""
    reference = [m.points_m for m in others if len(m.points_m)]
    tree = cKDTree(np.concatenate(reference)) if reference else None
    seams = []
    pieces = seam_map.seams if drawing is None else [piece for seam in seam_map.seams
                                                     for piece in split_at_the_drawing(seam, drawing)]
    for seam in pieces:
        probability, reprojection = _per_point(seam.points_m, evidence, options)
        offset = tree.query(seam.points_m)[0] if tree is not None else np.full(len(seam.points_m), np.nan)
        if absent_is_silent:
            offset[offset > options.silent_beyond_m] = np.nan
        seam = replace(seam, mask_probability=probability, reprojection_px=reprojection, lifting_offset_m=offset)
        seams.append(replace(seam, confidence=judge(seam, options, drawing=drawing)))
    if drawing is not None:
        seams = _beside_the_asked(seams, drawing)
    return replace(seam_map, seams=tuple(seams))


MIN_OFF_DRAWING_M = 0.01
"""A seam is cut where it leaves the drawing's lines (farther than their uncertainty) or comes back
for at least this long; shorter stretches keep their neighbours' side (a seam's frayed end)."""


def split_at_the_drawing(seam: SeamPolyline, drawing: SeamPrior) -> list[SeamPolyline]:
    """The seam in pieces that lie on the drawing's weld lines and pieces that do not: localization can
    join the weld asked for to one beside it (on a T-joint whose drawing asks for one fillet, both
    fillets round the web's end as one seam), and each is to be judged on its own. Pieces are open."""
    off = drawing.distance_m(seam.points_m) > drawing.uncertainty_m
    step = np.linalg.norm(np.diff(seam.points_m, axis=0), axis=1)
    spacing = float(np.median(step)) if len(step) else 0.0
    window = 2 * int(round(0.5 * MIN_OFF_DRAWING_M / max(spacing, 1e-6))) + 1
    if len(off) > window:
        off = median_filter(off.astype(np.uint8), size=window, mode="wrap" if seam.closed else "nearest") > 0
    changes = np.flatnonzero(np.diff(off.astype(np.int8))) + 1
    if not len(changes):
        return [seam]
    order = np.arange(len(off))
    if seam.closed:  # start at a change, so that the piece across the loop's start stays whole
        order = np.roll(order, -int(changes[0]))
        changes = np.flatnonzero(np.diff(off[order].astype(np.int8))) + 1
    return [replace(seam.subset(run), closed=False) for run in np.split(order, changes) if len(run) >= 2]


BESIDE_SHARE = 0.5
"""The drawing asks for one weld along each of its lines: a seam following the same stretch of a line
as another seam that lies nearer it, over more than this share of its length, is beside the weld asked
for (the two fillets either side of a web follow one line of a drawing that asks for one, 10-15 mm
apart, both within the drawing's usual 10 mm of it)."""
BESIDE_SLACK_M = 0.004
"""Stretches of a line this close along it count as the same (the seams' ends fray)."""


def _beside_the_asked(seams: list[SeamPolyline], drawing: SeamPrior) -> list[SeamPolyline]:
    """The seams, those beside another's stretch of the drawing (BESIDE_SHARE) not trusted, with the reason."""
    nearest = [drawing.nearest(seam.points_m)[1] for seam in seams]
    n_samples = int(max((idx.max() for idx in nearest if len(idx)), default=0)) + 1
    slack = int(round(BESIDE_SLACK_M / SAMPLE_SPACING_M))
    followed = []  # per seam: the drawing's samples it follows, widened by the slack
    for idx in nearest:
        on = np.zeros(n_samples, bool)
        on[idx] = True
        followed.append(maximum_filter1d(on, 2 * slack + 1))
    out = []
    for i, seam in enumerate(seams):
        # only a seam its own evidence trusts can claim a stretch: a doubtful one must not push the weld aside
        offset = seam.confidence.drawing_offset_m
        nearer = [j for j, other in enumerate(seams) if j != i and other.confidence.trusted
                  and other.confidence.drawing_offset_m < offset and np.mean(followed[j][nearest[i]]) > BESIDE_SHARE]
        if nearer:
            j = min(nearer, key=lambda k: seams[k].confidence.drawing_offset_m)
            reason = (f"seam {j} follows the same stretch of the drawing's weld line nearer it "
                      f"({seams[j].confidence.drawing_offset_m * 1000:.0f} mm against {offset * 1000:.0f} mm): "
                      "this one lies beside the weld asked for")
            seam = replace(seam, confidence=replace(seam.confidence, trusted=False,
                                                    reasons=seam.confidence.reasons + (reason,)))
        out.append(seam)
    return out
