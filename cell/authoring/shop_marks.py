"""Shop marks: what a weld shop leaves on a part that a camera may take for a weld.

Painted into the part's texture atlas, from each texel's 3D position and normal, so any part gets
them by the same path. Three kinds, each pale or bright on the darker steel as a bead is:

- guide lines: soapstone drawn beside the joint at a fixed distance (12-35 mm), 2-4 mm wide, over
  a stretch of the seam: a line parallel to the weld, the closest look-alike;
- labels: pale rectangles (30-60 x 15-30 mm) with dark text rows, as nameplates and stickers;
- strokes: paint-marker arcs (white, yellow or silver, 3-5 mm wide, 40-120 mm long).

None of them is a weld: ``seam.csv`` and the weld masks know nothing of them, so a seam the
pipeline lays along one is a wrong seam, which its own confidence must flag. They keep
``MIN_GAP_M`` from the bead's toes, so the weld itself and its heat tint stay as they were.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

KINDS = ("guide line", "label", "stroke")
MIN_GAP_M = 0.006  # between a mark and the nearest toe of a bead
PLACEMENT_TRIES = 40
SQUARE_TOLERANCE_M = 0.001  # a guide line's texel lies this close to square from its joint line
MIN_COVERED = 0.7  # share of a label's or stroke's area the part must hold where it is placed


@dataclass(frozen=True)
class ShopMark:
    """One mark as painted: its kind, its centre (workpiece frame, metres), size and colour."""

    kind: str
    centre_m: tuple[float, float, float]
    length_m: float
    width_m: float
    rgb: tuple[float, float, float]

    def describe(self) -> str:
        x, y, z = (1000 * v for v in self.centre_m)
        return (f"{self.kind} {self.length_m * 1000:.0f} x {self.width_m * 1000:.1f} mm at ({x:.0f}, {y:.0f}, "
                f"{z:.0f}) mm")


def _tangent_frame(normal: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Two unit axes across ``normal``, turned by a random angle about it."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    angle = rng.uniform(0, np.pi)
    return np.cos(angle) * e1 + np.sin(angle) * e2, -np.sin(angle) * e1 + np.cos(angle) * e2


def _on_face(pts: np.ndarray, normals: np.ndarray, centre: np.ndarray, normal: np.ndarray, reach_m: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the texels of the face around ``centre`` within reach_m (the face's own side, close
    to its tangent plane: a sticker's extent on a curved or bent part) and their offsets from it."""
    near = np.flatnonzero(np.all(np.abs(pts - centre) < reach_m, axis=1))
    offset = pts[near] - centre
    keep = (np.abs(offset @ normal) < 0.003) & (normals[near] @ normal > 0.8)
    return near[keep], offset[keep]


def _guide_line(pts: np.ndarray, seam_lines_m: list[np.ndarray], rng: np.random.Generator
                ) -> tuple[np.ndarray, np.ndarray, ShopMark]:
    """Texels at a distance from a stretch of one joint line, square to it (so the line stops at the
    stretch's ends instead of turning round them)."""
    line = seam_lines_m[rng.integers(len(seam_lines_m))]
    distance = rng.uniform(0.012, 0.035)
    width = rng.uniform(0.002, 0.004)
    half_length = rng.uniform(0.03, 0.09)
    centre = line[rng.integers(len(line))]
    stretch = line[np.linalg.norm(line - centre, axis=1) < half_length]
    tangent = np.gradient(stretch, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    near = np.flatnonzero(np.all(np.abs(pts - centre) < half_length + distance + width, axis=1))
    dist, nearest = cKDTree(stretch).query(pts[near])
    along = np.abs(np.einsum("ij,ij->i", pts[near] - stretch[nearest], tangent[nearest]))
    rows = near[(np.abs(dist - distance) < width / 2) & (along < SQUARE_TOLERANCE_M)]
    grey = rng.uniform(0.78, 0.9)
    length = float(np.linalg.norm(np.diff(stretch, axis=0), axis=1).sum())
    rgb = (grey, grey, grey * 0.97)
    return rows, np.asarray(rgb), ShopMark("guide line", tuple(centre), length, width, rgb)


def _label(pts: np.ndarray, normals: np.ndarray, centre: np.ndarray, normal: np.ndarray, texels_per_m: float,
           rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, ShopMark] | None:
    a, b = rng.uniform(0.015, 0.03), rng.uniform(0.0075, 0.015)
    rows, offset = _on_face(pts, normals, centre, normal, np.hypot(a, b))
    e1, e2 = _tangent_frame(normal, rng)
    u, v = offset @ e1, offset @ e2
    inside = (np.abs(u) < a) & (np.abs(v) < b)
    if inside.sum() < MIN_COVERED * 4 * a * b * texels_per_m ** 2:
        return None
    base = [(0.88, 0.88, 0.86), (0.75, 0.76, 0.78), (0.86, 0.76, 0.32)][rng.integers(3)]
    # text: rows 2.5 mm high every 4.5 mm inside a 3 mm margin, glyph-sized blocks inked at random
    row_pos = (v + b - 0.003) % 0.0045
    in_text = (np.abs(u) < a - 0.003) & (np.abs(v) < b - 0.003) & (row_pos < 0.0025)
    glyph = np.floor((u + a) / 0.0018).astype(int) * 131 + np.floor((v + b) / 0.0045).astype(int) * 7
    inked = in_text & (np.random.default_rng(int(rng.integers(1 << 31))).random(glyph.max() + 1)[glyph] < 0.7)
    colour = np.where(inked[inside, None], 0.08, np.asarray(base))
    return rows[inside], colour, ShopMark("label", tuple(centre), 2 * a, 2 * b, base)


def _stroke(pts: np.ndarray, normals: np.ndarray, centre: np.ndarray, normal: np.ndarray, texels_per_m: float,
            rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, ShopMark] | None:
    radius, length, width = rng.uniform(0.03, 0.15), rng.uniform(0.04, 0.12), rng.uniform(0.003, 0.005)
    rows, offset = _on_face(pts, normals, centre, normal, length / 2 + width)
    e1, e2 = _tangent_frame(normal, rng)
    # an arc through the centre, its circle's middle radius away along e2
    u, v = offset @ e1, offset @ e2 - radius
    angle = np.arctan2(u, -v)
    on = (np.abs(np.hypot(u, v) - radius) < width / 2) & (np.abs(angle) * radius < length / 2)
    if on.sum() < MIN_COVERED * length * width * texels_per_m ** 2:
        return None
    colour = [(0.92, 0.92, 0.9), (0.9, 0.8, 0.2), (0.72, 0.73, 0.75)][rng.integers(3)]
    return rows[on], np.asarray(colour), ShopMark("stroke", tuple(centre), length, width, colour)


def paint_shop_marks(rgb: np.ndarray, pts: np.ndarray, normals: np.ndarray, toes_m: np.ndarray,
                     seam_lines_m: list[np.ndarray], count: int, texels_per_m: float, seed: int,
                     kinds: tuple[str, ...] = KINDS) -> tuple[np.ndarray, list[ShopMark]]:
    """``count`` marks painted over the texels' colours rgb (N, 3) at pts (N, 3) with normals (N, 3);
    toes_m (T, 3) are the beads' toes, seam_lines_m the joint lines (each (S, 3), finely sampled). The
    kinds in turn from a seeded start; a label or stroke is placed where the part has room for it,
    12-90 mm from the bead, on a face a camera above the table sees (one that finds none is left out)."""
    unknown = set(kinds) - set(KINDS)
    if unknown or not kinds:
        raise ValueError(f"shop mark kinds {sorted(unknown) or '(none)'} unknown; kinds: {', '.join(KINDS)}")
    rng = np.random.default_rng(seed)
    out = rgb.copy()
    marks: list[ShopMark] = []
    if count <= 0 or not len(toes_m):
        return out, marks
    gap = cKDTree(toes_m).query(pts)[0]
    free = np.flatnonzero(gap >= MIN_GAP_M)  # the only texels a mark may take
    pts, normals, gap = pts[free], normals[free], gap[free]
    seen = (normals[:, 2] > -0.3) & (pts[:, 2] > 0.001)  # not facing down, not lying on the table
    candidates = np.flatnonzero((gap > 0.012) & (gap < 0.09) & seen)
    first = int(rng.integers(len(kinds)))
    for kind in (kinds[(first + k) % len(kinds)] for k in range(count)):
        if kind == "guide line":
            placed = _guide_line(pts, seam_lines_m, rng)
        else:
            placed = None
            place = _label if kind == "label" else _stroke
            for _ in range(PLACEMENT_TRIES if len(candidates) else 0):
                at = candidates[rng.integers(len(candidates))]
                placed = place(pts, normals, pts[at], normals[at], texels_per_m, rng)
                if placed is not None:
                    break
            if placed is None:
                continue
        rows, colour, mark = placed
        rows = free[rows]
        # chalk and paint lie unevenly: a little of the steel shows through
        cover = rng.uniform(0.75, 0.95, (len(rows), 1))
        out[rows] = out[rows] * (1 - cover) + colour * cover
        marks.append(mark)
    return out, marks
