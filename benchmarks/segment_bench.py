"""Segmenter throughput on this machine: inference images/s at capture resolutions (with the
stage's downscaling and without) and training steps/s, against the raw SegFormer forward pass.

Run: ``python benchmarks/segment_bench.py``.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from weldmap.segmodel import build_model, to_tensor
from weldmap.train import TrainConfig, predict_probability, weighted_loss


def per_call(fn, repeats: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats


def main() -> None:
    torch.manual_seed(0)
    model = build_model().eval()
    device = torch.device("cpu")
    rng = np.random.default_rng(0)
    print(f"{'case':52s} {'s/image':>9s} {'images/s':>9s} {'ratio':>7s}")
    for h, w in ((540, 960), (1080, 1920)):
        rgb = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
        x = to_tensor(rgb)
        with torch.no_grad():
            raw = per_call(lambda: model(pixel_values=x), 2)
        for max_side in (None, 960):
            t = per_call(lambda: predict_probability(model, rgb, device, max_side), 2)
            label = f"stage inference {w}x{h}" + (f" at {max_side} px" if max_side else " at full size")
            print(f"{label:52s} {t:9.3f} {1 / t:9.2f} {t / raw:7.2f}")
        print(f"{f'raw SegFormer forward {w}x{h}':52s} {raw:9.3f} {1 / raw:9.2f} {1.0:7.2f}")
    config = TrainConfig(data=None, out=None)  # only the loss settings are used
    train_model = build_model().train()
    optimizer = torch.optim.AdamW(train_model.parameters(), lr=1e-4)
    x = torch.randn(config.batch_size, 3, *config.crop_hw)
    y = torch.from_numpy(rng.integers(0, 2, (config.batch_size, *config.crop_hw)))

    def step() -> None:
        loss = weighted_loss(train_model(pixel_values=x).logits, y, config.weld_weight)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    t = per_call(step, 3)
    print(f"training step, batch {config.batch_size} at {config.crop_hw[0]}x{config.crop_hw[1]}: {t:.2f} s "
          f"({config.batch_size / t:.2f} images/s)")


if __name__ == "__main__":
    main()
