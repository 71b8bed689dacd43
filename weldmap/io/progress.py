"""One progress bar per stage on the terminal, driven by (stage, done, total) reports."""

from __future__ import annotations

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn


class StageProgress:
    """Context manager; pass its ``update`` wherever a stage takes a ``progress`` callback."""

    def __enter__(self) -> StageProgress:
        self._progress = Progress(TextColumn("{task.description:>10}"), BarColumn(), MofNCompleteColumn(),
                                  TimeElapsedColumn(), transient=False)
        self._progress.__enter__()
        self._tasks: dict[str, int] = {}
        return self

    def update(self, stage: str, done: int, total: int) -> None:
        if stage not in self._tasks:
            self._tasks[stage] = self._progress.add_task(stage, total=total)
        self._progress.update(self._tasks[stage], completed=done, total=total)

    def __exit__(self, *exc) -> None:
        self._progress.__exit__(*exc)
