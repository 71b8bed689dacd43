"""Sweeps on a local Ray instance: a 4-episode grid on 2 workers gives 4 rows of metrics, a re-run
recomputes nothing, a lost worker and a failing episode are recorded without stopping the
sweep, the report names the fastest settings meeting the target; a bad grid or address is
refused before any runs. The episodes are probes (tests/cell/episode/probe_episode.py): the sweep's
bookkeeping is under test here, the episode itself in test_episode.py."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from cell.errors import CellError
from cell.sweep.grid import SweepGrid, episode_id
from cell.sweep.report import pareto_front, write_sweep_report
from cell.sweep.run import SweepOptions, run_sweep

from ...conftest import DEFAULT_SCENE
from ..episode.probe_episode import probe_acquisition_s, probe_rmse_mm, run_probe_episode

GRID = {"preset": "ci", "timeout_s": 300,
        "axes": {"scene": [str(DEFAULT_SCENE)], "n_views": [6, 12], "noise_scale": [1.0, 2.0], "seed": [0]}}
OPTIONS = SweepOptions(workers=2, episode=run_probe_episode)


@pytest.fixture(scope="module")
def probe_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "sweep"
    seen = []
    rows = run_sweep(SweepGrid.from_dict(GRID), out, OPTIONS, progress=seen.append)
    return out, rows, seen


def test_a_four_episode_sweep_has_a_row_of_metrics_per_episode(probe_sweep):
    import pandas as pd

    out, rows, seen = probe_sweep
    assert len(rows) == 4 and all(r["status"] == "done" for r in rows), [r["error"] for r in rows]
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 4 and set(table["grid.n_views"]) == {6, 12} and set(table["grid.noise_scale"]) == {1.0, 2.0}
    for _, row in table.iterrows():
        assert row["seam.rmse_mm"] == pytest.approx(probe_rmse_mm(row["grid.n_views"], row["grid.noise_scale"]))
        assert row["acquisition_time_s"] == probe_acquisition_s(row["grid.n_views"])
    # every episode rendered its scene in a child of a Ray worker, with the driver's OpenGL backend
    assert (table["probe.rgb_std"] > 10).all() and (table["probe.weld_pixels"] > 100).all()
    assert set(table["probe.mujoco_gl"]) == {os.environ["MUJOCO_GL"]}
    assert len(pd.read_csv(out / "results.csv")) == 4
    assert seen[-1]["done"] == 4 and seen[-1]["failed"] == 0
    assert max(counts["running"] for counts in seen) <= 2 and max(counts["queued"] for counts in seen) >= 2


def test_a_rerun_recomputes_nothing(probe_sweep):
    out, rows, _ = probe_sweep
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("episodes/*/metrics.json")}
    seen = []
    again = run_sweep(SweepGrid.from_dict(GRID), out, OPTIONS, progress=seen.append)
    assert seen == [{"total": 4, "skipped": 4, "done": 0, "failed": 0, "running": 0, "queued": 0}]
    assert {p: p.stat().st_mtime_ns for p in out.glob("episodes/*/metrics.json")} == stamps
    assert [r["seam.rmse_mm"] for r in again] == [r["seam.rmse_mm"] for r in rows]


def test_a_lost_worker_and_a_failing_episode_are_rows_marked_failed(probe_sweep):
    out, _, _ = probe_sweep
    grid = SweepGrid.from_dict({**GRID, "axes": {**GRID["axes"], "noise_scale": [1.0, 2.0, 3.0]}})
    new = [episode_id(c) for c in grid.cells() if c["noise_scale"] > 2.0]
    rows = run_sweep(grid, out, SweepOptions(workers=2, max_retries=1, episode=run_probe_episode,
                                             faults={new[0]: "crash_worker", new[1]: "raise"}))
    by_name = {r["episode"]: r for r in rows}
    assert len(rows) == 6 and sum(r["status"] == "done" for r in rows) == 4
    assert by_name[new[0]]["status"] == "failed" and "worker lost" in by_name[new[0]]["error"]
    assert by_name[new[1]]["status"] == "failed" and by_name[new[1]]["error"]
    status = json.loads((out / "episodes" / new[0] / "sweep_status.json").read_text())
    assert status["cell"] == next(c for c in grid.cells() if episode_id(c) == new[0])


def test_a_hanging_episode_is_stopped_at_its_timeout(tmp_path):
    grid = SweepGrid.from_dict({**GRID, "timeout_s": 10, "axes": {**GRID["axes"], "n_views": [6],
                                                                  "noise_scale": [1.0]}})
    name = episode_id(grid.cells()[0])
    rows = run_sweep(grid, tmp_path / "s", SweepOptions(workers=1, episode=run_probe_episode, faults={name: "hang"}))
    assert rows[0]["status"] == "timeout" and "within 10 s" in rows[0]["error"]


def test_a_failure_is_reported_as_raised_not_as_an_earlier_attempt_s_metrics(tmp_path):
    from cell.episode.run import EpisodeConfig
    from cell.sweep.run import run_supervised

    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.json").write_text(json.dumps({"failed_stage": "scan_plan", "error": "an earlier attempt's"}))
    status = run_supervised(EpisodeConfig.from_preset("ci", scene=DEFAULT_SCENE), str(run), 60, fault="raise",
                            episode=run_probe_episode)
    assert status["status"] == "failed" and status["error"] == "RuntimeError: injected fault"


def test_the_sweep_report_names_the_fastest_settings_meeting_the_target(probe_sweep):
    out, _, _ = probe_sweep
    # 6 views at noise 1 (0.6 mm, 18 s) is the fastest within 0.6 mm; within 0.4 mm only 12 views at noise 1
    report = write_sweep_report(out, target_rmse_mm=0.6).read_text()
    assert "## Best settings for a seam RMSE of 0.6 mm" in report
    assert "n_views 6, noise_scale 1 (acquisition 18.0 s, RMSE mean 0.60 mm" in report
    assert "n_views 12, noise_scale 1 (acquisition 36.0 s" in write_sweep_report(out, target_rmse_mm=0.4).read_text()
    assert "## Failed episodes" in report and "worker lost" in report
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
    ({"preset": "ci", "axes": {"seed": [0, -1]}}, "seed must be 0 or more"),
    ({"preset": "ci", "axes": {"scene": ["scenes/no_such_part"]}}, "not a scene folder"),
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


def test_no_workers_is_refused():
    with pytest.raises(CellError, match="workers must be at least 1"):
        SweepOptions(workers=0)


def test_a_cluster_that_does_not_answer_is_refused_before_any_episode(tmp_path):
    with pytest.raises(CellError, match="does not answer"):
        run_sweep(SweepGrid.from_dict({"preset": "ci", "axes": {"seed": [0]}}), tmp_path / "s",
                  SweepOptions(address="127.0.0.1:1"))
    assert not (tmp_path / "s" / "episodes").exists()
