"""Evaluation on the highway scenarios: fixed seeds, one row per episode, a summary with 95% intervals.

Shaped like SB3's ``evaluate_policy``: the same episode seeds for every policy, a deterministic
policy, the figures a comparison needs. A policy here has ``act(obs) -> action`` and, if it reads the
road (the drivers of :mod:`navtactic.highway.drivers`), ``reset(env)`` after each reset.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np

from navtactic.errors import NavtacticError, PolicyFileError
from navtactic.highway.drivers import Driver
from navtactic.highway.episode import Episode
from navtactic.highway.scenarios import make_env
from navtactic.seeding import check_seed
from navtactic.stats import binomial_ci95, ci95

if TYPE_CHECKING:
    from highway_env.envs.common.abstract import AbstractEnv

EVAL_SEED_BASE = 1_000_000
"""Evaluation episodes use seeds EVAL_SEED_BASE + i, disjoint from training seeds (which stay below)."""


def episode_seeds(episodes: int, seed: int = 0) -> list[int]:
    """The seeds of ``episodes`` evaluation episodes (the same for every policy with the same ``seed``)."""
    check_seed(seed, "seed")
    if episodes < 1:
        raise NavtacticError(f"episodes must be at least 1, not {episodes}.")
    return [EVAL_SEED_BASE + seed * episodes + i for i in range(episodes)]


def run_episode(env, policy, seed: int) -> Episode:
    from highway_env.vehicle.kinematics import Vehicle

    from navtactic.highway.behaviour import Behaviour, road_arrays, step_measures, stock_collision_kind

    obs, info = env.reset(seed=seed)
    if isinstance(policy, Driver):
        policy.reset(env)
    total, progress, speeds, steps = 0.0, 0.0, [], 0
    collision = offroad = False
    terminated = truncated = False
    behaviour, one = Behaviour(1), np.zeros(1, dtype=np.int64)
    roads: dict[tuple, int] = {}
    while not (terminated or truncated):
        x_before = road_arrays(env)[0]
        obs, reward, terminated, truncated, info = env.step(policy.act(obs))
        x, lanes, vehicles, ego = road_arrays(env)
        speed = np.array([info["forward_speed"]]), np.array([info["lateral_speed"]])
        lane = env.unwrapped.vehicle.lane_index
        behaviour.add(
            one,
            step_measures(x_before, x, lanes, vehicles, ego, Vehicle.LENGTH, *speed),
            np.array([roads.setdefault(lane[:2], len(roads))]),
            np.array([lane[2]]),
        )
        total += reward
        progress += info["progress_m"]
        speeds.append(info["forward_speed"])
        collision |= bool(env.unwrapped.vehicle.crashed)  # the simulator's state, never the reward's term
        offroad |= info["offroad"]
        steps += 1
    frequency = env.unwrapped.config["policy_frequency"]
    completed, missed = info.get("route_completed"), info.get("missed_lane")
    return Episode(
        seed=seed,
        steps=steps,
        seconds=steps / frequency,
        episode_return=total,
        progress_m=progress,
        mean_speed=float(np.mean(speeds)),
        collision=collision,
        offroad=offroad,
        time_limit=bool(truncated and not terminated),
        route_completed=None if completed is None else bool(completed),
        **behaviour.figures(0),
        missed_lane=None if missed is None else bool(missed),
        collision_kind=stock_collision_kind(env) if collision else None,
    )


SHARES = ("collision_rate", "offroad_rate", "route_completion_rate")
"""The figures that are shares of episodes: their intervals are Clopper-Pearson's exact binomial ones."""


def summarise(episodes: list[Episode]) -> dict:
    """Mean of each figure over the episodes, with its 95% confidence interval (``<name>_ci``): for a share of
    episodes (:data:`SHARES`) Clopper-Pearson's exact binomial interval, for every other figure the bootstrap of
    the mean."""
    columns = {
        "collision_rate": [float(e.collision) for e in episodes],
        "offroad_rate": [float(e.offroad) for e in episodes],
        "mean_speed": [e.mean_speed for e in episodes],
        "mean_return": [e.episode_return for e in episodes],
        "mean_progress_m": [e.progress_m for e in episodes],
    }
    if all(e.route_completed is not None for e in episodes):
        columns["route_completion_rate"] = [float(bool(e.route_completed)) for e in episodes]
    for name in ("lane_changes", "lane_change_share", "overtakes", "mean_headway_s"):
        values = [getattr(e, name) for e in episodes if getattr(e, name) is not None]
        if values:  # the headway over the episodes that had a vehicle ahead
            columns[name] = [float(v) for v in values]
    out: dict = {"episodes": len(episodes)}
    for name, values in columns.items():
        out[name] = float(np.mean(values))
        out[f"{name}_ci"] = list(binomial_ci95(int(sum(values)), len(values)) if name in SHARES else ci95(values))
    return out


INCIDENTS = (("collisions", "collisions"), ("offroad", "off road"), ("missed_lanes", "missed lanes"))
"""The kinds of incident, by their count's key and their name: each episode's end is counted once, as a collision,
else off the road, else (on a corridor) in a lane that does not go on along the route."""


def incident_counts(episodes: list[Episode]) -> dict:
    """What safety at scale counts of evaluation episodes: their number, their kilometres of forward progress, the
    mean forward speed over them, each kind of incident (:data:`INCIDENTS`) and the collisions by who hit whom
    (``collision_kinds``, navtactic.highway.behaviour.collision_kind), all read from the simulator's state."""
    return {
        "episodes": len(episodes),
        "km": sum(e.progress_m for e in episodes) / 1000.0,
        "mean_speed": sum(e.mean_speed for e in episodes) / len(episodes),
        "collisions": sum(e.collision for e in episodes),
        "offroad": sum(e.offroad and not e.collision for e in episodes),
        "missed_lanes": sum(bool(e.missed_lane) and not (e.collision or e.offroad) for e in episodes),
        "collision_kinds": {
            kind: sum(e.collision_kind == kind for e in episodes)
            for kind in sorted({e.collision_kind for e in episodes if e.collision_kind is not None})
        },
    }


def incidents(counts: dict) -> int:
    """The incidents of :func:`incident_counts` (or of :func:`pool_counts`), every kind together."""
    return sum(counts[key] for key, _ in INCIDENTS)


def pool_counts(rows: list[dict]) -> dict:
    """Rows of :func:`incident_counts` as one (a policy's training seeds): their counts and kilometres summed, the
    mean speed over all their episodes."""
    episodes = sum(r["episodes"] for r in rows)
    out = {key: sum(r[key] for r in rows) for key in ("episodes", "km", *(k for k, _ in INCIDENTS))}
    out["mean_speed"] = sum(r["mean_speed"] * r["episodes"] for r in rows) / episodes
    if all("collision_kinds" in r for r in rows):  # rows measured before it was counted have none
        kinds: dict[str, int] = {}
        for r in rows:
            for kind, n in r["collision_kinds"].items():
                kinds[kind] = kinds.get(kind, 0) + n
        out["collision_kinds"] = dict(sorted(kinds.items()))
    return out


def per_1000_km(count: int, km: float) -> tuple[float, float, float]:
    """A count of events over ``km`` kilometres as (rate, low, high) per 1,000 km, with Garwood's exact 95% Poisson
    interval."""
    from navtactic.stats import poisson_ci95

    low, high = poisson_ci95(count, km / 1000.0)
    return 1000.0 * count / km, low, high


def format_interval(summary: dict, key: str, scale: float = 1.0, digits: int = 2, unit: str = "") -> str:
    """``mean<unit> [low, high]`` of a summary's figure and its 95% interval, times ``scale``; for a share of
    episodes (:data:`SHARES`) the exact binomial interval of its count, also where an older summary holds
    another."""
    low, high = summary[f"{key}_ci"]
    if key in SHARES:
        n = summary["episodes"]
        low, high = binomial_ci95(round(summary[key] * n), n)
    return f"{scale * summary[key]:.{digits}f}{unit} [{scale * low:.{digits}f}, {scale * high:.{digits}f}]"


def check_fits(env, policy) -> None:
    """A trained policy must see observations and give actions of the shapes it was trained on."""
    description = getattr(policy, "description", None)
    if not description:
        return
    obs = tuple(description["observation_space"]["shape"])
    if tuple(env.observation_space.shape) != obs:
        raise NavtacticError(
            f"the model was trained on observations of shape {obs}; this scenario gives "
            f"{tuple(env.observation_space.shape)}."
        )
    action = description["action_space"]
    kind = type(env.action_space).__name__
    if (
        action["type"] != kind
        or action.get("n", getattr(env.action_space, "n", None)) != getattr(env.action_space, "n", None)
        or tuple(action.get("shape", ())) != tuple(env.action_space.shape or ())
    ):
        raise NavtacticError(
            f"the model acts in a {action['type']} space that this scenario's {kind} action space is not."
        )


def evaluate(
    scenario: str, policy, episodes: int, seed: int = 0, overrides: dict | None = None, simulator: str = "stock"
) -> tuple[list[Episode], dict]:
    """``episodes`` episodes of ``policy`` on ``scenario``: (rows, summary). ``simulator="batched"`` runs
    them all at once on the batched simulator (a policy must then act on a batch of observations)."""
    from navtactic.highway.residual import KEY
    from navtactic.highway.sim.spec import check_simulator

    check_simulator(simulator)
    seeds = episode_seeds(episodes, seed)
    overrides = _own_actions(policy, overrides)
    if simulator == "batched":
        from navtactic.highway.sim.vector import HighwaySimEnv, run_episodes

        act = policy.act
        if isinstance(policy, Driver) and policy.batched:  # IDM+MOBIL: the residual mode's base, no correction
            overrides = {**overrides, KEY: 1.0}
            act = _no_correction
        elif isinstance(policy, Driver):
            raise NavtacticError("this driver reads highway-env's road itself; evaluate it with --sim stock.")
        check_fits(HighwaySimEnv(scenario, overrides), policy)
        rows = run_episodes(scenario, lambda obs, which: act(obs), seeds, overrides)
        return rows, summarise(rows)
    env = make_env(scenario, overrides)
    check_fits(env, policy)
    try:
        rows = [run_episode(env, policy, s) for s in seeds]
    finally:
        env.close()
    return rows, summarise(rows)


def _own_actions(policy, overrides: dict | None) -> dict:
    """The overrides a policy drives under: a driver gives whole actions, never corrections (no residual mode),
    from the road, not the observation (no observation extras)."""
    from navtactic.highway import extras
    from navtactic.highway.residual import KEY

    mine = (KEY, extras.KEY)
    return {k: v for k, v in (overrides or {}).items() if not (k in mine and isinstance(policy, Driver))}


def _no_correction(obs: np.ndarray) -> np.ndarray:
    return np.zeros((len(obs), 2), dtype=np.float32)


INTERFACE = ("action", "observation", "observation_extras", "policy_frequency", "residual")
"""The config keys that belong to a model rather than to its scenario: its action type (DQN's quantized
actions, highway-env's meta-actions), what it observes (with its extras, navtactic.highway.extras), how often
it decides, and whether its action is a correction on IDM+MOBIL's (navtactic.highway.residual)."""


def interface(overrides: dict) -> dict:
    """The keys of ``overrides`` that belong to the model (:data:`INTERFACE`)."""
    return {k: v for k, v in overrides.items() if k in INTERFACE}


def policy_task(sidecar: dict, env: str | None) -> tuple[str, dict]:
    """Where a saved policy drives: (scenario, overrides) from its sidecar.

    A policy runs on the scenario it was trained on, with its training overrides, unless ``env`` names another:
    then that scenario with only the overrides of :data:`INTERFACE` (how the policy acts and sees; check_fits
    asks for the same shapes), not those of the road and its traffic."""
    from navtactic.highway.scenarios import scenario

    task = sidecar.get("task") or {}
    if "scenario" not in task:
        raise PolicyFileError(f"the policy's sidecar (kind {sidecar.get('kind')!r}) names no highway scenario.")
    trained, overrides = task["scenario"], task.get("overrides", {})
    if env is None or scenario(env).name == scenario(trained).name:
        return trained, overrides
    return env, interface(overrides)


def write_gif(
    scenario: str, policy, path, seed: int = 0, episodes: int = 1, overrides: dict | None = None, index: int = 0
) -> None:
    """Evaluation episode ``index`` (the first by default) of ``policy`` as an animated GIF at ``path`` (one frame
    per decision)."""
    from pathlib import Path

    from PIL import Image

    from navtactic.artifacts import atomic_write

    env = make_env(scenario, _own_actions(policy, overrides))
    env.unwrapped.render_mode = "rgb_array"
    check_fits(env, policy)
    frames = []
    try:
        obs, _ = env.reset(seed=episode_seeds(episodes, seed)[index])
        if isinstance(policy, Driver):
            policy.reset(env)
        done = False
        while not done:
            frames.append(Image.fromarray(cast(np.ndarray, env.render())))  # an rgb_array frame
            obs, _, terminated, truncated, _ = env.step(policy.act(obs))
            done = terminated or truncated
        frames.append(Image.fromarray(cast(np.ndarray, env.render())))
    finally:
        env.close()
    highway: AbstractEnv = env.unwrapped
    frequency = highway.config["policy_frequency"]
    atomic_write(
        Path(path),
        lambda p: frames[0].save(
            p, format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / frequency), loop=0
        ),
    )
