"""The batched simulator as an SB3 ``VecEnv``; this module imports SB3, so
:func:`navtactic.highway.sim.vector.sb3_vec_env` imports it only when it is asked for one."""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices

from navtactic.errors import NavtacticError
from navtactic.highway.sim.simulator import ROUTE, BatchedHighway, term_dict


class HighwayVecEnv(VecEnv):
    """``num_envs`` highway scenarios as one SB3 vector environment (auto-reset, ``terminal_observation``
    and ``TimeLimit.truncated`` in the infos, as SB3's own vector environments give them)."""

    def __init__(self, name: str, num_envs: int, overrides: dict | None = None, reward_scale: float = 1.0) -> None:
        self.sim = BatchedHighway(name, num_envs, overrides)
        self.reward_scale = float(reward_scale)
        self.render_mode = None
        super().__init__(num_envs, self.sim.single_observation_space, self.sim.single_action_space)
        self._actions: np.ndarray | None = None
        self.resumed = False

    def reset(self) -> np.ndarray:
        if self.resumed:  # the roads of a checkpoint go on where they were
            self.resumed = False
            return self.sim.observe()
        obs = self.sim.reset(list(self._seeds))
        self._reset_seeds()
        return obs

    def seed_each(self, seeds: list[int | None]) -> None:
        """The seeds of each road's next reset (SB3's ``seed(s)`` gives roads ``s + i``)."""
        if len(seeds) != self.num_envs:
            raise NavtacticError(f"seed_each needs {self.num_envs} seeds, not {len(seeds)}.")
        self._seeds = list(seeds)

    def resume(self, path: str | Path) -> None:
        """Put back the simulator of :meth:`BatchedHighway.save_state`; the next reset goes on from it."""
        self.sim.load_state(path)
        self.resumed = True

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        obs, reward, terminated, truncated, info = self.sim.step(cast(np.ndarray, self._actions))  # step_async's
        done = terminated | truncated
        infos = []
        for b in range(self.num_envs):
            row = {
                "rewards": term_dict(info["rewards"], b),
                "forward_speed": float(info["forward_speed"][b]),
                "progress_m": float(info["progress_m"][b]),
                "offroad": bool(info["offroad"][b]),
                "crashed": bool(info["crashed"][b]),
            }
            row.update({key: info[key][b].item() for key in ROUTE if key in info})
            if done[b]:
                row["terminal_observation"] = info["final_obs"][b]
                row["TimeLimit.truncated"] = bool(truncated[b] and not terminated[b])
            infos.append(row)
        return obs, (reward * self.reward_scale).astype(np.float32), done, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args, indices: VecEnvIndices = None, **kwargs) -> list[Any]:
        raise NavtacticError(f"the batched highway has no per-environment method {method_name}.")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)


__all__ = ["HighwayVecEnv"]
