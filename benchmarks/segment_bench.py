"""Segmenter throughput on this machine: inference images/s at capture resolutions as the segment
stage runs it (a pass at 960 px as is and mirrored by default, and weldmap.seg.options.TWO_SCALES; torch
in float32 and bfloat16 where fast, and the ONNX twin in ONNX Runtime), each against the raw
torch SegFormer forwards of the same passes, and training steps/s in float32 and bfloat16.

Run: ``python benchmarks/segment_bench.py``.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from weldmap.seg.model import (Inference, bf16_supported, build_model, load_checkpoint, pass_input,
                               predict_mean_probability, to_tensor)
from weldmap.seg.onnx_twin import twin_session
from weldmap.seg.options import TWO_SCALES
from weldmap.seg.train import TrainConfig, weighted_loss
from weldmap.segmentation import SHIPPED_WEIGHTS


def per_call(fn, repeats: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats


def main() -> None:
    torch.manual_seed(0)
    model = load_checkpoint(SHIPPED_WEIGHTS)
    twin = twin_session(SHIPPED_WEIGHTS)  # the shipped weights' ONNX twin, as the segment stage runs it
    device = torch.device("cpu")
    fast_bf16 = bf16_supported(device)
    rng = np.random.default_rng(0)
    print(f"bfloat16 autocast fast here: {fast_bf16}")
    print(f"{'case':58s} {'s/image':>9s} {'images/s':>9s} {'ratio':>7s}")
    for h, w in ((540, 960), (1080, 1920)):
        rgb = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
        for name, inference in (("stage", Inference()), ("two-scales", TWO_SCALES)):
            # the raw forwards on the stage's own inputs, as many as it makes
            inputs = [to_tensor(pass_input(rgb, side, mirrored, upside_down))
                      for side, mirrored, upside_down in inference.passes]
            with torch.no_grad():
                raw = per_call(lambda: [model(pixel_values=x) for x in inputs], 2)
            for bf16 in sorted({False, fast_bf16}):
                t = per_call(lambda: predict_mean_probability(model, rgb, device, inference, bf16), 2)
                sides = "+".join(str(s) for s in inference.long_sides_px)
                passes = f"{inference.n_passes} pass{'es' if inference.n_passes > 1 else ''}"
                label = (f"{name} {w}x{h}, {passes} at {sides} px"
                         + (" bf16" if bf16 else " fp32"))
                print(f"{label:58s} {t:9.3f} {1 / t:9.2f} {t / raw:7.2f}")
            if twin is not None:
                t = per_call(lambda: predict_mean_probability(twin, rgb, device, inference), 2)
                label = f"{name} {w}x{h}, {inference.n_passes} passes, ONNX Runtime fp32"
                print(f"{label:58s} {t:9.3f} {1 / t:9.2f} {t / raw:7.2f}")
            print(f"{'raw fp32 SegFormer forwards of those passes':58s} {raw:9.3f} {1 / raw:9.2f} {1.0:7.2f}")
    config = TrainConfig(data=None, out=None)  # only the loss settings are used
    x = torch.randn(config.batch_size, 3, *config.crop_hw)
    y = torch.from_numpy(rng.integers(0, 2, (config.batch_size, *config.crop_hw)))
    for bf16 in sorted({False, fast_bf16}):
        train_model = build_model().train()
        optimizer = torch.optim.AdamW(train_model.parameters(), lr=1e-4)

        def step() -> None:
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                logits = train_model(pixel_values=x).logits
            loss = weighted_loss(logits, y, config.weld_weight, config.dice_weight)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()

        t = per_call(step, 3)
        print(f"training step, batch {config.batch_size} at {config.crop_hw[0]}x{config.crop_hw[1]}"
              f"{' bf16' if bf16 else ' fp32'}: {t:.2f} s ({config.batch_size / t:.2f} images/s)")


if __name__ == "__main__":
    main()
