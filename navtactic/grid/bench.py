"""Throughput of the grid task: environment steps per second, batched world against the Gymnasium env."""

from __future__ import annotations

import time

import numpy as np

from navtactic.grid.env import GridEnv
from navtactic.grid.world import GridSpec, shared_world


def _batched(seconds: float, batch: int, rng: np.random.Generator) -> float:
    world = shared_world(GridSpec())
    grids = rng.integers(len(world), size=batch)
    pos, steps = world.player[grids].copy(), np.zeros(batch, dtype=np.int64)
    done_steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        world.observe(grids, pos)  # what a policy would read
        pos, _, term, trunc, _ = world.step(grids, pos, rng.integers(4, size=batch), steps)
        steps += 1
        reset = np.flatnonzero(term | trunc)
        grids[reset] = rng.integers(len(world), size=len(reset))
        pos[reset], steps[reset] = world.player[grids[reset]], 0
        done_steps += batch
    return done_steps / (time.perf_counter() - start)


def _gym(seconds: float, rng: np.random.Generator) -> float:
    env = GridEnv()
    env.reset(seed=int(rng.integers(1 << 31)))
    done_steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, term, trunc, _ = env.step(int(rng.integers(4)))
        done_steps += 1
        if term or trunc:
            env.reset()
    return done_steps / (time.perf_counter() - start)


def step_throughput(seconds: float = 3.0, batch: int = 4096, seed: int = 0) -> dict:
    """Random-action steps per second of both, measured one after the other in the same process."""
    rng = np.random.default_rng(seed)
    batched = _batched(seconds, batch, rng)
    gym_rate = _gym(seconds, rng)
    return {
        "batched_steps_per_s": batched,
        "gym_steps_per_s": gym_rate,
        "ratio": batched / gym_rate,
        "batch": batch,
        "seconds": seconds,
    }
