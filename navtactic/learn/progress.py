"""One progress bar for every learner: steps done of a total, elapsed time, and a status line."""

from __future__ import annotations


class TrainingProgress:
    """A rich progress bar (nothing at all when ``enabled`` is false); use it as a context manager."""

    def __init__(self, enabled: bool, description: str, total: int, completed: int = 0) -> None:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        self.bar = Progress(
            TextColumn(description),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TextColumn("{task.fields[status]}"),
            disable=not enabled,
            transient=False,
        )
        self.task = self.bar.add_task(description, total=total, completed=completed, status="")

    def advance(self, status: str | None = None, steps: int = 1) -> None:
        """``steps`` steps more; ``status`` replaces the status line."""
        self.bar.advance(self.task, steps)
        if status is not None:
            self.bar.update(self.task, status=status)

    def __enter__(self) -> TrainingProgress:
        self.bar.start()
        return self

    def __exit__(self, *exc) -> None:
        self.bar.stop()
