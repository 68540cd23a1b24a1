"""The thesis grid task (section 3.3): enumerated grids, batched world, Gymnasium env, A* oracle, metrics."""

from navtactic.grid.world import ACTIONS, GridSpec, GridWorld

__all__ = ["ACTIONS", "GridSpec", "GridWorld"]
