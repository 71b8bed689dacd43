"""The tube butt joint's files agree with the part they describe."""

from __future__ import annotations

import numpy as np
import trimesh

from cell.authoring.rounded_rectangle import RoundedRectangle
from weldmap.io.ground_truth import read_seam_csv
from weldmap.io.markers import MarkerLayout

from ...conftest import DEFAULT_SCENE


def test_seam_is_a_closed_loop_spaced_at_most_1mm():
    truth = read_seam_csv(DEFAULT_SCENE / "seam.csv")
    loop = truth.seam(0)
    steps = np.linalg.norm(np.diff(np.vstack([loop, loop[:1]]), axis=0), axis=1)
    assert steps.max() <= 1e-3
    # the tube contour (100 x 50 mm, 6 mm corners) is 290 mm; the crown 2 mm outside it and its
    # ripple make the crown line a little longer
    assert 0.29 < steps.sum() < 0.32


def test_seam_crown_stands_about_2mm_proud_of_the_tube():
    truth = read_seam_csv(DEFAULT_SCENE / "seam.csv")
    outer = trimesh.load(DEFAULT_SCENE / "assets" / "tube_a_outer.obj", process=False)
    z_min, z_max = outer.vertices[:, 2].min(), outer.vertices[:, 2].max()
    y_max = outer.vertices[:, 1].max()
    contour = RoundedRectangle(y_max, 0.5 * (z_max - z_min), 0.006)
    yz = truth.points_m[:, 1:] - [0.0, 0.5 * (z_min + z_max)]
    # distance outside the contour, on the straight faces (away from the corners)
    on_top = np.abs(yz[:, 0]) < y_max - 0.01
    crown = yz[on_top & (yz[:, 1] > 0), 1] - contour.half_height_m
    assert 0.0015 < crown.mean() < 0.0025 and crown.min() > 0.001 and crown.max() < 0.003
    assert np.abs(truth.points_m[:, 0]).max() < 0.001  # the joint lies at x = 0


def test_hidden_stretch_is_the_bottom_against_the_table():
    truth = read_seam_csv(DEFAULT_SCENE / "seam.csv")
    hidden = truth.points_m[truth.hidden]
    assert 0.2 < truth.hidden.mean() < 0.45
    assert hidden[:, 2].max() < 0.01 and truth.points_m[~truth.hidden, 2].min() > -1e-9


def test_markers_lie_on_a_52mm_grid_of_40mm_tags():
    layout = MarkerLayout.from_json(DEFAULT_SCENE / "markers.json")
    assert layout.family == "tag36h11" and len(layout.tags) == 30
    for sheet in {t.sheet for t in layout.tags}:
        tags = [t for t in layout.tags if t.sheet == sheet]
        centers = np.array([t.center_m for t in tags])
        d = np.linalg.norm(centers[:, None] - centers[None], axis=2)
        np.fill_diagonal(d, np.inf)
        assert np.allclose(d.min(axis=1), 0.052, atol=1e-9)
        for t in tags:
            edges = np.linalg.norm(np.diff(np.vstack([t.corners_m, t.corners_m[:1]]), axis=0), axis=1)
            assert np.allclose(edges, 0.040, atol=1e-9) and np.allclose(edges, t.size_m)


def test_bead_mesh_is_closed():
    bead = trimesh.load(DEFAULT_SCENE / "assets" / "weld_bead.obj", process=False)
    bead.merge_vertices(merge_tex=True, merge_norm=True)  # the texture seam duplicates one row
    assert bead.is_watertight and bead.volume > 0
    # about 8 mm x 2 mm x 290 mm with a lens-shaped section, plus the sunk toes
    assert 2e-6 < bead.volume < 8e-6
