"""Sweeps on a local Ray instance: a 3-episode ci grid on 2 workers gives 3 rows of metrics, a re-run
recomputes nothing, a lost worker and a failing episode are recorded without stopping the
sweep, the report names the best settings; a bad grid or address is refused before any runs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cell.errors import CellError
from cell.sweep import SweepOptions, run_sweep
from cell.sweep_grid import SweepGrid, episode_id
from cell.sweep_report import pareto_front, write_sweep_report

from ..conftest import DEFAULT_SCENE

# the scanner placed at the planned poses: a sweep over acquisition settings need not wait for the robot's scan
GRID = {"preset": "ci", "timeout_s": 1200, "scan_execution": "placed",
        "axes": {"scene": [str(DEFAULT_SCENE)], "n_views": [10], "noise_scale": [1.0, 1.5, 2.0], "seed": [0]}}


@pytest.fixture(scope="module")
def ci_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "sweep"
    seen = []
    rows = run_sweep(SweepGrid.from_dict(GRID), out, SweepOptions(workers=2), progress=seen.append)
    return out, rows, seen


@pytest.mark.slow
def test_a_three_episode_sweep_has_a_row_of_metrics_per_episode(ci_sweep):
    import pandas as pd

    out, rows, seen = ci_sweep
    assert len(rows) == 3 and all(r["status"] == "done" for r in rows), [r["error"] for r in rows]
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 3 and set(table["grid.seed"]) == {0} and set(table["grid.noise_scale"]) == {1.0, 1.5, 2.0}
    assert (table["seam.rmse_mm"] < 2.0).all() and (table["scan.coverage"] > 0.9).all()
    assert len(pd.read_csv(out / "results.csv")) == 3
    assert seen[-1]["done"] == 3 and seen[-1]["failed"] == 0
    assert max(counts["running"] for counts in seen) <= 2  # two workers, one episode queued


@pytest.mark.slow
def test_a_rerun_recomputes_nothing(ci_sweep):
    out, rows, _ = ci_sweep
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("episodes/*/metrics.json")}
    seen = []
    again = run_sweep(SweepGrid.from_dict(GRID), out, SweepOptions(workers=2), progress=seen.append)
    assert seen == [{"total": 3, "skipped": 3, "done": 0, "failed": 0, "running": 0, "queued": 0}]
    assert {p: p.stat().st_mtime_ns for p in out.glob("episodes/*/metrics.json")} == stamps
    assert [r["seam.rmse_mm"] for r in again] == [r["seam.rmse_mm"] for r in rows]


@pytest.mark.slow
def test_a_lost_worker_and_a_failing_episode_are_rows_marked_failed(ci_sweep):
    out, _, _ = ci_sweep
    grid = SweepGrid.from_dict({**GRID, "axes": {**GRID["axes"], "noise_scale": [1.0, 1.5, 2.0, 3.0, 4.0]}})
    new = [episode_id(c) for c in grid.cells() if c["noise_scale"] > 2.0]
    rows = run_sweep(grid, out, SweepOptions(workers=2, max_retries=1,
                                             faults={new[0]: "crash_worker", new[1]: "raise"}))
    by_name = {r["episode"]: r for r in rows}
    assert len(rows) == 5 and sum(r["status"] == "done" for r in rows) == 3
    assert by_name[new[0]]["status"] == "failed" and "worker lost" in by_name[new[0]]["error"]
    assert by_name[new[1]]["status"] == "failed" and by_name[new[1]]["error"]
    status = json.loads((out / "episodes" / new[0] / "sweep_status.json").read_text())
    assert status["cell"] == next(c for c in grid.cells() if episode_id(c) == new[0])


@pytest.mark.slow
def test_the_sweep_report_names_the_fastest_settings_meeting_the_target(ci_sweep):
    out, _, _ = ci_sweep
    report = write_sweep_report(out, target_rmse_mm=2.0).read_text()
    assert "## Best settings for a seam RMSE of 2.0 mm" in report and "noise_scale" in report
    for png in ("rmse_vs_views.png", "pareto.png", "coverage_vs_hand_eye.png"):
        assert (out / png).stat().st_size > 1000 and f"({png})" in report
    strict = write_sweep_report(out, target_rmse_mm=0.01).read_text()
    assert "No settings met it on every seed" in strict


def test_the_pareto_front_keeps_only_undominated_points():
    times = [1.0, 2.0, 3.0, 2.5, 4.0]
    errors = [3.0, 2.0, 2.5, 1.0, 0.5]
    assert pareto_front(np.array(times), np.array(errors)).tolist() == [0, 1, 3, 4]


@pytest.mark.parametrize("doc, message", [
    ({"preset": "ci", "axes": {"seed": [0]}, "workers": 2}, "unknown key"),
    ({"preset": "ci", "axes": {"colour": ["red"]}}, "unknown axis colour"),
    ({"preset": "ci", "axes": {"seed": []}}, "axis seed is"),
    ({"preset": "ci", "axes": {}}, "at least one"),
    ({"preset": "ci", "axes": {"strategy": ["spiral"]}}, "unknown strategy 'spiral'"),
    ({"preset": "fast", "axes": {"seed": [0]}}, "unknown preset 'fast'"),
    ({"preset": "ci", "axes": {"mode": ["walk"]}}, "mode 'walk'"),
    ({"preset": "ci", "axes": {"n_views": [0]}}, "n_views must be"),
])
def test_a_bad_grid_is_refused_before_anything_runs(doc, message):
    with pytest.raises(CellError, match=message):
        SweepGrid.from_dict(doc)


def test_a_grid_file_is_read_as_toml(tmp_path):
    path = tmp_path / "grid.toml"
    path.write_text('preset = "ci"\ntimeout_s = 60\n[axes]\nstrategy = ["orbit", "hemisphere"]\nseed = [0, 1]\n')
    grid = SweepGrid.from_file(path)
    assert len(grid.cells()) == 4 and grid.timeout_s == 60
    assert grid.episode_config(grid.cells()[3]).capture.strategy.name == "hemisphere"
    path.write_text("preset = ")
    with pytest.raises(CellError, match="not valid TOML"):
        SweepGrid.from_file(path)


def test_a_cluster_that_does_not_answer_is_refused_before_any_episode(tmp_path):
    with pytest.raises(CellError, match="does not answer"):
        run_sweep(SweepGrid.from_dict({"preset": "ci", "axes": {"seed": [0]}}), tmp_path / "s",
                  SweepOptions(address="127.0.0.1:1"))
    assert not (tmp_path / "s" / "episodes").exists()
