"""A ci episode runs end to end, meets the seam figures, resumes without redoing its stages, and
leaves a report and a rerun recording that rerun's own tools read back; bad input is refused."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from cell.episode.run import STAGES, EpisodeConfig, run_episode
from cell.errors import CellError

from ...conftest import DEFAULT_SCENE

RERUN = str(Path(sys.executable).parent / "rerun")


@pytest.mark.slow
def test_ci_episode_localizes_and_plans_a_scan_that_covers_the_seam(ci_episode):
    config, run, metrics = ci_episode
    for key in ("n_views_planned", "n_views_captured", "acquisition_time_s", "reconstruction", "segmentation",
                "seam", "scan", "stage_wall_s"):
        assert key in metrics
    assert set(STAGES) | {"total"} == set(metrics["stage_wall_s"])
    assert metrics["seam"]["rmse_mm"] <= 1.0
    assert metrics["seam"]["completeness"] >= 0.95 and metrics["seam"]["precision"] >= 0.95
    # the scan, executed by the simulated robot: the acceptance of the scan guidance
    scan = metrics["scan"]
    assert scan["executed_by"].startswith("the simulated robot")
    # effort: the passes timed within the joints' acceleration and jerk limits against a raster
    # timed without them (a lower bound), 0.16-0.20 over this part's ci runs
    executed = json.loads((run / "scan_execution" / "executed_scan.json").read_text())
    assert scan["coverage"] >= 0.99, (f"coverage {scan['coverage']:.3f} with the seam's completeness "
                                      f"{metrics['seam']['completeness']:.3f}; the execution's issues: {executed['issues']}")
    assert scan["effort_ratio_vs_full_scan"] <= 0.3
    assert not scan["collision"] and scan["min_clearance_mm"] > 0 and scan["within_joint_limits"]
    assert scan["refined_rmse_mm"] <= 0.15  # the bead in the laser profiles: 0.03-0.11 mm over this part's ci runs
    # the profiles the refined seam keeps: where a tilt was needed, the pass goes back to the plan
    assert scan["refined_completeness"] >= 0.8, executed["issues"]
    assert json.loads((run / "config.json").read_text())["preset"] == "ci"
    # the robot program of the planned scan, as a real cell would run it
    from cell.scan.urscript import check_urscript

    script = (run / "scan_path.script").read_text()
    assert script.count("movel(") >= 10 and check_urscript(script) == []
    # resuming skips every stage: only the evaluation runs again, with the same result
    started = time.perf_counter()
    again = run_episode(config, run)
    assert time.perf_counter() - started < 0.5 * metrics["stage_wall_s"]["total"]
    assert again["seam"] == metrics["seam"] and again["stage_wall_s"] == metrics["stage_wall_s"]


@pytest.mark.slow
def test_the_recording_verifies_and_holds_the_seams_cameras_and_scan_path(ci_episode):
    _, run, _ = ci_episode
    rrd = run / "episode.rrd"
    verify = subprocess.run([RERUN, "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert verify.returncode == 0, verify.stderr
    printed = subprocess.run([RERUN, "rrd", "print", str(rrd)], capture_output=True, text=True, check=True).stdout
    entities: dict[str, str] = {}  # entity path: the columns of all its chunks
    for match in re.finditer(r" - (/\S+) - data columns: \[(.*)\]", printed):
        entities[match.group(1)] = entities.get(match.group(1), "") + " " + match.group(2)
    root = "/world/table/workpiece"
    assert "LineStrips3D" in entities[f"{root}/weldmap/seam/0"] and "Points3D" in entities[f"{root}/weldmap/seam/0/error"]
    assert "LineStrips3D" in entities[f"{root}/truth/seam"]
    assert "LineStrips3D" in entities[f"{root}/weldmap/scan/path"]
    cameras = {p for p in entities if re.fullmatch(rf"{root}/weldmap/cameras/view_\d+", p)}
    n_registered = json.loads((run / "metrics.json").read_text())["reconstruction"]["n_registered"]
    assert len(cameras) == n_registered
    assert any("Pinhole" in entities[p] for p in cameras)
    # the robot moves along the capture: its wrist carries a transform over time, the joints are series
    assert any(p.endswith("/wrist_3_link") for p in entities)
    assert any(p.startswith("/robot/joints/position/") for p in entities)


def test_the_budget_localized_in_a_worker_process_gives_the_runs_own_seams(ci_episode, tmp_path, monkeypatch):
    import shutil

    import weldmap.budget
    from weldmap.budget import error_budget
    from weldmap.localization import LIFTING_METHODS

    config, done, _ = ci_episode
    budget = json.loads((done / "budget" / "budget.json").read_text())
    assert set(budget) == {"estimated", "oracle_poses", "oracle_depth", "oracle_masks", "oracle_all"}
    # the true poses, depth and masks together leave the hybrid lifting (the default) nearer the truth
    assert budget["oracle_all"]["hybrid"]["rmse_mm"] < budget["estimated"]["hybrid"]["rmse_mm"]
    # the estimated variant localized again, in a worker process: the figures of the run's own seams
    run = tmp_path / "run"
    run.mkdir()
    for part in ("capture", "reconstruction", "masks"):
        (run / part).symlink_to(done / part)
    shutil.copytree(done / "localize", run / "localize")
    monkeypatch.setattr(weldmap.budget, "VARIANTS", {"estimated": ("estimated",) * 3})
    options = replace(config.localize, capture=run / "capture")
    own = error_budget(run / "capture", run, options, localized=True)  # as the episode's: read, not localized
    assert (run / "budget" / "estimated" / "localize").is_symlink()
    seams = (run / "localize" / "seam_hybrid.json").read_bytes()
    again = error_budget(run / "capture", run, options)
    assert not (run / "budget" / "estimated" / "localize").is_symlink()  # localized into its own folder
    assert (run / "localize" / "seam_hybrid.json").read_bytes() == seams  # not through the link
    for method in LIFTING_METHODS:
        for table in (own, again):
            assert json.dumps(table["estimated"][method], sort_keys=True) == \
                json.dumps(budget["estimated"][method], sort_keys=True), method


@pytest.mark.slow
def test_the_report_sets_the_run_against_the_paper_with_its_plots(ci_episode):
    _, run, metrics = ci_episode
    report = (run / "report.md").read_text()
    assert f"{metrics['seam']['rmse_mm']:.2f} mm | 4.2 mm" in report
    assert "## Error budget" in report and "oracle_depth" in report
    for png in ("seam_error.png", "stage_times.png", "seam_view.png"):
        assert (run / png).stat().st_size > 1000 and f"({png})" in report


@pytest.mark.parametrize("preset, strategy", [("ci", None), ("default", "seam_aware"), ("paper", "hemisphere")])
def test_a_config_json_reads_back_as_the_episode_that_wrote_it(preset, strategy, tmp_path):
    config = EpisodeConfig.from_preset(preset, scene=DEFAULT_SCENE, seed=3, strategy=strategy, error_budget=False,
                                       scan_execution="placed")
    (tmp_path / "config.json").write_text(json.dumps(config.to_json()))
    assert EpisodeConfig.from_json(json.loads((tmp_path / "config.json").read_text())) == config


def test_every_stage_option_is_in_the_config_and_reads_back(tmp_path):
    from weldmap.localization import LocalizeOptions
    from weldmap.scanplan import ScanPlanOptions

    config = replace(EpisodeConfig.from_preset("ci", scene=DEFAULT_SCENE, seed=4),
                     scan_plan=ScanPlanOptions(speed_m_s=0.03, smoothing_m=0.0),
                     localize=replace(LocalizeOptions(), lifting="depth"))
    doc = config.to_json()
    assert {"reconstruct", "segment", "localize", "scan_plan", "scan"} <= set(doc)
    assert doc["scan_plan"]["speed_m_s"] == 0.03 and doc["scan"]["seed"] == 4
    assert EpisodeConfig.from_json(json.loads(json.dumps(doc))) == config
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps(doc))
    with pytest.raises(CellError, match=r"holds another episode .*scan_plan\.speed_m_s"):
        run_episode(replace(config, scan_plan=ScanPlanOptions(smoothing_m=0.0)), run)


@pytest.mark.slow
def test_the_episodes_config_json_is_the_episode(ci_episode):
    config, run, _ = ci_episode
    # `cell episode --config RUN/config.json --out NEW` runs exactly this episode again
    assert EpisodeConfig.from_json(json.loads((run / "config.json").read_text())) == config


@pytest.mark.parametrize("edit, message", [
    (lambda doc: doc.pop("capture"), "not an episode's config.json"),
    (lambda doc: doc["capture"].update(colour="red"), "not an episode's config.json.*colour"),
    (lambda doc: doc["capture"]["strategy"].update(n_views=0), "n_views must be between"),
    # a misspelt stage option would run at its default without a word
    (lambda doc: doc["localize"]["trust"].update(min_support=2), r"unknown option\(s\) localize\.trust\.min_support"),
    (lambda doc: doc["scan_plan"].update(speed_m_s="fast"), r"scan_plan\.speed_m_s"),
])
def test_a_config_json_that_is_not_an_episodes_is_refused(edit, message, tmp_path, capsys):
    from cell.cli import main

    doc = EpisodeConfig.from_preset("ci", scene=DEFAULT_SCENE).to_json()
    edit(doc)
    (tmp_path / "config.json").write_text(json.dumps(doc))
    assert main(["episode", "--config", str(tmp_path / "config.json"), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and "Traceback" not in err, err
    assert not (tmp_path / "run").exists()


def test_every_option_of_the_tree_is_a_flag_over_the_preset_or_the_config_file(tmp_path, monkeypatch, capsys):
    import cell.episode.run
    from cell.cli import main

    ran = []

    def recorded(config, run, progress=None):
        ran.append(config)
        raise KeyboardInterrupt  # stops the command there: its config is what this test checks

    monkeypatch.setattr(cell.episode.run, "run_episode", recorded)
    flags = ["--segment.backend", "torch", "--capture.strategy.n-views", "12", "--scan-plan.speed-m-s", "0.03"]
    assert main(["episode", "--preset", "ci", "--seed", "5", "--out", str(tmp_path / "a"), *flags]) == 130
    config, preset = ran[-1], EpisodeConfig.from_preset("ci", seed=5)
    assert (config.segment.backend, config.capture.strategy.n_views, config.scan_plan.speed_m_s) == ("torch", 12, 0.03)
    assert replace(config, segment=preset.segment, capture=preset.capture, scan_plan=preset.scan_plan) == preset
    # over an episode's config.json
    (tmp_path / "config.json").write_text(json.dumps(replace(preset, seed=9).to_json()))
    assert main(["episode", "--config", str(tmp_path / "config.json"), "--out", str(tmp_path / "b"),
                 "--localize.lifting", "depth"]) == 130
    assert ran[-1].localize.lifting == "depth" and ran[-1].seed == 9
    capsys.readouterr()
    # a flag the tree does not have, or a value it refuses, is named; nothing runs
    for bad, named in ((["--segment.bakend", "torch"], "bakend"), (["--capture.strategy.n-views", "0"], "n_views")):
        try:
            code = main(["episode", "--preset", "ci", "--out", str(tmp_path / "c"), *bad])
        except SystemExit as exit:  # the command line's own parser stops with argparse's usage error
            code = exit.code
        assert code == 2
        err = capsys.readouterr().err
        assert named in err and "Traceback" not in err, err
    assert len(ran) == 2


def test_an_unknown_preset_or_strategy_is_refused():
    with pytest.raises(CellError, match="unknown preset 'fast'"):
        EpisodeConfig.from_preset("fast")
    with pytest.raises(CellError, match="unknown strategy 'spiral'"):
        EpisodeConfig.from_preset("ci", strategy="spiral")


def test_a_folder_of_another_episode_is_refused(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps(EpisodeConfig.from_preset("ci", seed=1).to_json()))
    with pytest.raises(CellError, match=r"holds another episode .*capture.*seed"):
        run_episode(EpisodeConfig.from_preset("ci", seed=2), run)


def test_a_failing_stage_is_named_in_metrics_and_keeps_what_was_made(tmp_path):
    run = tmp_path / "run"
    config = EpisodeConfig.from_preset("ci", scene=DEFAULT_SCENE)
    # a capture that claims to be finished but holds no images: the stage after it must fail
    (run / "capture" / "images").mkdir(parents=True)
    (run / "capture" / "capture.json").write_text("{}")
    with pytest.raises(Exception):
        run_episode(config, run)
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["failed_stage"] == "segment" and metrics["error"]
    assert (run / "capture" / "capture.json").is_file() and (run / "config.json").is_file()
    assert "failed in stage `segment`" in (run / "report.md").read_text()


@pytest.mark.slow
def test_a_changed_seam_map_is_planned_again_and_a_failure_keeps_the_figures_before_it(ci_episode, tmp_path):
    import shutil

    config, done, metrics = ci_episode
    run = tmp_path / "run"
    shutil.copytree(done, run, ignore=shutil.ignore_patterns("budget", "episode.rrd"))
    # another seam map than the one the scan was planned from: an empty one, which cannot be scanned
    seam = json.loads((run / "seam.json").read_text())
    (run / "seam.json").write_text(json.dumps({**seam, "seams": []}) + "\n")
    with pytest.raises(Exception, match="no seams"):
        run_episode(config, run)
    failed = json.loads((run / "metrics.json").read_text())
    assert failed["failed_stage"] == "scan_plan"
    # what the stages before it made is still evaluated: the same capture, reconstruction and masks
    for key in ("n_views_captured", "reconstruction", "segmentation"):
        assert failed[key] == metrics[key], key
    assert failed["seam"]["completeness"] == 0.0 and "scan" not in failed


@pytest.mark.slow
@pytest.mark.parametrize("stage, record, call_inside", [
    ("localize", "localize/localize.json", "weldmap.localization.extract_centerlines"),
    ("scan_plan", "scan_plan.json", "cell.scan.urscript.program_for_scan_path"),  # after scan_path.json is written
])
def test_an_episode_interrupted_in_a_stage_resumes_to_the_uninterrupted_figures(ci_episode, tmp_path, monkeypatch,
                                                                               stage, record, call_inside):
    import shutil

    config, done, metrics = ci_episode
    run = tmp_path / "run"
    shutil.copytree(done, run)
    (run / record).unlink()  # the stage began again, as after a change of its inputs

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(call_inside, interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_episode(config, run)
    assert not (run / record).exists()  # the stage is not taken for done
    later = {name: (run / name).stat().st_mtime_ns for name in ("scan.json", "episode.rrd")}
    monkeypatch.undo()
    resumed = run_episode(config, run)
    assert {k: v for k, v in resumed.items() if k != "stage_wall_s"} == \
        {k: v for k, v in metrics.items() if k != "stage_wall_s"}
    for name in ("seam.json", "scan_path.json", "scan_path.script"):
        assert (run / name).read_bytes() == (done / name).read_bytes(), name
    # the stages after it saw the same inputs, so they were not done again
    assert later == {name: (run / name).stat().st_mtime_ns for name in later}


def test_a_changed_seam_map_gets_a_new_recording_and_the_same_budget(ci_episode, tmp_path, monkeypatch):
    import shutil

    import cell.episode.run
    import cell.viz.recording
    import weldmap.budget

    config, done, _ = ci_episode
    run = tmp_path / "run"
    shutil.copytree(done, run)
    made = []
    monkeypatch.setattr(cell.viz.recording, "write_recording", lambda run, scene: made.append("recording"))
    monkeypatch.setattr(weldmap.budget, "error_budget", lambda *args, **kwargs: made.append("budget"))
    run_episode(config, run)
    assert made == []  # nothing changed: neither is made again
    # another seam map, the scan's stages left out: only what shows the seam is made again
    monkeypatch.setattr(cell.episode.run, "_stage_scan_plan", lambda run, config: None)
    monkeypatch.setattr(cell.episode.run, "_stage_scan", lambda config, run: None)
    seam = json.loads((run / "seam.json").read_text())
    seam["warnings"] = [*seam.get("warnings", []), "edited"]
    (run / "seam.json").write_text(json.dumps(seam) + "\n")
    run_episode(config, run)
    assert made == ["recording"]  # the budget depends on the capture, reconstruction and masks only


def test_a_config_json_written_before_an_option_existed_takes_its_default(tmp_path):
    config = EpisodeConfig.from_preset("ci", scene=DEFAULT_SCENE, seed=1)
    older = config.to_json()
    older.pop("scan_untrusted")  # as a folder made before the option was added holds it
    assert EpisodeConfig.from_json(older) == config
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps(older))
    with pytest.raises(CellError, match="holds another episode .*scan_untrusted"):
        run_episode(replace(config, scan_untrusted=True), run)  # not the default: another episode


def test_a_seam_map_of_untrusted_seams_stops_the_episode_before_the_robot_scans(ci_episode, tmp_path):
    import shutil

    config, done, _ = ci_episode
    run = tmp_path / "run"
    shutil.copytree(done, run, ignore=shutil.ignore_patterns("budget", "episode.rrd"))
    seam = json.loads((run / "seam.json").read_text())
    seam["seams"][0]["confidence"] = {**seam["seams"][0]["confidence"], "trusted": False,
                                      "reasons": ["2 views support it (at least 3)"]}
    (run / "seam.json").write_text(json.dumps(seam) + "\n")
    with pytest.raises(Exception, match="seam 0 .* not trustworthy: 2 views support it.*--force"):
        run_episode(config, run)
    failed = json.loads((run / "metrics.json").read_text())
    assert failed["failed_stage"] == "scan_plan" and failed["seam"]["untrusted_seams"] == 1
