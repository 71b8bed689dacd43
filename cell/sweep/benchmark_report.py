"""A benchmark's analysis: ``benchmark.md`` with every part's figures, each family's medians, the
targets met or missed, the failures with their stage, and plots per family."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cell.episode.plots import saved_figure
from cell.sweep.results import failures_section, read_results

FAMILY = "grid.family"
COLUMNS = (  # (results column, heading, format)
    ("seam.rmse_mm", "seam RMSE mm", "{:.2f}"),
    ("seam.max_error_mm", "seam max mm", "{:.1f}"),
    ("seam.trusted_rmse_mm", "trusted seams' RMSE mm", "{:.2f}"),
    ("seam.completeness", "completeness", "{:.3f}"),
    ("seam.precision", "precision", "{:.3f}"),
    ("segmentation.iou", "IoU", "{:.3f}"),
    ("scan.coverage", "scan coverage", "{:.3f}"),
    ("scan.refined_rmse_mm", "refined mm", "{:.3f}"),
    ("scan.refined_completeness", "refined share", "{:.2f}"),
    ("stage_wall_s.total", "stages s", "{:.0f}"),
)
SEAM_COUNTS = (  # per part only (a family's median count says little), failed parts included
    ("seam.n_seams", "seams", "{:.0f}"),
    ("seam.untrusted_seams", "untrusted", "{:.0f}"),
    ("seam.wrong_seams", "wrong", "{:.0f}"),
    ("seam.confident_wrong_seams", "wrong, trusted", "{:.0f}"),
)


@dataclass(frozen=True)
class BenchmarkTargets:
    """What every part (or the median, or the worst) must reach for the pipeline to count as general."""

    min_completeness: float = 0.95
    max_median_rmse_mm: float = 0.6
    max_worst_rmse_mm: float = 1.5
    min_median_iou: float = 0.85
    min_coverage: float = 0.99
    max_refined_rmse_mm: float = 0.1
    min_refined_completeness: float = 0.9


def _column(table, name: str) -> np.ndarray:
    return table[name].to_numpy(float) if name in table else np.full(len(table), np.nan)


def target_checks(table, targets: BenchmarkTargets = BenchmarkTargets()) -> list[tuple[str, str, bool]]:
    """(target, measured, met) for each target; a failed or unmeasured part misses every per-part target."""
    done = table[table["status"] == "done"]
    all_done = len(done) == len(table) and len(table) > 0

    def worst(name: str, fn) -> float:
        values = _column(done, name)
        return float(fn(values)) if values.size and not np.isnan(values).any() else float("nan")

    checks = [("every episode completes", f"{len(done)} of {len(table)}", all_done)]
    # the seams the scan takes: a wrong seam that localize flagged counts in the worst seam RMSE, not
    # here (results from before the figure existed have no column for it)
    trusted = (("worst RMSE of the seams localize trusted", worst("seam.trusted_rmse_mm", np.max),
                targets.max_worst_rmse_mm, True),) if "seam.trusted_rmse_mm" in table else ()
    for label, value, target, below in (
            ("completeness on each", worst("seam.completeness", np.min), targets.min_completeness, False),
            ("median seam RMSE", worst("seam.rmse_mm", np.median), targets.max_median_rmse_mm, True),
            ("worst seam RMSE", worst("seam.rmse_mm", np.max), targets.max_worst_rmse_mm, True),
            *trusted,
            ("median segmentation IoU", worst("segmentation.iou", np.median), targets.min_median_iou, False),
            ("scan coverage on each", worst("scan.coverage", np.min), targets.min_coverage, False),
            ("refined RMSE on each", worst("scan.refined_rmse_mm", np.max), targets.max_refined_rmse_mm, True),
            ("refined share of the seam on each", worst("scan.refined_completeness", np.min),
             targets.min_refined_completeness, False)):
        met = all_done and bool(value <= target if below else value >= target)
        checks.append((f"{label} {'<=' if below else '>='} {target:g}", f"{value:.3f}", met))
    # over every part localize finished, failed later or not: a wrong seam the scan plan refused is a flag that held
    seams, untrusted, wrong, trusted = (np.nansum(_column(table, f"seam.{name}")) for name in (
        "n_seams", "untrusted_seams", "wrong_seams", "confident_wrong_seams"))
    localized = int(np.isfinite(_column(table, "seam.n_seams")).sum())
    # the flags' other side: right seams flagged untrusted (a scan refused for nothing)
    checks.append(("no confident wrong seam (farther than 5 mm from the truth and trusted)",
                   f"{trusted:.0f} of {wrong:.0f} wrong seams trusted, {untrusted - (wrong - trusted):.0f} of "
                   f"{seams - wrong:.0f} right ones flagged, over {localized} parts localized",
                   localized == len(table) and len(table) > 0 and trusted == 0))
    return checks


def _cell(row, name: str, fmt: str) -> str:
    value = row.get(name)
    return "" if value is None or (isinstance(value, float) and np.isnan(value)) else fmt.format(value)


def _plot_by_family(table, name: str, ylabel: str, path: Path) -> bool:
    done = table[table["status"] == "done"]
    if done.empty or name not in done or done[name].isna().all():
        return False
    families = sorted(table[FAMILY].unique())
    with saved_figure(path, "part family", ylabel, size_in=(8.0, 4.0), grid_axis="y") as ax:
        for x, family in enumerate(families):
            values = done.loc[done[FAMILY] == family, name].to_numpy(float)
            ax.plot(np.full(values.size, x), values, "o", alpha=0.7)
        ax.set_xticks(range(len(families)), families, rotation=30, ha="right")
    return True


def write_benchmark_report(out: Path, targets: BenchmarkTargets = BenchmarkTargets()) -> Path:
    out = Path(out)
    table = read_results(out)
    done, failed = table[table["status"] == "done"], table[table["status"] != "done"]
    lines = [f"# Benchmark `{out.name}`", "",
             f"{len(table)} parts of {table[FAMILY].nunique()} families: {len(done)} done, {len(failed)} failed "
             "or not run.", "", "## Targets", "", "| target | measured | met |", "|---|---|---|"]
    lines += [f"| {label} | {value} | {'yes' if met else 'no'} |" for label, value, met in target_checks(table, targets)]
    lines += ["", "## Families (medians over the parts done)", "",
              "| family | parts | done | " + " | ".join(h for _, h, _ in COLUMNS[:-1]) + " |",
              "|---" * (len(COLUMNS) + 2) + "|"]
    for family, rows in table.groupby(FAMILY):
        rows_done = rows[rows["status"] == "done"]
        medians = {name: float(np.median(_column(rows_done, name))) if len(rows_done) else None
                   for name, _, _ in COLUMNS[:-1]}
        lines.append(f"| {family} | {len(rows)} | {len(rows_done)} | "
                     + " | ".join(_cell(medians, name, fmt) for name, _, fmt in COLUMNS[:-1]) + " |")
    per_part = COLUMNS + SEAM_COUNTS
    lines += ["", "## Parts", "", "| part | status | " + " | ".join(h for _, h, _ in per_part) + " |",
              "|---" * (len(per_part) + 2) + "|"]
    for _, row in table.iterrows():
        lines.append(f"| {row['episode']} | {row['status']} | "
                     + " | ".join(_cell(row, name, fmt) for name, _, fmt in per_part) + " |")
    lines.append("")
    for name, column, ylabel in (("seam_rmse_by_family.png", "seam.rmse_mm", "seam RMSE [mm]"),
                                 ("iou_by_family.png", "segmentation.iou", "segmentation IoU"),
                                 ("completeness_by_family.png", "seam.completeness", "seam completeness"),
                                 ("refined_share_by_family.png", "scan.refined_completeness",
                                  "share of the seam the refined scan describes")):
        if _plot_by_family(table, column, ylabel, out / name):
            lines += [f"![{ylabel}]({name})", ""]
    lines += failures_section(failed, "Failures", "part", 300)  # errors read "stage: message"
    path = out / "benchmark.md"
    path.write_text("\n".join(lines) + "\n")
    return path

