"""Environment steps per second on the highway scenarios: ours as configured, and stock highway-env."""

from __future__ import annotations

import time

import gymnasium as gym

from navtactic.highway.scenarios import SCENARIOS, make_env, scenario


def steps_per_second(make, seconds: float, seed: int = 0) -> float:
    """Random-action steps per second of an environment (resets included), one process."""
    env = make()
    env.reset(seed=seed)
    env.action_space.seed(seed)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        if terminated or truncated:
            env.reset()
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def stock(env_id: str):
    """A maker of the stock highway-env environment ``env_id`` with its own defaults."""
    def make():
        import highway_env  # noqa: F401

        return gym.make(env_id)

    return make


def throughput(names: list[str] | None = None, seconds: float = 5.0) -> list[dict]:
    """Per scenario: our steps per second (continuous actions at 5 Hz, the tactical reward) and, where
    one exists, the stock environment's with its own defaults (discrete meta-actions at 1 Hz)."""
    rows = []
    for name in names or list(SCENARIOS):
        s = scenario(name)
        stock_id = s.reference_id or None
        rows.append({
            "scenario": s.name,
            "navtactic_steps_per_s": steps_per_second(lambda name=s.name: make_env(name), seconds),
            "stock_id": stock_id,
            "stock_steps_per_s": steps_per_second(stock(stock_id), seconds) if stock_id else None,
        })
    return rows
