"""`cell render` writes the four pictures of every view it reaches."""

from __future__ import annotations

import numpy as np
from PIL import Image

from cell.cli import main

from ..conftest import DEFAULT_SCENE


def test_render_command_writes_pictures(tmp_path, capsys):
    out = tmp_path / "render"
    code = main(["render", "--scene", str(DEFAULT_SCENE), "--out", str(out), "--width", "480", "--height", "270"])
    printed = capsys.readouterr().out
    assert code == 0
    assert "intrinsics" in printed
    rgb_files = sorted(out.glob("*_rgb.png"))
    assert len(rgb_files) >= 3
    for rgb_path in rgb_files:
        stem = rgb_path.name[: -len("_rgb.png")]
        mask = np.asarray(Image.open(out / f"{stem}_mask.png"))
        rgb = np.asarray(Image.open(rgb_path))
        overlay = np.asarray(Image.open(out / f"{stem}_overlay.png"))
        assert rgb.shape == (270, 480, 3) and mask.shape == (270, 480)
        assert (out / f"{stem}_depth.png").is_file()
        assert 0 < (mask > 0).mean() < 0.1  # the bead is in view and small
        assert np.any(overlay[mask > 0] != rgb[mask > 0]) and np.array_equal(overlay[mask == 0], rgb[mask == 0])
    assert (out / "cameras.json").is_file()


def test_render_into_a_capture_folder_is_refused(tmp_path, capsys):
    capture = tmp_path / "capture"
    capture.mkdir()
    (capture / "capture.json").write_text("{}\n")
    (capture / "cameras.json").write_text('{"mine": 1}\n')
    assert main(["render", "--scene", str(DEFAULT_SCENE), "--out", str(capture)]) == 2
    assert "is a capture folder" in capsys.readouterr().err
    assert (capture / "cameras.json").read_text() == '{"mine": 1}\n'
