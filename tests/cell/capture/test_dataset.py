"""Synthetic segmentation data: masks match the rendered bead, splits are disjoint and reproducible."""

from __future__ import annotations

import hashlib

import cv2
import numpy as np
import pytest

from cell.capture.dataset import TRAIN, UNSEEN, DatasetConfig, SampleRenderer, generate_dataset
from cell.errors import CellError
from cell.sim.paths import KNOWN_SCENES as SCENES
from cell.sim.visibility import visible_points
from cell.transforms import apply
from weldmap.io.ground_truth import read_seam_csv
from weldmap.seg.data import list_split, read_image, read_mask
from weldmap.seg.model import resize_image, resize_mask

from ...conftest import REPO


@pytest.mark.slow
@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.name)
def test_masks_cover_the_visible_bead_of_randomized_views(scene):
    renderer = SampleRenderer(REPO / scene, 960, 540)
    truth = read_seam_csv(REPO / scene / "seam.csv")
    try:
        coverage = []
        for i in range(12):
            rng = np.random.default_rng([5, i])
            T_world_cam = renderer._randomize(TRAIN, rng)
            frame = renderer.renderer.render(renderer.data, T_world_cam=T_world_cam)
            points = apply(renderer.cell.T_world_workpiece(renderer.data), truth.points_m[~truth.hidden])
            seen, px = visible_points(frame, points)
            if seen.sum() < 50:
                continue
            px = px[seen]
            coverage.append(frame.weld_mask[px[:, 1], px[:, 0]].mean())
        # far, grazing views see the bead a couple of pixels wide, where rounding loses points
        assert len(coverage) >= 8 and np.median(coverage) >= 0.95 and min(coverage) > 0.5, coverage
    finally:
        renderer.close()


def test_a_supersampled_sample_is_the_photo_at_twice_its_size_reduced():
    draw = [11, 3]
    small, large = (SampleRenderer(REPO / SCENES[1], 320, 180, supersample=2),
                    SampleRenderer(REPO / SCENES[1], 640, 360, supersample=1))
    try:
        png, mask = small.sample(TRAIN, np.random.default_rng(draw))
        jpeg, mask_large = large.sample(TRAIN, np.random.default_rng(draw))
    finally:
        small.close()
        large.close()
    image = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    photo = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert png[:4] == b"\x89PNG" and image.shape == (180, 320, 3) and mask.shape == (180, 320)
    assert mask_large.sum() > 400  # the draw sees the bead
    np.testing.assert_array_equal(image, resize_image(photo, 320, 180))
    np.testing.assert_array_equal(mask, resize_mask(mask_large, 320, 180))


def test_a_sample_below_the_stored_size_is_refused():
    with pytest.raises(CellError, match="supersample is 0"):
        SampleRenderer(REPO / SCENES[0], 320, 180, supersample=0)


def test_unseen_ranges_lie_outside_the_training_ones():
    assert UNSEEN.distance_m[0] > TRAIN.distance_m[1]
    assert UNSEEN.light_colour_spread > TRAIN.light_colour_spread


@pytest.mark.slow
def test_dataset_is_in_the_training_layout_and_reproducible(tmp_path):
    config = DatasetConfig(scenes=tuple(REPO / p for p in SCENES), width_px=320, height_px=180, n_train=3,
                           n_val=1, n_test=1, n_test_unseen=1, seed=4)
    generate_dataset(config, tmp_path / "a")
    generate_dataset(config, tmp_path / "b", workers=2)  # the same samples, whichever process draws them
    digests = {}
    for root in ("a", "b"):
        for split in ("train", "val", "test", "test_unseen"):
            for sample in list_split(tmp_path / root / split):
                rgb = read_image(sample.image)
                mask = read_mask(sample.mask, rgb.shape[:2])
                assert rgb.shape == (180, 320, 3) and mask.dtype == bool
                digests.setdefault(root, []).append(hashlib.sha256(sample.image.read_bytes()).hexdigest())
    assert digests["a"] == digests["b"]
    assert len(set(digests["a"])) == len(digests["a"])  # no two samples alike: disjoint streams


def test_no_worker_is_refused_before_anything_is_written(tmp_path):
    with pytest.raises(CellError, match="workers is 0"):
        generate_dataset(DatasetConfig(n_train=1), tmp_path / "d", workers=0)
    assert not (tmp_path / "d").exists()


@pytest.mark.slow
def test_family_parts_are_made_into_scenes_and_rendered_with_their_welds(tmp_path):
    from cell.authoring.families import EVALUATION_SEEDS_FROM

    config = DatasetConfig(scenes=(), family_parts=2, families=("plate_butt", "pipe_on_plate"), width_px=320,
                           height_px=180, n_train=4, n_val=2, n_test=0, n_test_unseen=0, part_texels_per_mm=1.0)
    assert config.family_members() == [("plate_butt", 0), ("pipe_on_plate", 1)]
    card = generate_dataset(config, tmp_path / "d", workers=2)
    assert card["family_parts"] == ["plate_butt_0", "pipe_on_plate_1"]
    for name in card["family_parts"]:  # made for rendering only: no checks, the part's hull for collisions
        assert len(list((tmp_path / "d" / "parts" / name / "assets").glob("part_collision_*.obj"))) == 1
    samples = list_split(tmp_path / "d" / "train") + list_split(tmp_path / "d" / "val")
    assert len(samples) == 6
    for sample in samples:  # every sample shows some of its part's weld
        assert read_mask(sample.mask, (180, 320)).sum() > 20
    with pytest.raises(CellError, match="evaluation range"):
        DatasetConfig(family_parts=EVALUATION_SEEDS_FROM + 1)
    with pytest.raises(CellError, match="teapot"):
        DatasetConfig(family_parts=2, families=("teapot",))
