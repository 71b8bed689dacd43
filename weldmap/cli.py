"""The ``weldmap`` command line: one subcommand per pipeline stage, each on files on disk."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Literal

import tyro

from weldmap.errors import WeldmapError


def reconstruct(capture: tyro.conf.Positional[Path], out: Path, markers: Path | None = None, no_pose_priors: bool = False,
                refine_intrinsics: bool = False, overwrite: bool = False) -> None:
    """Reconstruct a capture folder in the metric AprilTag frame; writes OUT/reconstruction/.

    Args:
        capture: capture folder (images/, optionally cameras.json, poses.json, markers.json).
        out: run folder.
        markers: marker layout file (default: the capture's markers.json).
        no_pose_priors: match exhaustively even when poses.json exists.
        refine_intrinsics: refine focal length and distortion in bundle adjustment.
        overwrite: recompute what already exists.
    """
    from weldmap.evaluate import evaluate_reconstruction
    from weldmap.reconstruct import ReconstructOptions
    from weldmap.reconstruct import reconstruct as run_stage

    options = ReconstructOptions(markers=markers, use_pose_priors=not no_pose_priors,
                                 refine_intrinsics=refine_intrinsics, overwrite=overwrite)
    folder = run_stage(capture, out, options)
    report = json.loads((folder / "reconstruction.json").read_text())
    print(f"registered {report['n_registered']} of {report['n_images']} images, reprojection error "
          f"{report['mean_reprojection_error_px']:.2f} px, marker fit residual "
          f"{report['marker_frame']['residual_mm']:.2f} mm ({len(report['marker_frame']['tags_used'])} tags)")
    if (Path(capture) / "gt").is_dir():
        metrics_path = Path(out) / "metrics.json"
        metrics = json.loads(metrics_path.read_text()) if metrics_path.is_file() else {}
        metrics["reconstruction"] = evaluate_reconstruction(capture, out)
        metrics_path.write_text(json.dumps(metrics, indent=1) + "\n")
        m = metrics["reconstruction"]
        print(f"against gt/: camera centre error {m['camera_center_error_mm']:.3f} mm mean, "
              f"{m['camera_center_error_max_mm']:.3f} mm max")
    print(f"wrote {folder}")


def segment(capture: tyro.conf.Positional[Path], out: Path, segmenter: Literal["model", "oracle"] = "model",
            weights: Path | None = None, overwrite: bool = False) -> None:
    """Weld masks and probability maps for every image of a capture; writes OUT/masks/.

    Args:
        capture: capture folder.
        out: run folder.
        segmenter: model (the learned SegFormer) or oracle (the simulation's true masks, for error budgets).
        weights: checkpoint (default: the shipped weights).
        overwrite: recompute what already exists.
    """
    from weldmap.evaluate import evaluate_segmentation
    from weldmap.progress import StageProgress
    from weldmap.segment import SegmentOptions
    from weldmap.segment import segment as run_stage

    with StageProgress() as progress:
        folder = run_stage(capture, out, SegmentOptions(segmenter=segmenter, weights=weights, overwrite=overwrite),
                           progress=progress.update)
    if (Path(capture) / "gt" / "masks").is_dir():
        metrics_path = Path(out) / "metrics.json"
        metrics = json.loads(metrics_path.read_text()) if metrics_path.is_file() else {}
        metrics["segmentation"] = evaluate_segmentation(capture, out)
        metrics_path.write_text(json.dumps(metrics, indent=1) + "\n")
        print(f"against gt/: IoU {metrics['segmentation']['iou']:.3f}, F1 {metrics['segmentation']['f1']:.3f}")
    print(f"wrote {folder}")


def train(data: Path, out: Path, epochs: int = 20, batch_size: int = 4, init: Path | None = None,
          pretrained_encoder: str | None = None, seed: int = 0, no_resume: bool = False) -> None:
    """Train the weld segmenter (SegFormer-B0) on a dataset folder; checkpoints in OUT.

    Args:
        data: dataset folder with train/ and val/ (images/ and masks/ of the same names).
        out: folder for last.safetensors, best.safetensors, their JSON cards and the log.
        epochs: epochs in all (a resumed run continues up to this number).
        batch_size: images per step.
        init: start from these weights, e.g. the shipped model, to fine-tune on real photos.
        pretrained_encoder: start from a pretrained encoder by name (cached or online).
        seed: seeds initialisation, order and augmentation.
        no_resume: start afresh even if OUT holds a checkpoint.
    """
    from weldmap.progress import StageProgress
    from weldmap.train import TrainConfig
    from weldmap.train import train as run_training

    config = TrainConfig(data=data, out=out, epochs=epochs, batch_size=batch_size, init=init,
                         pretrained_encoder=pretrained_encoder, seed=seed, resume=not no_resume)
    with StageProgress() as progress:
        log = run_training(config, progress=progress.update)
    for entry in log["epochs"]:
        iou = "-" if entry["val_iou"] is None else f"{entry['val_iou']:.3f}"
        print(f"epoch {entry['epoch']:3d}  loss {entry['loss']:.4f}  val IoU {iou}  ({entry['seconds']:.0f} s)")
    print(f"checkpoints in {out}: last.safetensors, best.safetensors")


def main(argv: list[str] | None = None) -> int:
    try:
        tyro.extras.subcommand_cli_from_dict({"reconstruct": reconstruct, "segment": segment, "train": train},
                                             args=argv, prog="weldmap")
    except WeldmapError as err:
        print(f"weldmap: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
