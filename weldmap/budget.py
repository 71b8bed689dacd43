"""Error budget of seam localization: the same run with one stage's output replaced by the truth.

Variants (each a run folder under ``RUN/budget/``, sharing the run's reconstruction and masks
through symbolic links): ``estimated`` (as the pipeline runs), ``oracle_poses``,
``oracle_depth``, ``oracle_masks``, and ``oracle_all``. The drop in error from ``estimated`` to a
variant is what that stage costs. Simulated captures only (the oracles read ``gt/``).
"""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path

from weldmap.errors import InputFileError
from weldmap.eval.seam_eval import evaluate_seam_files
from weldmap.io.seam_map import read_seam_json
from weldmap.localization import LIFTING_METHODS, LocalizeOptions, localize
from weldmap.segmentation import SegmentOptions, segment

VARIANTS = {  # name: (poses, depth, masks)
    "estimated": ("estimated", "estimated", "estimated"),
    "oracle_poses": ("oracle", "estimated", "estimated"),
    "oracle_depth": ("estimated", "oracle", "estimated"),
    "oracle_masks": ("estimated", "estimated", "oracle"),
    "oracle_all": ("oracle", "oracle", "oracle"),
}


def _link(target: Path, link: Path) -> None:
    if not link.exists():
        os.symlink(os.path.relpath(target, link.parent), link)


def error_budget(capture_dir: Path, run_dir: Path, options: LocalizeOptions = LocalizeOptions()) -> dict:
    """Seam metrics of every variant and lifting method; also written to ``budget/budget.json``."""
    capture, run = Path(capture_dir), Path(run_dir)
    if not (capture / "gt").is_dir():
        raise InputFileError(f"{capture} has no gt/: an error budget needs a simulated capture")
    for needed in ("reconstruction", "masks"):
        if not (run / needed).is_dir():
            raise InputFileError(f"{run / needed} does not exist: run `weldmap run` (or its stages) first")
    oracle_masks_run = run / "budget" / "oracle_masks"
    oracle_masks_run.mkdir(parents=True, exist_ok=True)
    segment(capture, oracle_masks_run, SegmentOptions(segmenter="oracle"))
    table: dict = {}
    for name, (poses, depth, masks) in VARIANTS.items():
        folder = run / "budget" / name
        folder.mkdir(parents=True, exist_ok=True)
        _link(run / "reconstruction", folder / "reconstruction")
        if masks == "oracle" and name != "oracle_masks":
            _link(oracle_masks_run / "masks", folder / "masks")
        elif masks == "estimated":
            _link(run / "masks", folder / "masks")
        localize(folder, replace(options, poses=poses, depth=depth, capture=capture, overwrite=True))
        table[name] = {}
        for method in LIFTING_METHODS:
            metrics = evaluate_seam_files(capture, read_seam_json(folder / "localize" / f"seam_{method}.json"))
            table[name][method] = {k: v for k, v in metrics.items() if k != "error_along_seam"}
    (run / "budget" / "budget.json").write_text(json.dumps(table, indent=1) + "\n")
    return table


def budget_markdown(table: dict) -> str:
    """The budget as a Markdown table: one row per variant, RMSE / completeness / precision per lifting."""
    def cell(m: dict) -> str:
        if m["rmse_mm"] is None:
            return "-"
        return f"{m['rmse_mm']:.2f} mm / {m['completeness']:.2f} / {m['precision']:.2f}"

    methods = list(next(iter(table.values())))
    lines = ["| variant | " + " | ".join(f"{m}: RMSE / completeness / precision" for m in methods) + " |",
             "|---" * (len(methods) + 1) + "|"]
    lines += [f"| {name} | " + " | ".join(cell(row[m]) for m in methods) + " |" for name, row in table.items()]
    return "\n".join(lines) + "\n"
