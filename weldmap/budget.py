"""Error budget of seam localization: the same run with one stage's output replaced by the truth.

Variants (each a run folder under ``RUN/budget/``, sharing the run's reconstruction and masks
through symbolic links): ``estimated`` (as the pipeline runs), ``oracle_poses``,
``oracle_depth``, ``oracle_masks``, and ``oracle_all``. The drop in error from ``estimated`` to a
variant is what that stage costs. Simulated captures only (the oracles read ``gt/``).
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import replace
from pathlib import Path

from weldmap.errors import InputFileError
from weldmap.eval.seam_eval import evaluate_seam_files
from weldmap.io.seam_map import read_seam_json
from weldmap.io.worker_process import WorkerProcess
from weldmap.localization import LIFTING_METHODS, LocalizeOptions, localize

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


def _clear(path: Path) -> None:
    """path gone, whether a link, a file or a folder."""
    if path.is_symlink() or path.is_file():
        path.unlink()
    elif path.is_dir():
        shutil.rmtree(path)


def error_budget(capture_dir: Path, run_dir: Path, options: LocalizeOptions = LocalizeOptions(),
                 workers: int | None = None, localized: bool = False) -> dict:
    """Seam metrics of every variant and lifting method; also written to ``budget/budget.json``.
    The variants are localized in ``workers`` worker processes at once (None: one a core, at most
    one a variant): each localization keeps one core busy. localized: ``RUN/localize/`` holds the
    run's own localization with these options (as the episode's localize stage leaves it), which
    is the estimated variant: it is evaluated there instead of localized again."""
    # the segmentation (torch) only here: the workers import this module for variant_metrics
    from weldmap.segmentation import SegmentOptions, segment

    capture, run = Path(capture_dir), Path(run_dir)
    if not (capture / "gt").is_dir():
        raise InputFileError(f"{capture} has no gt/: an error budget needs a simulated capture")
    for needed in ("reconstruction", "masks"):
        if not (run / needed).is_dir():
            raise InputFileError(f"{run / needed} does not exist: run `weldmap run` (or its stages) first")
    if workers is not None and workers < 1:
        raise ValueError(f"workers {workers}: give one worker process or more (None: one a core)")
    (run / "budget" / "oracle_masks").mkdir(parents=True, exist_ok=True)
    segment(capture, run / "budget" / "oracle_masks", SegmentOptions(segmenter="oracle"))
    own = localized and options.poses == "estimated" and options.depth == "estimated"
    to_localize = [name for name in VARIANTS if not (own and name == "estimated")]
    n_workers = workers or min(len(os.sched_getaffinity(0)), len(to_localize))
    pool = [WorkerProcess() for _ in range(n_workers)]
    try:
        found = {name: pool[k % n_workers].submit(variant_metrics, capture, run, name, options)
                 for k, name in enumerate(to_localize)}
        table = {}
        if own:
            folder = run / "budget" / "estimated"
            folder.mkdir(parents=True, exist_ok=True)
            _clear(folder / "localize")  # an earlier budget's own localization, of other input
            for part in ("reconstruction", "masks", "localize"):
                _link(run / part, folder / part)
            table["estimated"] = _seam_metrics(capture, run)
        table.update({name: future.result() for name, future in found.items()})
        table = {name: table[name] for name in VARIANTS}
    finally:
        for worker in pool:
            worker.close()
    (run / "budget" / "budget.json").write_text(json.dumps(table, indent=1) + "\n")
    return table


def variant_metrics(capture: Path, run: Path, name: str, options: LocalizeOptions) -> dict:
    """One variant localized in ``RUN/budget/NAME`` (the oracle masks' segmentation made first);
    its seam metrics per lifting method."""
    poses, depth, masks = VARIANTS[name]
    folder = run / "budget" / name
    folder.mkdir(parents=True, exist_ok=True)
    _link(run / "reconstruction", folder / "reconstruction")
    if masks == "oracle" and name != "oracle_masks":
        _link(run / "budget" / "oracle_masks" / "masks", folder / "masks")
    elif masks == "estimated":
        _link(run / "masks", folder / "masks")
    # a link to the run's own localization (an episode's budget) must not be written through
    if (folder / "localize").is_symlink():
        (folder / "localize").unlink()
    localize(folder, replace(options, poses=poses, depth=depth, capture=capture, overwrite=True))
    return _seam_metrics(capture, folder)


def _seam_metrics(capture: Path, folder: Path) -> dict:
    """The seam metrics of a variant's localization in folder/localize/, per lifting method."""
    metrics = {}
    for method in LIFTING_METHODS:
        found = evaluate_seam_files(capture, read_seam_json(folder / "localize" / f"seam_{method}.json"))
        metrics[method] = {k: v for k, v in found.items() if k != "error_along_seam"}
    return metrics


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
