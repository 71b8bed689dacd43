"""The evaluation for parts of any shape: the reconstruction's distance to the part's true surface,
and dimensions measured only between sides where the part has faces."""

from __future__ import annotations

import numpy as np
import trimesh

from weldmap.evaluate import _surface_errors, faces_to_measure


def _mesh(part: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return np.asarray(part.vertices), np.asarray(part.faces), part.bounds[0], part.bounds[1]


def test_a_box_has_six_faces_to_measure_and_a_lying_pipe_only_its_ends():
    box = trimesh.creation.box((0.3, 0.1, 0.05))
    box.apply_translation((0, 0, 0.025))
    assert faces_to_measure(*_mesh(box)) == {"xmin", "xmax", "ymin", "ymax", "zmin", "zmax", "top spans x",
                                             "top spans y"}
    pipe = trimesh.creation.annulus(r_min=0.045, r_max=0.05, height=0.3, sections=96)
    pipe.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))
    pipe.apply_translation((0, 0, 0.05))
    # the round sides touch the box along lines only: no width or height to measure between faces
    assert faces_to_measure(*_mesh(pipe)) == {"xmin", "xmax"}


def test_the_surface_error_is_the_points_distance_to_the_true_surface():
    box = trimesh.creation.box((0.3, 0.1, 0.05))
    box.apply_translation((0, 0, 0.025))
    vertices, faces, lo, hi = _mesh(box)
    rng = np.random.default_rng(0)
    on_surface, face_index = trimesh.sample.sample_surface(box, 20000, seed=1)
    normals = box.face_normals[face_index]
    offset = np.abs(rng.normal(0, 0.0005, len(on_surface)))  # half-normal, 0.5 mm scale
    cloud = on_surface + normals * offset[:, None]
    table = np.column_stack([rng.uniform(-0.3, 0.3, 5000), rng.uniform(-0.3, 0.3, 5000), np.zeros(5000)])
    errors = _surface_errors((vertices, faces), {"dense": np.vstack([cloud, table])}, lo, hi)
    assert abs(errors["surface_error_median_mm"] - np.median(offset) * 1000) < 0.02
    # the table around the part (z = 0) is no part of it; the part's own bottom (also z = 0) neither
    assert errors["surface_points"] < len(cloud)
    assert _surface_errors(None, {"dense": cloud}, lo, hi) == {}


def test_the_top_of_a_t_joint_is_its_webs_and_does_not_measure_the_flanges_width():
    flange = trimesh.creation.box((0.3, 0.16, 0.008))
    flange.apply_translation((0, 0, 0.004))
    web = trimesh.creation.box((0.3, 0.012, 0.04))
    web.apply_translation((0, 0, 0.028))
    tee = trimesh.util.concatenate([flange, web])
    measurable = faces_to_measure(*_mesh(tee))
    assert "top spans x" in measurable and "top spans y" not in measurable
    assert {"ymin", "ymax", "zmax"} <= measurable
