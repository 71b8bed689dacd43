"""The ``cell`` command line: one subcommand per job, arguments generated from typed signatures."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import tyro

from cell.errors import CellError
from weldmap.errors import WeldmapError


def render(scene: Path = Path("scenes/tube_butt_joint"), out: Path = Path("recordings/render"),
           width: int = 1920, height: int = 1080, hfov_deg: float = 66.0) -> None:
    """Move the arm to a few views of the part and write RGB, depth, weld mask and overlay PNGs.

    Args:
        scene: scene folder (scene.xml, workpiece.xml, seam.csv, markers.json).
        out: folder for the PNGs and cameras.json.
        width: image width in pixels.
        height: image height in pixels.
        hfov_deg: horizontal field of view in degrees.
    """
    from cell.camera_tool import CameraSpec
    from cell.preview import render_preview
    from cell.scene import load_cell

    cell = load_cell(scene, CameraSpec(width_px=width, height_px=height, horizontal_fov_deg=hfov_deg))
    views, written = render_preview(cell, out)
    K = cell.camera.intrinsics().K
    print(f"camera intrinsics (OpenCV, {width}x{height} px, pixel centres at integers):")
    print(np.array2string(K, precision=3, suppress_small=True))
    for view in views:
        state = "rendered" if view.q is not None else "not reachable, skipped"
        print(f"  view {view.name:6s} {state}")
    print(f"wrote {len(written)} images and cameras.json to {out}")


def main(argv: list[str] | None = None) -> int:
    try:
        tyro.extras.subcommand_cli_from_dict({"render": render}, args=argv, prog="cell")
    except (CellError, WeldmapError, ValueError) as err:
        print(f"cell: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
