"""The on-disk formats the pipeline reads round-trip and reject malformed files with named errors."""

from __future__ import annotations

import numpy as np
import pytest

from weldmap.errors import InputFileError
from weldmap.io.camera import PinholeCamera, read_cameras_json, write_cameras_json
from weldmap.io.ground_truth import read_seam_csv
from weldmap.io.markers import MarkerLayout, Tag


def test_cameras_json_round_trip(tmp_path):
    cam = PinholeCamera(1920, 1080, 1478.3, 1478.3, 959.5, 539.5, (0.01, -0.02, 0.0, 0.0, 0.0))
    write_cameras_json({"phone": cam}, tmp_path / "cameras.json")
    assert read_cameras_json(tmp_path / "cameras.json") == {"phone": cam}


def test_projection_of_the_optical_axis_is_the_principal_point():
    cam = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5)
    assert np.allclose(cam.project(np.array([[0.0, 0.0, 2.0], [0.1, 0.0, 1.0]])), [[319.5, 239.5], [369.5, 239.5]])


def test_camera_entry_missing_a_field_is_named(tmp_path):
    (tmp_path / "cameras.json").write_text('{"phone": {"width": 10, "height": 10, "fx": 1}}')
    with pytest.raises(InputFileError, match="camera 'phone'.*fy"):
        read_cameras_json(tmp_path / "cameras.json")


def test_marker_layout_round_trip(tmp_path):
    corners = np.array([[0, 1, 0], [1, 1, 0], [1, 0, 0], [0, 0, 0]], float) * 0.04
    layout = MarkerLayout("tag36h11", "workpiece", (Tag(3, 0.04, corners, "a"),))
    layout.to_json(tmp_path / "markers.json")
    back = MarkerLayout.from_json(tmp_path / "markers.json")
    assert back.family == "tag36h11" and np.allclose(back.tags[0].corners_m, corners)


def test_marker_layout_rejects_unknown_family_and_repeated_ids():
    corners = np.zeros((4, 3))
    with pytest.raises(InputFileError, match="tag family 'tag25h9'"):
        MarkerLayout("tag25h9", "m", ())
    with pytest.raises(InputFileError, match=r"repeats tag ids: \[1, 1\]"):
        MarkerLayout("tag36h11", "m", (Tag(1, 0.04, corners), Tag(1, 0.04, corners)))


def test_marker_file_missing_corners_is_reported(tmp_path):
    (tmp_path / "m.json").write_text('{"family": "tag36h11", "tags": [{"id": 0, "size_m": 0.04}]}')
    with pytest.raises(InputFileError, match="corners_m"):
        MarkerLayout.from_json(tmp_path / "m.json")


def test_seam_csv_needs_its_columns(tmp_path):
    (tmp_path / "seam.csv").write_text("id,x,y\n0,1,2\n")
    with pytest.raises(InputFileError, match="seam_id,x,y,z"):
        read_seam_csv(tmp_path / "seam.csv")
    (tmp_path / "seam.csv").write_text("seam_id,x,y,z\n0,0,0,0\n0,0.001,0,0\n")
    truth = read_seam_csv(tmp_path / "seam.csv")
    assert truth.points_m.shape == (2, 3) and not truth.hidden.any()
