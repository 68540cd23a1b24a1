"""The NEAT core's runs: each draws from its own random states, so runs in one process do not mix."""

from __future__ import annotations

import random

from navtactic.grid.job import GridTrainJob
from navtactic.grid.level import GRID
from navtactic.grid.neat import grid_evolution, grid_policy, train_neat


def test_two_runs_alternating_in_one_process_equal_each_run_alone(tmp_path, world):
    """Generation by generation in turns, as a batch runner could; neither run nor the process's own
    random state notices the other. Each run alone is the grid's trainer as ``navtactic grid train``
    calls it (the run's policy and curve; tests/grid/test_neat.py checks what the job then writes)."""
    train, test = world.split(300, 200, 0)
    seeds = (7, 8)

    def job(name: str, seed: int) -> GridTrainJob:
        return GridTrainJob(
            algo="neat-thesis",
            seed=seed,
            out=tmp_path / name,
            train_grids=300,
            test_grids=200,
            progress=False,
            options={"generations": 3, "workers": 1, "neat_set": ["NEAT.pop_size=24"]},
        )

    outer = random.getstate()
    jobs = [job(f"turns{s}", s) for s in seeds]
    runs = [grid_evolution(j, world, train, test, GRID.learner(j.algo).options) for j in jobs]
    try:
        for _ in range(3):
            for run in runs:
                run.step()
    finally:
        for run in runs:
            run.close()
    assert random.getstate() == outer
    drop_time = lambda rows: [{k: v for k, v in r.items() if k != "seconds"} for r in rows]  # noqa: E731
    for run, j, seed in zip(runs, jobs, seeds, strict=True):
        alone = job(f"alone{seed}", seed)
        policy, info = train_neat(alone, world, train, test, GRID.learner(alone.algo).options)
        assert drop_time(run.curve) == drop_time(info["curve"]) and len(run.curve) == 3
        assert grid_policy(run, j).genome["connections"] == policy.genome["connections"]
    assert drop_time(runs[0].curve) != drop_time(runs[1].curve)
