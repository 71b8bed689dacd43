"""The ``cell`` command line: one subcommand per job, arguments generated from typed signatures."""

from __future__ import annotations

import functools
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Literal

import numpy as np
import tyro
from rich.console import Console
from rich.table import Table

from cell.errors import CellError
from cell.sensors.scanner import ScannerSpec
from cell.sim.paths import DEFAULT_SCENE, KNOWN_SCENES
from weldmap.errors import WeldmapError, run_command
from weldmap.io.progress import StageProgress

MIN_VIEWS_WITH_TAGS = 3  # views that see 4+ tags, for a metric scale with some redundancy


def render(scene: Path = DEFAULT_SCENE, out: Path = Path("recordings/render"),
           width: int = 1920, height: int = 1080, hfov_deg: float = 66.0) -> None:
    """Move the arm to a few views of the part and write RGB, depth, weld mask and overlay PNGs.

    Args:
        scene: scene folder (scene.xml, workpiece.xml, seam.csv, markers.json).
        out: folder for the PNGs and cameras.json.
        width: image width in pixels.
        height: image height in pixels.
        hfov_deg: horizontal field of view in degrees.
    """
    from cell.capture.preview import render_preview
    from cell.capture.session import COMPLETION_RECORD, INCOMPLETE_RECORD
    from cell.sim.camera_tool import CameraSpec
    from cell.sim.scene import load_cell

    if any((out / record).is_file() for record in (COMPLETION_RECORD, INCOMPLETE_RECORD)):
        raise CellError(f"{out} is a capture folder: rendering there would replace its cameras.json; choose "
                        "another --out")
    cell = load_cell(scene, CameraSpec(width_px=width, height_px=height, horizontal_fov_deg=hfov_deg))
    views, written = render_preview(cell, out)
    K = cell.camera.intrinsics().K
    print(f"camera intrinsics (OpenCV, {width}x{height} px, pixel centres at integers):")
    print(np.array2string(K, precision=3, suppress_small=True))
    for view in views:
        state = "rendered" if view.q is not None else "not reachable, skipped"
        print(f"  view {view.name:6s} {state}")
    print(f"wrote {len(written)} images and cameras.json to {out}")


def capture(out: Path, preset: Literal["ci", "default", "paper"] = "default",
            scene: Path | None = None, strategy: Literal["orbit", "hemisphere", "seam_aware"] | None = None,
            n_views: int | None = None, mode: Literal["stop", "fly"] | None = None,
            camera: Literal["realistic", "ideal"] | None = None, seed: int | None = None,
            stereo_baseline_m: float | None = None) -> None:
    """Simulate a photo session and write a capture folder (images, cameras.json, poses.json, gt/).

    Args:
        out: capture folder to write.
        preset: ci (14 views and a stereo partner beside each, 960x540), default (24 and their partners,
            1920x1080) or paper (68 views, no partners, 1920x1080).
        scene: scene folder (default: the preset's).
        strategy: viewpoint strategy (default: the preset's).
        n_views: views to plan (default: the preset's).
        mode: stop (settle, then expose) or fly (expose while moving).
        camera: realistic (distortion, noise, JPEG) or ideal (pinhole, lossless PNG).
        seed: seeds every random choice.
        stereo_baseline_m: add a partner view this far beside every view (pairs for dense stereo).
    """
    from cell.capture.config import CAPTURE_PRESETS
    from cell.capture.session import capture as run_capture

    config = CAPTURE_PRESETS[preset]
    strategy_config = config.strategy
    if strategy is not None:
        strategy_config = replace(strategy_config, name=strategy)
    if n_views is not None:
        strategy_config = replace(strategy_config, n_views=n_views)
    if stereo_baseline_m is not None:
        strategy_config = replace(strategy_config, stereo_baseline_m=stereo_baseline_m)
    overrides = {k: v for k, v in dict(scene=scene, mode=mode, camera=camera, seed=seed).items() if v is not None}
    config = replace(config, strategy=strategy_config, **overrides)
    with StageProgress() as progress:
        summary = run_capture(config, out, progress=progress.update)
    table = Table(title=f"capture {out}")
    for key in ("n_views_planned", "n_views_reachable", "n_views_captured", "n_views_with_4_tags",
                "acquisition_time_s", "max_tracking_error_rad", "wall_time_s"):
        value = summary.get(key)
        table.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value))
    Console().print(table)
    for view in summary["views"]:
        if view["status"] != "captured":
            print(f"  {view['name']}: {view['status']}: {view['reason']}")
    if summary["n_views_with_4_tags"] < MIN_VIEWS_WITH_TAGS:
        print(f"warning: only {summary['n_views_with_4_tags']} views see 4 or more AprilTags; the metric scale "
              f"needs at least {MIN_VIEWS_WITH_TAGS}: use more views, a larger radius or lower elevations",
              file=sys.stderr)


def dataset(out: Path, scenes: tuple[Path, ...] = KNOWN_SCENES, n_train: int = 400, n_val: int = 40,
            n_test: int = 60, n_test_unseen: int = 40, width: int = 960, height: int = 540, supersample: int = 2,
            seed: int = 0, workers: int = 1, family_parts: int = 0, families: tuple[str, ...] = (),
            part_texels_per_mm: float = 2.0) -> None:
    """Render a randomized weld-segmentation dataset (images and 0/255 masks per split).

    Args:
        out: dataset folder (train/, val/, test/, test_unseen/, dataset.json).
        scenes: scene folders to render; the samples are spread over them and the family parts.
        n_train: training samples.
        n_val: validation samples.
        n_test: held-out test samples, drawn like training.
        n_test_unseen: held-out samples from ranges training never sees (farther, coloured light).
        width: image width.
        height: image height.
        supersample: render at this many times width x height through the camera and reduce by area, as
            the segment stage reduces a 1920x1080 capture (1: store the render as the camera encoded it).
        seed: seeds every draw; splits use disjoint streams.
        workers: render in this many processes (the samples are the same as with one).
        family_parts: random members of the part families (seeds 0 .. N-1, never a benchmark's) made
            into scenes under OUT/parts/ and rendered beside SCENES.
        families: the families those parts come from (default: all).
        part_texels_per_mm: texture density of the family parts' scenes.
    """
    from cell.capture.dataset import DatasetConfig, generate_dataset

    config = DatasetConfig(scenes=tuple(scenes), width_px=width, height_px=height, n_train=n_train, n_val=n_val,
                           n_test=n_test, n_test_unseen=n_test_unseen, supersample=supersample, seed=seed,
                           family_parts=family_parts, families=tuple(families), part_texels_per_mm=part_texels_per_mm)
    with StageProgress() as progress:
        card = generate_dataset(config, out, progress=progress.update, workers=workers)
    print(f"wrote {sum(card['counts'].values())} samples to {out}: {card['counts']}")


def validate_scan(path: tyro.conf.Positional[Path], scene: Path = DEFAULT_SCENE,
                  standoff_m: float = ScannerSpec.standoff_m, range_m: float = ScannerSpec.range_m,
                  line_length_m: float = ScannerSpec.line_length_m,
                  points_per_profile: int = ScannerSpec.points_per_profile, seed: int = 0) -> None:
    """Check a scan path (scan_path.json, from weldmap plan-scan or elsewhere) against a scene's true seam.

    The scanner is placed at every pose (the robot parked) and ray-casts its profiles; the
    coverage is the share of the scene's visible seam that passed through the laser line.

    Args:
        path: scan_path.json with poses T_marker_scanner in the marker (workpiece) frame.
        scene: scene folder whose seam.csv is the truth.
        standoff_m: scanner standoff.
        range_m: measuring range around the standoff.
        line_length_m: laser line length at the standoff.
        points_per_profile: points per profile.
        seed: seeds the sensor noise.
    """
    from cell.scan.validation import scan_report
    from cell.sim.scene import load_cell

    spec = ScannerSpec(standoff_m=standoff_m, range_m=range_m, line_length_m=line_length_m,
                       points_per_profile=points_per_profile)
    result, scan = scan_report(load_cell(scene), scene, path, spec, rng=np.random.default_rng(seed))
    print(f"{result.n_profiles} profiles ({result.n_empty_profiles} empty), {len(result.points_workpiece_m)} points; "
          f"coverage of the visible seam {result.coverage:.3f}")
    if result.refined_rmse_mm is not None:
        print(f"refined seam: {len(result.refined_seam_m)} bead points, RMSE {result.refined_rmse_mm:.3f} mm "
              "against the scene's seam")
    print(f"scan {scan['duration_s']:.1f} s against {scan['full_scan_s']:.0f} s for a raster of the part's "
          f"{scan['full_scan_area_m2'] * 1e4:.0f} cm^2 with the same scanner and speed: effort ratio "
          f"{scan['effort_ratio_vs_full_scan']:.3f}")


def export_urscript(path: tyro.conf.Positional[Path], scene: Path = DEFAULT_SCENE,
                    out: Path | None = None) -> None:
    """Write a URScript program (movej/movel) that runs a scan path on the scene's UR robot.

    Args:
        path: scan_path.json (poses in the marker frame, which is the scene's workpiece frame).
        scene: scene folder: where the robot's base is against the workpiece.
        out: script file (default: scan_path.script beside the path).
    """
    from cell.scan.urscript import program_for_scan_path

    text, n_passes, n_poses = program_for_scan_path(path, scene)
    target = out or Path(path).with_name("scan_path.script")
    target.write_text(text)
    print(f"wrote {target}: {n_passes} passes, {n_poses} movel poses; not yet checked "
          "against the robot's reach (run the scan in the twin for that)")


def episode(out: Path, preset: Literal["ci", "default", "paper"] = "default", scene: Path | None = None,
            strategy: Literal["orbit", "hemisphere", "seam_aware"] | None = None, seed: int | None = None,
            error_budget: bool = True, scan_execution: Literal["robot", "placed"] = "robot",
            scan_untrusted: bool = False, config: Path | None = None, tree_help: bool = False,
            tree: tyro.conf.Suppress[tuple[str, ...]] = ()) -> None:
    """Run an episode: capture, reconstruct, segment, localize, plan the scan, check it, evaluate.

    Writes config.json, metrics.json, report.md and episode.rrd into OUT; re-running into the
    same folder resumes it (finished stages are skipped). With --config, the episode another
    run's config.json describes, into a new OUT. Every option of the configuration tree that
    config.json holds is a flag as well, set over the preset's (or --config's) value:
    --SECTION.OPTION VALUE, for example --segment.backend torch, --capture.strategy.n-views 12,
    --localize.lifting depth (--tree-help lists them all).

    Args:
        out: run folder (capture/, reconstruction/, masks/, seam.json, scan_path.*, metrics.json, ...).
        preset: ci, default or paper (the capture presets).
        scene: scene folder (default: the preset's).
        strategy: view planning strategy (default: the preset's).
        seed: seeds the capture and the scanner noise.
        error_budget: also localize with oracle poses, depth and masks for the report's error budget.
        scan_execution: robot (the simulated robot runs the scan, as `cell scan`) or placed (the
            scanner alone at every planned pose, robot parked: a quicker check of the path).
        scan_untrusted: scan seams the localization does not trust as well (without it they are left
            out, and a map with no trusted seam stops the episode at scan_plan, naming why).
        config: an episode's config.json: run exactly that episode (the other options above are then
            ignored; the tree's flags still apply).
        tree_help: list every option of the configuration tree, with the chosen preset's values, and stop.
    """
    from cell.episode.config import EpisodeConfig
    from cell.episode.run import run_episode

    if config is not None:
        if not config.is_file():
            raise CellError(f"--config {config} does not exist: give an episode's RUN/config.json")
        try:
            doc = json.loads(config.read_text())
        except json.JSONDecodeError as err:
            raise CellError(f"{config} is not valid JSON: {err}") from err
        chosen = EpisodeConfig.from_json(doc, str(config))
        preset = chosen.preset
    else:
        chosen = EpisodeConfig.from_preset(preset, scene=scene, seed=seed, strategy=strategy,
                                           error_budget=error_budget, scan_execution=scan_execution,
                                           scan_untrusted=scan_untrusted)
    if tree or tree_help:
        chosen = tyro.cli(EpisodeConfig, default=chosen, args=["--help"] if tree_help else list(tree),
                          prog="cell episode", description="The configuration tree of `cell episode`: "
                          "each option as a flag, its default the chosen preset's (or --config's) value.")
    with Console().status("episode") as status:
        metrics = run_episode(chosen, out, progress=lambda stage: (status.update(f"[bold]{stage}[/bold]"),
                                                                   print(f"[{stage}]", flush=True)))
    table = Table(title=f"episode {out} ({preset})")
    table.add_column("metric")
    table.add_column("value", justify="right")
    scan = metrics["scan"]
    rows = [("views captured / planned", f"{metrics['n_views_captured']} / {metrics['n_views_planned']}"),
            ("camera centre error", f"{metrics['reconstruction']['camera_center_error_mm']:.2f} mm"),
            ("segmentation IoU", f"{metrics['segmentation']['iou']:.3f}"),
            ("seam RMSE", "-" if metrics["seam"]["rmse_mm"] is None else f"{metrics['seam']['rmse_mm']:.2f} mm"),
            ("seam completeness / precision", f"{metrics['seam']['completeness']:.3f} / "
             f"{metrics['seam']['precision'] or 0:.3f}"),
            ("scan coverage", f"{scan['coverage']:.3f}"),
            ("refined seam RMSE", "-" if scan["refined_rmse_mm"] is None else f"{scan['refined_rmse_mm']:.3f} mm"),
            ("scan effort vs full raster", f"{scan['effort_ratio_vs_full_scan']:.3f}"),
            ("scan collision-free / within joint limits",
             f"{not scan['collision']} / {scan['within_joint_limits']}" if "collision" in scan else "robot parked"),
            ("total wall time", f"{metrics['stage_wall_s']['total']:.0f} s")]
    for name, value in rows:
        table.add_row(name, value)
    Console().print(table)
    print(f"wrote {Path(out) / 'metrics.json'}, {Path(out) / 'report.md'} and {Path(out) / 'episode.rrd'} "
          f"(`cell view {out}`); scan executed by {scan['executed_by']}")


def scan(run: tyro.conf.Positional[Path], scene: Path = DEFAULT_SCENE, seed: int = 0,
         max_segments: int | None = None) -> None:
    """Execute RUN/scan_path.json on the simulated robot: IK along every pass on one branch
    (varied where the plan has no clear solution, split where needed, all reported),
    collision-free transitions (OMPL RRT-Connect), ruckig timing, MuJoCo servos, and laser
    profiles from where the arm really holds the scanner. Writes RUN/scan_execution/.

    Args:
        run: run folder with scan_path.json (from `weldmap plan-scan` or an episode).
        scene: the scene the path is for.
        seed: seeds IK restarts, the planner and the scanner noise.
        max_segments: only the first segments of the path.
    """
    from cell.scan.execute import ScanExecutionOptions
    from cell.scan.run import run_scan

    report = run_scan(run, scene, ScanExecutionOptions(seed=seed), max_segments=max_segments)
    for issue in report["issues"]:
        print(f"  {issue}")
    print(f"coverage {report['coverage']:.3f}, refined seam RMSE "
          f"{report['refined_rmse_mm'] if report['refined_rmse_mm'] is None else round(report['refined_rmse_mm'], 3)} mm, "
          f"scanning {report['scan_time_s']:.1f} s of {report['duration_s']:.1f} s, effort ratio "
          f"{report['effort_ratio_vs_full_scan']:.3f}, smallest clearance {report['min_clearance_mm']:.1f} mm "
          f"({report['min_clearance_pair']}), within joint limits: {report['within_joint_limits']}; "
          f"wrote {Path(run) / 'scan_execution'}")


def view(run: tyro.conf.Positional[Path], web: bool = False, port: int = 9090) -> None:
    """Open an episode's recording (RUN/episode.rrd, or an .rrd file) in the rerun viewer.

    Without a display (no DISPLAY or WAYLAND_DISPLAY), or with --web, rerun's web viewer is
    served on localhost instead; the command says which, and where.

    Args:
        run: run folder or .rrd file.
        web: serve the web viewer even where a display exists.
        port: the web viewer's port.
    """
    from cell.viz.viewing import open_recording

    open_recording(run, web=web, port=port)


def sweep(grid: Path, out: Path, address: str | None = None, workers: int | None = None) -> None:
    """Run every episode of a grid (TOML or JSON; see cell/sweep/grid.py) as Ray tasks.

    Without --address a local Ray instance is started with one worker per core (or --workers);
    with it the sweep joins that cluster. Re-running skips finished episodes and retries
    failed ones. Writes OUT/episodes/<id>/, OUT/results.parquet and OUT/results.csv.

    Args:
        grid: the grid file.
        out: sweep folder.
        address: a Ray cluster ("auto", "host:port", "ray://host:port").
        workers: episodes at once on the local instance.
    """
    from rich.live import Live

    from cell.sweep.grid import SweepGrid
    from cell.sweep.run import SweepOptions, run_sweep

    options = SweepOptions(address=address, workers=workers)
    parsed = SweepGrid.from_file(grid)  # every error in the grid is found before Ray starts

    with Live("starting", refresh_per_second=2) as live:
        rows = run_sweep(parsed, out, options,
                         progress=lambda counts: live.update(_progress_line(counts)))
    _print_results(out, rows)


def _progress_line(counts: dict) -> str:
    return (f"{counts['done']} done, {counts['running']} running, {counts['queued']} queued, "
            f"{counts['failed']} failed, {counts['skipped']} already finished (of {counts['total']})")


def _print_results(out: Path, rows: list[dict]) -> None:
    failed = [r for r in rows if r["status"] != "done"]
    print(f"wrote {Path(out) / 'results.parquet'} and results.csv: {len(rows)} episodes, {len(failed)} failed"
          + "".join(f"\n  {r['episode']}: {r['error']}" for r in failed))


def benchmark(out: Path, parts: int = 20, seed: int = 0, families: tuple[str, ...] | None = None,
              preset: Literal["ci", "default", "paper"] = "ci", address: str | None = None, workers: int | None = None,
              timeout_s: float = 1800.0, texels_per_mm: float = 4.0, scene_checks: bool = True,
              shop_marks: int = 0, unasked_welds: int = 0) -> None:
    """The generalization benchmark: the episode on PARTS random parts of every family, never seen
    in training (seeds from the evaluation range), as Ray tasks like `cell sweep`.

    Each part's scene is made as `cell scene random` makes it, then the episode runs. Re-running
    skips finished parts and retries failed ones. Writes OUT/scenes/, OUT/episodes/,
    OUT/results.parquet, OUT/results.csv and OUT/benchmark.md (targets, families, parts, plots,
    failures with their stage).

    Args:
        out: benchmark folder.
        parts: how many parts; they cycle over the families, so 10 or more cover every one.
        seed: the benchmark's seed: it orders the families and picks the parts' seeds.
        families: only these families (default: all).
        preset: the episode preset.
        address: a Ray cluster ("auto", "host:port", "ray://host:port").
        workers: episodes at once on the local instance.
        timeout_s: per part, its scene included.
        texels_per_mm: texture density of the parts' scenes.
        scene_checks: check each part's scene as it is made (a failed check fails the part at "scene").
        shop_marks: soapstone lines, labels and paint strokes painted on each part: look-alikes of a weld,
            to measure that the seams found along them are flagged as not trustworthy.
        unasked_welds: on each part, up to this many of its welds (always leaving one) left out of the drawing
            and the truth: real welds not asked for, whose seams must be flagged (t_joint and curved_bracket
            have two).
    """
    from rich.live import Live

    from cell.authoring.families import FAMILIES
    from cell.sweep.benchmark import BenchmarkRequest, run_benchmark
    from cell.sweep.benchmark_report import write_benchmark_report
    from cell.sweep.run import SweepOptions

    request = BenchmarkRequest(n_parts=parts, seed=seed, families=tuple(families or FAMILIES), preset=preset,
                               timeout_s=timeout_s, part_texels_per_mm=texels_per_mm, scene_checks=scene_checks,
                               shop_marks=shop_marks, unasked_welds=unasked_welds)
    options = SweepOptions(address=address, workers=workers)
    with Live("starting", refresh_per_second=2) as live:
        rows = run_benchmark(request, out, options, progress=lambda counts: live.update(_progress_line(counts)))
    _print_results(out, rows)
    print(f"wrote {write_benchmark_report(out)}")


def sweep_report(out: tyro.conf.Positional[Path], target_rmse_mm: float = 1.0) -> None:
    """Plots and a Markdown summary of a sweep (OUT/sweep_report.md), naming the fastest
    settings that meet the target seam accuracy on every seed.

    Args:
        out: sweep folder of `cell sweep`.
        target_rmse_mm: the seam accuracy asked for.
    """
    from cell.sweep.report import write_sweep_report

    print(f"wrote {write_sweep_report(out, target_rmse_mm)}")


def scene_new(part: Path, seam: Path, out: Path, bead: Path | None = None,
              units: Literal["mm", "cm", "m", "in"] = "mm", placement: Literal["as_drawn", "stable"] = "as_drawn",
              yaw_deg: float = 0.0, offset_mm: tuple[float, float] = (0.0, 0.0),
              finish: Literal["mill_scale", "ground", "brushed", "primer", "galvanized",
                                                    "stainless", "rusty"] = "mill_scale",
              seed: int = 0, leg_mm: float | None = None, butt_width_mm: float | None = None,
              crown_mm: float | None = None, texels_per_mm: float = 4.0, checks: bool = True,
              shop_marks: int = 0, unasked_welds: int = 0) -> None:
    """Make a scene folder from a part mesh and its seam: the part placed on the table, a bead
    generated along the seam (unless --bead gives one), textures, collision proxies, marker
    sheets, seam.csv, seam_prior.json and a README with the checks' results.

    Args:
        part: the part: STL, OBJ, PLY, OFF, GLB/GLTF (or STEP with build123d installed).
        seam: CSV seam_id,x,y,z: the weld drawing's joint line(s) in the part's frame and units.
        out: the scene folder to create (it must not exist).
        bead: a bead mesh in the part's frame and units, instead of a generated bead.
        units: units of the part, the seam and the bead.
        placement: as_drawn (the CAD frame's z up) or stable (the face it most probably rests on).
        yaw_deg: turn about the vertical before centring on the table.
        offset_mm: shift (x, y) from the table's centre after centring, mm (room for a fixture or clamps).
        finish: the part's surface finish.
        seed: seeds the bead's variation and every texture.
        leg_mm: fillet leg (default 6 mm).
        butt_width_mm: butt bead width (default 8 mm).
        crown_mm: fillet convexity or butt crown (defaults 0.8 and 1.8 mm).
        texels_per_mm: the part's texture density.
        checks: render the scene and check it (tags, weld mask, reach).
        shop_marks: soapstone guide lines, labels and paint strokes painted on the part (none is a weld).
        unasked_welds: up to this many of the seams, the last ones (always leaving one), get their beads but stay
            out of seam.csv and seam_prior.json: welds the drawing does not ask for.
    """
    from cell.authoring.bead import BeadSpec
    from cell.authoring.part_import import Placement
    from cell.authoring.scene_new import SceneRequest, generate_scene

    bead_spec = BeadSpec()
    if leg_mm is not None:
        bead_spec = replace(bead_spec, fillet_leg_m=leg_mm / 1000)
    if butt_width_mm is not None:
        bead_spec = replace(bead_spec, butt_half_width_m=butt_width_mm / 2000)
    if crown_mm is not None:
        bead_spec = replace(bead_spec, fillet_convexity_m=crown_mm / 1000, butt_crown_m=crown_mm / 1000)
    if not texels_per_mm > 0:
        raise CellError(f"--texels-per-mm must be positive, got {texels_per_mm}")
    remake = (f"cell scene new --part source/{part.name} --seam source/{seam.name} --out NEW"
              + (f" --bead source/{bead.name}" if bead is not None else "")
              + f" --units {units} --placement {placement} --yaw-deg {yaw_deg:g}"
              + f" --offset-mm {offset_mm[0]:g} {offset_mm[1]:g} --finish {finish} --seed {seed}"
              + "".join(f" --{flag} {value:g}" for flag, value in (("leg-mm", leg_mm), ("butt-width-mm", butt_width_mm),
                                                                   ("crown-mm", crown_mm)) if value is not None)
              + f" --texels-per-mm {texels_per_mm:g}" + (f" --shop-marks {shop_marks}" if shop_marks else "")
              + (f" --unasked-welds {unasked_welds}" if unasked_welds else ""))
    on_table = Placement(mode=placement, yaw_deg=yaw_deg, offset_xy_m=(offset_mm[0] / 1000, offset_mm[1] / 1000))
    request = SceneRequest(part=part, seam=seam, out=out, bead=bead, units=units, placement=on_table,
                           finish=finish, seed=seed,
                           bead_spec=bead_spec, part_texels_per_m=texels_per_mm * 1000, checks=checks, remake=remake,
                           shop_marks=shop_marks, unasked_welds=unasked_welds)
    with Console().status(f"generating {out}"):
        summary = generate_scene(request)
    _print_scene(out, summary)


def _print_scene(out: Path, summary) -> None:
    """The checks' table and a line on what was written; a warning naming the checks that failed."""
    table = Table(title=f"scene {out}")
    table.add_column("check")
    table.add_column("result")
    table.add_column("passed")
    for name, check in summary.checks.items():
        table.add_row(name, check["value"], "yes" if check["passed"] else "[red]NO[/red]")
    if summary.checks:
        Console().print(table)
    seams = "; ".join(f"seam {s['seam_id']}: {s['bead']}, {s['length_mm']} mm" for s in summary.seams)
    print(f"wrote {out} ({seams}) in {summary.seconds['total']:.0f} s; see {Path(out) / 'README.md'}")
    failed = [name for name, check in summary.checks.items() if not check["passed"]]
    if failed:
        print(f"warning: {out}: checks not passed: {', '.join(failed)}", file=sys.stderr)


def scene_random(family: str, out: Path, seed: int = 0, checks: bool = True, texels_per_mm: float = 4.0,
                 shop_marks: int = 0, unasked_welds: int = 0) -> None:
    """Make a scene of a random member of a part family (or of every family with --family all),
    by the same path as `cell scene new`; the same seed gives the same files.

    Args:
        family: plate_butt, t_joint, lap_joint, outside_corner, tube_butt, pipe_butt, pipe_on_plate,
            set_on_branch, flange_on_pipe, curved_bracket, or all.
        out: the scene folder to create; with --family all, the folder that gets one scene per family
            (FAMILY_SEED).
        seed: draws the part's dimensions, its finish and its bead.
        checks: render the scene and check it (tags, weld mask, reach).
        texels_per_mm: the part's texture density.
        shop_marks: soapstone guide lines, labels and paint strokes painted on the part (none is a weld).
        unasked_welds: up to this many of the part's welds (always leaving one) stay out of seam.csv and
            seam_prior.json: welds the drawing does not ask for.
    """
    from cell.authoring.families import FAMILIES
    from cell.authoring.scene_new import SceneRequest
    from cell.authoring.scene_random import generate_random_scene

    if family != "all" and family not in FAMILIES:
        raise CellError(f"unknown part family {family!r}; families: {', '.join(FAMILIES)}, or all")
    if not texels_per_mm > 0:
        raise CellError(f"--texels-per-mm must be positive, got {texels_per_mm}")
    targets = ([(f, Path(out) / f"{f}_{seed}") for f in FAMILIES] if family == "all" else [(family, Path(out))])
    if family == "all":
        Path(out).mkdir(parents=True, exist_ok=True)
    failed = []
    for name, target in targets:
        template = SceneRequest(part=Path(), seam=Path(), out=target, part_texels_per_m=texels_per_mm * 1000,
                                checks=checks, shop_marks=shop_marks, unasked_welds=unasked_welds)
        try:
            with Console().status(f"generating {target}"):
                summary = generate_random_scene(name, seed, target, template)
        except CellError as err:
            if family != "all":
                raise
            # one family's failure leaves the others to be made; the command still fails at the end
            print(f"cell: error: {target}: {err}", file=sys.stderr)
            failed.append(name)
            continue
        _print_scene(target, summary)
    if failed:
        raise CellError(f"{len(failed)} of {len(targets)} families failed: {', '.join(failed)} (messages above)")


SCENE_COMMANDS = {"new": scene_new, "random": scene_random}


def scene() -> None:
    """Make scene folders: from a user's part (`cell scene new --part PART --seam SEAM.csv --out DIR`) or
    from a part family (`cell scene random --family F --seed N --out DIR`)."""
    # `main` hands `cell scene ...` to SCENE_COMMANDS; this entry only lists the group in `cell --help`
    tyro.extras.subcommand_cli_from_dict(SCENE_COMMANDS, args=["--help"], prog="cell scene")


def markers(out: Path, sheets: int = 2, spacing_mm: float = 360.0) -> None:
    """Write the marker sheets as printable A4 PDFs at exact scale, and the markers.json that
    describes them, for photographing a real part beside them (`weldmap run` on the photos).

    Args:
        out: folder for sheet_a.pdf, sheet_b.pdf, ... and markers.json (new or empty).
        sheets: how many sheets (15 tags each, ids counting from 0).
        spacing_mm: centre-to-centre distance of neighbouring sheets, in a row along y (the twin's
            layout: 360 mm, the part between them). Fix the sheets at this spacing, e.g. on one board.
    """
    from cell.authoring.marker_print import write_marker_print

    written = write_marker_print(out, n_sheets=sheets, spacing_m=spacing_mm / 1000)
    print(f"wrote {', '.join(str(p) for p in written)}; print at 100 % and check each page's scale bar; see "
          "docs/photo_guide.md for taking the photos")


def parse_keywords(function, args: list[str], prog: str | None = None, unknown: bool = False):
    """The keyword arguments tyro makes of a command line for function, without calling it; with
    unknown, also the arguments that none of function's parameters takes."""

    @functools.wraps(function)
    def keywords(**named):
        return named

    return tyro.cli(keywords, args=args, prog=prog, return_unknown_args=unknown)


COMMANDS = {"render": render, "capture": capture, "dataset": dataset, "validate-scan": validate_scan,
            "export-urscript": export_urscript, "episode": episode, "scan": scan, "view": view, "sweep": sweep,
            "sweep-report": sweep_report, "benchmark": benchmark, "scene": scene, "markers": markers}
"""The subcommands by name (``cell scene`` has its own: SCENE_COMMANDS)."""


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)

    def command() -> None:
        if argv[:1] == ["scene"]:
            tyro.extras.subcommand_cli_from_dict(SCENE_COMMANDS, args=argv[1:], prog="cell scene")
        elif argv[:1] == ["episode"]:
            # the flags of the configuration tree (--segment.backend ...) are the ones episode's own
            # signature does not know: they go to the tree, parsed against EpisodeConfig
            named, tree = parse_keywords(episode, argv[1:], prog="cell episode", unknown=True)
            episode(**{**named, "tree": tuple(tree)})
        else:
            tyro.extras.subcommand_cli_from_dict(COMMANDS, args=argv, prog="cell")

    return run_command("cell", command, (CellError, WeldmapError, ValueError))

if __name__ == "__main__":
    sys.exit(main())
