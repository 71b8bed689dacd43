"""A scanner pose sees the seam it is aimed at unless the part, the table or the arm hide it."""

from __future__ import annotations

import numpy as np
import pytest

from cell.sensors.line_sight import LineSight
from cell.sensors.scanner import ScannerSpec
from cell.sim.scene import load_cell

from ...conftest import DEFAULT_SCENE


@pytest.fixture(scope="module")
def cell():
    return load_cell(DEFAULT_SCENE, scanner=ScannerSpec())


def _aimed_at(cell, point_wp: np.ndarray, towards_scanner_wp: np.ndarray) -> np.ndarray:
    """World pose of the scanner at its standoff from a workpiece point, its line along the
    tube (across the butt weld), its laser arriving against towards_scanner_wp, its camera on
    the upper side of the laser."""
    back = towards_scanner_wp / np.linalg.norm(towards_scanner_wp)
    z = -back
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    x /= np.linalg.norm(x)
    if np.cross(z, x)[2] < 0:
        x = -x
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = point_wp + cell.scanner.standoff_m * back
    return cell.T_world_workpiece(cell.make_data()) @ T


def test_the_seam_is_seen_from_its_side_but_not_through_the_table_nor_grazing(cell):
    sight = LineSight(cell)
    q_home = cell.make_data().qpos[cell.qpos_indices].copy()
    top = np.array([0.0, 0.0, 0.054])  # the bead's crown on the top face
    assert sight.sees(q_home, _aimed_at(cell, top, np.array([0.0, 0.0, 1.0])))
    low_side = np.array([0.0, -0.052, 0.008])  # the bead on the -y side, 6 mm above the tube's bottom
    assert sight.sees(q_home, _aimed_at(cell, low_side, np.array([0.0, -1.0, 0.3])))
    # tilted 60 deg down towards the table, the laser arrives from below the table top
    assert not sight.sees(q_home, _aimed_at(cell, low_side, np.array([0.0, -1.0, -1.7])))
    # and steeply from above it grazes the side: no light returns
    assert not sight.sees(q_home, _aimed_at(cell, low_side, np.array([0.0, -0.1, 1.0])))
