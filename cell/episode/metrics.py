"""``metrics.json``'s shapes: the nested figures as one level of dotted keys, and the stage times."""

from __future__ import annotations

from cell.episode.config import STAGES


def flatten_metrics(doc: dict, prefix: str = "") -> dict:
    """Nested metrics as one level of dotted keys (``seam.rmse_mm``); lists stay values."""
    flat = {}
    for key, value in doc.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            flat.update(flatten_metrics(value, name))
        else:
            flat[name] = value
    return flat


def stage_times(wall: dict) -> dict:
    """metrics.json's ``stage_wall_s``: every stage (None where it has not run) and the total."""
    return {**{stage: wall.get(stage) for stage in STAGES}, "total": sum(wall.values())}
