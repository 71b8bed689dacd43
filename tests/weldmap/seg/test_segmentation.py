"""The weld segmenter: dataset checks, a training run that learns, exact checkpoints, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from weldmap.errors import InputFileError
from weldmap.eval.mask_scores import MaskScores
from weldmap.seg.data import list_split, read_image, read_mask
from weldmap.seg.model import (GRID_PX, Inference, build_model, edge_refined, focus_box, load_checkpoint,
                               padded_to_grid, pass_input, predict_mean_probability, predict_probability, resize_image,
                               resize_mask, save_checkpoint, to_tensor)
from weldmap.seg.train import TrainConfig, train, weighted_loss


def _sample(rng: np.random.Generator, h: int = 96, w: int = 160, weld: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Mottled grey steel with, when weld, a bright rippled band across it: a bead seen from above."""
    base = cv2.GaussianBlur(rng.uniform(60, 140, (h, w)).astype(np.float32), (0, 0), 3)
    img = np.repeat(base[..., None], 3, axis=2)
    mask = np.zeros((h, w), np.uint8)
    if weld:
        x0 = rng.uniform(0.3, 0.7) * w
        slope = rng.uniform(-0.4, 0.4)
        width = rng.uniform(6, 10)
        yy, xx = np.mgrid[0:h, 0:w]
        centre = x0 + slope * (yy - h / 2)
        inside = np.abs(xx - centre) < width / 2
        mask[inside] = 255
        ripple = 30 * np.cos(yy * 1.3)
        img[inside] = np.stack([200 + ripple, 190 + ripple, 160 + ripple], axis=-1)[inside]
    return np.clip(img, 0, 255).astype(np.uint8), mask


# validation at the samples' own size in one pass: the stage's plan would score 96x160 px samples at 960 px
NATIVE = Inference(long_sides_px=(None,), hflip=False, vflip=False)


def _dataset(root: Path, n_train: int = 8, n_val: int = 2, seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    for split, n in (("train", n_train), ("val", n_val)):
        (root / split / "images").mkdir(parents=True)
        (root / split / "masks").mkdir(parents=True)
        for i in range(n):
            img, mask = _sample(rng)
            cv2.imwrite(str(root / split / "images" / f"s{i:03d}.png"), img[..., ::-1])
            cv2.imwrite(str(root / split / "masks" / f"s{i:03d}.png"), mask)
    return root


def test_short_training_lowers_the_loss_and_leaves_plain_steel_empty(tmp_path):
    data = _dataset(tmp_path / "data")
    samples = [(read_image(s.image), None) for s in list_split(data / "train")]
    samples = [(rgb, read_mask(s.mask, rgb.shape[:2])) for (rgb, _), s in zip(samples, list_split(data / "train"))]
    x = torch.cat([to_tensor(rgb) for rgb, _ in samples])
    y = torch.from_numpy(np.stack([m for _, m in samples]).astype(np.int64))
    torch.manual_seed(0)
    config = TrainConfig(data=data, out=tmp_path / "run", epochs=6, batch_size=4, crop_hw=(64, 96),
                         scale_range=(0.8, 1.0), learning_rate=2e-3, warmup_steps=0, seed=0, inference=NATIVE)
    torch.manual_seed(config.seed)  # train() builds its model after the same seeding
    with torch.no_grad():
        before = float(weighted_loss(build_model().eval()(pixel_values=x).logits, y, config.weld_weight))
    log = train(config)
    model = load_checkpoint(tmp_path / "run" / "last.safetensors")
    with torch.no_grad():
        after = float(weighted_loss(model(pixel_values=x).logits, y, config.weld_weight))
    assert after < 0.6 * before, (before, after, log)
    assert log["epochs"][-1]["val_iou"] is not None and (tmp_path / "run" / "best.safetensors").is_file()
    assert "test_iou" not in log  # the tiny dataset has no test split
    plain, _ = _sample(np.random.default_rng(99), weld=False)
    assert (predict_probability(model, plain, torch.device("cpu"), long_side_px=None) > 0.5).mean() < 0.02
    # bfloat16 autocast (the default where the CPU runs it fast) gives the float32 masks
    welded, _ = _sample(np.random.default_rng(98))
    full, half = (predict_probability(model, welded, torch.device("cpu"), None, bf16) > 0.5 for bf16 in (False, True))
    assert full.any() and (full == half).mean() > 0.995


def test_dice_term_scores_overlap_as_iou_does():
    labels = torch.zeros(1, 8, 8, dtype=torch.int64)
    labels[0, :, 3:5] = 1
    sure = 20.0 * torch.stack([1 - 2 * labels, 2 * labels - 1], dim=1).float()  # right everywhere
    blind = 20.0 * torch.stack([torch.ones_like(labels), -torch.ones_like(labels)], dim=1).float()  # no weld
    ce_only = weighted_loss(blind, labels, 2.0)
    assert weighted_loss(blind, labels, 2.0, dice_weight=0.0) == ce_only
    # 16 weld pixels, none found: Dice (0 + 1) / (16 + 1) with its smoothing term of 1
    assert float(weighted_loss(blind, labels, 2.0, dice_weight=1.0) - ce_only) == pytest.approx(16 / 17, abs=1e-4)
    assert float(weighted_loss(sure, labels, 2.0, dice_weight=1.0)) == pytest.approx(0.0, abs=1e-3)


def test_probabilities_come_back_at_the_image_size_whatever_the_inference_size():
    torch.manual_seed(0)
    model = build_model().eval()
    rgb = np.random.default_rng(0).integers(0, 255, (200, 400, 3), dtype=np.uint8)
    for long_side in (128, 400, 640, None):
        assert predict_probability(model, rgb, torch.device("cpu"), long_side).shape == (200, 400)


def test_the_stage_probability_is_the_mean_of_its_passes():
    torch.manual_seed(0)
    model = build_model().eval()
    cpu = torch.device("cpu")
    rgb = np.random.default_rng(1).integers(0, 255, (120, 200, 3), dtype=np.uint8)
    one = Inference(long_sides_px=(128,), hflip=False, vflip=False, guided_radius_px=None)
    assert np.array_equal(predict_mean_probability(model, rgb, cpu, one), predict_probability(model, rgb, cpu, 128))
    two = predict_mean_probability(model, rgb, cpu, Inference(long_sides_px=(128, None), hflip=False,
                                                                    vflip=False, guided_radius_px=None))
    expected = (predict_probability(model, rgb, cpu, 128) + predict_probability(model, rgb, cpu, None)) / 2
    np.testing.assert_allclose(two, expected, atol=1e-6)
    assert two.shape == (120, 200) and not np.allclose(two, predict_probability(model, rgb, cpu, 128), atol=1e-3)


def test_flipped_passes_make_the_probability_map_flip_with_the_image():
    torch.manual_seed(0)
    model = build_model().eval()
    cpu = torch.device("cpu")
    rgb = np.random.default_rng(2).integers(0, 255, (96, 160, 3), dtype=np.uint8)
    mirrored, upside_down = np.ascontiguousarray(rgb[:, ::-1]), np.ascontiguousarray(rgb[::-1])
    for sides in ((128, 256), (None,)):
        for hflip, vflip in ((True, False), (False, True), (True, True)):
            inference = Inference(long_sides_px=sides, hflip=hflip, vflip=vflip)
            assert inference.n_passes == len(sides) * (1 + hflip) * (1 + vflip)
            probability = predict_mean_probability(model, rgb, cpu, inference)
            # equal but for rounding: the flips sum in another order, the filter's box sums run one way
            if hflip:
                np.testing.assert_allclose(predict_mean_probability(model, mirrored, cpu, inference),
                                           probability[:, ::-1], atol=1e-5)
            if vflip:
                np.testing.assert_allclose(predict_mean_probability(model, upside_down, cpu, inference),
                                           probability[::-1], atol=1e-5)
    # a single pass of a random model is not symmetric, so the properties above are the flipped passes' doing
    plain = Inference(long_sides_px=(None,), hflip=False, vflip=False)
    for flip, image in ((np.fliplr, mirrored), (np.flipud, upside_down)):
        assert not np.allclose(predict_mean_probability(model, image, cpu, plain),
                               flip(predict_mean_probability(model, rgb, cpu, plain)), atol=1e-3)


class _BlockModel:
    """Stands in for the ONNX twin: each 4x4 block's weld logit from its own brightness, nothing
    from around it, so a pass over part of an image gives what the whole image's pass gives there."""

    def __init__(self):
        self.inputs_hw: list[tuple[int, int]] = []

    def logits(self, pixel_values: np.ndarray) -> np.ndarray:
        self.inputs_hw.append(pixel_values.shape[2:])
        grey = pixel_values[0].mean(axis=0)
        h, w = grey.shape
        blocks = grey.reshape(h // 4, 4, w // 4, 4).mean(axis=(1, 3))
        return np.stack([np.zeros_like(blocks), 4.0 * (blocks - 0.5)])[None].astype(np.float32)


def test_later_passes_see_only_the_box_round_what_the_first_found():
    rng = np.random.default_rng(8)
    rgb = rng.integers(20, 60, (256, 384, 3)).astype(np.uint8)
    rgb[100:140, 160:200] = 250  # the "bead": the only pixels the stand-in calls weld
    cpu = torch.device("cpu")
    # a box on the stand-in's 4 px grid (48 px margin), so that its blocks are the whole image's
    whole = Inference(long_sides_px=(None,), guided_radius_px=None, focus_probability=None)
    focused = Inference(long_sides_px=(None,), guided_radius_px=None, focus_probability=0.2, focus_margin=0.125)
    model = _BlockModel()
    expected = predict_mean_probability(model, rgb, cpu, whole)
    assert model.inputs_hw == [(256, 384)] * 2
    model.inputs_hw.clear()
    got = predict_mean_probability(model, rgb, cpu, focused)
    rows, cols = focus_box(predict_probability(_BlockModel(), rgb, cpu, None), 0.2, 0.125)
    assert (rows, cols) == (slice(52, 188), slice(112, 248))
    # the mirrored pass ran on the box alone (padded to the grid), and gave the whole pass's values
    # there, but for the bilinear upsampling's reach into the padding at the box's edges
    assert model.inputs_hw == [(256, 384), (160, 160)]
    np.testing.assert_allclose(got[60:180, 120:240], expected[60:180, 120:240], atol=1e-6)
    assert got[:52].max() < 0.2 and got[:, 248:].max() < 0.2
    # nothing above the focus probability: the first pass is the result, no other pass runs
    dark = np.full_like(rgb, 30)
    model.inputs_hw.clear()
    np.testing.assert_array_equal(predict_mean_probability(model, dark, cpu, focused),
                                  predict_probability(_BlockModel(), dark, cpu, None))
    assert model.inputs_hw == [(256, 384)]


def test_a_focus_box_grows_by_its_margin_and_stays_on_the_image():
    p = np.zeros((100, 200), np.float32)
    p[10:20, 150:170] = 0.5
    assert focus_box(p, 0.1, 0.1) == (slice(0, 40), slice(130, 190))
    assert focus_box(p, 0.6, 0.1) is None
    assert focus_box(p, 0.1, 0.0) == (slice(10, 20), slice(150, 170))


def test_the_guided_filter_moves_a_spread_edge_onto_the_image_edge():
    # a 12 px bright bead on mottled steel, and a probability as the model's upsampled grid gives
    # it: spread over a cell either side and 2 px off, as the coarse stages' features can be
    rng = np.random.default_rng(4)
    h, w = 96, 160
    bead = np.zeros((h, w), bool)
    bead[40:52] = True
    grey = np.where(bead, 190.0, 90.0) + cv2.GaussianBlur(rng.normal(0, 12, (h, w)), (0, 0), 1.5)
    rgb = np.clip(grey, 0, 255).astype(np.uint8)[..., None].repeat(3, axis=2)
    spread = cv2.blur(np.roll(bead, 2, axis=0).astype(np.float32), (9, 9))
    refined = edge_refined(rgb, spread, None, radius_px=4, eps=1e-3)
    before, after = MaskScores().add(spread > 0.5, bead), MaskScores().add(refined > 0.5, bead)
    assert before.iou < 0.75 and after.iou > 0.95, (before, after)
    assert refined.min() >= 0.0 and refined.max() <= 1.0
    # where the image has no edge the filter smooths: nothing is drawn from a flat probability
    flat = edge_refined(rgb, np.full((h, w), 0.3, np.float32), None, radius_px=4, eps=1e-3)
    np.testing.assert_allclose(flat, 0.3, atol=1e-4)


def test_the_filter_runs_at_the_coarsest_pass_and_returns_the_image_size():
    torch.manual_seed(0)
    model = build_model().eval()
    rgb = np.random.default_rng(5).integers(0, 255, (120, 200, 3), dtype=np.uint8)
    cpu = torch.device("cpu")
    plan = Inference(long_sides_px=(100, None), hflip=False, vflip=False)
    raw = predict_mean_probability(model, rgb, cpu, Inference(long_sides_px=(100, None), hflip=False, vflip=False,
                                                              guided_radius_px=None))
    expected = edge_refined(rgb, raw, 100, plan.guided_radius_px, plan.guided_eps)
    np.testing.assert_allclose(predict_mean_probability(model, rgb, cpu, plan), expected, atol=1e-6)
    assert expected.shape == (120, 200) and not np.allclose(expected, raw, atol=1e-3)


def test_the_model_sees_every_image_padded_to_its_grid():
    rgb = np.random.default_rng(6).integers(0, 255, (540, 950, 3), dtype=np.uint8)
    padded = padded_to_grid(rgb)
    assert padded.shape == (544, 960, 3) and all(side % GRID_PX == 0 for side in padded.shape[:2])
    assert np.array_equal(padded[:540, :950], rgb)
    assert np.array_equal(padded[540:544, :950], rgb[538:534:-1])  # mirrored about the last row
    assert padded_to_grid(padded) is padded
    assert np.array_equal(pass_input(rgb, None, mirrored=True), padded_to_grid(np.ascontiguousarray(rgb[:, ::-1])))
    assert np.array_equal(pass_input(rgb, None, mirrored=True, upside_down=True),
                          padded_to_grid(np.ascontiguousarray(rgb[::-1, ::-1])))
    # the probabilities of the image are those of its padded input, cropped
    torch.manual_seed(0)
    model = build_model().eval()
    small = np.ascontiguousarray(rgb[:100, :150])
    cpu = torch.device("cpu")
    whole = predict_probability(model, padded_to_grid(small), cpu, None)
    np.testing.assert_allclose(predict_probability(model, small, cpu, None), whole[:100, :150], atol=1e-5)


@pytest.mark.parametrize("kwargs, message", [({"long_sides_px": ()}, "empty"), ({"long_sides_px": (960, 16)}, "16"),
                                             ({"threshold": 1.0}, "threshold"), ({"guided_radius_px": 0}, "radius"),
                                             ({"guided_eps": 0.0}, "eps"),
                                             ({"focus_probability": 0.5}, "focus_probability"),
                                             ({"focus_margin": -0.1}, "focus_margin")])
def test_an_impossible_inference_plan_is_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Inference(**kwargs)


@pytest.mark.parametrize("width_px", [507, 1330])  # reduced by area, enlarged bilinearly
def test_resized_masks_keep_the_bead_edge_where_the_resized_image_has_it(width_px):
    h, w, first, stop = 54, 960, 201, 211  # a vertical bead over columns 201-210
    mask = np.zeros((h, w), bool)
    mask[:, first:stop] = True
    scale = width_px / w
    resized = resize_mask(mask, width_px, h)
    # a new pixel is weld where its centre lies on the bead, i.e. the bead covers most of it
    centres_px = (np.arange(width_px) + 0.5) / scale
    expected = (centres_px >= first) & (centres_px < stop)
    assert np.array_equal(resized[h // 2], expected)
    # and the image, resized the same way, crosses half its contrast at the same columns
    image = resize_image(np.where(mask, 255, 0).astype(np.uint8)[..., None].repeat(3, axis=2), width_px, h)
    assert np.array_equal(image[h // 2, :, 0] >= 128, expected)


def test_training_resumes_where_it_stopped(tmp_path):
    data = _dataset(tmp_path / "data", n_train=4, n_val=1)
    common = dict(data=data, batch_size=4, crop_hw=(64, 96), scale_range=(0.8, 1.0), seed=3, inference=NATIVE)
    straight = train(TrainConfig(out=tmp_path / "a", epochs=2, **common))
    train(TrainConfig(out=tmp_path / "b", epochs=1, **common))
    resumed = train(TrainConfig(out=tmp_path / "b", epochs=2, **common))
    assert len(resumed["epochs"]) == 2
    assert resumed["epochs"][1]["loss"] == pytest.approx(straight["epochs"][1]["loss"], rel=1e-4)


def test_checkpoint_reload_gives_identical_logits(tmp_path):
    torch.manual_seed(1)
    model = build_model().eval()
    save_checkpoint(model, tmp_path / "m.safetensors", {"note": "test"})
    again = load_checkpoint(tmp_path / "m.safetensors")
    x = torch.randn(1, 3, 64, 96)
    with torch.no_grad():
        assert torch.equal(model(pixel_values=x).logits, again(pixel_values=x).logits)


def test_iou_and_f1_of_known_masks():
    a = np.zeros((10, 10), bool)
    b = np.zeros((10, 10), bool)
    a[:, :4], b[:, 2:6] = True, True
    scores = MaskScores().add(a, b)
    assert (scores.iou, scores.f1) == pytest.approx((20 / 60, 40 / 80))
    empty = MaskScores().add(np.zeros((3, 3), bool), np.zeros((3, 3), bool))
    assert (empty.iou, empty.f1) == (1.0, 1.0)


def test_unmatched_names_are_listed(tmp_path):
    data = _dataset(tmp_path / "data", n_train=2, n_val=0)
    (data / "train" / "masks" / "s001.png").rename(data / "train" / "masks" / "other.png")
    with pytest.raises(InputFileError, match=r"images without masks \['s001'\].*masks without images \['other'\]"):
        list_split(data / "train")


def test_mask_with_foreign_values_is_refused(tmp_path):
    cv2.imwrite(str(tmp_path / "m.png"), np.full((40, 40), 7, np.uint8))
    with pytest.raises(InputFileError, match=r"m\.png holds values \[7\]"):
        read_mask(tmp_path / "m.png", (40, 40))


def test_corrupt_and_foreign_checkpoints_are_named(tmp_path):
    (tmp_path / "bad.safetensors").write_bytes(b"not a checkpoint")
    with pytest.raises(InputFileError, match="bad.safetensors is not a readable"):
        load_checkpoint(tmp_path / "bad.safetensors")
    from safetensors.torch import save_file
    from transformers import SegformerConfig, SegformerForSemanticSegmentation

    three = SegformerForSemanticSegmentation(SegformerConfig(num_labels=3))
    save_file({k: v.contiguous() for k, v in three.state_dict().items()}, str(tmp_path / "three.safetensors"))
    with pytest.raises(InputFileError, match="for 3 classes"):
        load_checkpoint(tmp_path / "three.safetensors")


def test_a_16_bit_image_is_read_as_8_bits_and_a_cut_one_is_refused(tmp_path):
    rgb, _ = _sample(np.random.default_rng(5))
    cv2.imwrite(str(tmp_path / "deep.png"), rgb[..., ::-1].astype(np.uint16) * 257)
    assert np.array_equal(read_image(tmp_path / "deep.png"), rgb)
    cv2.imwrite(str(tmp_path / "photo.jpg"), rgb[..., ::-1])
    data = (tmp_path / "photo.jpg").read_bytes()
    (tmp_path / "photo.jpg").write_bytes(data[:len(data) * 2 // 3])
    with pytest.raises(InputFileError, match="photo.jpg.*truncated"):
        read_image(tmp_path / "photo.jpg")


def test_tiny_image_is_refused_before_torch(tmp_path):
    cv2.imwrite(str(tmp_path / "tiny.png"), np.zeros((8, 8, 3), np.uint8))
    with pytest.raises(InputFileError, match="tiny.png is 8x8 px"):
        read_image(tmp_path / "tiny.png")


def test_train_command_writes_checkpoints_and_reports_iou(tmp_path, capsys):
    from weldmap.cli import main

    data = _dataset(tmp_path / "data", n_train=4, n_val=1)
    # the command trains at its default crop; images must be at least that large
    for split in ("train", "val"):
        for path in (data / split / "images").iterdir():
            cv2.imwrite(str(path), resize_image(cv2.imread(str(path)), 640, 384))
        for path in (data / split / "masks").iterdir():
            mask = resize_mask(cv2.imread(str(path), cv2.IMREAD_UNCHANGED) > 0, 640, 384)
            cv2.imwrite(str(path), mask.astype(np.uint8) * 255)
    assert main(["train", "--data", str(data), "--out", str(tmp_path / "run"), "--epochs", "1"]) == 0
    assert "val IoU" in capsys.readouterr().out
    assert (tmp_path / "run" / "best.safetensors").is_file() and (tmp_path / "run" / "best.json").is_file()
    # the augmentation's crop and scale are options too, recorded with the run
    assert main(["train", "--data", str(data), "--out", str(tmp_path / "small"), "--epochs", "1",
                 "--crop-hw", "128", "224", "--scale-range", "0.3", "0.5"]) == 0
    recorded = json.loads((tmp_path / "small" / "train_config.json").read_text())
    assert recorded["crop_hw"] == [128, 224] and recorded["scale_range"] == [0.3, 0.5]
    assert json.loads((tmp_path / "run" / "train_config.json").read_text())["crop_hw"] == [288, 512]


@pytest.mark.parametrize("kwargs, message", [({"crop_hw": (100, 160)}, "multiples of 32"),
                                             ({"crop_hw": (0, 160)}, "multiples of 32"),
                                             ({"scale_range": (1.5, 0.6)}, "smallest <= largest"),
                                             ({"scale_range": (0.0, 1.0)}, "smallest <= largest")])
def test_an_impossible_augmentation_is_refused(tmp_path, kwargs, message):
    with pytest.raises(ValueError, match=message):
        TrainConfig(data=tmp_path, out=tmp_path / "run", **kwargs)


def _fake_capture(root: Path, n: int = 2) -> Path:
    rng = np.random.default_rng(0)
    (root / "images").mkdir(parents=True)
    (root / "gt" / "masks").mkdir(parents=True)
    for i in range(n):
        img, mask = _sample(rng, h=108, w=192)
        cv2.imwrite(str(root / "images" / f"view_{i:03d}.jpg"), img[..., ::-1])
        cv2.imwrite(str(root / "gt" / "masks" / f"view_{i:03d}.png"), mask)
    return root


def test_segment_stage_writes_full_resolution_masks_and_probabilities(tmp_path):
    from weldmap.segmentation import SegmentOptions, segment

    capture = _fake_capture(tmp_path / "capture")
    torch.manual_seed(0)
    save_checkpoint(build_model().eval(), tmp_path / "w.safetensors", {})
    inference = Inference(long_sides_px=(None, 384), hflip=True, vflip=False, threshold=0.45)  # TWO_SCALES's shape
    out = segment(capture, tmp_path / "run", SegmentOptions(weights=tmp_path / "w.safetensors", inference=inference))
    threshold = inference.threshold * 255
    for i in range(2):
        mask = cv2.imread(str(out / f"view_{i:03d}.png"), cv2.IMREAD_UNCHANGED)
        prob = cv2.imread(str(out / f"view_{i:03d}_prob.png"), cv2.IMREAD_UNCHANGED)
        assert mask.shape == prob.shape == (108, 192)
        clear = np.abs(prob - threshold) > 0.5  # the stored probability is rounded to 1/255
        assert set(np.unique(mask)) <= {0, 255} and np.array_equal((mask > 0)[clear], (prob > threshold)[clear])


def test_segment_command_runs_and_records_the_two_scales_plan(tmp_path):
    import json

    from weldmap.cli import main
    from weldmap.seg.options import TWO_SCALES

    capture = _fake_capture(tmp_path / "capture", n=1)
    torch.manual_seed(0)
    save_checkpoint(build_model().eval(), tmp_path / "w.safetensors", {})
    assert main(["segment", str(capture), "--out", str(tmp_path / "run"), "--weights", str(tmp_path / "w.safetensors"),
                 "--two-scales"]) == 0
    report = json.loads((tmp_path / "run" / "masks" / "segment.json").read_text())
    assert report["options"]["inference"] == {"long_sides_px": list(TWO_SCALES.long_sides_px), "hflip": True,
                                              "vflip": False,
                                              "threshold": TWO_SCALES.threshold,
                                              "guided_radius_px": TWO_SCALES.guided_radius_px,
                                              "guided_eps": TWO_SCALES.guided_eps,
                                              "focus_probability": TWO_SCALES.focus_probability,
                                              "focus_margin": TWO_SCALES.focus_margin}
    assert cv2.imread(str(tmp_path / "run" / "masks" / "view_000_prob.png"), cv2.IMREAD_UNCHANGED).shape == (108, 192)


def test_segment_resumes_an_interrupted_run_and_redoes_masks_made_another_way(tmp_path, monkeypatch):
    from dataclasses import replace

    import weldmap.segmentation as stage

    capture, run = _fake_capture(tmp_path / "capture", n=3), tmp_path / "run"
    torch.manual_seed(0)
    save_checkpoint(build_model().eval(), tmp_path / "w.safetensors", {})
    options = stage.SegmentOptions(weights=tmp_path / "w.safetensors", inference=NATIVE)
    real = stage.predict_mean_probability
    state = {"calls": 0, "interrupt_at": 2}

    def counted(*args):
        state["calls"] += 1
        if state["calls"] == state["interrupt_at"]:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(stage, "predict_mean_probability", counted)
    with pytest.raises(KeyboardInterrupt):
        stage.segment(capture, run, options)
    assert not (run / "masks" / "segment.json").exists() and (run / "masks" / "view_000.png").is_file()
    state.update(calls=0, interrupt_at=0)
    stage.segment(capture, run, options)
    assert state["calls"] == 2  # from the image it stopped at
    stage.segment(capture, run, options)
    assert state["calls"] == 2  # done: nothing again
    # another inference plan (as `--two-scales` on an existing run): every mask is made again
    stage.segment(capture, run, replace(options, inference=replace(NATIVE, hflip=True)))
    assert state["calls"] == 5
    assert json.loads((run / "masks" / "segment.json").read_text())["options"]["inference"]["hflip"] is True


def test_oracle_segmenter_reproduces_the_truth_and_says_it_is_an_oracle(tmp_path):
    import json

    from weldmap.evaluate import evaluate_segmentation
    from weldmap.segmentation import SegmentOptions, segment

    capture = _fake_capture(tmp_path / "capture")
    out = segment(capture, tmp_path / "run", SegmentOptions(segmenter="oracle"))
    assert evaluate_segmentation(capture, tmp_path / "run") == {"iou": 1.0, "f1": 1.0}
    assert json.loads((out / "segment.json").read_text())["oracle"] is True


def test_missing_weights_are_named(tmp_path):
    from weldmap.segmentation import SegmentOptions, segment

    capture = _fake_capture(tmp_path / "capture")
    with pytest.raises(InputFileError, match="no segmentation weights at .*nowhere.safetensors"):
        segment(capture, tmp_path / "run", SegmentOptions(weights=tmp_path / "nowhere.safetensors"))


def test_the_shipped_onnx_twin_is_of_the_shipped_weights_and_gives_their_probabilities():
    """The twin the segment stage runs by default matches the checkpoint beside it (re-export it
    with `weldmap export-onnx` after retraining) and gives torch's weld probability to 1e-3, at a
    size other than the one it was exported at (its height and width are dynamic)."""
    from weldmap.seg.onnx_twin import OnnxSegmenter, twin_of, twin_session
    from weldmap.segmentation import SHIPPED_WEIGHTS

    twin = twin_session(SHIPPED_WEIGHTS)
    assert twin is not None, f"{twin_of(SHIPPED_WEIGHTS)} is missing or of other weights"
    assert isinstance(twin, OnnxSegmenter)
    rgb, _ = _sample(np.random.default_rng(4), h=192, w=320)
    torch_p = predict_probability(load_checkpoint(SHIPPED_WEIGHTS), rgb, torch.device("cpu"), None)
    onnx_p = predict_probability(twin, rgb, torch.device("cpu"), None)
    assert onnx_p.shape == (192, 320) and np.abs(onnx_p - torch_p).max() < 1e-3


def test_an_onnx_twin_of_other_weights_is_refused_by_name_and_passed_over_by_auto(tmp_path):
    import shutil

    from weldmap.seg.onnx_twin import OnnxSegmenter, twin_of, twin_session
    from weldmap.segmentation import SHIPPED_WEIGHTS, SegmentOptions, segment

    torch.manual_seed(0)
    weights = tmp_path / "w.safetensors"
    save_checkpoint(build_model().eval(), weights, {})
    shutil.copy(twin_of(SHIPPED_WEIGHTS), twin_of(weights))  # a twin, but of the shipped weights
    with pytest.raises(InputFileError, match="exported from other weights.*weldmap export-onnx"):
        OnnxSegmenter(twin_of(weights), weights)
    assert twin_session(weights) is None
    capture = _fake_capture(tmp_path / "capture", n=1)
    with pytest.raises(InputFileError, match="exported from other weights"):
        segment(capture, tmp_path / "strict", SegmentOptions(weights=weights, backend="onnxruntime", inference=NATIVE))
    segment(capture, tmp_path / "auto", SegmentOptions(weights=weights, inference=NATIVE))
    assert json.loads((tmp_path / "auto" / "masks" / "segment.json").read_text())["backend"] == "torch"
    twin_of(weights).write_bytes(b"not onnx")
    with pytest.raises(InputFileError, match="not a readable ONNX model"):
        OnnxSegmenter(twin_of(weights), weights)


@pytest.mark.slow
def test_export_onnx_writes_a_twin_the_segment_stage_then_runs(tmp_path):
    from weldmap.cli import main

    torch.manual_seed(0)
    weights = tmp_path / "w.safetensors"
    save_checkpoint(build_model().eval(), weights, {})
    assert main(["export-onnx", str(weights)]) == 0
    capture = _fake_capture(tmp_path / "capture", n=1)
    assert main(["segment", str(capture), "--out", str(tmp_path / "run"), "--weights", str(weights),
                 "--backend", "onnxruntime"]) == 0
    assert json.loads((tmp_path / "run" / "masks" / "segment.json").read_text())["backend"] == "onnxruntime"
