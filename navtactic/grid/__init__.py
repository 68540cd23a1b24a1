"""The thesis grid task (section 3.3): enumerated grids, batched world, Gymnasium env, A* oracle, metrics."""

import gymnasium

from navtactic.grid.world import ACTIONS, GridSpec, GridWorld

if "navtactic/Grid-v0" not in gymnasium.registry:
    gymnasium.register(id="navtactic/Grid-v0", entry_point="navtactic.grid.env:GridEnv")

__all__ = ["ACTIONS", "GridSpec", "GridWorld"]
