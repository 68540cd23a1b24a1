"""One progress bar for every learner: steps done of a total, elapsed time, and a status line."""

from __future__ import annotations

import random
from types import ModuleType


def _rich_progress() -> ModuleType:
    """``rich.progress``, imported without touching Python's global random state: rich draws from it when it is
    first imported (``rich.style``'s id counter), so a process's first training would otherwise change the state
    its caller sees (runs keep their random numbers to themselves; a test says so)."""
    state = random.getstate()
    try:
        from rich import progress
    finally:
        random.setstate(state)
    return progress


class TrainingProgress:
    """A rich progress bar (nothing at all when ``enabled`` is false); use it as a context manager."""

    def __init__(self, enabled: bool, description: str, total: int, completed: int = 0) -> None:
        p = _rich_progress()
        self.bar = p.Progress(
            p.TextColumn(description),
            p.BarColumn(),
            p.MofNCompleteColumn(),
            p.TimeElapsedColumn(),
            p.TextColumn("{task.fields[status]}"),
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

    def __exit__(self, *exc: object) -> None:
        self.bar.stop()
