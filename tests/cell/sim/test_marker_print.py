"""`cell markers`: printable marker sheets at exact scale, described by the markers.json written with them."""

from __future__ import annotations

import re

import cv2
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg

from cell.authoring.marker_print import _page
from cell.cli import main
from cell.sim.markers import MarkerSheet
from weldmap.io.markers import MarkerLayout
from weldmap.sfm.tags import detector_for

PX_PER_MM = 10.0


def test_sheets_are_a4_pdfs_and_markers_json_lists_their_tags(tmp_path):
    out = tmp_path / "print"
    assert main(["markers", "--out", str(out), "--sheets", "2", "--spacing-mm", "400"]) == 0
    for name in ("sheet_a.pdf", "sheet_b.pdf"):
        box = re.search(rb"/MediaBox \[ 0 0 ([0-9.]+) ([0-9.]+) \]", (out / name).read_bytes())
        width_mm, height_mm = (float(v) / 72 * 25.4 for v in box.groups())  # PDF points are 1/72 inch
        assert abs(width_mm - 297.0) < 0.01 and abs(height_mm - 210.0) < 0.01
    layout = MarkerLayout.from_json(out / "markers.json")
    assert sorted(t.id for t in layout.tags) == list(range(30))
    centres = {sheet: np.mean([t.corners_m.mean(axis=0) for t in layout.tags if t.sheet == sheet], axis=0)
               for sheet in ("marker_sheet_a", "marker_sheet_b")}
    assert np.allclose(centres["marker_sheet_b"] - centres["marker_sheet_a"], [0.0, 0.4, 0.0], atol=1e-9)


def test_printed_tags_sit_where_markers_json_says_at_exact_scale():
    sheet = MarkerSheet("marker_sheet_b", 15, center_m=(0.0, 0.18))
    fig = _page(sheet, (0.0, 180.0))
    fig.set_dpi(PX_PER_MM * 25.4)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    gray = cv2.cvtColor(np.asarray(canvas.buffer_rgba())[..., :3], cv2.COLOR_RGB2GRAY)
    corners, ids, _ = detector_for(sheet.family).detectMarkers(gray)
    found = {int(i): c.reshape(4, 2) for c, i in zip(corners, ids.ravel())}
    assert sorted(found) == list(range(15, 30))
    h_px = gray.shape[0]
    for tag in sheet.tags():
        # page mm from the bottom-left: the sheet's centre is the page's
        page_mm = (tag.corners_m[:, :2] - np.asarray(sheet.center_m)) * 1000 + np.array([148.5, 105.0])
        # pixel centres at integers, rows downwards; the corner lies between pixels
        expected_px = np.column_stack([page_mm[:, 0] * PX_PER_MM - 0.5, h_px - page_mm[:, 1] * PX_PER_MM - 0.5])
        assert np.abs(found[tag.id] - expected_px).max() < 0.2 * PX_PER_MM  # 0.2 mm on the paper


def test_overlapping_sheets_and_a_full_folder_are_refused(tmp_path, capsys):
    assert main(["markers", "--out", str(tmp_path / "a"), "--spacing-mm", "150"]) == 2
    assert "overlap" in capsys.readouterr().err
    full = tmp_path / "full"
    full.mkdir()
    (full / "notes.txt").write_text("mine")
    assert main(["markers", "--out", str(full)]) == 2
    assert "not empty" in capsys.readouterr().err and (full / "notes.txt").read_text() == "mine"
