"""The A* oracle of the grid task: 4-neighbourhood, Manhattan heuristic, the optimal number of steps."""

from __future__ import annotations

import heapq

import numpy as np


def astar_steps(width: int, blocked: np.ndarray, plus_cells: list[int], start: int) -> int:
    """Fewest moves from ``start`` to any plus without entering a blocked cell; -1 if none.

    ``blocked`` is a flat boolean array over all cells (border walls, inner walls and minus items).
    The heuristic is the Manhattan distance to the nearest plus, which is admissible and consistent,
    so the first time a plus is popped its cost is optimal.
    """
    targets = [(p // width, p % width) for p in plus_cells]
    plus = set(plus_cells)

    def h(cell: int) -> int:
        r, c = divmod(cell, width)
        return min(abs(r - tr) + abs(c - tc) for tr, tc in targets)

    best = {start: 0}
    heap = [(h(start), 0, start)]
    while heap:
        _, g, cell = heapq.heappop(heap)
        if cell in plus:
            return g
        if g > best.get(cell, g):
            continue
        for nxt in (cell - width, cell + width, cell - 1, cell + 1):
            if blocked[nxt] and nxt not in plus:
                continue
            ng = g + 1
            if ng < best.get(nxt, 1 << 30):
                best[nxt] = ng
                heapq.heappush(heap, (ng + h(nxt), ng, nxt))
    return -1


def astar_steps_all(world) -> np.ndarray:
    """A*'s optimal step count for every grid of a :class:`~navtactic.grid.world.GridWorld`."""
    width = world.spec.width
    out = np.empty(len(world), dtype=np.int32)
    for i in range(len(world)):
        out[i] = astar_steps(width, world.blocked[i], world.plus[i].tolist(), int(world.player[i]))
    return out
