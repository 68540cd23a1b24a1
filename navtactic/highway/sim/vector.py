"""The batched simulator as the environments learners use: a gymnasium ``VectorEnv``, an SB3 ``VecEnv``,
a single gymnasium ``Env``, and an episode runner that evaluates policies on many seeds at once.

Every one of them is :class:`~navtactic.highway.sim.simulator.BatchedHighway` underneath, so an
environment reset with seed ``s`` starts where stock highway-env's ``make_env(scenario)`` reset with
``s`` starts, and steps as it does (within 1e-6 m).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike

from navtactic.errors import EpisodeOverError, NavtacticError
from navtactic.highway.behaviour import Behaviour, collision_kind, step_measures
from navtactic.highway.episode import Episode
from navtactic.highway.reward import EPISODE_OVER, TERMS, check_action
from navtactic.highway.sim.layout import CRASHED, HEADING, L_SEGMENT, LANE, LENGTH, SPEED, X, Y
from navtactic.highway.sim.simulator import ROUTE, BatchedHighway, term_dict

if TYPE_CHECKING:
    from navtactic.highway.sim.sb3_vec import HighwayVecEnv


class HighwayVectorEnv(VectorEnv):
    """``num_envs`` highway scenarios as one gymnasium vector environment; an episode that ends is reset in
    the same step (``AutoresetMode.SAME_STEP``: its last observation is ``infos["final_obs"]``)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, name: str, num_envs: int, overrides: dict | None = None) -> None:
        self.sim = BatchedHighway(name, num_envs, overrides)
        self.num_envs = num_envs
        self.single_observation_space = self.sim.single_observation_space
        self.single_action_space = self.sim.single_action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if options:
            raise NavtacticError("the batched highway takes no reset options.")
        return self.sim.reset(seed), {}

    def step(self, actions: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.sim.step(actions)
        infos = {
            "forward_speed": info["forward_speed"],
            "progress_m": info["progress_m"],
            "crashed": info["crashed"],
            "offroad": info["offroad"],
            "rewards": {name: info["rewards"][:, t] for t, name in enumerate(TERMS)},
        }
        infos.update({key: info[key] for key in ROUTE if key in info})
        done = terminated | truncated
        if done.any():
            final = np.empty(self.num_envs, dtype=object)
            for b in np.flatnonzero(done):
                final[b] = info["final_obs"][b]
            infos["final_obs"], infos["_final_obs"] = final, done
        return obs, reward, terminated, truncated, infos


def sb3_vec_env(name: str, num_envs: int, overrides: dict | None = None, reward_scale: float = 1.0) -> HighwayVecEnv:
    """The batched highway as an SB3 ``VecEnv`` (SB3 is imported only here)."""
    from navtactic.highway.sim.sb3_vec import HighwayVecEnv

    return HighwayVecEnv(name, num_envs, overrides, reward_scale)


class HighwaySimEnv(gym.Env):
    """One batched-simulator highway as a plain gymnasium environment (the stock environment's interface:
    ``reset(seed=...)``, ``step(action)``, the tactical reward's info)."""

    metadata = {"render_modes": []}

    def __init__(self, name: str, overrides: dict | None = None) -> None:
        self.sim = BatchedHighway(name, 1, overrides)
        self.observation_space = self.sim.single_observation_space
        self.action_space = self.sim.single_action_space
        self.config = self.sim.config
        self.render_mode = None
        self.over = True
        """The episode has ended (or not begun): no step until the next reset."""

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.sim.reset_envs([0], [seed])
        self.over = False
        return self.sim.observe()[0], self._info(None)

    def _info(self, info: dict | None) -> dict:
        if info is None:
            out = {
                "rewards": dict.fromkeys(TERMS, 0.0),
                "forward_speed": float(self.sim.forward_speed()[0]),
                "lateral_speed": float(self.sim.lateral_speed()[0]),
                "progress_m": 0.0,
                "offroad": False,
                "crashed": False,
            }
            if self.sim.spec.corridor:
                out.update(route_completed=False, missed_lane=False, route_progress=0.0)
            return out
        out = {
            "rewards": term_dict(info["rewards"], 0),
            "forward_speed": float(info["forward_speed"][0]),
            "lateral_speed": float(info["lateral_speed"][0]),
            "progress_m": float(info["progress_m"][0]),
            "offroad": bool(info["offroad"][0]),
            "crashed": bool(info["crashed"][0]),
        }
        out.update({key: info[key][0].item() for key in ROUTE if key in info})
        return out

    def step(self, action: ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.over:
            raise EpisodeOverError(EPISODE_OVER)
        check_action(self.action_space, action)
        actions = np.asarray(action)[None]
        obs, reward, terminated, truncated, info = self.sim.step(actions, autoreset=False)
        self.over = bool(terminated[0] or truncated[0])
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), self._info(info)


def run_episodes(
    name: str,
    act: Callable[[np.ndarray, np.ndarray], np.ndarray],
    seeds: list[int],
    overrides: dict | None = None,
    batch: int = 256,
    sim: BatchedHighway | None = None,
) -> list[Episode]:
    """One episode per seed on the batched simulator, ``batch`` at a time: ``act(obs, which)`` gives the
    actions for the observations (M, rows, features) of the episodes ``which`` (indices into ``seeds``).
    Rows as :func:`navtactic.highway.evaluation.run_episode` gives them (on the corridor with
    ``route_completed``), in the order of ``seeds``."""
    if not seeds:
        return []
    sim = sim or BatchedHighway(name, min(batch, len(seeds)), overrides)
    width = sim.num_envs
    frequency = sim.spec.policy_frequency
    slot_episode = np.full(width, -1, dtype=np.int64)
    totals, progress, speed_sum = np.zeros(len(seeds)), np.zeros(len(seeds)), np.zeros(len(seeds))
    steps = np.zeros(len(seeds), dtype=np.int64)
    collision = np.zeros(len(seeds), dtype=bool)
    offroad = np.zeros(len(seeds), dtype=bool)
    time_limit = np.zeros(len(seeds), dtype=bool)
    completed = np.zeros(len(seeds), dtype=bool)
    missed = np.zeros(len(seeds), dtype=bool)
    kinds: list[str | None] = [None] * len(seeds)
    corridor = sim.spec.corridor
    behaviour = Behaviour(len(seeds))
    next_episode = 0

    def fill(slots: np.ndarray) -> None:
        nonlocal next_episode
        take = slots[: max(0, len(seeds) - next_episode)]
        slot_episode[slots] = -1
        slot_episode[take] = np.arange(next_episode, next_episode + len(take))
        sim.reset_envs(take, [seeds[e] for e in slot_episode[take]])
        next_episode += len(take)

    fill(np.arange(width))
    obs = sim.observe()
    neutral = np.zeros((width, *(sim.single_action_space.shape or ())), dtype=sim.single_action_space.dtype)
    while (slot_episode >= 0).any():
        active = slot_episode >= 0
        actions = neutral.copy()
        live = np.flatnonzero(active)
        actions[live] = act(obs[live], slot_episode[live])
        x_before = sim.f[live, :, X]
        obs, reward, terminated, truncated, info = sim.step(actions, autoreset=False, active=active)
        e = slot_episode[live]
        ego, lanes = sim.ego[live], sim.k[live, :, LANE]
        measures = step_measures(
            x_before,
            sim.f[live, :, X],
            lanes,
            sim.count[live] - len(sim.objects),
            ego,
            LENGTH,
            info["forward_speed"][live],
            info["lateral_speed"][live],
        )
        ego_lane = lanes[np.arange(len(live)), ego]
        behaviour.add(e, measures, sim.li[ego_lane, L_SEGMENT], ego_lane)
        totals[e] += reward[live]
        progress[e] += info["progress_m"][live]
        speed_sum[e] += info["forward_speed"][live]
        steps[e] += 1
        collision[e] |= info["crashed"][live]  # the ego's crash flag, never the reward's term
        offroad[e] |= info["offroad"][live]
        ended = live[(terminated | truncated)[live]]
        for b in ended[collision[slot_episode[ended]]]:  # who hit whom, before the road is drawn anew
            n = int(sim.count[b])
            kinds[slot_episode[b]] = collision_kind(
                sim.f[b, :n, X],
                sim.f[b, :n, Y],
                sim.f[b, :n, HEADING],
                sim.f[b, :n, SPEED],
                sim.k[b, :n, CRASHED],
                n - len(sim.objects),
                int(sim.ego[b]),
            )
        if len(ended):
            time_limit[slot_episode[ended]] = truncated[ended] & ~terminated[ended]
            if corridor:  # the last step's info, as run_episode reads it
                completed[slot_episode[ended]] = info["route_completed"][ended]
                missed[slot_episode[ended]] = info["missed_lane"][ended]
            fill(ended)
            obs = sim.observe()
    return [
        Episode(
            seed=int(seeds[i]),
            steps=int(steps[i]),
            seconds=float(steps[i] / frequency),
            episode_return=float(totals[i]),
            progress_m=float(progress[i]),
            mean_speed=float(speed_sum[i] / steps[i]),
            collision=bool(collision[i]),
            offroad=bool(offroad[i]),
            time_limit=bool(time_limit[i]),
            route_completed=bool(completed[i]) if corridor else None,
            **behaviour.figures(i),
            missed_lane=bool(missed[i]) if corridor else None,
            collision_kind=kinds[i],
        )
        for i in range(len(seeds))
    ]


__all__ = ["HighwaySimEnv", "HighwayVectorEnv", "run_episodes", "sb3_vec_env"]
