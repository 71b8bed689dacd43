"""The generalization benchmark's bookkeeping: its parts cycle over the families with seeds no
training draws, each task makes its part's scene and runs the episode (a probe here, as in
test_sweep.py), a re-run recomputes nothing, a part whose scene cannot be made fails at the
stage "scene", and the report states every target met or missed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cell.authoring.families import EVALUATION_SEEDS_FROM, FAMILIES
from cell.errors import CellError
from cell.sweep import BenchmarkRequest, BenchmarkTargets, SweepOptions, run_benchmark, write_benchmark_report
from cell.sweep.benchmark import BenchmarkPart, PartEpisode
from cell.sweep.benchmark_report import target_checks
from cell.sweep.run import run_supervised

from ..episode.probe_episode import run_probe_episode

# two cheap families at a draft texture density, unchecked: the scenes are real, their detail is not
# under test here (test_scene_new.py checks every family's)
REQUEST = BenchmarkRequest(n_parts=2, seed=3, families=("plate_butt", "lap_joint"), part_texels_per_mm=1.0,
                           timeout_s=600, scene_checks=False)
OPTIONS = SweepOptions(workers=2, episode=run_probe_episode)


def test_the_parts_cycle_over_every_family_with_seeds_no_training_draws():
    parts = BenchmarkRequest(n_parts=23).parts()
    counts = {family: sum(p.family == family for p in parts) for family in FAMILIES}
    assert set(counts.values()) == {2, 3} and sum(counts.values()) == 23
    seeds = [p.seed for p in parts]
    assert min(seeds) >= EVALUATION_SEEDS_FROM and len(set(seeds)) == len(seeds)
    assert BenchmarkRequest(n_parts=23).parts() == parts  # the same seed, the same parts
    assert not {p.seed for p in BenchmarkRequest(n_parts=23, seed=1).parts()} & set(seeds)


@pytest.mark.parametrize("kwargs, message", [
    ({"n_parts": 0}, "--parts"), ({"n_parts": 2, "seed": -1}, "--seed"),
    ({"n_parts": 2, "families": ("teapot",)}, "teapot"), ({"n_parts": 2, "families": ()}, "famil"),
    ({"n_parts": 2, "timeout_s": 0}, "timeout_s"), ({"n_parts": 2, "shop_marks": -1}, "--shop-marks")])
def test_a_bad_request_is_refused(kwargs, message):
    with pytest.raises(CellError, match=message):
        BenchmarkRequest(**kwargs)


@pytest.fixture(scope="module")
def probe_benchmark(tmp_path_factory):
    out = tmp_path_factory.mktemp("benchmark") / "bench"
    return out, run_benchmark(REQUEST, out, OPTIONS)


def test_every_part_gets_its_scene_and_a_row_of_metrics(probe_benchmark):
    out, rows = probe_benchmark
    assert [r["status"] for r in rows] == ["done", "done"], [r["error"] for r in rows]
    assert {r["grid.family"] for r in rows} == {"plate_butt", "lap_joint"}
    for part in REQUEST.parts():
        scene = out / "scenes" / part.name
        assert (scene / "scene.xml").is_file()
        assert f"`{part.family}`, seed {part.seed}" in (scene / "README.md").read_text()
        metrics = json.loads((out / "episodes" / part.name / "metrics.json").read_text())
        assert metrics["probe"]["weld_pixels"] > 100  # the episode saw the part's weld in its own scene


def test_a_rerun_recomputes_nothing_and_another_request_is_refused(probe_benchmark):
    out, _ = probe_benchmark
    seen = []
    run_benchmark(REQUEST, out, OPTIONS, progress=seen.append)
    assert seen == [{"total": 2, "skipped": 2, "done": 0, "failed": 0, "running": 0, "queued": 0}]
    with pytest.raises(CellError, match="another benchmark"):
        run_benchmark(BenchmarkRequest(n_parts=3, seed=3), out, OPTIONS)


def test_the_report_of_a_run_states_its_targets_and_families(probe_benchmark):
    out, _ = probe_benchmark
    text = write_benchmark_report(out).read_text()
    assert "| every episode completes | 2 of 2 | yes |" in text
    assert "| plate_butt | 1 | 1 |" in text and "| lap_joint | 1 | 1 |" in text


def test_a_part_whose_scene_cannot_be_made_fails_at_the_scene_stage(tmp_path):
    part = BenchmarkPart("plate_butt", EVALUATION_SEEDS_FROM)
    config = REQUEST.episode_config(part, tmp_path / "no_such_folder")  # its scenes/ folder does not exist
    run = tmp_path / "episodes" / part.name
    status = run_supervised(config, str(run), 120, episode=PartEpisode(part, 1.0, False, episode=run_probe_episode))
    assert status["status"] == "failed" and status["error"].startswith("scene: SceneError")
    assert "does not exist" in status["error"]


def _table(**columns):
    import pandas as pd

    n = len(next(iter(columns.values())))
    base = {"episode": [f"p{i}" for i in range(n)], "grid.family": ["a"] * n, "status": ["done"] * n,
            "error": [""] * n, "seam.rmse_mm": [0.4] * n, "seam.completeness": [0.99] * n,
            "segmentation.iou": [0.9] * n, "scan.coverage": [1.0] * n, "scan.refined_rmse_mm": [0.05] * n,
            "scan.refined_completeness": [0.95] * n, "seam.n_seams": [1] * n, "seam.untrusted_seams": [0] * n,
            "seam.wrong_seams": [0] * n, "seam.confident_wrong_seams": [0] * n}
    return pd.DataFrame({**base, **columns})


def test_targets_are_met_by_good_figures_and_missed_by_one_bad_part():
    assert all(met for _, _, met in target_checks(_table(**{"seam.rmse_mm": [0.3, 0.5, 0.6]})))
    checks = {label: met for label, _, met in target_checks(_table(**{"seam.rmse_mm": [0.3, 0.5, 1.6]}))}
    assert not checks["worst seam RMSE <= 1.5"] and checks["median seam RMSE <= 0.6"]
    failed = _table(status=["done", "failed"], **{"seam.rmse_mm": [0.3, np.nan], "seam.n_seams": [1, np.nan]})
    assert not any(met for _, _, met in target_checks(failed))  # a failure before localize fails every target
    # a part whose only wrong seam was flagged: its seam RMSE misses, its trusted seams' meets
    flagged = {label: (value, met) for label, value, met in target_checks(
        _table(**{"seam.rmse_mm": [0.3, 3.2], "seam.trusted_rmse_mm": [0.3, 0.4]}))}
    assert not flagged["worst seam RMSE <= 1.5"][1]
    assert flagged["worst RMSE of the seams localize trusted <= 1.5"] == ("0.400", True)
    strict = BenchmarkTargets(max_median_rmse_mm=0.2)
    assert not dict((label, met) for label, _, met in target_checks(_table(**{"seam.rmse_mm": [0.3]}),
                                                                     strict))["median seam RMSE <= 0.2"]


def test_the_report_lists_failures_with_their_stage(tmp_path):
    _table(status=["done", "failed"], error=["", "scene: SceneError: no room"],
           **{"seam.rmse_mm": [0.3, np.nan]}).to_parquet(tmp_path / "results.parquet")
    text = write_benchmark_report(Path(tmp_path)).read_text()
    assert "| p1 | failed | scene: SceneError: no room |" in text and "| every episode completes | 1 of 2 | no |" in text


def test_a_wrong_seam_counts_against_the_benchmark_only_where_it_was_trusted():
    label = "no confident wrong seam (farther than 5 mm from the truth and trusted)"
    # the second part's only seam was wrong and flagged: the scan plan refused it, so the episode failed
    flagged = _table(status=["done", "failed"], **{"seam.wrong_seams": [0, 1], "seam.untrusted_seams": [1, 1],
                                                    "seam.n_seams": [2, 1]})
    checks = {name: (value, met) for name, value, met in target_checks(flagged)}
    assert checks[label] == ("0 of 1 wrong seams trusted, 1 of 2 right ones flagged, over 2 parts localized", True)
    trusted = _table(**{"seam.n_seams": [2, 1], "seam.wrong_seams": [1, 0], "seam.confident_wrong_seams": [1, 0]})
    assert not dict((name, met) for name, _, met in target_checks(trusted))[label]
    unlocalized = _table(status=["done", "failed"], **{"seam.n_seams": [1, np.nan]})
    assert not dict((name, met) for name, _, met in target_checks(unlocalized))[label]
