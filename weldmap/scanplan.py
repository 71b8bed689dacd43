"""Scan path planning: laser-scanner poses along every seam of a seam map, robot-agnostic.

Each pose puts the laser line across the seam, centred on it, with the seam at the middle of
the measuring range (the standoff) and the laser looking along the surface normal (tilted
about the seam's direction by ``tilt_deg`` when asked). The poses follow the seam at a
constant scan speed, a pose every ``spacing_m``; an approach and a retract pose lie
``approach_m`` out along the normal before the first and after the last. The line must reach
past the bead and its toes on both sides by the seam's localization uncertainty; where it
cannot, the stretch is listed. Scanner frame: z along the middle laser ray, x along the line,
y = z x x (the side of the profiler's camera). Poses are T_marker_scanner (scanner to marker
frame), metres.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d
from scipy.signal import savgol_filter
from scipy.spatial.transform import Rotation

from weldmap.errors import InputFileError, UntrustedSeamError
from weldmap.io.seam_map import SeamMap, untrusted_warnings
from weldmap.plan.options import ScanPlanOptions

MIN_STEP_M = 1e-6  # consecutive seam points closer than this are one point
UP = np.array([0.0, 0.0, 1.0])  # the marker frame's z: the table's normal, where a seam has no normals


@dataclass(frozen=True)
class ScanSegment:
    """Poses along one seam: T_marker_scanner (K, 4, 4), time_s (K,) from the segment's first
    scanning pose, arc_m (K,) along the seam; approach and retract poses (4, 4)."""

    seam_id: int
    poses: np.ndarray
    time_s: np.ndarray
    arc_m: np.ndarray
    approach: np.ndarray
    retract: np.ndarray
    lateral_margin_m: np.ndarray


@dataclass(frozen=True)
class ScanPlan:
    segments: tuple[ScanSegment, ...]
    options: ScanPlanOptions
    warnings: tuple[str, ...]

    @property
    def duration_s(self) -> float:
        return float(sum(s.time_s[-1] for s in self.segments if len(s.time_s)))


def _frames(tangent: np.ndarray, normals: np.ndarray, tilt_rad: float) -> np.ndarray:
    """Rotation matrices (N, 3, 3) scanner to marker: x across the seam, z against the normal."""
    tangent = tangent / np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    n = normals - np.einsum("ij,ij->i", normals, tangent)[:, None] * tangent  # square to the seam
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    if tilt_rad:
        n = Rotation.from_rotvec(tilt_rad * tangent).apply(n)
    z = -n
    x = np.cross(n, tangent)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)


RUN_OUT_BEND_M = 0.010
"""A run-out continues the bend of its seam's last 2 x this: the turn from one such stretch's
direction to the next's. A seam that localization stopped short of the table on a pipe or round a
tube's corner curves on, where a straight run-out leaves it by run-out^2 / (2 radius); a seam's
last millimetres are its least sure, so the stretches are long. The 26 unseen parts' scans planned
again and executed by the robot: coverage tube_butt 1000016 0.988 -> 1.000, curved_bracket 1001003
0.985 -> 0.990, three more up to 1.000, none lower. With 5 mm stretches a straight seam's hooked end
bent its run-out away (t_joint 1001000 with the scanner parked at the poses: 0.994 -> 0.977)."""


def _run_out(points: np.ndarray, normals: np.ndarray, options: ScanPlanOptions) -> tuple[np.ndarray, np.ndarray]:
    """Points every spacing_m over run_out_m beyond a seam's end (points[-1], the seam ordered
    towards it), bending on as the seam bends over its last 2 x RUN_OUT_BEND_M, and their normals
    (the end's, turned alike); (K, 3) each, stopped min_target_height_m above the table."""
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    back = arc[-1] - np.array([2.0, 1.0, 0.0]) * min(RUN_OUT_BEND_M, 0.5 * arc[-1])
    p0, p1, p2 = (np.array([np.interp(b, arc, points[:, i]) for i in range(3)]) for b in back)
    before, last = _unit(p1 - p0), _unit(p2 - p1)
    cross = np.cross(before, last)
    # radians per metre about the bend's axis, from one stretch's middle to the next's
    rate = np.arctan2(np.linalg.norm(cross), before @ last) / max(0.5 * (back[2] - back[0]), 1e-12)

    def turn(length_m: float) -> Rotation:
        return Rotation.from_rotvec(_unit(cross) * rate * length_m)

    # the last stretch's chord is the seam's direction at its middle: turned on to the end
    position, direction, normal = p2, turn(0.5 * (back[2] - back[1])).apply(last), normals[-1]
    half_step, step = turn(0.5 * options.spacing_m), turn(options.spacing_m)
    out, out_normals = [], []
    for _ in range(int(round(options.run_out_m / options.spacing_m))):
        position = position + options.spacing_m * half_step.apply(direction)  # along the step's chord
        direction, normal = step.apply(direction), step.apply(normal)
        if position[2] < options.min_target_height_m:
            break  # heading down onto the table
        out.append(position)
        out_normals.append(normal)
    return np.reshape(out, (-1, 3)), np.reshape(out_normals, (-1, 3))


MAX_TILT_RATE_DEG_MM = 3.0
"""The tilt eases in and out along the seam by at most this much per millimetre, from the need of
every pose (then averaged over smoothing_m): 40 deg/s at the default scan speed. Taking the
largest need within 2 x smoothing_m instead tilted the laser on a lying pipe's girth seam to
what the wall needed 15 deg further down (at 60 mm above the table: 47 deg from the normal where
14 deg lifted the scanner high enough), and the profiles leading 50-65 deg along the seam there
lay 0.3-2 mm off it, so the refined seam left them out."""


def _ramped(need: np.ndarray, rate: float, closed: bool) -> np.ndarray:
    """The least values at or above need (K,) that change by at most rate from one sample to the
    next: the upper envelope of ramps of that slope down from every need (on a closed seam round
    its end)."""
    n = len(need)
    values = np.tile(need, 3) if closed else need
    k = np.arange(len(values)) * rate
    up = np.maximum.accumulate(values + k) - k
    down = (np.maximum.accumulate((values - k)[::-1]) + k[::-1])[::-1]
    envelope = np.maximum(up, down)
    return envelope[n:2 * n] if closed else envelope


def _keep_above_table(points: np.ndarray, R: np.ndarray, closed: bool,
                      options: ScanPlanOptions) -> tuple[np.ndarray, np.ndarray]:
    """Tilt the frames about their x (the line: the laser then looks along the seam, as onto a
    seam running down a wall) or their y (the seam's direction: it looks across, as onto a seam
    along a wall) until the scanner origin, standoff_m back along the laser through the seam
    point, is scanner_height_m above the table; (frames, tilted).

    One axis and sense for each stretch that needs a tilt, the one needing the smallest largest
    angle over it (where no tilt up to max_tilt_deg is enough, the one that leaves the scanner
    least short, at the tilt that lifts it highest), and the angle eased in and out along the
    seam (the largest need nearby, averaged over smoothing_m): chosen point by point,
    neighbouring poses may swing between tilts tens of degrees apart."""
    angles = np.radians(np.arange(0.0, options.max_tilt_deg + 1e-9, 1.0))
    choices = [(axis, sense) for axis in (0, 1) for sense in (1.0, -1.0)]
    # need[c, k]: the smallest tilt of choice c that lifts frame k high enough (inf: none does);
    # highest[c, k], at_highest[c, k]: the scanner's greatest height under choice c and its tilt
    need = np.full((len(choices), len(R)), np.inf)
    highest = np.full((len(choices), len(R)), -np.inf)
    at_highest = np.zeros((len(choices), len(R)))
    for c, (axis, sense) in enumerate(choices):
        for angle in angles:
            turned = Rotation.from_rotvec(sense * angle * R[:, :, axis]).as_matrix() @ R
            height = points[:, 2] - options.standoff_m * turned[:, 2, 2]
            need[c] = np.where(np.isinf(need[c]) & (height >= options.scanner_height_m), angle, need[c])
            at_highest[c] = np.where(height > highest[c], angle, at_highest[c])
            highest[c] = np.maximum(highest[c], height)
    low = need.min(axis=0) > 0
    if not low.any():
        return R.copy(), low
    mode = "wrap" if closed else "nearest"
    rate = np.radians(MAX_TILT_RATE_DEG_MM) * 1000.0 * options.spacing_m  # per sample
    # how far the eased tilt reaches beyond a stretch: its ramp down from the largest tilt, and the average
    reach = (int(np.ceil(angles[-1] / rate)) + int(round(2 * options.smoothing_m / options.spacing_m))
             if options.smoothing_m else 0)
    angle_k = np.zeros(len(R))
    choice_k = np.zeros(len(R), int)
    # stretches less than twice the reach apart are one: the eased angles would meet between them
    for stretch in _runs(maximum_filter1d(low, size=2 * reach + 1, mode=mode), closed):
        inside = stretch[low[stretch]]
        worst = np.where(np.isinf(need[:, inside]), angles[-1] + 1.0, need[:, inside]).max(axis=1)
        # where no tilt lifts a frame high enough (low on a pipe's side, its normal facing down), the
        # choice that comes closest: any other (a tilt the other way) sends the scanner under the table
        shortfall = np.clip(options.scanner_height_m - highest[:, inside], 0.0, None).sum(axis=1)
        c = int(np.lexsort((shortfall, worst))[0])
        choice_k[stretch] = c
        angle_k[inside] = np.where(np.isinf(need[c, inside]), at_highest[c, inside], need[c, inside])
    if reach:  # eased: under a ramp of bounded slope from every need, averaged over smoothing_m, never below the need
        ramp = _ramped(angle_k, rate, closed)
        angle_k = np.maximum(gaussian_filter1d(ramp, options.smoothing_m / options.spacing_m, mode=mode), angle_k)
    # beyond a stretch, where the eased angle reaches, the nearest stretch's axis and sense
    nearest = _nearest_in(low, closed)
    axes = np.array([choices[choice_k[j]][0] for j in nearest])
    senses = np.array([choices[choice_k[j]][1] for j in nearest])
    rotvec = (senses * angle_k)[:, None] * R[np.arange(len(R)), :, axes]
    tilted = angle_k > np.radians(0.5)
    return np.where(tilted[:, None, None], Rotation.from_rotvec(rotvec).as_matrix() @ R, R), tilted


def _runs(mask: np.ndarray, closed: bool) -> list[np.ndarray]:
    """Index arrays of the runs of True in mask; on a closed seam a run may wrap round the end."""
    idx = np.flatnonzero(mask)
    if not len(idx):
        return []
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    if closed and len(runs) > 1 and runs[0][0] == 0 and runs[-1][-1] == len(mask) - 1:
        runs = [np.concatenate([runs[-1], runs[0]])] + runs[1:-1]
    return runs


def _nearest_in(mask: np.ndarray, closed: bool) -> np.ndarray:
    """For every index, the nearest index where mask holds (mask must hold somewhere)."""
    idx = np.flatnonzero(mask)
    k = np.arange(len(mask))
    after = np.searchsorted(idx, k)
    # the neighbours on either side; on a closed seam they wrap round the ends
    sides = np.stack([after - 1, after])
    sides = sides % len(idx) if closed else np.clip(sides, 0, len(idx) - 1)
    gap = np.abs(k - idx[sides])
    if closed:
        gap = np.minimum(gap, len(mask) - gap)
    return idx[sides[np.argmin(gap, axis=0), k]]


def _smoothed(values: np.ndarray, closed: bool, options: ScanPlanOptions, derivative: int = 0) -> np.ndarray:
    """Rows of values at the resampled seam's points (or their derivative along it, per sample)
    from a local quadratic fit over about twice options.smoothing_m (Savitzky-Golay): on a
    curved seam it follows the curve, up to its open ends, where a plain average would turn the
    tangent by the curvature times the averaging length."""
    window = 2 * int(round(2 * options.smoothing_m / options.spacing_m)) + 1
    window = min(window, len(values) if len(values) % 2 else len(values) - 1)
    if not options.smoothing_m or window < 5:
        return np.gradient(values, axis=0) if derivative else values
    return savgol_filter(values, window, 2, deriv=derivative, axis=0, mode="wrap" if closed else "interp")


def _unit_rows(v: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length; a row averaged to nothing (opposite normals) becomes UP."""
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(length > 1e-6, v / np.maximum(length, 1e-12), UP)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


MIN_SIDE_RUN_M = 0.010
"""A stretch of seam shorter than this keeps its neighbours' camera side: the bead dipping into
its end crater (2.3 mm over its last 5 mm on a web's fillet) reads as steep, and the pass that
started there scanned one pose of seam and the run-out. Of 110 saved ci episodes' plans, 30 lost
50 such passes of their own (1-20 poses each) this way; the plans of seams running down a wall
(the tube and pipe butts) stayed as they were."""


def _camera_sides(y_axes: np.ndarray, on_seam: np.ndarray, spacing_m: float, closed: bool, steep: float = 0.3
                  ) -> np.ndarray:
    """+1 where the scanner keeps its camera side, -1 where it turns half round to keep the
    camera above the line; changes only where the seam clearly rises or falls (hysteresis) over
    MIN_SIDE_RUN_M or more (on a closed seam, round its end). The poses off the seam (on_seam
    False: the run-outs) keep the side of the seam's end they continue."""
    seam = np.flatnonzero(on_seam)
    side = np.ones(len(y_axes), int)
    if not len(seam):
        return side
    current, along = 1, np.ones(len(seam), int)
    for k, rise in enumerate(y_axes[seam] @ UP):
        if abs(rise) > steep:
            current = 1 if rise > 0 else -1
        along[k] = current
    # the shortest stretch of one side that is too short takes its longer neighbour's, until none
    # is; a closed seam is looked at from a change of side on, so its first and last stretch are one
    changes = np.flatnonzero(np.diff(along) != 0) + 1
    shift = int(changes[0]) if closed and len(changes) and along[0] == along[-1] else 0
    along = np.roll(along, -shift)
    min_run = max(int(round(MIN_SIDE_RUN_M / spacing_m)), 1)
    while True:
        cuts = np.flatnonzero(np.diff(along) != 0) + 1
        starts, ends = np.r_[0, cuts], np.r_[cuts, len(along)]
        lengths = ends - starts
        k = int(np.argmin(lengths))
        if len(lengths) == 1 or lengths[k] >= min_run:
            break
        neighbours = [j for j in (k - 1, k + 1) if 0 <= j < len(lengths)]
        j = max(neighbours, key=lambda j: lengths[j])
        along[starts[k]:ends[k]] = along[starts[j]]
    along = np.roll(along, shift)
    side[seam] = along
    side[:seam[0]], side[seam[-1] + 1:] = along[0], along[-1]
    return side


def _resample(points: np.ndarray, closed: bool, spacing_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points every spacing_m along a polyline: (positions (K, 3), arc (K,), source segment index (K,))."""
    pts = np.vstack([points, points[:1]]) if closed else points
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    arc = np.r_[0.0, np.cumsum(seg)]
    s = np.arange(0.0, arc[-1] + 1e-12, spacing_m)
    idx = np.clip(np.searchsorted(arc, s, side="right") - 1, 0, len(seg) - 1)
    f = ((s - arc[idx]) / np.maximum(seg[idx], 1e-12))[:, None]
    return pts[idx] * (1 - f) + pts[idx + 1] * f, s, idx


def plan_scan(seam_map: SeamMap, options: ScanPlanOptions = ScanPlanOptions(), force: bool = False) -> ScanPlan:
    """Scanner poses along every seam of the map. A seam localize did not trust is left out (a robot
    sent along a wrong seam wastes the scan, or worse), and a map with no trusted seam is refused,
    unless ``force``."""
    warnings = []
    if not seam_map.seams:
        raise InputFileError("the seam map has no seams: nothing to scan (localize found no weld; see its warnings)")
    untrusted = untrusted_warnings(seam_map)
    skipped = set() if force else {k for k, seam in enumerate(seam_map.seams)
                                   if seam.confidence is not None and not seam.confidence.trusted}
    if len(skipped) == len(seam_map.seams):
        raise UntrustedSeamError("; ".join(untrusted) + ". Look at the seam map (seam.ply, `cell view`) against the "
                                 "part; plan the scan anyway with --force, or photograph the part again (more views, "
                                 "better light)")
    warnings.extend(f"{line}: {'scanned as --force asks' if force else 'left out of the scan (--force scans it)'}"
                    for line in untrusted)
    segments = []
    for seam_id, seam in enumerate(seam_map.seams):
        if seam_id in skipped:
            continue
        # repeated points (a seam written twice over a stretch) give no direction: dropped
        keep = np.concatenate([[True], np.linalg.norm(np.diff(seam.points_m, axis=0), axis=1) > MIN_STEP_M])
        if keep.sum() < 2:
            warnings.append(f"seam {seam_id} has fewer than 2 distinct points: skipped")
            continue
        if not keep.all():
            seam = seam.subset(keep)
        normals = seam.normals
        if normals is None or not np.isfinite(normals).all():
            warnings.append(f"seam {seam_id} has no surface normals (no depth maps): the scanner looks down the "
                            "marker frame's z")
            normals = np.tile(UP, (len(seam.points_m), 1))
        polyline, n_head = seam.points_m, 0
        if not seam.closed and options.run_out_m > 0:
            head, head_normals = _run_out(polyline[::-1], normals[::-1], options)
            tail, tail_normals = _run_out(polyline, normals, options)
            polyline = np.vstack([head[::-1], polyline, tail])
            normals = np.vstack([head_normals[::-1], normals, tail_normals])
            n_head = len(head)
        points, arc, idx = _resample(polyline, seam.closed, options.spacing_m)
        # the tangent and the normals fitted over a few millimetres: from points a millimetre
        # apart the tangent would swing with their localization noise
        normals_k = _unit_rows(_smoothed(normals[np.clip(idx, 0, len(normals) - 1)], seam.closed, options))
        R = _frames(_smoothed(points, seam.closed, options, derivative=1), normals_k, np.radians(options.tilt_deg))
        R, tilted = _keep_above_table(points, R, seam.closed, options)
        if tilted.any():
            warnings.append(f"seam {seam_id}: over {tilted.mean() * 100:.0f}% of its length the laser is tilted "
                            f"towards the table's normal to keep the scanner {options.scanner_height_m * 1000:.0f} mm "
                            "above the table")
        # the profiler's camera sits along +-y, i.e. ahead of or behind the line; keep it on the
        # upper side (where a seam runs down a wall, a camera below would look through the
        # table) by turning the scanner half round, and start a new pass where that flips
        # a run-out bends on as its seam's end does and may swing from rising to falling: it
        # keeps the side of the end it continues
        on_seam = np.ones(len(points), bool) if seam.closed else \
            (idx >= n_head) & (idx < n_head + len(seam.points_m) - 1)
        side = _camera_sides(R[:, :, 1], on_seam, options.spacing_m, seam.closed)
        R[side < 0] *= np.array([-1.0, -1.0, 1.0])  # half round about z: x and y reversed
        poses = np.tile(np.eye(4), (len(points), 1, 1))
        poses[:, :3, :3] = R
        poses[:, :3, 3] = points - options.standoff_m * R[:, :, 2]  # the seam at the standoff, along z
        source = np.clip(idx - n_head, 0, len(seam.spread_m) - 1)
        spread = np.maximum(seam.spread_m[source], options.min_uncertainty_m)
        margin = 0.5 * options.line_length_m - options.bead_half_width_m - options.uncertainty_sigmas * spread
        short = margin < 0
        if short.any():
            warnings.append(f"seam {seam_id}: over {short.mean() * 100:.0f}% of its length the line is too short "
                            "to reach past the bead and the localization uncertainty; those stretches need a "
                            "second pass or a longer line")
        cuts = np.flatnonzero(np.diff(side) != 0) + 1
        if len(cuts):
            warnings.append(f"seam {seam_id} is scanned in {len(cuts) + 1} passes: the profiler's camera changes "
                            "side where the seam turns from rising to falling")
        for part in np.split(np.arange(len(points)), cuts):
            approach, retract = poses[part[0]].copy(), poses[part[-1]].copy()
            approach[:3, 3] += options.approach_m * -R[part[0], :, 2]
            retract[:3, 3] += options.approach_m * -R[part[-1], :, 2]
            a = arc[part] - arc[part[0]]
            segments.append(ScanSegment(seam_id, poses[part], a / options.speed_m_s, arc[part], approach, retract,
                                        margin[part]))
    if not segments:
        raise InputFileError("no seam of the map has 2 distinct points: nothing to scan (" + "; ".join(warnings) + ")")
    return ScanPlan(tuple(segments), options, tuple(warnings))


def write_scan_path(plan: ScanPlan, json_path: Path, csv_path: Path) -> None:
    """``scan_path.json`` (poses as matrices, with the options) and ``scan_path.csv`` (one row per
    pose: segment, kind, time, position, quaternion xyzw), both in the marker frame."""
    doc = {"frame": "marker", "units": "m, s", "convention": "T_marker_scanner: scanner (z along the laser, x "
           "along the line) to the marker frame", "options": asdict(plan.options), "warnings": list(plan.warnings),
           "duration_s": plan.duration_s, "segments": []}
    rows = ["segment,kind,time_s,x_m,y_m,z_m,qx,qy,qz,qw"]
    for k, seg in enumerate(plan.segments):
        doc["segments"].append({"seam_id": seg.seam_id, "approach": seg.approach.round(7).tolist(),
                                "retract": seg.retract.round(7).tolist(), "time_s": seg.time_s.round(5).tolist(),
                                "arc_m": seg.arc_m.round(6).tolist(), "poses": seg.poses.round(7).tolist(),
                                "lateral_margin_m": seg.lateral_margin_m.round(6).tolist()})
        entries = [("approach", 0.0, seg.approach)] + [("scan", t, T) for t, T in zip(seg.time_s, seg.poses)] + \
            [("retract", float(seg.time_s[-1]), seg.retract)]
        for kind, t, T in entries:
            q = Rotation.from_matrix(T[:3, :3]).as_quat()
            rows.append(f"{k},{kind},{t:.5f},{T[0, 3]:.7f},{T[1, 3]:.7f},{T[2, 3]:.7f},"
                        f"{q[0]:.7f},{q[1]:.7f},{q[2]:.7f},{q[3]:.7f}")
    Path(json_path).write_text(json.dumps(doc) + "\n")
    Path(csv_path).write_text("\n".join(rows) + "\n")


def read_scan_path_doc(path: Path) -> dict:
    """A ``scan_path.json`` as written by write_scan_path, its segments' poses checked."""
    path = Path(path)
    if path.is_dir():
        raise InputFileError(f"{path} is a folder: give its scan_path.json"
                             + ("" if (path / "scan_path.json").is_file() else " (it holds none: run `weldmap plan-scan` "
                                "first)"))
    if not path.is_file():
        raise InputFileError(f"scan path {path} does not exist: run `weldmap plan-scan` first")
    try:
        doc = json.loads(path.read_text())
        for seg in doc["segments"]:
            for key in ("approach", "retract", "poses"):
                if not np.isfinite(np.asarray(seg[key], float).reshape(-1, 4, 4)).all():
                    raise ValueError(f"a segment's {key} is not finite")
            times_s = np.asarray(seg["time_s"], float)
            if times_s.shape != (len(seg["poses"]),) or not np.isfinite(times_s).all():
                raise ValueError("a segment's time_s is not one finite time per pose")
        float(doc["options"]["speed_m_s"]), float(doc["duration_s"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise InputFileError(f"{path} is not a scan path ({err}); see weldmap/scanplan.py for the format") from err
    return doc


def scan_segments(doc: dict) -> tuple[ScanSegment, ...]:
    """The segments of a ``scan_path.json`` read by read_scan_path_doc (a lateral margin the file
    does not hold is NaN)."""
    out = []
    for seg in doc["segments"]:
        poses = np.asarray(seg["poses"], float).reshape(-1, 4, 4)
        unknown = np.full(len(poses), np.nan)
        out.append(ScanSegment(int(seg.get("seam_id", -1)), poses, np.asarray(seg["time_s"], float),
                               np.asarray(seg.get("arc_m", unknown), float),
                               np.asarray(seg["approach"], float).reshape(4, 4),
                               np.asarray(seg["retract"], float).reshape(4, 4),
                               np.asarray(seg.get("lateral_margin_m", unknown), float)))
    return tuple(out)


def read_scan_path(path: Path) -> list[np.ndarray]:
    """The scanning poses (K, 4, 4) of every segment of a ``scan_path.json``."""
    return [seg.poses for seg in scan_segments(read_scan_path_doc(path))]
