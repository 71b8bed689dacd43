"""A sweep's results table, built from its episode folders: one row per grid cell with the
cell's settings, its status, and the episode's metrics flattened (``seam.rmse_mm``, ...)."""

from __future__ import annotations

import json
from pathlib import Path

from cell.episode.metrics import flatten_metrics
from cell.errors import CellError

STATUS_FILE = "sweep_status.json"


def episode_row(folder: Path, name: str, cell: dict) -> dict:
    row: dict = {"episode": name, **{f"grid.{k}": v for k, v in cell.items()}}
    status = json.loads((folder / STATUS_FILE).read_text()) if (folder / STATUS_FILE).is_file() else {}
    metrics = json.loads((folder / "metrics.json").read_text()) if (folder / "metrics.json").is_file() else {}
    finished = bool(metrics) and "failed_stage" not in metrics
    row["status"] = "done" if finished else status.get("status", "not run")
    row["error"] = "" if finished else status.get("error", metrics.get("error", ""))
    row["wall_s"] = status.get("wall_s")
    # a failed episode keeps the figures of the stages it finished (a seam map refused by the scan plan
    # still shows how wrong its seams were); lists (per-axis errors) as JSON text: a cell holds one value
    figures = {k: v for k, v in metrics.items() if k not in ("failed_stage", "error")}
    row.update({k: json.dumps(v) if isinstance(v, list) else v for k, v in flatten_metrics(figures).items()})
    return row


def write_results(out: Path, cells: dict[str, dict]) -> list[dict]:
    import pandas as pd

    rows = [episode_row(Path(out) / "episodes" / name, name, cell) for name, cell in cells.items()]
    table = pd.DataFrame(rows)
    table.to_csv(Path(out) / "results.csv", index=False)
    table.to_parquet(Path(out) / "results.parquet", index=False)
    return rows


def read_results(out: Path):
    import pandas as pd

    path = Path(out) / "results.parquet"
    if not path.is_file():
        raise CellError(f"{path} does not exist: run `cell sweep --out {out}` first")
    return pd.read_parquet(path)


def failures_section(failed, title: str, row_label: str, error_chars: int) -> list[str]:
    """A report's Markdown table of the rows that did not finish: their name, status and error."""
    if failed.empty:
        return []
    return ([f"## {title}", "", f"| {row_label} | status | error |", "|---|---|---|"]
            + [f"| {r['episode']} | {r['status']} | {str(r['error'])[:error_chars]} |" for _, r in failed.iterrows()]
            + [""])
