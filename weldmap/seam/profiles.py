"""The bead in laser profiles, and the refined seam built from it.

A profile is a line of points across the seam in the scanner frame (x along the line, z the
depth). Either side of the bead the parent surface is fitted (robustly, beyond ``side_m`` from
the line's middle, where the plan put the seam; a line, or a parabola where it spans enough to
curve) on the one surface that meets the bead there, not past a plate's edge; each point's
height is its distance above the part's surface those two make (in an inside corner the nearer of
the two to the scanner, on a convex edge the farther). The seam point is the bead's middle: the
height-weighted centre, along the parent surfaces' mean direction, of the part of the bead standing
above a third of its peak height (on a rippled bead the highest point wanders by a millimetre
between ripples, the centre of the cross-section does not). For a butt weld that is the crown
line; for a fillet, where the two lines are the two plates, the middle of the bead's face.

A bead seen only in part gives a middle that leans towards the part seen: profiles whose bead
has a hole (a flank in the laser's shadow or hidden from the scanner's camera, on views tilted
about the seam), or is far lower or narrower or wider than the scan's typical bead, or whose
laser met the surface obliquely (read from the profiles themselves), are left out of the
refined seam (docs/experiments.md has what each filter buys).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from math import comb

import numpy as np


@dataclass(frozen=True)
class BeadInProfile:
    """crown_scanner_m: (3,) the seam point in the scanner frame; height_m: its height above
    the parent surfaces; toes_x_m: (2,) where the height falls below toe_height_m either side;
    across_scanner: (3,) unit direction of the parent surfaces across the bead, in the line's
    plane (scanner frame)."""

    crown_scanner_m: np.ndarray
    height_m: float
    toes_x_m: np.ndarray
    across_scanner: np.ndarray
    on_step: bool = False
    """found between parents that form a step (a lap joint; see _bead_on_a_step)"""
    bulge_m: float = np.nan
    """on a step: how far the samples between the toes stand out of the toes' chord towards the
    scanner (median; a bead's convex face stands out, a bare step's corner lies behind it)"""
    as_corner: BeadInProfile | None = None
    """on a step: the same bead read as a corner's, above the lower parent and the upper one's edge
    face. A fillet next to a convex edge looks like a step: a pipe standing on a plate that reaches
    little beyond it, whose fillet covers most of the plate's top, shows the pipe's wall and the
    plate's edge face on either side, parallel and apart as a lap joint's plates (see refine_seam)."""
    parents_turn_deg: float = 0.0
    """How far the parent surfaces turn from each other across the bead, in the line's plane (the left
    one's slope angle less the right one's, at side_m from the middle): about 0 between plates in
    line, 90 in a right-angled inside corner, negative on a convex edge; 0 on a step."""


MIN_CURVE_SPAN_M = 0.008
"""A side's surface is fitted as a parabola where its points span at least this much along the line
(a pipe's wall under the laser curves by a few tenths of a millimetre over 15 mm, as much as the
bead's height varies), else as a line."""


def _robust_fit(x: np.ndarray, z: np.ndarray, degree: int, iterations: int = 3) -> np.ndarray | None:
    """Polynomial coefficients of z(x) (highest power first, as np.polyval takes them), refitted on
    the points within 3 MADs of the previous fit. The fits solve the normal equations in x
    centred and scaled to [-1/2, 1/2] (well conditioned for the degrees used, 1 and 2): np.polyfit's
    SVD cost more than the rest of the bead finder."""
    if len(x) < 5 + degree:
        return None
    centre, scale = float(x.mean()), max(float(np.ptp(x)), 1e-12)
    basis = _powers((x - centre) / scale, degree)[:, ::-1]  # (N, degree + 1), highest first
    keep = np.ones(len(x), bool)
    coef = None
    for _ in range(iterations):
        if keep.sum() < 5 + degree:
            break
        kept = basis[keep]
        coef = np.linalg.solve(kept.T @ kept, kept.T @ z[keep])
        r = z - basis @ coef
        mad = _median(np.abs(r[keep])) + 1e-7
        keep = np.abs(r) < 3 * 1.4826 * mad
    return None if coef is None else _unscaled(coef, centre, scale)


def _powers(u: np.ndarray, highest: int) -> np.ndarray:
    """(N, highest + 1): u ** 0 .. u ** highest, each column the last one times u: the values of
    np.vander(u, highest + 1, increasing=True) in half its time for these short rows (its
    accumulation runs along the rows). A power with an array of exponents calls pow for every
    element: it was a fifth of the bead finder's time."""
    out = np.empty((len(u), highest + 1))
    out[:, 0] = 1.0
    for k in range(1, highest + 1):
        np.multiply(out[:, k - 1], u, out=out[:, k])
    return out


def _median(values: np.ndarray) -> float:
    """np.median of a 1-D array without its checks and dispatch (the same value)."""
    n = len(values)
    lo, hi = (n - 1) // 2, n // 2
    part = np.partition(values, (lo, hi))
    return 0.5 * (float(part[lo]) + float(part[hi]))


def _unscaled(coef: np.ndarray, centre: float, scale: float) -> np.ndarray:
    """Coefficients in x of a polynomial given in u = (x - centre) / scale (highest power first):
    the binomial expansion of each power of u."""
    ascending = coef[::-1]
    out = [sum(ascending[k] * comb(k, j) * (-centre) ** (k - j) / scale**k for k in range(j, len(ascending)))
           for j in range(len(ascending))]
    return np.array(out[::-1])


SIDE_SEED_M = 0.004
"""A side's surface is first fitted over this much of the line beyond side_m (or less, SEED_FLAT_M)..."""
SIDE_GROW_M = 0.002
"""...then grown outwards by this much at a time..."""
SIDE_BREAK_M = 0.0005
"""...while the next stretch's samples lie within this of the fit so far (median): past a
plate's edge, where the line drops to the table, or past a second face turned by 20 deg or
more, the samples belong to another surface, which would bend the side's fit (a parabola
through a plate and the table beyond its edge put the bead's middle 1.7 mm off the seam of a
pipe standing on a plate). A parent curving at 30 mm radius leaves a line fitted over 8 mm
of it by 0.33 mm over the next stretch, below this. Measured square to the fit: a steep parent
(the wall of a branch pipe that the line cuts obliquely, rising at 1-2 mm a millimetre) leaves a
fit by its slope's secant more along the line than across it (on a lateral's saddle the refined
seam 0.107 mm over 90.7 % -> 0.084 mm over 92.6 %; docs/experiments.md)."""


SIDE_OFF_RUN = 10
"""...and the fit stops before the first SIDE_OFF_RUN samples in a row beyond SIDE_BREAK_M of it: a stretch
whose first half lies on the surface passes the median test with a millimetre of the next face in it
(synthetic fillets with the plate's edge 2-12 mm beyond the bead's toe: the middle 0.04-0.76 mm off where
the edge fell in a stretch's second half, within 0.01 mm this way). Saved scans: pipe_on_plate 1009012
0.061 mm over 97.5 % -> 0.054 mm over 100 %, 1009002 0.041 -> 0.039 mm, the ci tube's 0.0283 mm over
92.3 % -> 0.0282 mm over 92.1 %, 20 others within 0.0001 mm and 0.2 %."""


def _degree(x: np.ndarray) -> int:
    return 2 if len(x) and np.ptp(x) >= MIN_CURVE_SPAN_M else 1


SEED_FLAT_M = 0.0001
"""A seed is SIDE_SEED_M long where a line fits 90 % of its samples within this, else a half or a
quarter of it if that one's does: a seed holding a corner (a plate's top turning down into its edge
face 1-4 mm beyond side_m) fits neither surface. On pipe_on_plate 1009012 (a plate reaching 10 mm
beyond the pipe) the refined seam then described 97.5 % of the seam instead of 88.2 % (0.057 ->
0.061 mm); 0.05 mm gave the same within 0.001 mm. A line over 4 mm of a 20 mm radius leaves 0.05 mm."""


def _seed_length(x: np.ndarray, z: np.ndarray, out: np.ndarray, side_m: float) -> float:
    """The first fit's span beyond side_m (SEED_FLAT_M); x, z, out: the side's samples in outward order."""
    for seed in (SIDE_SEED_M, SIDE_SEED_M / 2, SIDE_SEED_M / 4):
        n = int(np.searchsorted(out, side_m + seed, side="right"))
        if n < 8:
            break
        dx, dz = x[:n] - x[:n].mean(), z[:n] - z[:n].mean()
        residual = dz - dx * ((dx @ dz) / max(float(dx @ dx), 1e-18))  # off the least-squares line
        if np.count_nonzero(np.abs(residual) > SEED_FLAT_M) <= 0.1 * n:
            return seed
    return SIDE_SEED_M


def _side_surface(x: np.ndarray, z: np.ndarray, side_m: float, sign: int) -> np.ndarray | None:
    """The parent surface on one side (sign -1: x < -side_m, +1: x > side_m) as a polynomial z(x),
    fitted on the one surface that meets the bead's side (SIDE_SEED_M)."""
    outward = sign * x
    order = np.argsort(outward)
    order = order[outward[order] > side_m]
    x, z, out = x[order], z[order], outward[order]
    if len(x) < 8:
        return None
    # Stretch j (SIDE_GROW_M long, the seed's end first) is tested against the least-squares fit
    # over everything before it; all fits come at once from prefix sums of the normal equations
    # (u scales x to a few units to keep those sums well conditioned). The median residual of a
    # stretch is within SIDE_BREAK_M where half its samples are.
    seed = _seed_length(x, z, out, side_m)
    u = (x - x[0]) / SIDE_SEED_M
    powers = _powers(u, 4)
    moments, moments_z = np.cumsum(powers, axis=0), np.cumsum(powers[:, :3] * z[:, None], axis=0)
    starts = side_m + seed + SIDE_GROW_M * np.arange(max(int(np.ceil((out[-1] - side_m - seed)
                                                                    / SIDE_GROW_M)), 0) + 1)
    ends = np.maximum(np.searchsorted(out, starts, side="right"), 8)  # fit j spans the first ends[j] samples
    index = np.add.outer(np.arange(3), np.arange(3))
    normal, rhs = moments[ends - 1][:, index], moments_z[ends - 1]
    parabola = np.linalg.solve(normal, rhs[..., None])[..., 0]  # ascending powers of u
    line = np.zeros_like(parabola)  # the same, its u ** 2 term 0
    line[:, :2] = np.linalg.solve(normal[:, :2, :2], rhs[:, :2, None])[..., 0]
    stretch = np.searchsorted(ends, np.arange(ends[0], len(x)), side="right") - 1
    count = np.bincount(stretch, minlength=len(ends))

    def followed(curved: np.ndarray) -> int:
        """How many samples the fits follow, parabolas where curved (per fit), lines elsewhere."""
        coef = np.where(curved[:, None], parabola, line)
        sample_fit, sample_u = coef[stretch], powers[ends[0]:, 1]
        fitted = np.einsum("ik,ik->i", sample_fit, powers[ends[0]:, :3])
        slope = (sample_fit[:, 1] + 2.0 * sample_fit[:, 2] * sample_u) / SIDE_SEED_M  # dz/dx of the fit there
        within = np.abs(z[ends[0]:] - fitted) <= SIDE_BREAK_M * np.sqrt(1.0 + slope**2)  # square to it
        broken = np.flatnonzero((count > 0) & (2 * np.bincount(stretch, within, minlength=len(ends)) < count))
        n = int(ends[broken[0]]) if len(broken) else len(x)
        # a stretch half on the surface still ends where its samples leave the fit for good (SIDE_OFF_RUN)
        off = (~within).astype(np.int32)
        if len(off) >= SIDE_OFF_RUN:
            runs = np.flatnonzero(np.convolve(off, np.ones(SIDE_OFF_RUN, np.int32), "valid") == SIDE_OFF_RUN)
            if len(runs):
                n = min(n, int(ends[0] + runs[0]))
        return n

    grown = np.arange(len(ends)) > 0
    n = followed((out[ends - 1] - out[0] >= MIN_CURVE_SPAN_M) & grown)
    if out[n - 1] - out[0] < MIN_CURVE_SPAN_M:
        # the lines stopped short of a parabola's span: a parent curving tightly across the line
        # (a branch pipe cut obliquely) leaves a line within a few millimetres, and a line carried
        # to the bead misses its toe; parabolas from the first stretch on may follow it further (on
        # a lateral's saddle the refined seam 0.141 mm over 81 % -> 0.087 mm over 86 %; see
        # docs/experiments.md)
        n_curved = followed(grown)
        if out[n_curved - 1] - out[0] >= MIN_CURVE_SPAN_M:
            n = n_curved
    return _robust_fit(x[:n], z[:n], _degree(x[:n]))


def _height_above(surface: np.ndarray, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Height of the points towards the scanner (smaller depth) above the side's surface, measured
    square to it (by its local slope)."""
    slope = np.polyval(np.polyder(surface), x)
    return (np.polyval(surface, x) - z) / np.sqrt(1 + slope**2)


MIN_STEP_M = 0.0025
"""Parent surfaces that meet the line's middle this far apart in depth form a step, not a corner:
a lap joint, the upper plate's edge standing on the lower plate (see _bead_on_a_step)."""
MAX_STEP_TURN_DEG = 30.0
"""...and that run within this angle of parallel. Faces at a corner (a fillet's plate and wall,
90 to 120 deg apart in the profiles of a pipe standing on a plate) are no step whatever their
depths at the middle: the steep face's line, carried to the middle, passes far from the other's
when the laser sees the corner from one side."""


def _side_slopes(left: np.ndarray, right: np.ndarray, side_m: float) -> tuple[float, float]:
    """The parents' slopes dz/dx (polynomials z(x)) where they meet the bead's sides, at -+side_m."""
    return float(np.polyval(np.polyder(left), -side_m)), float(np.polyval(np.polyder(right), side_m))


def _turn_deg(slopes: tuple[float, float]) -> float:
    """How far the parents turn from each other (BeadInProfile.parents_turn_deg) at these slopes."""
    return float(np.degrees(np.arctan(slopes[0]) - np.arctan(slopes[1])))


def _forms_step(left: np.ndarray, right: np.ndarray, side_m: float) -> bool:
    """Whether the two sides' surfaces (polynomials z(x)) form a step (see MIN_STEP_M)."""
    if abs(np.polyval(left, 0.0) - np.polyval(right, 0.0)) <= MIN_STEP_M:
        return False
    return abs(_turn_deg(_side_slopes(left, right, side_m))) <= MAX_STEP_TURN_DEG


EDGE_STRIP_M = 0.0001
"""Samples within this of the upper plate's edge line (square to the plate from its corner) lie
on the bare edge above a lap joint's bead, not on the bead (ten times the scanner's noise)."""


EDGE_FACE_FIT_M = 0.001
"""A step's bead is read as a corner's too (BeadInProfile.as_corner) with the upper plate's edge face
fitted over the samples within this of its corner (on pipe_on_plate 1009012, whose plate's top shows
1.5 mm beyond the fillet: 0.7 and 1.5 mm gave the same refined seam within 0.003 mm)."""


def _bead_on_a_step(p: np.ndarray, left: np.ndarray, right: np.ndarray, side_m: float, toe_height_m: float,
                    min_height_m: float, max_gap_ratio: float) -> BeadInProfile | None:
    """The bead of a profile across a step, where the bead lies between the lower parent and the
    upper one's edge and so stands above neither surface as a whole: the samples near the middle
    on neither surface, out to the last sample on each (the toes); the seam point is where the
    corner's bisector through the middle of the toes' chord meets the bead's face (the upper
    plate's edge, under the bead, taken square to the plates). The face's point halfway between
    the toes lay 0.28 mm (median) up the face from the crown line on a robot-executed lap-joint
    scan, where the chord rose 21 deg; the height above the two surfaces found no bead there."""
    p = p[np.argsort(p[:, 0])]
    x, z = p[:, 0], p[:, 2]
    off_left, off_right = np.abs(_height_above(left, x, z)), np.abs(_height_above(right, x, z))
    off = np.minimum(off_left, off_right)
    middle = np.flatnonzero(np.abs(x) < side_m)
    if not len(middle) or off[middle].max() < min_height_m:
        return None
    k = middle[np.argmax(off[middle])]
    lo, hi = k, k
    while lo > 0 and off_left[lo - 1] >= toe_height_m:
        lo -= 1
    while hi < len(x) - 1 and off_right[hi + 1] >= toe_height_m:
        hi += 1
    if lo == 0 or hi == len(x) - 1:
        return None  # the line ends before one of the parents is reached again
    spacing = np.diff(x)
    if spacing[lo - 1:hi + 1].max() > max_gap_ratio * float(np.median(spacing)):
        return None
    lower_on_right = bool(np.polyval(right, 0.0) > np.polyval(left, 0.0))
    lower, upper, sign = (right, left, 1.0) if lower_on_right else (left, right, -1.0)
    # The upper plate's edge runs square to it from its corner (the toe found on the upper side);
    # where the laser sees the bare edge between the corner and the bead, those samples lie on
    # that line: the bead's toe is the last of them.
    corner_index = lo - 1 if lower_on_right else hi + 1
    corner = p[corner_index][[0, 2]]
    up_slope = float(np.polyval(np.polyder(upper), corner[0]))
    down = np.array([-up_slope, 1.0]) / np.hypot(up_slope, 1.0)  # into the part, square to the upper plate
    inward = range(lo, hi + 1) if lower_on_right else range(hi, lo - 1, -1)
    on_edge = 0
    for i in inward:
        d = p[i][[0, 2]] - corner
        if d @ down <= 0 or abs(d[0] * down[1] - d[1] * down[0]) > EDGE_STRIP_M:
            break
        on_edge += 1
    if on_edge:
        lo, hi = (lo + on_edge, hi) if lower_on_right else (lo, hi - on_edge)
        if lo > hi:
            return None
    toe_a, toe_b = p[lo - 1], p[hi + 1]
    chord = (toe_b - toe_a)[[0, 2]]
    length = float(np.linalg.norm(chord))
    # The corner's bisector, between the lower parent's normal and the edge's, facing the lower side.
    slope = float(np.polyval(np.polyder(lower), (toe_b if lower_on_right else toe_a)[0]))
    normal = np.array([slope, -1.0]) / np.hypot(slope, 1.0)  # towards the scanner: depth decreasing
    bisector = normal + sign * np.array([1.0, slope]) / np.hypot(slope, 1.0)
    bisector /= np.linalg.norm(bisector)
    from_middle = (p[lo:hi + 1] - 0.5 * (toe_a + toe_b))[:, [0, 2]]
    crown = p[lo + int(np.argmin(np.abs(from_middle @ np.array([-bisector[1], bisector[0]]))))]
    out_of_chord = np.array([chord[1], -chord[0]]) / length
    out_of_chord *= -np.sign(out_of_chord[1]) or 1.0  # towards the scanner: depth decreasing
    bulge = float(np.median((p[lo:hi + 1] - toe_a)[:, [0, 2]] @ out_of_chord))
    # the edge face as the bare samples next to the corner show it: square to the upper plate on a
    # lap joint, not on a plate's top cut by a laser line that crosses its straight edge obliquely
    inward_from_corner = np.arange(corner_index, len(p)) if lower_on_right else np.arange(corner_index, -1, -1)
    near = np.linalg.norm(p[inward_from_corner][:, [0, 2]] - corner, axis=1) <= EDGE_FACE_FIT_M
    bare = inward_from_corner[:np.argmin(near) if not near.all() else len(near)]
    edge = _robust_fit(p[bare, 0], p[bare, 2], 1)
    as_corner = None if edge is None else _bead_above(p, *((edge, lower) if lower_on_right else (lower, edge)),
                                                       side_m, toe_height_m, min_height_m, max_gap_ratio)
    return BeadInProfile(crown, float(off[k]), np.array([toe_a[0], toe_b[0]]),
                         np.array([chord[0], 0.0, chord[1]]) / length, on_step=True, bulge_m=bulge,
                         as_corner=as_corner)


def find_bead(points_scanner_m: np.ndarray, side_m: float = 0.007, toe_height_m: float = 0.0002,
              min_height_m: float = 0.0003, max_gap_ratio: float = 15.0) -> BeadInProfile | None:
    """The bead of one profile ((P, 3), NaN rows for missing points), or None when there is no
    surface on both sides, nothing stands out of it, or the bead has a hole: samples along it
    (and to the first sample beyond either end) more than max_gap_ratio times the profile's
    median spacing apart, or, between its toes, a hole that hides a foot (MAX_FOOT_HOLE_SHARE).
    Each side's parent surface is a line or, where the profile holds enough of it, a parabola: on
    a saddle (a branch pipe on a header) lines put the bead's middle 0.4 mm off the seam (median
    over the profiles of one scan), parabolas 0.15 mm, as on flat plates."""
    p = points_scanner_m[np.all(np.isfinite(points_scanner_m), axis=1)]
    if len(p) < 20:
        return None
    x, z = p[:, 0], p[:, 2]
    left, right = _side_surface(x, z, side_m, -1), _side_surface(x, z, side_m, 1)
    if left is None or right is None:
        return None
    if _forms_step(left, right, side_m):
        return _bead_on_a_step(p, left, right, side_m, toe_height_m, min_height_m, max_gap_ratio)
    return _bead_above(p, left, right, side_m, toe_height_m, min_height_m, max_gap_ratio)


MIN_CONVEX_TURN_DEG = 20.0
"""Parents turned this far from each other at the line's middle meet in an edge, convex or not; a butt
weld's plates, a pipe's wall either side of its bead, run within a few degrees."""


def _meet_convex(left: np.ndarray, right: np.ndarray, side_m: float, turn_deg: float) -> bool:
    """Whether the parents (polynomials z(x), z the depth, turned turn_deg from each other) meet in a
    convex edge, an outside corner: turned MIN_CONVEX_TURN_DEG or more from each other, and each one
    carried past the middle passes nearer the scanner than the other's surface."""
    if abs(turn_deg) < MIN_CONVEX_TURN_DEG:
        return False
    return bool(np.polyval(right, -side_m) < np.polyval(left, -side_m)
                and np.polyval(left, side_m) < np.polyval(right, side_m))


def _run_around_peak(height: np.ndarray, middle: np.ndarray) -> tuple[int, int, int]:
    """(peak, first, last): the highest sample in the middle and the contiguous run of samples around
    it standing above a third of its height."""
    k = int(np.flatnonzero(middle)[np.argmax(height[middle])])
    above = height > height[k] / 3.0
    lo, hi = k, k
    while lo > 0 and above[lo - 1]:
        lo -= 1
    while hi < len(height) - 1 and above[hi + 1]:
        hi += 1
    return k, lo, hi


def _largest_step(steps: np.ndarray, lo: int, hi: int) -> float:
    """The largest of steps (between consecutive samples) within the run of samples lo..hi and to the
    first sample beyond either end; 0 for none."""
    span = steps[max(lo - 1, 0):min(hi + 1, len(steps))]
    return float(span.max()) if len(span) else 0.0


def _has_hole(s: np.ndarray, lo: int, hi: int, max_gap_ratio: float) -> bool:
    """Whether samples of the run lo..hi (and the first beyond either end) lie more than max_gap_ratio
    times the profile's median spacing apart."""
    spacing = np.diff(s)
    return _largest_step(spacing, lo, hi) > max_gap_ratio * float(np.median(spacing))


MAX_FOOT_HOLE_SHARE = 0.2
"""A hole between a bead's toes longer than this share of its toe-to-toe width hides a foot (the
table beside a lying tube's wall), and the middle of what is left leans away from it by up to
millimetres; the laser's own shadow of a foot is shorter and leaves the middle within a tenth of a
millimetre (docs/experiments.md, "The bead in the laser profiles")."""


def _hides_a_foot(p: np.ndarray, first: int, last: int, width_m: float, max_gap_ratio: float) -> bool:
    """Whether the samples first..last (p (P, 3) in the bead's order, finite; the toes) and the
    next beyond either leave a hole longer than MAX_FOOT_HOLE_SHARE of width_m along the profile
    in the line's plane, and max_gap_ratio of its median spacing: a cliff in depth where a foot
    drops out of sight is one, though the samples follow each other closely across the line."""
    if not np.isfinite(width_m):
        return False
    steps = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 2]))
    return _largest_step(steps, first, last) > max(MAX_FOOT_HOLE_SHARE * width_m,
                                                   max_gap_ratio * float(np.median(steps)))


def _middle_of(s: np.ndarray, height: np.ndarray, lo: int, hi: int) -> float | None:
    """The height-weighted centre of the run lo..hi along s. Each sample weighs its height times the
    stretch of surface it stands for: the laser's rays are evenly spaced along the line, so on a tilted
    view the flank facing the scanner holds more samples than the far one, and a plain mean over
    samples leans towards it."""
    run = s[lo:hi + 1]
    w = height[lo:hi + 1] * (np.gradient(run) if len(run) > 1 else np.ones(1))
    return float((run * w).sum() / w.sum()) if w.sum() > 0 else None


def _bead_above(p: np.ndarray, left: np.ndarray, right: np.ndarray, side_m: float, toe_height_m: float,
                min_height_m: float, max_gap_ratio: float) -> BeadInProfile | None:
    """The bead of a profile (p (P, 3), finite) standing above its parent surfaces (polynomials z(x)):
    see :func:`find_bead`. A point's height is its height above the part's surface: above the nearer of
    the parents (towards the scanner) in an inside corner or on plates in line, above the farther one
    on a convex edge, where each parent carried past the edge stands in the air over the other. Read
    above both (the wedge over the edge), the bead of an outside corner is narrow and its middle
    anchored to the edge while the bead's meander moves its crown off it: the refined seams of two
    outside corners' ci scans were 0.091 and 0.107 mm that way, 0.063 and 0.065 mm this way (over
    97.5 and 97.8 % of the seam)."""
    x, z = p[:, 0], p[:, 2]
    above_left, above_right = _height_above(left, x, z), _height_above(right, x, z)
    wedge = np.minimum(above_left, above_right)  # above both parents
    slopes = _side_slopes(left, right, side_m)
    turn_deg = _turn_deg(slopes)
    convex = _meet_convex(left, right, side_m, turn_deg)
    height = np.maximum(above_left, above_right) if convex else wedge
    middle = np.abs(x) < side_m
    if not middle.any() or height[middle].max() < min_height_m:
        return None
    # positions along the parent surfaces' mean direction (at the bead's edges), not along the
    # line: seen at an angle (the scanner tilted about the seam) the bead's cross-section is turned
    # in the profile, and a centre taken along the line would lean towards the scanner by its
    # height times the tilt
    directions = [np.array([1.0, slope]) / np.hypot(1.0, slope) for slope in slopes]
    along = directions[0] + directions[1]
    along /= np.linalg.norm(along)
    s = x * along[0] + z * along[1]
    order = np.argsort(s)
    x, s, height, wedge, p = x[order], s[order], height[order], wedge[order], p[order]
    middle = np.abs(x) < side_m
    k, lo, hi = _run_around_peak(height, middle)
    # a hole in the bead (a flank in the laser's shadow or hidden from the scanner's camera, on
    # a view tilted about the seam) leaves only the lit side, whose middle leans towards it
    centred_on = height
    if _has_hole(s, lo, hi, max_gap_ratio):
        if not convex or wedge[middle].max() < min_height_m:
            return None
        # on a convex edge the wedge's narrow run may still be whole (its middle anchored to the edge,
        # a tenth of a millimetre off, rather than the profile lost)
        _, wedge_lo, wedge_hi = _run_around_peak(wedge, middle)
        if _has_hole(s, wedge_lo, wedge_hi, max_gap_ratio):
            return None
        centred_on, lo, hi = wedge, wedge_lo, wedge_hi
    s_peak = _middle_of(s, centred_on, lo, hi)
    if s_peak is None:
        return None
    crown = np.array([np.interp(s_peak, s, p[:, i]) for i in range(3)])
    # the toes: the first samples out from the peak that are back down on the parent surface
    below = np.flatnonzero(height < toe_height_m)
    left, right = below[below < k], below[below > k]
    toes = np.array([x[left[-1]] if len(left) else np.nan, x[right[0]] if len(right) else np.nan])
    if not convex and _hides_a_foot(p, left[-1] if len(left) else lo, right[0] if len(right) else hi,
                                    toes[1] - toes[0], max_gap_ratio):
        return None
    return BeadInProfile(crown, float(np.interp(s_peak, s, height)), toes, np.array([along[0], 0.0, along[1]]),
                         parents_turn_deg=turn_deg)


@dataclass(frozen=True)
class LaserIncidence:
    """How each of K profiles' laser meets the bead, in degrees (NaN where the profiles cannot tell)."""
    side_deg: np.ndarray
    """(K,) the laser leaning to one flank, from the surface normal in the plane square to the seam"""
    lead_deg: np.ndarray
    """(K,) the laser leaning along the seam, from the surface normal"""
    skew_deg: np.ndarray
    """(K,) the laser's line turned in the surface from square to the seam: it then cuts the bead
    over a stretch of the seam, and where the bead changes along it (its ends, a bend) its crown
    there is not the seam's"""


def laser_incidence_deg(crowns_m: np.ndarray, across_m: np.ndarray, lasers_m: np.ndarray,
                        half_span_m: float = 0.002, max_gap_m: float = 0.005) -> LaserIncidence:
    """How each profile's laser (middle ray, (K, 3) unit, marker frame) meets the surface at its
    bead, from the profiles alone: its angles from the surface normal, and its line's from square
    to the seam (:class:`LaserIncidence`). The normal is square to the parent surfaces' direction
    across the bead (across_m, along the laser's line) and to the seam's direction, which the
    crowns (K, 3, in scanning order) give over half_span_m either side.
    A profile whose crowns around it span less than half of half_span_m (the scanner turning in
    place at the end of a pass) takes the seam's direction from the nearest profile of its run
    that moved along the seam, so that a steep profile there is still read as steep. NaN where no
    profile of a run moved along the seam."""
    n = len(crowns_m)
    step = np.linalg.norm(np.diff(crowns_m, axis=0), axis=1)
    side, lead, skew = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    for run in np.split(np.arange(n), np.flatnonzero(step > max_gap_m) + 1):
        s = np.concatenate([[0.0], np.cumsum(step[run[:-1]])])  # arc length along the run
        lo = run[np.clip(np.searchsorted(s, s - half_span_m), 0, len(run) - 1)]
        hi = run[np.clip(np.searchsorted(s, s + half_span_m, side="right") - 1, 0, len(run) - 1)]
        tangent = crowns_m[hi] - crowns_m[lo]
        moved = np.flatnonzero(np.linalg.norm(tangent, axis=1) >= 0.5 * half_span_m)
        if not len(moved):
            continue  # a run shorter than the span tells nothing
        # the seam bends little over a few profiles: those that did not move borrow the nearest direction
        index = np.arange(len(run))
        slot = np.searchsorted(moved, index)
        after = moved[np.clip(slot, 0, len(moved) - 1)]
        before = moved[np.clip(slot - 1, 0, len(moved) - 1)]
        tangent = tangent[np.where(np.abs(before - index) < np.abs(after - index), before, after)]
        tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
        along = np.einsum("ij,ij->i", across_m[run], tangent)
        across = across_m[run] - along[:, None] * tangent
        length = np.linalg.norm(across, axis=1)
        ok = length > 1e-9
        skew[run[ok]] = np.degrees(np.arctan2(np.abs(along[ok]), length[ok]))
        tangent, across, laser = tangent[ok], across[ok] / length[ok, None], lasers_m[run][ok]
        normal = np.cross(across, tangent)
        side[run[ok]] = np.degrees(np.arctan2(np.abs(np.einsum("ij,ij->i", laser, across)),
                                              np.abs(np.einsum("ij,ij->i", laser, normal))))
        lead[run[ok]] = np.degrees(np.arcsin(np.clip(np.abs(np.einsum("ij,ij->i", laser, tangent)), 0.0, 1.0)))
    return LaserIncidence(side, lead, skew)


MAX_INCIDENCE_DEG = 40.0
"""The refined seam's limit on how far the laser may lean from the surface normal to one flank
(the side angle of :func:`laser_incidence_deg`); the scan's choice of pose variants keeps under it."""
MAX_STEP_INCIDENCE_DEG = 30.0
"""...and where the bead lies in a step (a lap joint) at this: there it is seen past the upper
plate's edge, which hides its foot or shows the bare edge as soon as the laser leans. On the ci
scans of lap joints, profiles leaning 20-30 deg lay 0.07 mm off the seam (median, 860 profiles),
30-40 deg 0.9 mm (10) and, at lap_joint 1000002's ends, 1.4-1.9 mm; on the tubes' butt welds those
leaning 30-40 deg lay 0.02 mm off."""
MIN_BULGE_TOLERANCE_M = 0.0002
"""A step's bead is kept where its bulge (BeadInProfile.bulge_m) lies within half the scan's
typical bulge of it, or within this. On lap_joint 1000012's ci scan the beads within 0.2 mm of
the true seam bulged 0.32-0.45 mm (5th-95th percentile, median 0.38), the 409 more than 0.5 mm
off -2.2-0.0 mm (in the craters, and beyond the bead's ends on the bare step, whose height as a
step is the bead's: 5-6 mm)."""
MAX_LEAD_DEG = 60.0
"""...and along the seam: leaning along it, the line still cuts the whole bead and neither flank
shades the other. On the robot-executed ci scans of two tubes (the tube_butt_joint scene and
tube_butt 1000006), profiles leading 40-50 deg lay 0.02-0.03 mm from the true seam (median, 350
profiles), 50-70 deg 0.03 mm (30), as those within 20 deg did. Where the surface curves along the
seam they lean: on a pipe's (pipe_butt 1000000, 46 mm radius) 0.05 mm at 30-40 deg, 0.10-0.12 mm
at 40-60 deg (median), and its refined seam was 0.038 mm over 85 % of the seam with a 40 deg
limit, 0.055 mm over 97 % with this one (the tubes': 78-89 % -> 93-97 %, 0.02-0.04 mm)."""


MAX_SKEW_DEG = 15.0
"""...and where its line turned from square to the seam (LaserIncidence.skew_deg), which a planned
pass keeps within a few degrees and the scanner's turn in place at a pass's end does not. Over the
robot-executed ci scans of 26 unseen parts (93 000 profiles the other limits kept) those within
5 deg lay 0.036 mm from the true seam (median), 5-10 deg 0.1 mm, 10-15 deg 0.3 mm, beyond 15 deg
1.2 mm (most at a bead's end). Replayed with this limit: t_joint 1001000's refined seam 0.119 ->
0.043 mm (124 profiles of its scanner's turn at a crater), pipe_butt 1000010's 0.075 -> 0.043 mm,
92-100 % of each seam still described; with 10 deg 3 % less of the pipes' seams for 0.01-0.02 mm."""
MAX_STANDOFF_OFF_M = 0.004
"""The plan puts the seam at the middle of the scanner's measuring range, so a bead the line found
farther than this from it along the laser is something else the line met. Over 42 robot-executed ci
scans of unseen parts and the known tube, the beads so found lay 2.8-98 mm from the true seam (median
per scan); on a web leaning over its fillets, 22 such points at the web's end, taken while the
scanner stood past it looking back at its end face, made the refined seam 0.63 mm instead of 0.035
mm. Leaving them out changed no other scan's refined seam but one pipe's (95.7 -> 95.0 % described)."""


def find_beads(profiles_scanner_m: Sequence[np.ndarray]) -> list[BeadInProfile | None]:
    """:func:`find_bead` of every profile ((P, 3) each, the scanner's frame), in order."""
    return [find_bead(points) for points in profiles_scanner_m]


def refine_seam(profiles: list[tuple[np.ndarray, np.ndarray]], width_tolerance: float = 0.5,
                height_tolerance: float = 0.2, max_incidence_deg: float = MAX_INCIDENCE_DEG,
                max_lead_deg: float = MAX_LEAD_DEG, max_skew_deg: float = MAX_SKEW_DEG,
                beads: Sequence[BeadInProfile | None] | None = None, standoff_m: float | None = None) -> np.ndarray:
    """Refined seam points (K, 3) in the marker frame from (points_scanner (P, 3), T_marker_scanner)
    pairs in scanning order. Profiles without a bead are skipped, and so are those whose bead
    (its legs: toe to toe over cos(BeadInProfile.parents_turn_deg / 2)) is wider or narrower than
    the median bead by more than width_tolerance of it (there the line crossed something else, a
    corner or the table, along with the bead) or lower or higher than the median bead by more than
    height_tolerance of it (the line saw only part of the bead; the bead's own crown varies by
    about 12 %, so 0.2 keeps whole beads and drops partial ones). A line leading along the seam
    cuts the bead obliquely and sees it higher by 1 / cos(lead), so the heights are compared as the
    bead's own: on two tubes' scans those leading 45-55 deg measured 1.25-1.53 times the median,
    their own heights 0.95-1.07 times the median of those.

    Left out too are the profiles whose laser leant to one flank more than max_incidence_deg
    from the surface normal (:func:`laser_incidence_deg`): that flank then shades the other and
    the bead's middle leans (on two robot-executed scans of the tube, profiles at 40-60 deg were
    0.4-0.6 mm off, those within 40 deg 0.05-0.1 mm; on three, 45 deg gave refined seams of
    0.06-0.11 mm, 40 deg 0.06-0.10 mm, with 1-12 % less of the seam described; a step's bead:
    MAX_STEP_INCIDENCE_DEG), those that led along the seam more than max_lead_deg, and those whose
    line turned from square to the seam more than max_skew_deg. beads: the profiles' beads where
    already found (:func:`find_beads`, one per profile, in order). standoff_m: where the plan put the
    seam along the laser (the middle of the scanner's measuring range); given, beads farther from it
    than MAX_STANDOFF_OFF_M are left out first."""
    if beads is None:
        beads = find_beads([points_scanner for points_scanner, _ in profiles])
    elif len(beads) != len(profiles):
        raise ValueError(f"{len(beads)} beads given for {len(profiles)} profiles: give one per profile, in order")
    beads = [(b, T) for b, (_, T) in zip(beads, profiles) if b is not None]
    # a seam is a step (a lap joint) along most of its length or nowhere: the few step profiles of
    # another joint are its ends, where the line runs off a plate onto the table
    on_step = bool(beads) and np.mean([b.on_step for b, _ in beads]) > 0.5
    if on_step:
        beads = [(b, T) for b, T in beads if b.on_step]
    else:  # a step's bead in a corner's seam is read as the corner's (BeadInProfile.as_corner)
        beads = [(b.as_corner if b.on_step else b, T) for b, T in beads]
        beads = [(b, T) for b, T in beads if b is not None]
    if standoff_m is not None:
        beads = [(b, T) for b, T in beads if abs(b.crown_scanner_m[2] - standoff_m) <= MAX_STANDOFF_OFF_M]
    if not beads:
        return np.zeros((0, 3))
    crowns = np.array([T[:3, :3] @ b.crown_scanner_m + T[:3, 3] for b, T in beads])
    incidence = laser_incidence_deg(crowns, np.array([T[:3, :3] @ b.across_scanner for b, T in beads]),
                                    np.array([T[:3, 2] for _, T in beads]))
    side, lead = incidence.side_deg, incidence.lead_deg
    # toe to toe, a fillet is the chord between its legs, 2 leg cos(turn / 2) for parents turned by
    # turn from each other: the legs, what the weld is drawn with, keep along a seam whose corner
    # opens and closes, the chord does not (a lateral's saddle, its corner opening from 45 to 139
    # deg, measured 4.5 mm toe to toe where acute and 10.9 mm where open: 0.41 of it, the legs'
    # chords 0.44), so the widths are compared as legs
    widths = np.array([(b.toes_x_m[1] - b.toes_x_m[0]) / np.cos(np.radians(b.parents_turn_deg) / 2) for b, _ in beads])
    typical = np.nanmedian(widths) if np.isfinite(widths).any() else np.nan
    heights = np.array([b.height_m for b, _ in beads]) * np.where(np.isfinite(lead), np.cos(np.radians(lead)), 1.0)
    typical_height = float(np.median(heights))
    keep = np.abs(heights - typical_height) <= height_tolerance * typical_height
    if np.isfinite(typical):
        keep &= np.isfinite(widths) & (np.abs(widths - typical) <= width_tolerance * typical)
    if on_step:
        # a step's "height" is the step's own, bead or not: the bead's bulge out of its toes' chord
        # is what a crater or the bare edge beyond the bead's end lacks
        bulges = np.array([b.bulge_m for b, _ in beads])
        typical_bulge = float(np.nanmedian(bulges))
        keep &= np.abs(bulges - typical_bulge) <= max(0.5 * abs(typical_bulge), MIN_BULGE_TOLERANCE_M)
    max_side_deg = min(max_incidence_deg, MAX_STEP_INCIDENCE_DEG) if on_step else max_incidence_deg
    # NaN (no neighbour to tell) is kept
    keep &= ~(side > max_side_deg) & ~(lead > max_lead_deg) & ~(incidence.skew_deg > max_skew_deg)
    return drop_off_curve(crowns[keep])


def refine_seams(profiles: list[tuple[np.ndarray, np.ndarray]], seam_of_profile: Sequence[int],
                 beads: Sequence[BeadInProfile | None] | None = None, standoff_m: float | None = None) -> np.ndarray:
    """:func:`refine_seam` of each seam's profiles on their own (seam_of_profile: a label per profile),
    their points one seam after the other: the typical bead that the width and height limits compare
    with is each seam's own. A part's welds differ: on a web leaning 30 deg over its plate the fillets
    in its 60 and 120 deg corners measured 6.3 and 9.9 mm toe to toe (median), and compared with the
    scan's median the wider one lost 655 of its 716 profiles over the second half of its length."""
    labels = np.asarray(seam_of_profile)
    if len(labels) != len(profiles):
        raise ValueError(f"{len(labels)} seam labels given for {len(profiles)} profiles: give one per profile")
    if beads is None:
        beads = find_beads([points_scanner for points_scanner, _ in profiles])
    parts = []
    for label in dict.fromkeys(labels.tolist()):  # in the order the seams were scanned
        idx = np.flatnonzero(labels == label)
        parts.append(refine_seam([profiles[i] for i in idx], beads=[beads[i] for i in idx], standoff_m=standoff_m))
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def drop_off_curve(points_m: np.ndarray, half_window: int = 5, max_offset_m: float = 0.0003,
                   max_gap_m: float = 0.005) -> np.ndarray:
    """The points (in scanning order) that lie within max_offset_m of a quadratic through their
    neighbours (half_window either side, the point itself left out). A profile that grazes the
    part low on its side, or catches the table, gives a bead point off the seam that its
    neighbours do not follow; a seam is smooth at the scale of a few profiles. Runs are split
    where consecutive points are more than max_gap_m apart (a new pass)."""
    n = len(points_m)
    if n < 2 * half_window + 1:
        return points_m
    keep = np.ones(n, bool)
    breaks = np.flatnonzero(np.linalg.norm(np.diff(points_m, axis=0), axis=1) > max_gap_m) + 1
    for run in np.split(np.arange(n), breaks):
        if len(run) < 2 * half_window + 1:
            continue
        for i in range(len(run)):
            lo, hi = max(0, i - half_window), min(len(run), i + half_window + 1)
            others = [j for j in range(lo, hi) if j != i]
            t = np.array(others, float) - i
            fit = np.polyfit(t, points_m[run[others]], 2)  # one quadratic per coordinate, at t = 0
            if np.linalg.norm(points_m[run[i]] - fit[2]) > max_offset_m:
                keep[run[i]] = False
    return points_m[keep]
