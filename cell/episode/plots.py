"""One way to make the reports' PNG plots: headless (Agg), the same size, grid and file handling."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def saved_figure(path: Path, xlabel: str, ylabel: str | None = None, size_in: tuple[float, float] = (6.5, 4.0),
                 legend: bool = False, grid_axis: str = "both") -> Iterator:
    """Yields the axes to draw on; labels, grids, lays out, writes ``path`` and closes the figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=size_in, dpi=110)
    try:
        yield ax
        ax.set_xlabel(xlabel)
        if ylabel is not None:
            ax.set_ylabel(ylabel)
        ax.grid(axis=grid_axis, alpha=0.3)
        if legend:
            ax.legend()
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)
