"""Marker sheets for a real cell: printable A4 PDFs at exact scale and the markers.json that
describes them, the same sheets the twin lays beside its parts.

Every black cell of every tag is a vector rectangle, so the print is exact at any printer
resolution; a 100 mm scale bar says whether the printer scaled the page. The layout frame is
the twin's: sheets in a row along y, each centred at x = 0, printed side up.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from matplotlib.backends.backend_pdf import FigureCanvasPdf
from matplotlib.collections import PatchCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from cell.errors import CellError
from cell.sim.markers import MarkerSheet
from weldmap.io.markers import ARUCO_DICTIONARIES, MarkerLayout

MM_PER_INCH = 25.4
SCALE_BAR_MM = 100.0
MAX_SHEETS = 8  # ids 0-119: tag36h11 has 587, but a cell rarely needs more than two sheets


def sheet_centres_m(n_sheets: int, spacing_m: float) -> list[tuple[float, float]]:
    """Sheet centres (x, y) in the layout frame: a row along y, centred on the origin."""
    if not 1 <= n_sheets <= MAX_SHEETS:
        raise CellError(f"--sheets must lie in 1..{MAX_SHEETS}, got {n_sheets}")
    sheet = MarkerSheet("probe", 0)
    if n_sheets > 1 and spacing_m < sheet.size_m[1]:
        raise CellError(f"--spacing-mm {spacing_m * 1000:.0f} is less than a sheet's height "
                        f"({sheet.size_m[1] * 1000:.0f} mm): the sheets would overlap")
    offsets = (np.arange(n_sheets) - (n_sheets - 1) / 2) * spacing_m
    return [(0.0, float(y)) for y in offsets]


def _tag_cells(family: str, tag_id: int) -> np.ndarray:
    """The tag's cells as a (n, n) bool array, True where black, border included."""
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, ARUCO_DICTIONARIES[family]))
    n = dictionary.markerSize + 2  # data cells and the black border, one cell each side
    return cv2.aruco.generateImageMarker(dictionary, tag_id, n, borderBits=1) < 128


def _page(sheet: MarkerSheet, layout_centre_mm: tuple[float, float]) -> Figure:
    """One A4 page: the sheet's tags at exact size, ids, a scale bar and how to place the sheet."""
    w_mm, h_mm = sheet.size_m[0] * 1000, sheet.size_m[1] * 1000
    fig = Figure(figsize=(w_mm / MM_PER_INCH, h_mm / MM_PER_INCH))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, w_mm)
    ax.set_ylim(0, h_mm)
    ax.set_axis_off()
    # page coordinates in mm from the bottom-left; the sheet frame's +y points up the page
    origin = np.array([w_mm / 2, h_mm / 2]) - np.asarray(sheet.center_m) * 1000
    black = []
    for tag in sheet.tags():
        cells = _tag_cells(sheet.family, tag.id)
        n = cells.shape[0]
        cell_mm = tag.size_m * 1000 / n
        left, top = tag.corners_m[0, :2] * 1000 + origin
        for r, c in zip(*np.nonzero(cells)):
            black.append(Rectangle((left + c * cell_mm, top - (r + 1) * cell_mm), cell_mm, cell_mm))
        centre = tag.corners_m[:, :2].mean(axis=0) * 1000 + origin
        # in the middle of the gap below the tag, clear of the white quiet zone a detector needs
        gap_mm = (sheet.pitch_m - sheet.tag_size_m) * 1000
        ax.text(centre[0], centre[1] - tag.size_m * 500 - gap_mm / 2, str(tag.id), ha="center", va="center",
                fontsize=5, color="0.6")
    ax.add_collection(PatchCollection(black, facecolor="black", edgecolor="none", linewidth=0))
    # the scale bar in the bottom margin, ticks every 10 mm
    x0, y0 = (w_mm - SCALE_BAR_MM) / 2, 9.0
    ax.add_patch(Rectangle((x0, y0), SCALE_BAR_MM, 0.6, facecolor="black", edgecolor="none"))
    for k in range(11):
        ax.add_patch(Rectangle((x0 + 10 * k - 0.15, y0), 0.3, 3.0 if k % 5 == 0 else 1.8, facecolor="black",
                               edgecolor="none"))
    ax.text(w_mm / 2, y0 - 4.0, f"{SCALE_BAR_MM:.0f} mm. Print at 100 % (no 'fit to page') and measure this bar: "
            "a scaled print scales the seam the photos give", ha="center", va="center", fontsize=6)
    ids = [t.id for t in sheet.tags()]
    ax.text(w_mm / 2, h_mm - 10.0, f"{sheet.name}: {sheet.family} tags {ids[0]}-{ids[-1]}, "
            f"{sheet.tag_size_m * 1000:.0f} mm (black border), {sheet.pitch_m * 1000:.0f} mm pitch. Lay it flat, "
            f"printed side up, its centre at ({layout_centre_mm[0]:.0f}, {layout_centre_mm[1]:.0f}) mm of the "
            "layout (markers.json), this edge towards +y", ha="center", va="center", fontsize=6)
    # the centre lines marked at the page's edges, for placing the sheet (the centre itself is a tag's)
    for x, y, dx, dy in ((w_mm / 2 - 0.15, 0, 0.3, 5), (w_mm / 2 - 0.15, h_mm - 5, 0.3, 5),
                         (0, h_mm / 2 - 0.15, 5, 0.3), (w_mm - 5, h_mm / 2 - 0.15, 5, 0.3)):
        ax.add_patch(Rectangle((x, y), dx, dy, facecolor="0.5", edgecolor="none"))
    return fig


def write_marker_print(out_dir: Path, n_sheets: int = 2, spacing_m: float = 0.36) -> list[Path]:
    """``sheet_a.pdf``, ``sheet_b.pdf``, ... and ``markers.json`` in ``out_dir``; returns the files."""
    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()):
        raise CellError(f"{out_dir} is not empty: choose a new folder for the marker sheets")
    centres = sheet_centres_m(n_sheets, spacing_m)
    out_dir.mkdir(parents=True, exist_ok=True)
    written, tags = [], []
    for k, centre in enumerate(centres):
        sheet = MarkerSheet(name=f"marker_sheet_{chr(ord('a') + k)}", first_id=15 * k, center_m=centre)
        fig = _page(sheet, (centre[0] * 1000, centre[1] * 1000))
        path = out_dir / f"sheet_{chr(ord('a') + k)}.pdf"
        FigureCanvasPdf(fig).print_pdf(str(path), metadata={"Creator": "weld-twin cell markers",
                                                            "CreationDate": None})
        written.append(path)
        tags.extend(sheet.tags())
    layout_path = out_dir / "markers.json"
    MarkerLayout(family="tag36h11", frame="workpiece", tags=tuple(tags)).to_json(layout_path)
    return [*written, layout_path]
