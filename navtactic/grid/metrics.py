"""The evaluation figures of thesis Table 4.13 for any grid policy on any set of grids."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from navtactic.grid.world import GridWorld

ActFn = Callable[[np.ndarray], np.ndarray]
"""A greedy policy: observations ``(n, obs_size)`` float32 -> actions ``(n,)`` in 0..3."""


def share(count: int, total: int) -> float | None:
    """``count / total``; a share of nothing is not a number: None (JSON null, shown as "—")."""
    return count / total if total else None


def format_rate(rate: float | None, digits: int = 2) -> str:
    """A share in percent, or "—" where there is none."""
    return "—" if rate is None else f"{100 * rate:.{digits}f}%"


@dataclass(frozen=True)
class GridMetrics:
    """Table 4.13: grids, unsolved grids, result value, times more steps, difference steps, optimal steps."""

    grids: int
    unsolved: int
    solved_rate: float | None
    """The result value: share of grids where the plus is reached within the step limit (None: no grids)."""
    times_more_steps: int
    """Solved grids that took more steps than A*."""
    difference_steps: int
    """Extra steps over A*, summed over the solved grids."""
    optimal_rate: float | None
    """Share of the solved grids solved in A*'s number of steps (None: no grid solved)."""

    def to_dict(self) -> dict:
        return asdict(self)


def rollout(world: GridWorld, grids: np.ndarray, act: ActFn) -> tuple[np.ndarray, np.ndarray]:
    """Run ``act`` greedily on ``grids`` from their start; return (reached plus, steps taken) per grid."""
    grids = np.asarray(grids, dtype=np.int64)
    pos = world.player[grids].copy()
    steps = np.zeros(len(grids), dtype=np.int64)
    solved = np.zeros(len(grids), dtype=bool)
    alive = np.arange(len(grids))
    while len(alive):
        actions = np.asarray(act(world.observe(grids[alive], pos[alive])), dtype=np.int64)
        new, _, terminated, truncated, hit_plus = world.step(grids[alive], pos[alive], actions, steps[alive])
        pos[alive] = new
        steps[alive] += 1
        solved[alive[hit_plus]] = True
        alive = alive[~(terminated | truncated)]
    return solved, steps


def evaluate(world: GridWorld, grids: np.ndarray, act: ActFn) -> GridMetrics:
    """Table 4.13 figures of a greedy policy on ``grids``; "optimal" is A*'s step count."""
    solved, steps = rollout(world, grids, act)
    extra = (steps - world.optimal_steps()[np.asarray(grids)])[solved]
    n, k = len(solved), int(solved.sum())
    return GridMetrics(
        grids=n,
        unsolved=n - k,
        solved_rate=share(k, n),
        times_more_steps=int((extra > 0).sum()),
        difference_steps=int(extra.sum()),
        optimal_rate=share(int((extra == 0).sum()), k),
    )


def format_table(rows: dict[str, GridMetrics]) -> str:
    """Metrics of several grid sets side by side in the layout of Table 4.13 (markdown)."""
    names = list(rows)
    lines = ["| | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    fields = [
        ("Grids", lambda m: f"{m.grids:,}"),
        ("Unsolved grids", lambda m: f"{m.unsolved:,}"),
        ("Result value", lambda m: format_rate(m.solved_rate)),
        ("Times more steps", lambda m: f"{m.times_more_steps:,}"),
        ("Difference steps", lambda m: f"{m.difference_steps:,}"),
        ("Optimal steps", lambda m: format_rate(m.optimal_rate)),
    ]
    for label, fmt in fields:
        lines.append(f"| {label} | " + " | ".join(fmt(rows[n]) for n in names) + " |")
    return "\n".join(lines)
