"""IoU and F1 of the weld class, accumulated over pixels of many masks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class MaskScores:
    """Pixel counts of true positives, false positives and false negatives."""

    tp: int = 0
    fp: int = 0
    fn: int = 0

    def add(self, predicted: np.ndarray, truth: np.ndarray) -> MaskScores:
        self.tp += int(np.logical_and(predicted, truth).sum())
        self.fp += int(np.logical_and(predicted, ~truth).sum())
        self.fn += int(np.logical_and(~predicted, truth).sum())
        return self

    @property
    def iou(self) -> float:
        """1.0 when neither mask has a weld pixel."""
        total = self.tp + self.fp + self.fn
        return self.tp / total if total else 1.0

    @property
    def f1(self) -> float:
        total = 2 * self.tp + self.fp + self.fn
        return 2 * self.tp / total if total else 1.0
