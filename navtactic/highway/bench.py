"""Environment steps per second on the highway scenarios: ours as configured, and stock highway-env;
the fast path (:mod:`navtactic.highway.fast`) and the batched simulator (:mod:`navtactic.highway.sim`)
against highway-env's own code, step for step."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from navtactic.errors import NavtacticError
from navtactic.highway.scenarios import SCENARIOS, make_env, scenario

BATCH = 256
"""Environments the batched simulator steps at once in ``navtactic bench highway``."""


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


def throughput(
    names: list[str] | None = None,
    seconds: float = 5.0,
    compare_episodes: int = 0,
    compare_steps: int = 200,
    batch: int = BATCH,
) -> list[dict]:
    """Per scenario: our steps per second (continuous actions at 5 Hz, the tactical reward, the fast path),
    ``stock_steps_per_s`` (the same scenario on highway-env's own code) and, where one exists, the
    reference environment's with its own defaults (``reference_id``: discrete meta-actions at 1 Hz).
    Where the batched simulator models the scenario: ``fast_steps_per_s`` (``batch`` environments, one
    core), ``speedup`` over stock and, with ``compare_episodes``, :func:`compare_batched`'s
    ``max_position_diff_m``. With ``compare_episodes``, also :func:`compare_paths` (``fast_path``)."""
    from navtactic.highway.sim.spec import MODELLED

    rows = []
    for name in names or list(SCENARIOS):
        s = scenario(name)
        reference_id = s.reference_id or None
        stock_rate = steps_per_second(lambda name=s.name: make_env(name, {"fast_path": False}), seconds)
        row = {
            "scenario": s.name,
            "navtactic_steps_per_s": steps_per_second(lambda name=s.name: make_env(name), seconds),
            "stock_steps_per_s": stock_rate,
            "reference_id": reference_id,
            "reference_steps_per_s": steps_per_second(stock(reference_id), seconds) if reference_id else None,
            "fast_steps_per_s": None,
            "batch": None,
            "speedup": None,
            "max_position_diff_m": None,
        }
        if s.env_id in MODELLED:
            fast = batched_steps_per_second(s.name, batch, seconds)
            row.update(fast_steps_per_s=fast, batch=batch, speedup=fast / stock_rate)
            if compare_episodes:
                row["batched"] = compare_batched(s.name, compare_episodes, compare_steps)
                row["max_position_diff_m"] = row["batched"]["max_position_diff_m"]
        if compare_episodes:
            row["fast_path"] = compare_paths(s.name, compare_episodes, compare_steps)
        rows.append(row)
    return rows


def batched_steps_per_second(name: str, batch: int, seconds: float, seed: int = 0) -> float:
    """Environment steps per second of the batched simulator with ``batch`` environments and random
    continuous actions (the episodes that end are reset in the same step, and that is counted)."""
    from navtactic.highway.sim.simulator import BatchedHighway

    sim = BatchedHighway(name, batch)
    sim.reset(seed)
    rng = np.random.default_rng(seed)

    def sample() -> np.ndarray:
        if isinstance(sim.single_action_space, gym.spaces.Discrete):
            return rng.integers(sim.single_action_space.n, size=batch)
        return rng.uniform(-1, 1, (batch, 2)).astype(np.float32)

    sim.step(sample())  # compiles (or loads) the simulator's kernels before the clock starts
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        sim.step(sample())
        steps += batch
    return steps / (time.perf_counter() - start)


def compare_batched(
    name: str,
    episodes: int,
    steps: int,
    actions: str = "idm",
    overrides: dict | None = None,
    first_seed: int = 0,
    reference_fast_path: bool = False,
) -> dict:
    """Stock highway-env (its own code) and the batched simulator side by side: ``episodes`` episodes
    (seeds ``first_seed``, ...) of at most ``steps`` steps, both reset with the episode's seed (the
    simulator draws its own initial state) and given the same actions: navtactic's IDM+MOBIL driver's
    on the stock road (``actions="idm"``), its lane keeper's (``"lane"``) or uniform random ones
    (``"random"``; random indices for a ``DiscreteAction`` scenario). ``reference_fast_path`` runs the
    stock side through the fast path, which is bit-identical to highway-env's code
    (:mod:`navtactic.highway.fast`) and faster. Returns the steps compared, the largest difference of
    any vehicle's position [m] and of any observation entry, and
    the first step at which an event differed (a crash, a vehicle's lane or target lane, the reward
    by more than 1e-9, termination or truncation, and on the corridor the route's end, a missed lane or
    the route's progress), or None; also how many episodes ended before ``steps`` (``ended``) and how
    many of those in a crash, and on the corridor how many with the route completed or a lane missed,
    and how many vehicle-steps had a car changing lanes within the merge look-ahead of its lane's end
    (``merging``)."""
    from navtactic.highway.drivers import driver
    from navtactic.highway.sim.layout import CRASHED, L_ENDS_AT, LANE, MERGE_LOOKAHEAD, TARGET_LANE, X, Y
    from navtactic.highway.sim.simulator import BatchedHighway

    if actions not in ("idm", "lane", "random"):
        raise NavtacticError(f"compare with actions 'idm', 'lane' or 'random', not {actions!r}.")
    env = make_env(name, {**(overrides or {}), "fast_path": reference_fast_path})
    sim = BatchedHighway(name, 1, overrides)
    discrete = isinstance(env.action_space, gym.spaces.Discrete)
    if discrete and actions != "random":
        raise NavtacticError(
            "the drivers give continuous actions; compare a DiscreteAction scenario with random actions."
        )
    compared, worst, worst_obs, first_event = 0, 0.0, 0.0, None
    counts = {"ended": 0, "crashed": 0, "route_completed": 0, "missed_lane": 0, "merging": 0}
    corridor = sim.spec.corridor
    for episode in range(episodes):
        seed = first_seed + episode
        obs, _ = env.reset(seed=seed)
        sim.reset([seed])
        drive = driver(actions) if actions != "random" else None
        if drive is not None:
            drive.reset(env)
        rng = np.random.default_rng(seed)
        for _ in range(steps):
            if discrete:
                action = int(rng.integers(env.action_space.n))
            else:
                action = (rng.uniform(-1, 1, 2) if drive is None else np.asarray(drive.act(obs))).astype(np.float32)
            obs, reward, terminated, truncated, info = env.step(action)
            sim_obs, sim_reward, sim_terminated, sim_truncated, sim_info = sim.step(np.array([action]), autoreset=False)
            compared += 1
            vehicles = env.unwrapped.road.vehicles
            n = len(vehicles)
            if sim.count[0] - len(sim.objects) != n:
                first_event = compared if first_event is None else first_event
                worst = float("inf")
                break
            position = np.array([v.position for v in vehicles])
            worst = max(worst, float(np.abs(position - sim.f[0, :n][:, [X, Y]]).max()))
            both = np.array([obs, sim_obs[0]])
            if np.isnan(both).any() and not np.array_equal(np.isnan(both[0]), np.isnan(both[1])):
                worst_obs = float("inf")  # NaN (an obstacle's heading) in one of them only
            worst_obs = max(worst_obs, float(np.nan_to_num(np.abs(both[0] - both[1]), nan=0.0).max()))
            keys = sim.lane_keys
            events = (
                [bool(v.crashed) for v in vehicles] == list(sim.k[0, :n, CRASHED].astype(bool))
                and [v.lane_index for v in vehicles] == [keys[q] for q in sim.k[0, :n, LANE]]
                and [getattr(v, "target_lane_index", v.lane_index) for v in vehicles]
                == [
                    keys[sim.k[0, i, TARGET_LANE if hasattr(v, "target_lane_index") else LANE]]
                    for i, v in enumerate(vehicles)
                ]
                and abs(reward - sim_reward[0]) <= 1e-9
                and terminated == sim_terminated[0]
                and truncated == sim_truncated[0]
            )
            if corridor:
                events = (
                    events
                    and info["route_completed"] == sim_info["route_completed"][0]
                    and info["missed_lane"] == sim_info["missed_lane"][0]
                    and abs(info["route_progress"] - sim_info["route_progress"][0]) <= 1e-9
                )
                lanes = sim.k[0, :n, LANE]
                counts["merging"] += int(
                    (
                        (lanes != sim.k[0, :n, TARGET_LANE])
                        & (sim.lt[lanes, L_ENDS_AT] - sim.f[0, :n, X] <= MERGE_LOOKAHEAD)
                    ).sum()
                )
            if not events and first_event is None:
                first_event = compared
            if terminated or truncated:
                counts["ended"] += 1
                counts["crashed"] += int(env.unwrapped.vehicle.crashed)
                if corridor:
                    counts["route_completed"] += int(info["route_completed"])
                    counts["missed_lane"] += int(info["missed_lane"])
                break
    env.close()
    return {
        "scenario": scenario(name).name,
        "episodes": episodes,
        "actions": actions,
        "steps": compared,
        "max_position_diff_m": worst,
        "max_observation_diff": worst_obs,
        "first_event_difference_at_step": first_event,
        **counts,
    }


def vehicle_state(env) -> list[tuple]:
    """Every vehicle's position, speed, heading, lane and crash flag, exactly."""
    return [
        (v.position.tobytes(), float(v.speed), float(v.heading), v.lane_index, bool(v.crashed))
        for v in env.unwrapped.road.vehicles
    ]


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
            same = (
                out[0][0].tobytes() == out[1][0].tobytes()
                and out[0][1:4] == out[1][1:4]
                and vehicle_state(envs[0]) == vehicle_state(envs[1])
            )
            if not same and first_diff is None:
                first_diff = compared
            if out[0][2] or out[0][3]:
                seed += 100_000
                if not _same_reset(envs, seed) and first_diff is None:
                    first_diff = compared
    for env in envs:
        env.close()
    return {
        "scenario": scenario(name).name,
        "steps": compared,
        "stock_path_steps_per_s": compared / seconds[0],
        "fast_path_steps_per_s": compared / seconds[1],
        "fast_path_speedup": seconds[0] / seconds[1],
        "max_position_diff_m": worst,
        "first_difference_at_step": first_diff,
    }
