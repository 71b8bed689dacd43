"""The ``weldmap`` command line: one subcommand per pipeline stage, each on files on disk."""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Literal

import tyro

from weldmap.errors import InputFileError, run_command
from weldmap.plan.options import ScanPlanOptions


def _merge_metrics(run: Path, block: str, values: dict) -> None:
    path = Path(run) / "metrics.json"
    metrics = json.loads(path.read_text()) if path.is_file() else {}
    metrics[block] = values
    path.write_text(json.dumps(metrics, indent=1) + "\n")


def reconstruct(capture: tyro.conf.Positional[Path], out: Path, markers: Path | None = None, no_pose_priors: bool = False,
                mapper: Literal["auto", "known_poses", "incremental", "global"] | None = None,
                refine_intrinsics: bool = False, dense_region: Literal["image", "welds"] = "image",
                no_pose_left_out: bool = False, overwrite: bool = False) -> None:
    """Reconstruct a capture folder in the metric AprilTag frame; writes OUT/reconstruction/.

    Args:
        capture: capture folder (images/, optionally cameras.json, poses.json, markers.json).
        out: run folder.
        markers: marker layout file (default: the capture's markers.json).
        no_pose_priors: match exhaustively even when poses.json exists.
        mapper: how the images are posed: known_poses (poses.json's, triangulated and adjusted), COLMAP's
            incremental or global mapper, or auto (known_poses where poses.json exists); default: the stage's.
        refine_intrinsics: refine focal length and distortion in bundle adjustment even where cameras.json
            gives them (they are refined anyway where there is no cameras.json).
        dense_region: where the depth maps are matched: the whole images, or only round the welds of
            OUT/masks/ (run `weldmap segment` first), the rest of each view at half that scale: the same
            seams for half the dense stereo's time.
        no_pose_left_out: leave out the images the mapper cannot register, even where poses.json gives
            their poses (by default they join the model at those poses, carried into its frame).
        overwrite: recompute what already exists.
    """
    from weldmap.evaluate import evaluate_reconstruction
    from weldmap.reconstruction import ReconstructOptions
    from weldmap.reconstruction import reconstruct as run_stage

    options = ReconstructOptions(markers=markers, use_pose_priors=not no_pose_priors,
                                 refine_intrinsics=True if refine_intrinsics else None, dense_region=dense_region,
                                 pose_left_out=not no_pose_left_out, overwrite=overwrite)
    if mapper is not None:
        options = replace(options, mapper=mapper)
    folder = run_stage(capture, out, options)
    report = json.loads((folder / "reconstruction.json").read_text())
    print(f"registered {report['n_registered']} of {report['n_images']} images, reprojection error "
          f"{report['mean_reprojection_error_px']:.2f} px, marker fit residual "
          f"{report['marker_frame']['residual_mm']:.2f} mm ({len(report['marker_frame']['tags_used'])} tags)")
    if report.get("posed_from_poses_json"):
        print(f"{len(report['posed_from_poses_json'])} of them at their poses.json poses (the mapper left them out): "
              f"{', '.join(report['posed_from_poses_json'])}")
    if (Path(capture) / "gt").is_dir():
        m = evaluate_reconstruction(capture, out)
        _merge_metrics(out, "reconstruction", m)
        print(f"against gt/: camera centre error {m['camera_center_error_mm']:.3f} mm mean, "
              f"{m['camera_center_error_max_mm']:.3f} mm max")
    print(f"wrote {folder}")


def segment(capture: tyro.conf.Positional[Path], out: Path, segmenter: Literal["model", "oracle"] = "model",
            weights: Path | None = None, two_scales: bool = False,
            backend: Literal["auto", "torch", "onnxruntime"] = "auto", overwrite: bool = False) -> None:
    """Weld masks and probability maps for every image of a capture; writes OUT/masks/.

    Args:
        capture: capture folder.
        out: run folder.
        segmenter: model (the learned SegFormer) or oracle (the simulation's true masks, for error budgets).
        weights: checkpoint (default: the shipped weights).
        two_scales: the mean of four passes of the model (960 and 1920 px, each also mirrored) instead
            of the two at 960 px: it sees narrow beads at twice the scale, but with the shipped
            weights scores below the default on the synthetic test set (docs/experiments.md).
        backend: what runs the model: onnxruntime (the weights' ONNX twin, see `weldmap export-onnx`), torch,
            or auto (the twin where it matches the weights and no GPU or bfloat16 is in use).
        overwrite: recompute what already exists.
    """
    from weldmap.evaluate import evaluate_segmentation
    from weldmap.io.progress import StageProgress
    from weldmap.seg.options import TWO_SCALES, Inference
    from weldmap.segmentation import SegmentOptions
    from weldmap.segmentation import segment as run_stage

    options = SegmentOptions(segmenter=segmenter, weights=weights, inference=TWO_SCALES if two_scales else Inference(),
                             backend=backend, overwrite=overwrite)
    with StageProgress() as progress:
        folder = run_stage(capture, out, options, progress=progress.update)
    if (Path(capture) / "gt" / "masks").is_dir():
        m = evaluate_segmentation(capture, out)
        _merge_metrics(out, "segmentation", m)
        print(f"against gt/: IoU {m['iou']:.3f}, F1 {m['f1']:.3f}")
    print(f"wrote {folder}")


def train(data: Path, out: Path, epochs: int = 20, batch_size: int = 4, steps_per_epoch: int | None = None,
          learning_rate: float = 6e-4, crop_hw: tuple[int, int] | None = None,
          scale_range: tuple[float, float] | None = None, init: Path | None = None,
          pretrained_encoder: str | None = None, seed: int = 0, no_resume: bool = False) -> None:
    """Train the weld segmenter (SegFormer-B0) on a dataset folder; checkpoints in OUT.

    Args:
        data: dataset folder with train/ and val/ (images/ and masks/ of the same names).
        out: folder for last.safetensors, best.safetensors, their JSON cards and the log.
        epochs: epochs in all (a resumed run continues up to this number).
        batch_size: images per step.
        steps_per_epoch: at most this many steps an epoch (default: one pass over train/).
        learning_rate: peak AdamW rate (after the warm-up, before the cosine decay).
        crop_hw: training crop, height and width in px, multiples of 32 (default: TrainConfig's 288 512).
        scale_range: smallest and largest random rescale of an image before it is cropped
            (default: TrainConfig's 0.6 1.5).
        init: start from these weights, e.g. the shipped model, to fine-tune on real photos.
        pretrained_encoder: start from a pretrained encoder by name (cached or online).
        seed: seeds initialisation, order and augmentation.
        no_resume: start afresh even if OUT holds a checkpoint.
    """
    from weldmap.io.progress import StageProgress
    from weldmap.seg.train import TrainConfig
    from weldmap.seg.train import train as run_training

    augmentation = {k: v for k, v in (("crop_hw", crop_hw), ("scale_range", scale_range)) if v is not None}
    config = TrainConfig(data=data, out=out, epochs=epochs, batch_size=batch_size,
                         max_steps_per_epoch=steps_per_epoch, learning_rate=learning_rate, init=init,
                         pretrained_encoder=pretrained_encoder, seed=seed, resume=not no_resume, **augmentation)
    with StageProgress() as progress:
        log = run_training(config, progress=progress.update)
    for entry in log["epochs"]:
        iou = "-" if entry["val_iou"] is None else f"{entry['val_iou']:.3f}"
        print(f"epoch {entry['epoch']:3d}  loss {entry['loss']:.4f}  val IoU {iou}  ({entry['seconds']:.0f} s)")
    print(f"checkpoints in {out}: last.safetensors, best.safetensors")


def localize(run: tyro.conf.Positional[Path], capture: Path | None = None,
             lifting: Literal["auto", "depth", "triangulation", "hybrid"] = "auto",
             poses: Literal["estimated", "oracle"] = "estimated", depth: Literal["estimated", "oracle"] = "estimated",
             drawing: Path | None = None, overwrite: bool = False) -> None:
    """Seam map from a run's reconstruction and masks; writes RUN/seam.json, RUN/seam.ply, RUN/localize/.

    Args:
        run: run folder with reconstruction/ and masks/.
        capture: the capture folder; with gt/ the seam is evaluated (and oracle switches need it).
        lifting: lifting that gives seam.json (all are computed and kept in localize/); hybrid takes the
            triangulated seam's position across the bead and the depth maps' height.
        poses: estimated (the reconstruction's) or oracle (the simulation's, error budgets only).
        depth: estimated (the reconstruction's depth maps) or oracle (gt/depth, error budgets only).
        drawing: the drawing's weld lines (a seam_prior.json, marker frame); a seam lying farther from them than
            their uncertainty is not trusted. Default: the capture folder's seam_prior.json, if it has one.
        overwrite: recompute what already exists.
    """
    from weldmap.localization import LocalizeOptions
    from weldmap.localization import localize as run_stage

    result = run_stage(run, LocalizeOptions(lifting=lifting, poses=poses, depth=depth, capture=capture,
                                            drawing=drawing, overwrite=overwrite))
    report = json.loads((Path(run) / "localize" / "localize.json").read_text())
    for method, entry in report["lifted"].items():
        lengths = ", ".join(f"{s['length_m'] * 1000:.0f} mm{' closed' if s['closed'] else ''}" for s in entry["seams"])
        print(f"{method:13s}: {entry['n_points']} points lifted, {entry.get('n_supported', 0)} supported by other "
              f"views, {len(entry['seams'])} seams ({lengths or 'none'})")
    for warning in report["warnings"]:
        print(f"warning: {warning}")
    if result is None:
        print("(seam map already there; --overwrite recomputes it)")
    if capture is not None and (Path(capture) / "gt" / "seam.csv").is_file():
        _evaluate_seam(Path(capture), Path(run), report["chosen"])
    print(f"wrote {Path(run) / 'seam.json'} ({report['chosen']} lifting)")


def _evaluate_seam(capture: Path, run: Path, chosen: str) -> None:
    from weldmap.eval.seam_eval import evaluate_seam_files, plot_error_along_seam
    from weldmap.io.seam_map import read_seam_json
    from weldmap.localization import LIFTING_METHODS

    evaluations = {m: evaluate_seam_files(capture, read_seam_json(run / "localize" / f"seam_{m}.json"))
                   for m in LIFTING_METHODS}
    plot_error_along_seam(evaluations, run / "seam_error.png")
    summary = {m: {k: v for k, v in e.items() if k != "error_along_seam"} for m, e in evaluations.items()}
    _merge_metrics(run, "seam", {**summary[chosen], "lifting": chosen, "by_lifting": summary})
    for m, e in summary.items():
        if e["rmse_mm"] is None:
            print(f"against gt/ ({m}): no seam estimated")
            continue
        print(f"against gt/ ({m}): RMSE {e['rmse_mm']:.2f} mm, max {e['max_error_mm']:.2f} mm, completeness "
              f"{e['completeness']:.3f}, precision {e['precision']:.3f}")


def run(capture: tyro.conf.Positional[Path], out: Path, segmenter: Literal["model", "oracle"] = "model",
        weights: Path | None = None, two_scales: bool = False, markers: Path | None = None,
        overwrite: bool = False) -> None:
    """Segment, reconstruct (the depth maps round the welds found) and localize a capture folder
    (simulated or real photos) into OUT.

    Args:
        capture: capture folder (images/, optionally cameras.json, poses.json, markers.json, seam_prior.json).
        out: run folder.
        segmenter: model (the learned SegFormer) or oracle (true masks, simulated captures only).
        weights: segmentation checkpoint (default: the shipped weights).
        two_scales: segment with the mean of four passes at two scales (slower; see segment).
        markers: marker layout file (default: the capture's markers.json).
        overwrite: recompute what already exists.
    """
    segment(capture, out, segmenter=segmenter, weights=weights, two_scales=two_scales, overwrite=overwrite)
    reconstruct(capture, out, markers=markers, dense_region="welds", overwrite=overwrite)
    localize(out, capture=capture, overwrite=overwrite)


def plan_scan(run: tyro.conf.Positional[Path], standoff_m: float = ScanPlanOptions.standoff_m,
              line_length_m: float = ScanPlanOptions.line_length_m, speed_m_s: float = ScanPlanOptions.speed_m_s,
              tilt_deg: float = ScanPlanOptions.tilt_deg, force: bool = False) -> None:
    """Scanner poses along the run's seam map; writes RUN/scan_path.json and RUN/scan_path.csv.

    Args:
        run: run folder with seam.json.
        standoff_m: scanner standoff (the seam at the middle of the measuring range).
        line_length_m: laser line length at the standoff.
        speed_m_s: constant scan speed along the seam.
        tilt_deg: tilt of the laser about the seam's direction, away from the surface normal.
        force: plan along seams that localize does not trust too (left out without it; a map with
            no trusted seam is refused).
    """
    from weldmap.io.seam_map import read_seam_json
    from weldmap.scanplan import plan_scan as run_planner
    from weldmap.scanplan import write_scan_path

    seam_json = Path(run) / "seam.json"
    options = ScanPlanOptions(standoff_m=standoff_m, line_length_m=line_length_m, speed_m_s=speed_m_s,
                              tilt_deg=tilt_deg)
    try:
        plan = run_planner(read_seam_json(seam_json), options, force=force)
    except InputFileError as err:  # an untrusted seam is no InputFileError: its own message stands
        raise InputFileError(err if str(seam_json) in str(err) else f"{seam_json}: {err}") from None
    write_scan_path(plan, Path(run) / "scan_path.json", Path(run) / "scan_path.csv")
    for warning in plan.warnings:
        print(f"warning: {warning}")
    print(f"{len(plan.segments)} segments, {sum(len(s.poses) for s in plan.segments)} poses, "
          f"{plan.duration_s:.1f} s of scanning; wrote {Path(run) / 'scan_path.json'} and scan_path.csv")


def budget(capture: tyro.conf.Positional[Path], run: tyro.conf.Positional[Path]) -> None:
    """Error budget: localize again with oracle poses, depth and masks swapped in one at a time.

    Args:
        capture: the simulated capture folder (with gt/).
        run: a run folder of that capture with reconstruction/ and masks/.
    """
    from weldmap.budget import budget_markdown, error_budget

    table = error_budget(capture, run)
    text = budget_markdown(table)
    (Path(run) / "budget" / "budget.md").write_text(text)
    print(text)


def export_onnx(weights: tyro.conf.Positional[Path], out: Path | None = None) -> None:
    """Export a segmentation checkpoint to ONNX for ONNX Runtime (the segment stage's fast CPU path),
    checked against torch to 1e-3 in probability. The twin records the checkpoint's SHA-256, so
    that it is only used with these weights.

    Args:
        weights: the checkpoint (.safetensors, from `weldmap train`).
        out: where to write it (default: beside the weights, NAME.onnx, where the segment stage looks).
    """
    from weldmap.seg.onnx_twin import export_onnx as export

    print(f"wrote {export(weights, out)}")


COMMANDS = {"reconstruct": reconstruct, "segment": segment, "localize": localize, "run": run, "budget": budget,
            "plan-scan": plan_scan, "train": train, "export-onnx": export_onnx}
"""The subcommands by name."""


def main(argv: list[str] | None = None) -> int:
    return run_command("weldmap", lambda: tyro.extras.subcommand_cli_from_dict(COMMANDS, args=argv, prog="weldmap"))

if __name__ == "__main__":
    sys.exit(main())
