"""The seam map: fused 3D seam polylines with per-point confidence, and its files.

``seam.json``::

    {"frame": "marker", "units": "m", "method": "depth" | "triangulation",
     "seams": [{"id": 0, "closed": false, "length_m": 0.21,
                "points_m": [[x, y, z], ...],          # ordered along the seam
                "support_views": [...],               # views whose masks agree with the point
                "agreement": [...],                   # support_views / views that see the point
                "spread_m": [...],                    # RMS distance of the raw lifted points
                "normals": [[nx, ny, nz], ...],       # surface normal at each point (optional)
                "mask_probability": [...],            # the segmenter's probability where it projects
                "reprojection_px": [...],             # distance to the supporting views' centrelines
                "lifting_offset_m": [...],            # distance to another lifting method's seam
                "confidence": {"trusted": true, "reasons": [], "support_views": 5, ...}}],
     "warnings": [...]}

The last four are written by localize (``weldmap.seam.confidence``); a seam map without them (one
a user wrote) has no verdict and is taken as it is.

``seam.ply`` holds the same points as vertices (with their support and agreement) and the
polylines as edges, readable by Open3D, MeshLab and CloudCompare.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from weldmap.errors import InputFileError

MAX_SEAM_SPAN_M = 5.0
"""Longer than any part the cell holds: a seam map this large is in the wrong units."""


POINT_EVIDENCE = ("mask_probability", "reprojection_px", "lifting_offset_m")
"""Per-point evidence fields of a seam beyond support and agreement (see weldmap.seam.confidence)."""


@dataclass(frozen=True)
class SeamConfidence:
    """A seam's verdict: the medians over its points of the evidence, and the gates it failed."""

    trusted: bool
    reasons: tuple[str, ...]
    support_views: float
    agreement: float
    mask_probability: float
    reprojection_px: float
    lifting_agreement: float
    """Share of the points near another lifting method's seam; NaN where there was none to compare."""
    drawing_offset_m: float = float("nan")
    """How far the seam lies from the drawing's weld lines (median); NaN without a drawing."""

    def to_json(self) -> dict:
        return {"trusted": self.trusted, "reasons": list(self.reasons),
                **{k: _finite_or_none(getattr(self, k)) for k in CONFIDENCE_FIGURES}}

    @classmethod
    def from_json(cls, doc: dict) -> SeamConfidence:
        return cls(trusted=bool(doc["trusted"]), reasons=tuple(str(r) for r in doc["reasons"]),
                   **{k: float("nan") if doc.get(k) is None else float(doc[k]) for k in CONFIDENCE_FIGURES})


CONFIDENCE_FIGURES = ("support_views", "agreement", "mask_probability", "reprojection_px", "lifting_agreement",
                      "drawing_offset_m")


def _finite_or_none(value: float) -> float | None:
    return round(float(value), 4) if np.isfinite(value) else None


@dataclass(frozen=True)
class SeamPolyline:
    """One seam: points_m (N, 3) ordered, in the marker frame; per-point confidences (N,);
    normals (N, 3): unit surface normals facing away from the part, where the depth maps gave them;
    the per-point evidence and the verdict of ``weldmap.seam.confidence`` where it was assessed."""

    points_m: np.ndarray
    closed: bool
    support_views: np.ndarray
    agreement: np.ndarray
    spread_m: np.ndarray
    normals: np.ndarray | None = None
    mask_probability: np.ndarray | None = None
    reprojection_px: np.ndarray | None = None
    lifting_offset_m: np.ndarray | None = None
    confidence: SeamConfidence | None = None

    @property
    def length_m(self) -> float:
        pts = np.vstack([self.points_m, self.points_m[:1]]) if self.closed else self.points_m
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())

    def subset(self, keep: np.ndarray) -> SeamPolyline:
        """The seam through the points where keep (N,) is set, with their confidences and normals."""
        def cut(values: np.ndarray | None) -> np.ndarray | None:
            return None if values is None else values[keep]

        return SeamPolyline(self.points_m[keep], self.closed, self.support_views[keep], self.agreement[keep],
                            self.spread_m[keep], cut(self.normals), cut(self.mask_probability),
                            cut(self.reprojection_px), cut(self.lifting_offset_m), self.confidence)


@dataclass(frozen=True)
class SeamMap:
    seams: tuple[SeamPolyline, ...]
    method: str
    warnings: tuple[str, ...] = field(default=())

    @property
    def points_m(self) -> np.ndarray:
        return np.concatenate([s.points_m for s in self.seams]) if self.seams else np.zeros((0, 3))


def untrusted_warnings(seam_map: SeamMap) -> list[str]:
    """One line per seam whose verdict is "not trustworthy", naming why."""
    return [f"seam {k} ({seam.length_m * 1000:.0f} mm) is not trustworthy: {'; '.join(seam.confidence.reasons)}"
            for k, seam in enumerate(seam_map.seams) if seam.confidence is not None and not seam.confidence.trusted]


def write_seam_json(seam_map: SeamMap, path: Path) -> None:
    doc = {"frame": "marker", "units": "m", "method": seam_map.method, "warnings": list(seam_map.warnings),
           "seams": [{"id": i, "closed": s.closed, "length_m": s.length_m,
                      "points_m": np.round(s.points_m, 7).tolist(),
                      "support_views": s.support_views.astype(int).tolist(),
                      "agreement": np.round(s.agreement, 4).tolist(),
                      "spread_m": np.round(s.spread_m, 7).tolist(),
                      **({"normals": np.round(s.normals, 6).tolist()} if s.normals is not None else {}),
                      **{k: [_finite_or_none(v) for v in getattr(s, k)] for k in POINT_EVIDENCE
                         if getattr(s, k) is not None},
                      **({"confidence": s.confidence.to_json()} if s.confidence is not None else {})}
                     for i, s in enumerate(seam_map.seams)]}
    Path(path).write_text(json.dumps(doc, indent=1) + "\n")


def read_seam_json(path: Path) -> SeamMap:
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"seam map {path} does not exist: run `weldmap localize` first")
    try:
        doc = json.loads(path.read_text())
        seams = []
        for entry in doc["seams"]:
            pts = np.asarray(entry["points_m"], float).reshape(-1, 3)
            n = len(pts)
            if not isinstance(entry["closed"], bool):
                raise ValueError(f"a seam's closed is {entry['closed']!r}; give true or false")
            seams.append(SeamPolyline(pts, entry["closed"],
                                      np.asarray(entry.get("support_views", [0] * n), int),
                                      np.asarray(entry.get("agreement", [1.0] * n), float),
                                      np.asarray(entry.get("spread_m", [0.0] * n), float),
                                      np.asarray(entry["normals"], float).reshape(-1, 3) if "normals" in entry
                                      else None,
                                      *(np.array([np.nan if v is None else v for v in entry[k]], float)
                                        if k in entry else None for k in POINT_EVIDENCE),
                                      SeamConfidence.from_json(entry["confidence"]) if "confidence" in entry
                                      else None))
        seam_map = SeamMap(tuple(seams), str(doc.get("method", "unknown")), tuple(doc.get("warnings", ())))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise InputFileError(f"{path} is not a seam map ({err}); see weldmap/io/seam_map.py for the format") from err
    for k, seam in enumerate(seam_map.seams):
        bad = np.flatnonzero(~np.isfinite(seam.points_m).all(axis=1))
        if len(bad):
            raise InputFileError(f"{path}: seam {k} has {len(bad)} point(s) that are not finite (the first is point "
                                 f"{bad[0]}); remove them or localize again")
        per_point = {"support_views": seam.support_views, "agreement": seam.agreement, "spread_m": seam.spread_m,
                     "normals": seam.normals, **{name: getattr(seam, name) for name in POINT_EVIDENCE}}
        uneven = [name for name, values in per_point.items() if values is not None and len(values) != len(seam.points_m)]
        if uneven:
            raise InputFileError(f"{path}: seam {k} has {len(seam.points_m)} points but {len(per_point[uneven[0]])} "
                                 f"{uneven[0]}; every per-point list has one entry per point")
        if len(seam.points_m) and np.ptp(seam.points_m, axis=0).max() > MAX_SEAM_SPAN_M:
            raise InputFileError(f"{path}: seam {k} spans {np.ptp(seam.points_m, axis=0).max():.1f} m; a seam map is "
                                 "in metres (was it written in millimetres?)")
    return seam_map


def write_seam_ply(seam_map: SeamMap, path: Path) -> None:
    """ASCII PLY: vertices (x, y, z, support, agreement) and the polylines' edges."""
    vertices, edges, offset = [], [], 0
    for seam in seam_map.seams:
        n = len(seam.points_m)
        vertices.extend(f"{x:.7f} {y:.7f} {z:.7f} {int(s)} {a:.4f}" for (x, y, z), s, a in
                        zip(seam.points_m, seam.support_views, seam.agreement))
        edges.extend(f"{offset + k} {offset + k + 1}" for k in range(n - 1))
        if seam.closed and n > 2:
            edges.append(f"{offset + n - 1} {offset}")
        offset += n
    header = ["ply", "format ascii 1.0", "comment seam map, marker frame, metres",
              f"element vertex {len(vertices)}", "property float x", "property float y", "property float z",
              "property uchar support_views", "property float agreement",
              f"element edge {len(edges)}", "property int vertex1", "property int vertex2", "end_header"]
    Path(path).write_text("\n".join(header + vertices + edges) + "\n")
