"""The Gymnasium environment ``navtactic/Grid-v0``: one grid at a time over the batched world."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from navtactic.errors import NavtacticError
from navtactic.grid.world import ACTIONS, GridSpec, shared_world


class GridEnv(gym.Env):
    """The thesis grid task for one player: 144 binary inputs, 4 moves, +10 / -10 / -1, 10 steps.

    :param spec: grid size and items (the thesis's by default).
    :param grids: indices of the grids that ``reset`` draws from (all grids by default);
        ``reset(options={"grid": i})`` starts on grid ``i`` itself.
    """

    metadata = {"render_modes": ["ansi"]}

    def __init__(
        self, spec: GridSpec | None = None, grids: np.ndarray | None = None, render_mode: str | None = None
    ) -> None:
        self.world = shared_world(spec or GridSpec())
        self.grids = np.arange(len(self.world)) if grids is None else np.asarray(grids, dtype=np.int64)
        if len(self.grids) == 0 or self.grids.min() < 0 or self.grids.max() >= len(self.world):
            raise NavtacticError("the environment's grid indices must be non-empty and within the grid set.")
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0.0, 1.0, shape=(self.world.spec.obs_size,), dtype=np.float32)
        self.action_space = spaces.Discrete(len(ACTIONS))
        self._grid = np.zeros(1, dtype=np.int64)
        self._pos = np.zeros(1, dtype=np.int64)
        self._steps = np.zeros(1, dtype=np.int64)

    def _obs(self) -> np.ndarray:
        return self.world.observe(self._grid, self._pos)[0]

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if options and "grid" in options:
            grid = int(options["grid"])
            if not 0 <= grid < len(self.world):
                raise NavtacticError(f"grid {grid} is not one of the {len(self.world):,} grids.")
        else:
            grid = int(self.grids[self.np_random.integers(len(self.grids))])
        self._grid[0], self._pos[0], self._steps[0] = grid, self.world.player[grid], 0
        return self._obs(), {"grid": grid}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        new, reward, term, trunc, plus = self.world.step(self._grid, self._pos, np.array([int(action)]), self._steps)
        self._pos, self._steps = new, self._steps + 1
        info = {"grid": int(self._grid[0]), "reached_plus": bool(plus[0]), "steps": int(self._steps[0])}
        return self._obs(), float(reward[0]), bool(term[0]), bool(trunc[0]), info

    def render(self) -> str:
        return self.world.render(int(self._grid[0]), int(self._pos[0]))
