"""A ci episode runs end to end, meets the seam figures, and resumes without redoing its stages."""

from __future__ import annotations

import json
import time

import pytest

from cell.episode import STAGES, EpisodeConfig, run_episode

from ..conftest import DEFAULT_SCENE


@pytest.mark.slow
def test_ci_episode_localizes_and_plans_a_scan_that_covers_the_seam(tmp_path):
    config = EpisodeConfig.from_preset("ci", scene=DEFAULT_SCENE)
    metrics = run_episode(config, tmp_path / "run")
    for key in ("n_views_planned", "n_views_captured", "acquisition_time_s", "reconstruction", "segmentation",
                "seam", "scan", "stage_wall_s"):
        assert key in metrics
    assert set(STAGES) | {"total"} == set(metrics["stage_wall_s"])
    assert metrics["seam"]["rmse_mm"] <= 1.0
    assert metrics["seam"]["completeness"] >= 0.95 and metrics["seam"]["precision"] >= 0.95
    assert metrics["scan"]["coverage"] >= 0.95 and metrics["scan"]["effort_ratio_vs_full_scan"] < 0.2
    assert json.loads((tmp_path / "run" / "config.json").read_text())["preset"] == "ci"
    # resuming skips every stage: only the evaluation runs again, with the same result
    started = time.perf_counter()
    again = run_episode(config, tmp_path / "run")
    assert time.perf_counter() - started < 0.5 * metrics["stage_wall_s"]["total"]
    assert again["seam"] == metrics["seam"] and again["stage_wall_s"] == metrics["stage_wall_s"]
