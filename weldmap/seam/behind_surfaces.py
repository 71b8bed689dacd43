"""Seams that lie behind the surfaces every depth map sees: lifted wrong, since no camera saw them.

A weld the photos show lies on a surface the cameras see. Triangulation can pair centreline points
of two views that belong to different stretches of the bead (the two fillets either side of a web
look alike), and the ray pair then meets inside the part. Such a piece lies behind the surface in
every view whose depth map covers it and on it in none; a seam on the part's surface is on it in the
views that see it and behind it only in those the part hides it from. On two T-joints' ci captures
the three pieces lifted 8-17 mm off (hybrid lifting, left at their triangulated height since no
depth map saw their surface) lay behind the surface in 24-26 of 28 depth maps and on it in none;
their four true seams lay on it in 12-14. Below the table (the marker frame's z = 0, where the
markers lie) no surface is seen at all: a point lower than the tolerance counts as behind one too
(on a web leaning over its fillet a 35 mm piece was lifted 81 mm under the table, where the depth
maps, made only round the welds, held no pixel of it in most views).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from weldmap.io.seam_map import SeamMap, SeamPolyline
from weldmap.io.views import RegisteredImage
from weldmap.seam.fuse import projected_depths
from weldmap.seam.lift import DepthMap

MIN_VIEWS_BEHIND = 2
"""A point is contradicted where at least this many depth maps see a surface in front of it and none
sees it on the surface..."""
MAX_CONTRADICTED_SHARE = 0.5
"""...and a seam is dropped where more than this share of its points are."""


@dataclass(frozen=True)
class HiddenSeam:
    """A seam left out of a seam map, with the views' counts (medians over its points)."""

    seam: SeamPolyline
    views_behind: float
    views_on: float
    below_table: bool = False
    """most of its points lie under the table"""

    def warning(self, method: str) -> str:
        where = ("under the table" if self.below_table else
                 f"behind the surface the depth maps see there ({self.views_behind:.0f} views) and on it in none")
        return (f"a {self.seam.length_m * 1000:.0f} mm seam ({method} lifting) lies {where}: no camera could have "
                "seen it there, so it was lifted wrong; it is left out of the seam map")

    def to_json(self) -> dict:
        return {"n_points": len(self.seam.points_m), "length_m": self.seam.length_m,
                "views_behind": self.views_behind, "views_on": self.views_on, "below_table": self.below_table,
                "points_m": np.round(self.seam.points_m, 7).tolist()}


def views_behind_and_on(points_m: np.ndarray, views: dict[str, RegisteredImage], depths: dict[str, DepthMap],
                        tolerance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Per point (N,): the depth maps whose surface lies more than tolerance_m in front of it, and those
    whose surface lies within tolerance_m of it (maps without depth at its pixel count in neither)."""
    behind, on = np.zeros(len(points_m), int), np.zeros(len(points_m), int)
    for name, depth in depths.items():
        image = views[name]
        _, z, _, surface_z = projected_depths(points_m, image, depth, (image.camera.height_px, image.camera.width_px),
                                              window_px=3)
        known = np.isfinite(surface_z)
        gap = np.where(known, z - surface_z, 0.0)
        behind += known & (gap > tolerance_m)
        on += known & (np.abs(gap) <= tolerance_m)
    return behind, on


def drop_hidden_seams(seam_map: SeamMap, views: dict[str, RegisteredImage], depths: dict[str, DepthMap],
                      tolerance_m: float) -> tuple[SeamMap, list[HiddenSeam]]:
    """The seam map without the seams behind the seen surfaces or under the table (see the module), each
    dropped one named in its warnings, and those seams."""
    if not seam_map.seams:
        return seam_map, []
    kept, hidden = [], []
    for seam in seam_map.seams:
        behind, on = views_behind_and_on(seam.points_m, views, depths, tolerance_m)
        under_table = seam.points_m[:, 2] < -tolerance_m
        contradicted = ((behind >= MIN_VIEWS_BEHIND) & (on == 0)) | under_table
        if np.mean(contradicted) > MAX_CONTRADICTED_SHARE:
            hidden.append(HiddenSeam(seam, float(np.median(behind)), float(np.median(on)),
                                     bool(np.mean(under_table) > MAX_CONTRADICTED_SHARE)))
        else:
            kept.append(seam)
    if not hidden:
        return seam_map, []
    notes = tuple(h.warning(seam_map.method) for h in hidden)
    return replace(seam_map, seams=tuple(kept), warnings=seam_map.warnings + notes), hidden
