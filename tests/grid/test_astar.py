"""A*'s step counts: the nearest plus as breadth-first search finds it, and an enclosed player."""

from __future__ import annotations

import numpy as np

from navtactic.grid.astar import astar_steps
from navtactic.grid.world import bfs_distances


def test_astar_equals_brute_force_bfs_on_every_grid(world):
    dist = bfs_distances(world.spec, world.blocked, world.plus_mask)
    bfs = dist[np.arange(len(world)), world.player]
    assert (bfs > 0).all()
    assert (world.optimal_steps() == bfs).all()
    assert world.optimal_steps().max() <= world.spec.max_steps


def test_astar_reports_unreachable():
    blocked = np.zeros(36, dtype=bool)
    blocked[[8, 13]] = True  # corner cell 7 enclosed
    for cell in range(36):
        r, c = divmod(cell, 6)
        if r in (0, 5) or c in (0, 5):
            blocked[cell] = True
    assert astar_steps(6, blocked, [7], 28) == -1
    assert astar_steps(6, blocked, [28], 10) == 3
    assert astar_steps(6, blocked, [19], 9) == 4  # around the wall at 13 (9 -> 15 -> 14 -> 20 -> 19)
