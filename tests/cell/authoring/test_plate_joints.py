"""The fillet-welded plate parts (T-joint, lap joint): seams on their beads, beads in their corners."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from cell.authoring.plate_joint import PlateJointSpec, layout
from weldmap.io.ground_truth import read_seam_csv
from weldmap.io.markers import MarkerLayout

from ...conftest import REPO

SCENES = {"t_joint": REPO / "scenes" / "t_joint_fillet", "lap_joint": REPO / "scenes" / "lap_joint"}


@pytest.mark.parametrize("kind", SCENES)
def test_every_fillet_has_a_straight_seam_on_its_bead_face(kind):
    scene = SCENES[kind]
    truth = read_seam_csv(scene / "seam.csv")
    plates, fillets = layout(PlateJointSpec(kind=kind))
    assert sorted(set(truth.seam_id)) == list(range(len(fillets)))
    spec = PlateJointSpec(kind=kind)
    for k, fillet in enumerate(fillets):
        seam = truth.seam(k)
        assert np.linalg.norm(np.diff(seam, axis=0), axis=1).max() <= 1e-3
        bead = trimesh.load(scene / "assets" / f"weld_bead_{k}.obj", process=False)
        # the seam is the middle of the bead face: on the mesh, and out of the corner by about
        # half a leg in y and z plus the convexity (away from the crater ends)
        middle = np.abs(seam[:, 0]) < 0.5 * spec.length_m - spec.end_margin_m - spec.taper_m
        distance, _ = cKDTree(bead.vertices).query(seam[middle])  # the face's middle row of vertices
        assert distance.max() < 1e-6
        dy = fillet.sign_y * (seam[middle, 1] - fillet.corner_y_m)
        dz = seam[middle, 2] - fillet.corner_z_m
        assert 0.0025 < np.median(dy) < 0.0045 and 0.0025 < np.median(dz) < 0.0045
        assert not truth.hidden.any()


@pytest.mark.parametrize("kind", SCENES)
def test_beads_are_closed_and_marker_sheets_lie_beside_the_part(kind):
    scene = SCENES[kind]
    plates, fillets = layout(PlateJointSpec(kind=kind))
    for k in range(len(fillets)):
        bead = trimesh.load(scene / "assets" / f"weld_bead_{k}.obj", process=False)
        bead.merge_vertices(merge_tex=True, merge_norm=True)
        assert bead.is_watertight and bead.volume > 0
    y_lo, y_hi = min(p.y_m[0] for p in plates), max(p.y_m[1] for p in plates)
    corners = np.concatenate([t.corners_m for t in MarkerLayout.from_json(scene / "markers.json").tags])
    assert np.all((corners[:, 1] < y_lo - 0.01) | (corners[:, 1] > y_hi + 0.01))


def test_the_lap_joints_bead_ends_below_the_upper_plates_top():
    # a 6 mm leg on the 6 mm edge: beyond the top the bead would stand in the air over the corner
    spec = PlateJointSpec(kind="lap_joint")
    bead = trimesh.load(SCENES["lap_joint"] / "assets" / "weld_bead_0.obj", process=False)
    assert bead.vertices[:, 2].max() < spec.base_thickness_m + spec.upper_thickness_m
