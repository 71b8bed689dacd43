"""A sweep's analysis: plots and a Markdown summary from its results table.

- seam RMSE against the number of views, one line per strategy, the seeds' spread as bars;
- seam RMSE against acquisition time, every settings' mean over seeds, with the Pareto front
  (no other settings both faster and more accurate);
- scan coverage against the hand-eye calibration error each capture drew;
- the fastest settings whose worst seed still meets the target accuracy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cell.episode.plots import saved_figure
from cell.sweep.results import failures_section, read_results

RMSE = "seam.rmse_mm"
TIME = "acquisition_time_s"


def _value(v: object) -> str:
    """A grid value as written in the grid (pandas turns integer columns with gaps into floats)."""
    return str(int(v)) if isinstance(v, float) and v.is_integer() else str(v)


def _settings_columns(table) -> list[str]:
    return [c for c in table.columns if c.startswith("grid.") and c != "grid.seed"]


def summarize(table):
    """One row per settings (seeds pooled): mean, worst and spread of the RMSE, mean time and coverage."""
    done = table[table["status"] == "done"]
    keys = _settings_columns(done)
    if done.empty:
        return done
    grouped = done.groupby(keys, dropna=False) if keys else done.assign(_all=0).groupby("_all")
    return grouped.agg(rmse_mean_mm=(RMSE, "mean"), rmse_worst_mm=(RMSE, "max"), rmse_best_mm=(RMSE, "min"),
                       acquisition_s=(TIME, "mean"), coverage=("scan.coverage", "mean"),
                       seeds=(RMSE, "size")).reset_index()


def pareto_front(times: np.ndarray, errors: np.ndarray) -> np.ndarray:
    """Indices of the points no other point beats in both time and error, by increasing time."""
    order = np.lexsort((errors, times))
    front, best = [], np.inf
    for i in order:
        if errors[i] < best:
            front.append(i)
            best = errors[i]
    return np.array(front, int)


def _plot_rmse_vs_views(table, path: Path) -> bool:
    """Against the views captured (what the reconstruction had), whether or not the grid varies them."""
    if table.empty or table[RMSE].isna().all():
        return False
    strategies = table["grid.strategy"] if "grid.strategy" in table else None
    with saved_figure(path, "views captured", "seam RMSE [mm] (mean, seeds' range)", legend=True) as ax:
        for strategy in (sorted(strategies.dropna().unique()) if strategies is not None else [None]):
            rows = table if strategy is None else table[strategies == strategy]
            stats = rows.groupby("n_views_captured")[RMSE].agg(["mean", "min", "max"]).sort_index()
            ax.errorbar(stats.index, stats["mean"], yerr=[stats["mean"] - stats["min"], stats["max"] - stats["mean"]],
                        marker="o", capsize=3, label=strategy or "preset's strategy")
    return True


def _plot_pareto(summary, path: Path) -> bool:
    if summary.empty:
        return False
    t, e = summary["acquisition_s"].to_numpy(float), summary["rmse_mean_mm"].to_numpy(float)
    front = pareto_front(t, e)
    with saved_figure(path, "acquisition time [s]", "seam RMSE [mm]", legend=True) as ax:
        ax.plot(t, e, "o", color="#9aa", label="settings (mean over seeds)")
        ax.plot(t[front], e[front], "o-", color="#d33", label="Pareto front")
    return True


def _plot_coverage_vs_hand_eye(table, path: Path) -> bool:
    """Against the error each capture actually drew (capture.json), so any grid gives a spread."""
    if table.empty or "scan.coverage" not in table:
        return False
    with saved_figure(path, "hand-eye translation error of the capture [mm]",
                      "scan coverage of the visible seam") as ax:
        ax.plot(table["hand_eye_error_mm"], table["scan.coverage"], "o")
    return True


def write_sweep_report(out: Path, target_rmse_mm: float = 1.0) -> Path:
    out = Path(out)
    table = read_results(out)
    done, failed = table[table["status"] == "done"], table[table["status"] != "done"]
    summary = summarize(table)
    lines = [f"# Sweep `{out.name}`", "",
             f"{len(table)} episodes: {len(done)} done, {len(failed)} failed or not run.", ""]
    keys = _settings_columns(summary) if not summary.empty else []
    if not summary.empty:
        meeting = summary[summary["rmse_worst_mm"] <= target_rmse_mm].sort_values("acquisition_s")
        lines += [f"## Best settings for a seam RMSE of {target_rmse_mm} mm", ""]
        if meeting.empty:
            best = summary.sort_values("rmse_worst_mm").iloc[0]
            lines += [f"No settings met it on every seed; the closest worst case is {best['rmse_worst_mm']:.2f} mm ("
                      + ", ".join(f"{k[5:]} {_value(best[k])}" for k in keys) + ").", ""]
        else:
            best = meeting.iloc[0]
            lines += ["The fastest settings whose worst seed meets it: " + ", ".join(f"{k[5:]} {_value(best[k])}" for k in keys)
                      + f" (acquisition {best['acquisition_s']:.1f} s, RMSE mean {best['rmse_mean_mm']:.2f} mm, "
                      f"worst {best['rmse_worst_mm']:.2f} mm over {int(best['seeds'])} seed(s)).", ""]
        lines += ["## All settings (seeds pooled)", "",
                  "| " + " | ".join(k[5:] for k in keys) + " | seeds | RMSE mean | worst | acquisition s | coverage |",
                  "|---" * (len(keys) + 5) + "|"]
        for _, row in summary.iterrows():
            lines.append("| " + " | ".join(_value(row[k]) for k in keys) + f" | {int(row['seeds'])} | "
                         f"{row['rmse_mean_mm']:.2f} | {row['rmse_worst_mm']:.2f} | {row['acquisition_s']:.1f} | "
                         f"{row['coverage']:.3f} |")
        lines.append("")
    for name, title, made in (
            ("rmse_vs_views.png", "Seam RMSE against the number of views", _plot_rmse_vs_views(done, out / "rmse_vs_views.png")),
            ("pareto.png", "Seam RMSE against acquisition time", _plot_pareto(summary, out / "pareto.png")),
            ("coverage_vs_hand_eye.png", "Scan coverage against the hand-eye error",
             _plot_coverage_vs_hand_eye(done, out / "coverage_vs_hand_eye.png"))):
        if made:
            lines += [f"## {title}", "", f"![{title}]({name})", ""]
    lines += failures_section(failed, "Failed episodes", "episode", 200)
    path = out / "sweep_report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
