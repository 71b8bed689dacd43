"""The shipped segmenter on fresh renders of every workpiece (seeds no dataset split uses): it
finds the bead, and (almost) nothing on the same view of the unwelded part: bead hidden, steel
without its material (whose texture holds the heat tint, a weld's mark beside it)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from cell.capture.dataset import TRAIN, SampleRenderer
from cell.sim.paths import KNOWN_SCENES as SCENES
from weldmap.eval.mask_scores import MaskScores
from weldmap.seg.model import bf16_supported, load_checkpoint, predict_probability
from weldmap.segmentation import SHIPPED_WEIGHTS

from ...conftest import REPO

CPU = torch.device("cpu")


def _decode(payload: bytes) -> np.ndarray:
    return cv2.cvtColor(cv2.imdecode(np.frombuffer(payload, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


@pytest.fixture(scope="module")
def shipped():
    return load_checkpoint(SHIPPED_WEIGHTS)


@pytest.mark.slow
@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.name)
def test_shipped_weights_find_the_bead_and_nothing_where_it_is_hidden(scene, shipped):
    renderer = SampleRenderer(REPO / scene, 960, 540)
    bf16 = bf16_supported(CPU)
    try:
        scores, draws = MaskScores(), []
        for i in range(4):
            rng = np.random.default_rng([7, i])
            state = rng.bit_generator.state
            payload, truth = renderer.sample(TRAIN, rng)
            scores.add(predict_probability(shipped, _decode(payload), CPU, bf16=bf16) > 0.5, truth)
            draws.append((state, truth))
        renderer.unweld()
        false_alarms = []
        for state, truth in draws:
            rng = np.random.default_rng()
            rng.bit_generator.state = state  # the same view, lights and materials without the bead
            payload, hidden = renderer.sample(TRAIN, rng)
            assert not hidden.any()
            predicted = predict_probability(shipped, _decode(payload), CPU, bf16=bf16) > 0.5
            false_alarms.append(predicted.sum() / max(truth.sum(), 1))
    finally:
        renderer.close()
    assert scores.iou > 0.7, scores
    # weld found on the bare joint, as a share of the bead's area in the same view
    assert np.median(false_alarms) < 0.1, false_alarms
