"""AprilTag marker sheets: the printed image, the thin slab that carries it, and its tag corners."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cell.authoring import textures
from cell.authoring.meshio import TexturedMesh, slab_mesh
from weldmap.io.markers import ARUCO_DICTIONARIES, Tag

A4_LANDSCAPE_M = (0.297, 0.210)  # ISO 216 A4, long side along x


@dataclass(frozen=True)
class MarkerSheet:
    """A sheet of tags lying flat on the table, printed side up.

    The image's columns run along +x of the sheet's frame and its rows along -y, so a
    camera above the sheet with +y up sees the print upright. center_m is the sheet's centre
    (x, y) in the frame it is placed in; the printed face is at z = thickness_m.
    tag_size_m is the edge of the black border (8 of the 10 cells of a 36h11 tag); tags sit
    on a square grid of pitch_m, row-major from the top-left, ids counting from first_id.
    """

    name: str
    first_id: int
    center_m: tuple[float, float] = (0.0, 0.0)
    size_m: tuple[float, float] = A4_LANDSCAPE_M
    tag_size_m: float = 0.040
    pitch_m: float = 0.052
    columns: int = 5
    rows: int = 3
    thickness_m: float = 0.0003
    family: str = "tag36h11"
    texels_per_m: float = 8000.0
    seed: int = 0

    def tag_centers_m(self) -> np.ndarray:
        """(rows * columns, 2) tag centres (x, y), row-major from the top-left of the print."""
        cx = (np.arange(self.columns) - 0.5 * (self.columns - 1)) * self.pitch_m
        cy = -(np.arange(self.rows) - 0.5 * (self.rows - 1)) * self.pitch_m
        grid = np.array([(x, y) for y in cy for x in cx])
        return grid + np.asarray(self.center_m)

    def tags(self) -> list[Tag]:
        half = 0.5 * self.tag_size_m
        # detection order on the upright print: top-left, top-right, bottom-right, bottom-left
        offsets = np.array([[-half, half], [half, half], [half, -half], [-half, -half]])
        out = []
        for i, (x, y) in enumerate(self.tag_centers_m()):
            corners = np.column_stack([offsets + (x, y), np.full(4, self.thickness_m)])
            out.append(Tag(id=self.first_id + i, size_m=self.tag_size_m, corners_m=corners, sheet=self.name))
        return out

    def image(self) -> np.ndarray:
        """The printed sheet, uint8 (H, W, 3): slightly uneven paper, tags in matte black."""
        w = int(round(self.size_m[0] * self.texels_per_m))
        h = int(round(self.size_m[1] * self.texels_per_m))
        rng = np.random.default_rng(self.seed)
        paper = 0.86 + 0.06 * textures.fractal_noise((h, w), rng, octaves=4, base_period_px=400)
        sheet = np.repeat(paper[..., None], 3, axis=2) * np.array([1.0, 0.99, 0.96])
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, ARUCO_DICTIONARIES[self.family]))
        side_px = int(round(self.tag_size_m * self.texels_per_m))
        origin = np.array([self.size_m[0] / 2 - self.center_m[0], self.size_m[1] / 2 + self.center_m[1]])
        for tag in self.tags():
            tag_img = cv2.aruco.generateImageMarker(dictionary, tag.id, side_px, borderBits=1)
            x_left, y_top = tag.corners_m[0, 0], tag.corners_m[0, 1]
            col = int(round((x_left + origin[0]) * self.texels_per_m))
            row = int(round((origin[1] - y_top) * self.texels_per_m))
            ink = np.where(tag_img[..., None] > 127, sheet[row:row + side_px, col:col + side_px], 0.07)
            sheet[row:row + side_px, col:col + side_px] = ink
        return (np.clip(sheet, 0, 1) * 255 + 0.5).astype(np.uint8)


def sheet_mesh(sheet: MarkerSheet) -> TexturedMesh:
    """The sheet as a thin closed slab, printed on top, blank paper on its edges."""
    (cx, cy), (w, h) = sheet.center_m, sheet.size_m
    return slab_mesh((cx - w / 2, cx + w / 2), (cy - h / 2, cy + h / 2), (0.0, sheet.thickness_m))
