"""Environment steps per second on the highway scenarios: ours as configured, and stock highway-env;
the fast path (:mod:`navtactic.highway.fast`) against highway-env's own code, step for step."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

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


def throughput(names: list[str] | None = None, seconds: float = 5.0, compare_episodes: int = 0,
               compare_steps: int = 200) -> list[dict]:
    """Per scenario: our steps per second (continuous actions at 5 Hz, the tactical reward) and, where
    one exists, the stock environment's with its own defaults (discrete meta-actions at 1 Hz); with
    ``compare_episodes``, also :func:`compare_paths` (``fast_path``: highway-env's code against the fast path)."""
    rows = []
    for name in names or list(SCENARIOS):
        s = scenario(name)
        stock_id = s.reference_id or None
        row = {
            "scenario": s.name,
            "navtactic_steps_per_s": steps_per_second(lambda name=s.name: make_env(name), seconds),
            "stock_id": stock_id,
            "stock_steps_per_s": steps_per_second(stock(stock_id), seconds) if stock_id else None,
        }
        if compare_episodes:
            row["fast_path"] = compare_paths(s.name, compare_episodes, compare_steps)
        rows.append(row)
    return rows


def vehicle_state(env) -> list[tuple]:
    """Every vehicle's position, speed, heading, lane and crash flag, exactly."""
    return [(v.position.tobytes(), float(v.speed), float(v.heading), v.lane_index, bool(v.crashed))
            for v in env.unwrapped.road.vehicles]


def _same_reset(envs: list, seed: int) -> bool:
    obs = [env.reset(seed=seed)[0].tobytes() for env in envs]
    return obs[0] == obs[1] and vehicle_state(envs[0]) == vehicle_state(envs[1])


def compare_paths(name: str, seeds: int, steps: int, overrides: dict | None = None) -> dict:
    """Stock highway-env code and the fast path side by side on the same random continuous actions:
    ``seeds`` episodes (the next seed after each end) of ``steps`` steps each. Returns the steps
    compared, each path's steps per second (measured step by step, in turn), the largest difference
    of any vehicle's position [m] and the first step at which anything differed (observation, reward,
    termination, any vehicle's state), or None."""
    envs = [make_env(name, {**(overrides or {}), "fast_path": fast}) for fast in (False, True)]
    seconds = [0.0, 0.0]
    compared, worst, first_diff = 0, 0.0, None
    for episode in range(seeds):
        rng = np.random.default_rng(episode)
        seed = episode
        if not _same_reset(envs, seed) and first_diff is None:
            first_diff = compared
        for _ in range(steps):
            action = rng.uniform(-1, 1, 2).astype(np.float32)
            out = []
            for k, env in enumerate(envs):
                start = time.perf_counter()
                out.append(env.step(action))
                seconds[k] += time.perf_counter() - start
            compared += 1
            a, b = (np.array([v.position for v in e.unwrapped.road.vehicles]) for e in envs)
            worst = max(worst, float(np.abs(a - b).max()) if a.shape == b.shape else float("inf"))
            same = (out[0][0].tobytes() == out[1][0].tobytes() and out[0][1:4] == out[1][1:4]
                    and vehicle_state(envs[0]) == vehicle_state(envs[1]))
            if not same and first_diff is None:
                first_diff = compared
            if out[0][2] or out[0][3]:
                seed += 100_000
                if not _same_reset(envs, seed) and first_diff is None:
                    first_diff = compared
    for env in envs:
        env.close()
    return {"scenario": scenario(name).name, "steps": compared, "stock_path_steps_per_s": compared / seconds[0],
            "fast_path_steps_per_s": compared / seconds[1], "fast_path_speedup": seconds[0] / seconds[1],
            "max_position_diff_m": worst, "first_difference_at_step": first_diff}
