"""Training the weld segmenter: augmentation, loss, validation IoU, safetensors checkpoints, resume."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from safetensors.torch import load_file, save_file

from weldmap.eval.mask_scores import MaskScores
from weldmap.seg.data import Sample, list_split, read_image, read_mask
from weldmap.seg.model import (GRID_PX, Inference, build_model, load_checkpoint, predict_mean_probability, resize_image,
                               resize_mask, save_checkpoint, to_tensor, use_bf16)


@dataclass(frozen=True)
class TrainConfig:
    """Training settings (a resolved copy is saved as ``train_config.json`` beside the checkpoints)."""

    data: Path
    """Dataset folder with train/ and val/ (see weldmap/seg/data.py)."""
    out: Path
    """Folder for checkpoints and the training log."""
    epochs: int = 20
    batch_size: int = 4
    crop_hw: tuple[int, int] = (288, 512)
    """Training crop (height, width), px."""
    scale_range: tuple[float, float] = (0.6, 1.5)
    """Random log-uniform rescale of the image before cropping; it spans 1.0 because the segment
    stage sees images at the dataset's 960 px (weldmap.seg.options.Inference), so training sees
    beads at that size and around it."""
    learning_rate: float = 6e-4
    weight_decay: float = 0.01
    cosine_decay: bool = True
    """Decay the learning rate along a half cosine to zero at the last step (resume-safe: the rate
    is a function of the global step)."""
    weld_weight: float = 2.0
    """Cross-entropy weight of the weld class (beads cover a few % of an image)."""
    dice_weight: float = 1.0
    """Weight of the soft Dice loss of the weld class beside the cross-entropy: it scores overlap
    as IoU does, so the few pixels at a thin bead's edges count as much as its middle."""
    warmup_steps: int = 50
    """Linear learning-rate warm-up from zero (fresh AdamW moments are noisy, more so when fine-tuning)."""
    bf16: bool | None = None
    """bfloat16 autocast for the forward pass (weights and optimizer stay float32); None: where the
    hardware runs it fast (about twice the speed on a CPU with AMX)."""
    inference: Inference = Inference()
    """Validation and test images are segmented as the segment stage does by default (a pass at 960 px
    as is and mirrored, refined; Inference(hflip=False) scores one pass at half the cost)."""
    seed: int = 0
    init: Path | None = None
    """Start from these weights (fine-tuning the shipped model); default: random init."""
    pretrained_encoder: str | None = None
    """Or start from a pretrained encoder by name (cached or online), e.g. nvidia/mit-b0."""
    resume: bool = True
    """Continue from out/last.safetensors when it exists."""
    max_steps_per_epoch: int | None = None
    device: str = "auto"
    """'auto' picks CUDA when present, else the CPU."""

    def __post_init__(self) -> None:
        ch, cw = self.crop_hw
        if min(ch, cw) < GRID_PX or ch % GRID_PX or cw % GRID_PX:
            # inference pads to this grid (padded_to_grid); an off-grid crop shifts the coarse features
            raise ValueError(f"TrainConfig.crop_hw {self.crop_hw}: both sides must be positive multiples of "
                             f"{GRID_PX} px")
        lo, hi = self.scale_range
        if not 0.0 < lo <= hi:
            raise ValueError(f"TrainConfig.scale_range {self.scale_range} must be (smallest, largest) with "
                             "0 < smallest <= largest")
        positive = {name: getattr(self, name) for name in ("epochs", "batch_size", "learning_rate")
                    if not getattr(self, name) > 0}
        positive.update({name: getattr(self, name) for name in ("max_steps_per_epoch",)
                         if getattr(self, name) is not None and not getattr(self, name) > 0})
        if positive:
            raise ValueError("TrainConfig: " + ", ".join(f"{k} = {v}" for k, v in positive.items())
                             + " (must be positive)")
        at_least_zero = {name: getattr(self, name) for name in ("weight_decay", "weld_weight", "dice_weight",
                                                                "warmup_steps") if not getattr(self, name) >= 0}
        if at_least_zero:
            raise ValueError("TrainConfig: " + ", ".join(f"{k} = {v}" for k, v in at_least_zero.items())
                             + " (must be 0 or more)")


def _augment(rgb: np.ndarray, mask: np.ndarray, config: TrainConfig, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]:
    """Random log-uniform scale and crop (kept on the bead most of the time), flips, photometric jitter, blur."""
    ch, cw = config.crop_hw
    h, w = mask.shape
    # never below the scale at which the crop still fits: squeezing would distort the bead
    s = max(np.exp(rng.uniform(*np.log(config.scale_range))), ch / h, cw / w)
    nh, nw = max(int(round(h * s)), ch), max(int(round(w * s)), cw)
    rgb = resize_image(rgb, nw, nh)
    mask = resize_mask(mask, nw, nh)
    ys, xs = np.nonzero(mask)
    if len(ys) and rng.uniform() < 0.8:  # centre most crops near weld pixels
        k = rng.integers(len(ys))
        y0 = int(np.clip(ys[k] - rng.integers(ch), 0, nh - ch))
        x0 = int(np.clip(xs[k] - rng.integers(cw), 0, nw - cw))
    else:
        y0, x0 = int(rng.integers(nh - ch + 1)), int(rng.integers(nw - cw + 1))
    rgb, mask = rgb[y0:y0 + ch, x0:x0 + cw], mask[y0:y0 + ch, x0:x0 + cw]
    if rng.uniform() < 0.5:
        rgb, mask = rgb[:, ::-1], mask[:, ::-1]
    if rng.uniform() < 0.5:
        rgb, mask = rgb[::-1], mask[::-1]
    img = rgb.astype(np.float32) / 255.0
    img = img * rng.uniform(0.6, 1.4) + rng.uniform(-0.1, 0.1)  # exposure and offset
    grey = img.mean(axis=2, keepdims=True)
    img = grey + (img - grey) * rng.uniform(0.5, 1.5)  # saturation
    img = np.clip(img, 0, 1) ** rng.uniform(0.7, 1.4)  # gamma
    if rng.uniform() < 0.3:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.5, 1.8))
    return (np.clip(img, 0, 1) * 255).astype(np.uint8), np.ascontiguousarray(mask)


def _load(samples: list[Sample]) -> list[tuple[np.ndarray, np.ndarray]]:
    data = []
    for sample in samples:
        rgb = read_image(sample.image)
        data.append((rgb, read_mask(sample.mask, rgb.shape[:2])))
    return data


def weighted_loss(logits: torch.Tensor, labels: torch.Tensor, weld_weight: float, dice_weight: float = 0.0
                  ) -> torch.Tensor:
    """Weighted cross-entropy plus dice_weight times the soft Dice loss of the weld class, on
    logits upsampled to the labels' size (SegFormer predicts at 1/4 resolution)."""
    up = F.interpolate(logits.float(), size=labels.shape[-2:], mode="bilinear", align_corners=False)
    weight = torch.tensor([1.0, weld_weight], device=logits.device)
    loss = F.cross_entropy(up, labels, weight=weight)
    if dice_weight:
        weld = torch.softmax(up, dim=1)[:, 1]
        truth = labels.float()
        # pooled over the batch, as the scores are: crops without weld add only their false alarms
        dice = (2 * (weld * truth).sum() + 1.0) / (weld.sum() + truth.sum() + 1.0)
        loss = loss + dice_weight * (1.0 - dice)
    return loss


def pooled_scores(model, data: list[tuple[np.ndarray, np.ndarray]], device: torch.device,
                  inference: Inference, bf16: bool = False) -> tuple[float, float]:
    """Weld IoU and F1 over all pixels of all images (images without weld weigh by their false alarms)."""
    scores = MaskScores()
    for rgb, truth in data:
        scores.add(predict_mean_probability(model, rgb, device, inference, bf16) > inference.threshold, truth)
    return scores.iou, scores.f1


def _learning_rate(config: TrainConfig, global_step: int, steps_per_epoch: int) -> float:
    """Linear warm-up, then constant or a half cosine to zero at the last step (a function of the
    global step, so a resumed run continues the schedule)."""
    rate = config.learning_rate * min(1.0, (global_step + 1) / max(config.warmup_steps, 1))
    if config.cosine_decay:
        rate *= 0.5 * (1.0 + np.cos(np.pi * global_step / (config.epochs * steps_per_epoch)))
    return rate


def _optimizer_state(optimizer: torch.optim.Optimizer) -> dict[str, torch.Tensor]:
    tensors = {}
    for i, state in optimizer.state_dict()["state"].items():
        for key, value in state.items():
            tensors[f"{i}.{key}"] = torch.as_tensor(value).detach().contiguous()
    return tensors


def _restore_optimizer(optimizer: torch.optim.Optimizer, tensors: dict[str, torch.Tensor]) -> None:
    state_dict = optimizer.state_dict()
    state: dict[int, dict] = {}
    for name, value in tensors.items():
        i, key = name.split(".", 1)
        state.setdefault(int(i), {})[key] = value
    state_dict["state"] = state
    optimizer.load_state_dict(state_dict)


def train(config: TrainConfig, progress: Callable[[str, int, int], None] | None = None) -> dict:
    """Train, validating after every epoch; returns the log (also in ``out/train_log.json``)."""
    progress = progress or (lambda stage, done, total: None)
    device = torch.device("cuda" if config.device == "auto" and torch.cuda.is_available() else
                          ("cpu" if config.device == "auto" else config.device))
    bf16 = use_bf16(config.bf16, device)
    torch.manual_seed(config.seed)
    train_data = _load(list_split(Path(config.data) / "train"))
    val_split = Path(config.data) / "val"
    val_data = _load(list_split(val_split)) if val_split.is_dir() else []
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "train_config.json").write_text(json.dumps(asdict(config), indent=1, default=str) + "\n")
    last = out / "last.safetensors"
    log: dict = {"epochs": []}
    start_epoch = 0
    if config.resume and last.is_file():
        model = load_checkpoint(last).train()
        log = json.loads((out / "train_log.json").read_text())
        start_epoch = len(log["epochs"])
    elif config.init is not None:
        model = load_checkpoint(config.init).train()
    else:
        model = build_model(config.pretrained_encoder).train()
    model.to(device)
    optimizer = torch.optim.AdamW(model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
    if start_epoch and (out / "optimizer.safetensors").is_file():
        _restore_optimizer(optimizer, load_file(str(out / "optimizer.safetensors")))
    steps_per_epoch = max(len(train_data) // config.batch_size, 1)
    if config.max_steps_per_epoch:
        steps_per_epoch = min(steps_per_epoch, config.max_steps_per_epoch)
    for epoch in range(start_epoch, config.epochs):
        # every epoch has its own stream: a resumed run draws what the uninterrupted one would have
        rng = np.random.default_rng([config.seed, epoch])
        torch.manual_seed(config.seed * 100_003 + epoch)  # dropout and drop-path draws, per epoch too
        order = rng.permutation(len(train_data))
        losses = []
        started = time.perf_counter()
        for step in range(steps_per_epoch):
            batch = [train_data[i] for i in order[step * config.batch_size:(step + 1) * config.batch_size]]
            pairs = [_augment(rgb, mask, config, rng) for rgb, mask in batch]
            x = torch.cat([to_tensor(rgb) for rgb, _ in pairs]).to(device)
            y = torch.from_numpy(np.stack([m for _, m in pairs]).astype(np.int64)).to(device)
            for group in optimizer.param_groups:
                group["lr"] = _learning_rate(config, epoch * steps_per_epoch + step, steps_per_epoch)
            with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
                logits = model(pixel_values=x).logits
            loss = weighted_loss(logits, y, config.weld_weight, config.dice_weight)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(loss.item())
            progress(f"epoch {epoch + 1}", step + 1, steps_per_epoch)
        model.eval()
        val_iou, val_f1 = (pooled_scores(model, val_data, device, config.inference, bf16)
                           if val_data else (None, None))
        model.train()
        entry = {"epoch": epoch + 1, "loss": float(np.mean(losses)), "seconds": time.perf_counter() - started,
                 "val_iou": val_iou, "val_f1": val_f1, "bf16": bf16}
        log["epochs"].append(entry)
        card = {"config": json.loads(json.dumps(asdict(config), default=str)), "epoch": epoch + 1, **entry}
        save_checkpoint(model, last, card)
        save_file(_optimizer_state(optimizer), str(out / "optimizer.safetensors"))
        best = max((e["val_iou"] or 0.0) for e in log["epochs"])
        if entry["val_iou"] is not None and entry["val_iou"] >= best:
            save_checkpoint(model, out / "best.safetensors", card)
        (out / "train_log.json").write_text(json.dumps(log, indent=1) + "\n")
    # held-out splits, scored once with the best weights
    best_path = out / "best.safetensors" if (out / "best.safetensors").is_file() else last
    best_model = load_checkpoint(best_path).to(device)
    for split in ("test", "test_unseen"):
        if (Path(config.data) / split).is_dir():
            iou, f1 = pooled_scores(best_model, _load(list_split(Path(config.data) / split)), device,
                                    config.inference, bf16)
            log[f"{split}_iou"], log[f"{split}_f1"] = iou, f1
    card = json.loads(best_path.with_suffix(".json").read_text())
    card.update({k: v for k, v in log.items() if k.startswith("test")})
    best_path.with_suffix(".json").write_text(json.dumps(card, indent=1) + "\n")
    (out / "train_log.json").write_text(json.dumps(log, indent=1) + "\n")
    return log
