"""Fixtures of the batch tests: a tiny scenario (a grid with the A* oracle and a small DQN) and one uninterrupted
run of it, which tests of every backend compare against."""

from __future__ import annotations

from pathlib import Path

import pytest

from navtactic.batch.runner import run_batch

TINY = """
name = "tiny"

[experiments.grid]
level = "grid"
seeds = [0, 1]
env = {{ grid_size = 5, train_grids = 200, test_grids = 60 }}
eval = {{ split = "test" }}

[experiments.grid.policies.astar]
algo = "astar"

[experiments.grid.policies.dqn]
algo = "dqn"
budget = {budget}
options = {{ envs = 64, batch = 64, eval_every = 20, hidden = [16, 16] }}
{extra}
"""


def scenario(tmp_path: Path, name: str = "tiny.toml", budget: int = 20, extra: str = "") -> Path:
    path = tmp_path / name
    path.write_text(TINY.format(budget=budget, extra=extra), encoding="utf-8")
    return path


def text(path: Path) -> str:
    return path.read_text(encoding="utf-8")


NEAT_TINY = (
    TINY.format(budget=0, extra="").split("[experiments.grid.policies.astar]")[0]
    + '[experiments.grid.policies.neat]\nalgo = "neat"\nbudget = 4\n'
    + 'options = { checkpoint_every = 2, train_sample = 0 }\nneat = { "NEAT.pop_size" = 12 }\n'
)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict:
    """An uninterrupted run of the tiny scenario, shared by the tests that compare against it."""
    tmp = tmp_path_factory.mktemp("ref")
    path = scenario(tmp)
    out = tmp / "out"
    result = run_batch([path], out, backend="inline", progress=False)
    return {"path": path, "out": out, "result": result, "summary": text(out / "summary.csv")}
