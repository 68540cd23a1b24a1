"""The grid world of thesis 3.3: enumeration of all grids, the 144-value encoding and a batched step.

A grid is ``height x width`` cells with a surrounding wall; the items (one player, inner walls, minus
items and plus items) sit on the inner cells. The thesis's task is 6x6 with one of each item:
16*15*14*13 = 43,680 placements, of which 208 leave the player or the plus enclosed in a corner by
the inner wall and the minus; 43,472 grids remain. In general a grid is dropped when the player
cannot reach any plus without touching a wall or a minus, which for the thesis's sizes is exactly
the corner enclosure (a test checks the 208).

Cells are numbered row-major over the whole grid, border included. The observation is four stacked
layers of ``height*width`` binary values (Figure 3.4): player, walls (border included), minus, plus.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import asdict, dataclass

import numpy as np

from navtactic.errors import NavtacticError
from navtactic.seeding import check_seed

ACTIONS = ("up", "down", "left", "right")
REWARD_PLUS = 10.0
REWARD_HIT = -10.0
REWARD_STEP = -1.0
MAX_STEPS = 10
MAX_ENUMERATED = 5_000_000


@dataclass(frozen=True)
class GridSpec:
    """Size and item counts of a grid task; the defaults are exactly the thesis's."""

    height: int = 6
    width: int = 6
    walls: int = 1
    minus: int = 1
    plus: int = 1
    max_steps: int = MAX_STEPS
    reward: str = "thesis"
    """'thesis': +10 plus, -10 wall or minus, -1 a step; 'steps': the plus pays 11 - steps (4.1.10)."""

    def __post_init__(self) -> None:
        if self.height < 3 or self.width < 3:
            raise NavtacticError(f"a grid needs at least 3x3 cells (one inner cell), not {self.height}x{self.width}.")
        if self.walls < 0 or self.minus < 0 or self.plus < 1:
            raise NavtacticError("item counts must be walls >= 0, minus >= 0 and plus >= 1.")
        items = 1 + self.walls + self.minus + self.plus
        if items > self.inner_cells:
            raise NavtacticError(
                f"{items} items do not fit on the {self.inner_cells} inner cells of a {self.height}x{self.width} grid."
            )
        if self.max_steps < 1:
            raise NavtacticError(f"max_steps must be at least 1, not {self.max_steps}.")
        if self.reward not in ("thesis", "steps"):
            raise NavtacticError(f"unknown reward {self.reward!r}; choose 'thesis' or 'steps'.")

    @property
    def cells(self) -> int:
        return self.height * self.width

    @property
    def inner_cells(self) -> int:
        return (self.height - 2) * (self.width - 2)

    @property
    def obs_size(self) -> int:
        return 4 * self.cells

    def placements(self) -> int:
        """Number of placements before unsolvable grids are dropped (items of one kind are alike)."""
        n = self.inner_cells
        return (
            n
            * math.comb(n - 1, self.walls)
            * math.comb(n - 1 - self.walls, self.minus)
            * math.comb(n - 1 - self.walls - self.minus, self.plus)
        )

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> GridSpec:
        try:
            return cls(**data)
        except TypeError as exc:
            raise NavtacticError(f"not a grid spec: {exc}.") from None


def _inner_cells(spec: GridSpec) -> np.ndarray:
    return np.array([r * spec.width + c for r in range(1, spec.height - 1) for c in range(1, spec.width - 1)])


def _enumerate(spec: GridSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All placements in a fixed order: player, then wall, minus and plus combinations (lexicographic)."""
    count = spec.placements()
    if count > MAX_ENUMERATED:
        raise NavtacticError(
            f"a {spec.height}x{spec.width} grid with these items has {count:,} placements, more than the "
            f"{MAX_ENUMERATED:,} that can be enumerated."
        )
    inner = _inner_cells(spec)
    n = len(inner)
    player, walls, minus, plus = [], [], [], []
    for p in range(n):
        rest = [i for i in range(n) if i != p]
        for w in itertools.combinations(rest, spec.walls):
            rest_w = [i for i in rest if i not in w]
            for m in itertools.combinations(rest_w, spec.minus):
                rest_m = [i for i in rest_w if i not in m]
                for q in itertools.combinations(rest_m, spec.plus):
                    player.append(p)
                    walls.append(w)
                    minus.append(m)
                    plus.append(q)
    k = len(player)
    as_cells = lambda idx, width: inner[np.asarray(idx, dtype=np.int64).reshape(k, width)]  # noqa: E731
    return (
        inner[np.asarray(player)],
        as_cells(walls, spec.walls),
        as_cells(minus, spec.minus),
        as_cells(plus, spec.plus),
    )


def _masks(spec: GridSpec, cells: np.ndarray) -> np.ndarray:
    out = np.zeros((cells.shape[0], spec.cells), dtype=bool)
    if cells.shape[1]:
        np.put_along_axis(out, cells, True, axis=1)
    return out


def border_mask(spec: GridSpec) -> np.ndarray:
    grid = np.ones((spec.height, spec.width), dtype=bool)
    grid[1:-1, 1:-1] = False
    return grid.ravel()


def border_inputs(spec: GridSpec) -> np.ndarray:
    """Indices of the border cells in the wall layer of an observation: the inputs that thesis 3.3's
    encoding leaves at zero (each item layer holds its items only) and that are 1 in every state here."""
    return spec.cells + np.flatnonzero(border_mask(spec))


def bfs_distances(spec: GridSpec, blocked: np.ndarray, plus: np.ndarray) -> np.ndarray:
    """Steps from every cell to the nearest plus avoiding blocked cells, for a batch of grids at once.

    A brute-force breadth-first sweep: -1 where no plus is reachable (and on blocked cells).
    """
    n = blocked.shape[0]
    h, w = spec.height, spec.width
    dist = np.where(plus, 0, -1).astype(np.int32).reshape(n, h, w)
    free = (~blocked).reshape(n, h, w)
    frontier = plus.reshape(n, h, w).copy()
    step = 0
    while frontier.any():
        step += 1
        grown = np.zeros_like(frontier)
        grown[:, 1:, :] |= frontier[:, :-1, :]
        grown[:, :-1, :] |= frontier[:, 1:, :]
        grown[:, :, 1:] |= frontier[:, :, :-1]
        grown[:, :, :-1] |= frontier[:, :, 1:]
        frontier = grown & free & (dist < 0)
        dist[frontier] = step
    return dist.reshape(n, h * w)


class GridWorld:
    """All solvable grids of a spec, their encodings, and a batched step over any subset of them.

    :param spec: grid size and item counts (the thesis's by default).
    """

    def __init__(self, spec: GridSpec | None = None) -> None:
        self.spec = spec or GridSpec()
        s = self.spec
        player, walls, minus, plus = _enumerate(s)
        self.placements = len(player)
        wall_mask = _masks(s, walls) | border_mask(s)
        minus_mask = _masks(s, minus)
        plus_mask = _masks(s, plus)
        blocked = wall_mask | minus_mask
        dist = bfs_distances(s, blocked, plus_mask)
        solvable = dist[np.arange(len(player)), player] > 0
        self.dropped = int((~solvable).sum())
        self.player = player[solvable]
        self.walls = walls[solvable]
        self.minus = minus[solvable]
        self.plus = plus[solvable]
        self.wall_mask = wall_mask[solvable]
        self.minus_mask = minus_mask[solvable]
        self.plus_mask = plus_mask[solvable]
        self.blocked = blocked[solvable]
        self._static = np.concatenate(
            [np.zeros_like(self.wall_mask), self.wall_mask, self.minus_mask, self.plus_mask], axis=1
        ).astype(np.float32)
        self.deltas = np.array([-s.width, s.width, -1, 1], dtype=np.int64)

    def __len__(self) -> int:
        return len(self.player)

    # -- splits ---------------------------------------------------------------------------------
    def split(self, train: int = 7500, test: int = 2500, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """A seeded train/test split of grid indices (disjoint, drawn without replacement)."""
        check_seed(seed, "split seed")
        if train < 1 or test < 0:
            raise NavtacticError(
                f"the split needs at least one training grid and no negative sizes (train={train}, test={test})."
            )
        if train + test > len(self):
            raise NavtacticError(
                f"a split of {train:,} + {test:,} grids is larger than the {len(self):,} grids of this task."
            )
        order = np.random.default_rng(seed).permutation(len(self))
        return np.sort(order[:train]), np.sort(order[train : train + test])

    # -- encoding -------------------------------------------------------------------------------
    def observe(self, grids: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """The 4-layer binary observation (float32, ``(len(grids), 4*cells)``) with the player at ``positions``."""
        obs = self._static[grids].copy()
        obs[np.arange(len(grids)), positions] = 1.0
        return obs

    # -- dynamics -------------------------------------------------------------------------------
    def step(
        self, grids: np.ndarray, positions: np.ndarray, actions: np.ndarray, steps: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Move the players of ``grids`` from ``positions`` by ``actions``; ``steps`` counts moves so far.

        Returns ``(new_positions, rewards, terminated, truncated, reached_plus)``: reaching a plus pays
        +10 (or 11 - steps with the 'steps' reward), a wall or a minus -10, both end the episode; any
        other move costs -1, and the episode is cut after ``max_steps`` moves.
        """
        new = positions + self.deltas[actions]
        hit_plus = self.plus_mask[grids, new]
        hit_block = self.blocked[grids, new]
        steps = steps + 1
        rewards = np.full(len(grids), REWARD_STEP, dtype=np.float32)
        if self.spec.reward == "steps":
            rewards[hit_plus] = 11.0 - steps[hit_plus]
        else:
            rewards[hit_plus] = REWARD_PLUS
        rewards[hit_block] = REWARD_HIT
        terminated = hit_plus | hit_block
        truncated = ~terminated & (steps >= self.spec.max_steps)
        return new, rewards, terminated, truncated, hit_plus

    def transitions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The task as a table: for every grid and action, the next grid, the reward and termination.

        A grid is a state: the player moving to a free cell gives the grid with the same walls, minus
        and plus and the player on that cell, which is itself one of the grids (it reaches the plus,
        as the grid it came from did). ``next[g, a]`` is -1 where the move ends the episode. Rewards
        are the thesis's (+10 / -10 / -1); the step limit is not part of the table.
        """
        if not hasattr(self, "_transitions"):
            layout_keys = np.concatenate([self.walls, self.minus, self.plus], axis=1)
            _, layout = np.unique(layout_keys, axis=0, return_inverse=True)
            layout = layout.ravel()
            index = np.full((layout.max() + 1, self.spec.cells), -1, dtype=np.int64)
            index[layout, self.player] = np.arange(len(self))
            new = self.player[:, None] + self.deltas[None, :]
            rows = np.arange(len(self))[:, None]
            hit_plus, hit_block = self.plus_mask[rows, new], self.blocked[rows, new]
            terminal = hit_plus | hit_block
            nxt = np.where(terminal, -1, index[layout[:, None], new])
            reward = np.where(hit_plus, REWARD_PLUS, np.where(hit_block, REWARD_HIT, REWARD_STEP)).astype(np.float32)
            self._transitions = (nxt, reward, terminal)
        return self._transitions

    def optimal_steps(self) -> np.ndarray:
        """A*'s number of steps from the player to the nearest plus, for every grid (cached)."""
        if not hasattr(self, "_optimal"):
            from navtactic.grid.astar import astar_steps_all

            self._optimal = astar_steps_all(self)
        return self._optimal

    def render(self, grid: int, position: int | None = None) -> str:
        """A text picture of one grid: '#' wall, 'P' player, '-' minus, '+' plus, '.' free."""
        s = self.spec
        pos = self.player[grid] if position is None else position
        chars = []
        for c in range(s.cells):
            if c == pos:
                chars.append("P")
            elif self.wall_mask[grid, c]:
                chars.append("#")
            elif self.minus_mask[grid, c]:
                chars.append("-")
            elif self.plus_mask[grid, c]:
                chars.append("+")
            else:
                chars.append(".")
        return "\n".join("".join(chars[r * s.width : (r + 1) * s.width]) for r in range(s.height))


@functools.lru_cache(maxsize=8)
def shared_world(spec: GridSpec | None = None) -> GridWorld:
    """One enumerated world per spec and process, shared read-only by training, evaluation and environments
    (enumerating the thesis's 43,472 grids and A*'s step counts on them take seconds, the same every time)."""
    return GridWorld(spec or GridSpec())
