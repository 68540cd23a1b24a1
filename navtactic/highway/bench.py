"""Environment steps per second on the highway scenarios: ours as configured, and stock highway-env;
the fast path (:mod:`navtactic.highway.fast`) and the batched simulator (:mod:`navtactic.highway.sim`)
against highway-env's own code, step for step."""

from __future__ import annotations

import hashlib
import itertools
import json
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import numpy as np

from navtactic.errors import NavtacticError
from navtactic.highway.scenarios import SCENARIOS, make_env, scenario

if TYPE_CHECKING:
    from highway_env.envs.common.abstract import AbstractEnv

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


def stock(env_id: str) -> Callable[[], gym.Env]:
    """A maker of the stock highway-env environment ``env_id`` with its own defaults."""

    def make() -> gym.Env:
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
        row: dict[str, Any] = {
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
    (``merging``). The stock side is :func:`stock_trajectory`, the comparison :func:`compare_trajectory`."""
    trajectory = stock_trajectory(name, episodes, steps, actions, overrides, first_seed, reference_fast_path)
    return compare_trajectory(name, trajectory, overrides)


TRAJECTORY_STEPS = ("actions", "obs", "reward", "terminated", "truncated")
"""A trajectory's arrays with a row per step (all episodes one after the other); on the corridor also
:data:`ROUTE_STEPS`."""
ROUTE_STEPS = ("route_completed", "missed_lane", "route_progress")
TRAJECTORY_VEHICLES = ("position", "crashed", "lane", "target_lane")
"""A trajectory's arrays with a row per vehicle and step (each step's vehicles in the road's order)."""


def stock_trajectory(
    name: str,
    episodes: int,
    steps: int,
    actions: str = "idm",
    overrides: dict | None = None,
    first_seed: int = 0,
    reference_fast_path: bool = False,
) -> dict[str, np.ndarray]:
    """Stock highway-env's side of :func:`compare_batched`: what it did at every step, as arrays.

    ``driver`` names the actions; per episode ``seeds``, ``lengths`` (its steps), ``vehicles`` (its vehicle
    count) and ``ego`` (the ego's index); per step :data:`TRAJECTORY_STEPS` (and on the corridor
    :data:`ROUTE_STEPS`); per vehicle and step :data:`TRAJECTORY_VEHICLES`, the lanes as indices into
    ``lane_keys`` (a JSON list of highway-env's lane indices in the network's order; ``target_lane`` -1 for a
    vehicle without one)."""
    from navtactic.highway.drivers import IDMDriver, LaneDriver

    if actions not in ("idm", "lane", "random"):
        raise NavtacticError(f"compare with actions 'idm', 'lane' or 'random', not {actions!r}.")
    env = make_env(name, {**(overrides or {}), "fast_path": reference_fast_path})
    highway: AbstractEnv = env.unwrapped
    discrete = isinstance(env.action_space, gym.spaces.Discrete)
    if discrete and actions != "random":
        raise NavtacticError(
            "the drivers give continuous actions; compare a DiscreteAction scenario with random actions."
        )
    corridor = scenario(name).name == "corridor"
    per_step: dict[str, list] = {key: [] for key in TRAJECTORY_STEPS + (ROUTE_STEPS if corridor else ())}
    per_vehicle: dict[str, list] = {key: [] for key in TRAJECTORY_VEHICLES}
    seeds, lengths, vehicles, egos = [], [], [], []
    rows: dict = {}
    for episode in range(episodes):
        seed = first_seed + episode
        obs, _ = env.reset(seed=seed)
        if not rows:
            graph = highway.road.network.graph
            keys = [(f, t, i) for f, to in graph.items() for t, lanes in to.items() for i in range(len(lanes))]
            rows = {key: q for q, key in enumerate(keys)}
        drive = {"idm": IDMDriver, "lane": LaneDriver}[actions]() if actions != "random" else None
        if drive is not None:
            drive.reset(env)
        rng = np.random.default_rng(seed)
        road = highway.road.vehicles
        seeds.append(seed)
        vehicles.append(len(road))
        egos.append(road.index(highway.vehicle))
        length = 0
        for _ in range(steps):
            action: int | np.ndarray
            if discrete:
                action = int(rng.integers(cast(gym.spaces.Discrete, env.action_space).n))
            else:
                action = (rng.uniform(-1, 1, 2) if drive is None else np.asarray(drive.act(obs))).astype(np.float32)
            obs, reward, terminated, truncated, info = env.step(action)
            length += 1
            for key, value in zip(
                TRAJECTORY_STEPS, (action, np.array(obs), reward, terminated, truncated), strict=True
            ):
                per_step[key].append(value)
            if corridor:
                for key in ROUTE_STEPS:
                    per_step[key].append(info[key])
            for v in highway.road.vehicles:
                per_vehicle["position"].append(np.array(v.position, dtype=np.float64))  # a copy: it moves in place
                per_vehicle["crashed"].append(bool(v.crashed))
                per_vehicle["lane"].append(rows[v.lane_index])
                target = getattr(v, "target_lane_index", None)
                per_vehicle["target_lane"].append(-1 if target is None else rows[target])
            if terminated or truncated:
                break
        lengths.append(length)
    env.close()
    dtypes = {"actions": np.int64 if discrete else np.float32, "obs": np.float32, "reward": np.float64}
    dtypes |= {"route_progress": np.float64, "position": np.float64, "lane": np.int64, "target_lane": np.int64}
    out = {key: np.array(values, dtype=dtypes.get(key, bool)) for key, values in (per_step | per_vehicle).items()}
    out["position"] = out["position"].reshape(-1, 2)
    out.update(
        seeds=np.array(seeds, dtype=np.int64),
        lengths=np.array(lengths, dtype=np.int64),
        vehicles=np.array(vehicles, dtype=np.int64),
        ego=np.array(egos, dtype=np.int64),
        lane_keys=np.array(json.dumps(list(rows))),
        driver=np.array(actions),
    )
    return out


def compare_trajectory(name: str, trajectory: dict[str, np.ndarray], overrides: dict | None = None) -> dict:
    """The batched simulator given a :func:`stock_trajectory`'s seeds and actions, compared with what stock
    highway-env did: :func:`compare_batched`'s figures."""
    from navtactic.highway.sim.layout import CRASHED, L_ENDS_AT, LANE, MERGE_LOOKAHEAD, TARGET_LANE, X, Y
    from navtactic.highway.sim.simulator import BatchedHighway

    sim = BatchedHighway(name, 1, overrides)
    corridor = sim.spec.corridor
    stock_keys = [tuple(key) for key in json.loads(str(trajectory["lane_keys"]))]
    compared, worst, worst_obs, first_event = 0, 0.0, 0.0, None
    counts = {"ended": 0, "crashed": 0, "route_completed": 0, "missed_lane": 0, "merging": 0}
    t = v0 = 0  # the first step's row, and its first vehicle's
    for seed, length, n, ego in zip(
        trajectory["seeds"], trajectory["lengths"], trajectory["vehicles"], trajectory["ego"], strict=True
    ):
        sim.reset([int(seed)])
        for s in range(t, t + length):
            action = trajectory["actions"][s]
            sim_obs, sim_reward, sim_terminated, sim_truncated, sim_info = sim.step(np.array([action]), autoreset=False)
            compared += 1
            vs = slice(v0 + (s - t) * n, v0 + (s - t + 1) * n)
            if sim.count[0] - len(sim.objects) != n:
                first_event = compared if first_event is None else first_event
                worst = float("inf")
                break
            worst = max(worst, float(np.abs(trajectory["position"][vs] - sim.f[0, :n][:, [X, Y]]).max()))
            both = np.array([trajectory["obs"][s], sim_obs[0]])
            if np.isnan(both).any() and not np.array_equal(np.isnan(both[0]), np.isnan(both[1])):
                worst_obs = float("inf")  # NaN (an obstacle's heading) in one of them only
            worst_obs = max(worst_obs, float(np.nan_to_num(np.abs(both[0] - both[1]), nan=0.0).max()))
            keys = sim.lane_keys
            lanes, targets = trajectory["lane"][vs], trajectory["target_lane"][vs]
            events = (
                list(trajectory["crashed"][vs]) == list(sim.k[0, :n, CRASHED].astype(bool))
                and [stock_keys[q] for q in lanes] == [keys[q] for q in sim.k[0, :n, LANE]]
                and [stock_keys[q if q >= 0 else lane] for q, lane in zip(targets, lanes, strict=True)]
                == [keys[sim.k[0, i, TARGET_LANE if q >= 0 else LANE]] for i, q in enumerate(targets)]
                and abs(trajectory["reward"][s] - sim_reward[0]) <= 1e-9
                and trajectory["terminated"][s] == sim_terminated[0]
                and trajectory["truncated"][s] == sim_truncated[0]
            )
            if corridor:
                events = (
                    events
                    and trajectory["route_completed"][s] == sim_info["route_completed"][0]
                    and trajectory["missed_lane"][s] == sim_info["missed_lane"][0]
                    and abs(trajectory["route_progress"][s] - sim_info["route_progress"][0]) <= 1e-9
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
            if trajectory["terminated"][s] or trajectory["truncated"][s]:
                counts["ended"] += 1
                counts["crashed"] += int(trajectory["crashed"][vs][ego])
                if corridor:
                    counts["route_completed"] += int(trajectory["route_completed"][s])
                    counts["missed_lane"] += int(trajectory["missed_lane"][s])
        t += length
        v0 += length * n
    return {
        "scenario": scenario(name).name,
        "episodes": len(trajectory["seeds"]),
        "actions": str(trajectory["driver"]),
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


def compare_paths(name: str, seeds: int, steps: int, overrides: dict | None = None) -> dict:
    """Stock highway-env code and the fast path side by side on the same random continuous actions:
    ``seeds`` episodes (the next seed after each end) of ``steps`` steps each. Returns the steps
    compared, each path's steps per second (measured step by step, in turn), the largest difference
    of any vehicle's position [m] and the first step at which anything differed (observation, reward,
    termination, any vehicle's state), or None."""
    envs = [make_env(name, {**(overrides or {}), "fast_path": fast}) for fast in (False, True)]
    clocks = [[0.0], [0.0]]
    streams = [_signatures(env, _path_trace(env, seeds, steps, clock)) for env, clock in zip(envs, clocks, strict=True)]
    compared, worst, first_diff = _compare_signatures(*streams)
    for env in envs:
        env.close()
    seconds = [clock[0] for clock in clocks]
    return {
        "scenario": scenario(name).name,
        "steps": compared,
        "stock_path_steps_per_s": compared / seconds[0],
        "fast_path_steps_per_s": compared / seconds[1],
        "fast_path_speedup": seconds[0] / seconds[1],
        "max_position_diff_m": worst,
        "first_difference_at_step": first_diff,
    }


def path_record(name: str, seeds: int, steps: int, overrides: dict | None = None) -> dict[str, np.ndarray]:
    """Stock highway-env's side of :func:`compare_paths` (its own code), as arrays: per reset and step
    (``is_step``) a digest of everything compared (``digests``, SHA-256) and each vehicle's position
    (``positions``, ``vehicles`` of them per row)."""
    env = make_env(name, {**(overrides or {}), "fast_path": False})
    rows = list(_signatures(env, _path_trace(env, seeds, steps)))
    env.close()
    return {
        "is_step": np.array([kind == "step" for kind, _, _ in rows]),
        "digests": np.array([np.frombuffer(digest, dtype=np.uint8) for _, digest, _ in rows]),
        "vehicles": np.array([len(p) for _, _, p in rows], dtype=np.int64),
        "positions": np.concatenate([p for _, _, p in rows]).reshape(-1, 2),
    }


def compare_path_record(
    name: str, record: dict[str, np.ndarray], seeds: int, steps: int, overrides: dict | None = None
) -> dict:
    """The fast path on the episodes of a :func:`path_record` against what highway-env's own code did:
    :func:`compare_paths`'s steps, ``max_position_diff_m`` and ``first_difference_at_step``."""
    env = make_env(name, {**(overrides or {}), "fast_path": True})
    ends = np.cumsum(record["vehicles"])
    stored = (
        ("step" if is_step else "reset", digest.tobytes(), record["positions"][end - n : end])
        for is_step, digest, n, end in zip(record["is_step"], record["digests"], record["vehicles"], ends, strict=True)
    )
    compared, worst, first_diff = _compare_signatures(stored, _signatures(env, _path_trace(env, seeds, steps)))
    env.close()
    return {
        "scenario": scenario(name).name,
        "steps": compared,
        "max_position_diff_m": worst,
        "first_difference_at_step": first_diff,
    }


def _path_trace(env, seeds: int, steps: int, clock: list[float] | None = None):
    """The episodes :func:`compare_paths` runs on one environment: ``("reset", obs)`` after each reset
    and ``("step", (obs, reward, terminated, truncated, info))`` after each step; the steps' time
    (``env.step`` only) is added to ``clock[0]``."""
    for episode in range(seeds):
        rng = np.random.default_rng(episode)
        seed = episode
        yield "reset", env.reset(seed=seed)[0]
        for _ in range(steps):
            action = rng.uniform(-1, 1, 2).astype(np.float32)
            start = time.perf_counter()
            out = env.step(action)
            if clock is not None:
                clock[0] += time.perf_counter() - start
            yield "step", out
            if out[2] or out[3]:
                seed += 100_000
                yield "reset", env.reset(seed=seed)[0]


def _signatures(env, trace):
    """Each item of a :func:`_path_trace` as (kind, digest, positions): the digest of the observation's
    bytes, the reward's, termination and truncation (a step) and :func:`vehicle_state`."""
    for kind, value in trace:
        obs = value if kind == "reset" else value[0]
        digest = hashlib.sha256(kind.encode() + np.ascontiguousarray(obs).tobytes())
        if kind == "step":
            digest.update(np.float64(value[1]).tobytes() + bytes([bool(value[2]), bool(value[3])]))
        digest.update(repr(vehicle_state(env)).encode())
        yield kind, digest.digest(), np.array([v.position for v in env.unwrapped.road.vehicles]).reshape(-1, 2)


def _compare_signatures(a, b) -> tuple[int, float, int | None]:
    """Two runs' signatures in turn: (steps compared, the largest position difference [m], the first step
    at which anything differed or None); a run that resets or ends where the other does not differs there."""
    compared, worst, first_diff = 0, 0.0, None
    for x, y in itertools.zip_longest(a, b):
        if x is None or y is None or x[0] != y[0]:
            first_diff = compared if first_diff is None else first_diff
            break
        if x[0] == "step":
            compared += 1
            same_shape = x[2].shape == y[2].shape
            worst = max(worst, float(np.abs(x[2] - y[2]).max()) if same_shape else float("inf"))
        if x[1] != y[1] and first_diff is None:
            first_diff = compared
    return compared, worst, first_diff
