"""The grid task's side of the batched NEAT evaluator: encodings and the rollout of all grids at once.

On the grid task the inputs are one-hot layers, so the input part of every node is a sum of a few
rows of the input-weight matrix (:class:`Encoding` says which: for the thesis's and the compact
encoding a part fixed per grid plus the player's row, for the egocentric one a part per player cell
plus one row per item). :func:`grid_rollout` plays all grids in one numba kernel
(:mod:`navtactic.grid.neat_kernel`); :func:`numpy_rollout` is the same in numpy, stepping all grids
together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navtactic.grid.neat_kernel import rollout_kernel
from navtactic.grid.world import REWARD_PLUS, REWARD_STEP, GridWorld, border_inputs, border_mask
from navtactic.learn.neat.evaluator import CompiledNet


# -- the grid task --------------------------------------------------------------------------------
@dataclass
class InputParts:
    """The input part of every node, for episodes ``i`` with the player on ``cell``::

        static[i or 0] + player[cell] + sum over items k of item_rows[item_index[cell, item_layer[k], item_cells[i, k]]]

    (the thesis and compact encodings have no item terms: their items are in ``static``; the
    egocentric one has nothing in ``static``: everything moves with the player).
    """

    static: np.ndarray
    player: np.ndarray
    item_rows: np.ndarray
    item_cells: np.ndarray
    item_layer: np.ndarray
    item_index: np.ndarray

    def __call__(self, rows: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """The input parts ``(len(rows), nodes)`` for episodes ``rows`` with players on ``cells``."""
        out = self.static[rows if len(self.static) > 1 else np.zeros_like(rows)] + self.player[cells]
        for k, layer in enumerate(self.item_layer.tolist()):
            out += self.item_rows[self.item_index[cells, layer, self.item_cells[rows, k]]]
        return out


class Encoding:
    """How a grid state becomes network inputs.

    - ``thesis``: the 144 one-hot values of Figure 3.4 (player, walls with the border, minus, plus).
    - ``items``: the same 144 values with the wall layer holding the wall items only, as thesis 3.3 words
      it ("all values are set to zero except the used item") and ``dqn-thesis`` reads it: the 20 border
      cells, walls to the dynamics, are not inputs that are on in every state.
    - ``compact``: one value per inner cell, a different number for each item (thesis 5.2).
    - ``ego``: the wall, minus and plus layers seen from the player: a 7x7 window centred on the
      player (offsets -3..3, which reach every inner cell from every inner cell), without the centre
      cell, which always holds the player: 3 x 48 = 144 binary values. Border cells inside the window
      count as walls. A rule learned for one player cell holds on all of them, as with the DQN's
      egocentric view.

    The thesis, items and compact encodings are a constant part per grid (walls, minus, plus) plus the
    player's part, so the input part of the nodes is ``static[grid] + player_rows[position]``; the
    egocentric one is a part per player cell (the border in the window) plus one weight row per item,
    chosen by the item's offset from the player. :meth:`parts` hides the difference.
    """

    NAMES = ("thesis", "items", "compact", "ego")
    WALL, MINUS, PLUS, PLAYER = -1.0, -0.5, 0.5, 1.0
    """Cell values of the compact encoding (thesis 5.2: "different numbers for the items")."""
    EGO_REACH = 3

    @classmethod
    def input_count(cls, spec, name: str) -> int:
        """Number of network inputs of encoding ``name`` on a grid of ``spec``."""
        side = 2 * cls.EGO_REACH + 1
        return {
            "thesis": spec.obs_size,
            "items": spec.obs_size,
            "compact": spec.inner_cells,
            "ego": 3 * (side * side - 1),
        }[name]

    def __init__(self, world: GridWorld, name: str = "thesis") -> None:
        if name not in self.NAMES:
            raise ValueError(f"unknown encoding {name!r}")
        self.world, self.name = world, name
        s = world.spec
        inner = np.array([r * s.width + c for r in range(1, s.height - 1) for c in range(1, s.width - 1)])
        self.inner = inner
        self.cell_to_inner = np.full(s.cells, -1, dtype=np.int64)
        self.cell_to_inner[inner] = np.arange(len(inner))
        self.num_inputs = self.input_count(s, name)
        if name in ("thesis", "items"):
            c = s.cells
            self.border_rows = border_inputs(s)
            self.constant_rows = self.border_rows if name == "thesis" else np.zeros(0, np.int64)
            self.item_rows = [(c + world.walls, 1.0), (2 * c + world.minus, 1.0), (3 * c + world.plus, 1.0)]
            self.player_rows = np.arange(c)  # indexed by cell
            self.player_value = 1.0
        elif name == "compact":
            self.constant_rows = np.zeros(0, dtype=np.int64)
            self.item_rows = [
                (self.cell_to_inner[world.walls], self.WALL),
                (self.cell_to_inner[world.minus], self.MINUS),
                (self.cell_to_inner[world.plus], self.PLUS),
            ]
            self.player_rows = self.cell_to_inner
            self.player_value = self.PLAYER
        else:
            self._init_ego()

    def _init_ego(self) -> None:
        s, reach = self.world.spec, self.EGO_REACH
        side = 2 * reach + 1
        offsets = [(dr, dc) for dr in range(-reach, reach + 1) for dc in range(-reach, reach + 1) if (dr, dc) != (0, 0)]
        window = {o: k for k, o in enumerate(offsets)}
        per_layer = side * side - 1
        # ego_index[p, layer, cell]: the input that an item of ``layer`` on ``cell`` switches on when the
        # player is on ``p``; num_inputs (a zero row) where the cell lies outside the window
        index = np.full((s.cells, 3, s.cells), self.num_inputs, dtype=np.int64)
        for p in range(s.cells):
            pr, pc = divmod(p, s.width)
            for cell in range(s.cells):
                k = window.get((cell // s.width - pr, cell % s.width - pc))
                if k is not None:
                    index[p, :, cell] = np.arange(3) * per_layer + k
        self.ego_index = index
        self.border_cells = np.flatnonzero(border_mask(s))
        self.ego_items = [self.world.walls, self.world.minus, self.world.plus]

    def parts(self, input_weights: np.ndarray, grids: np.ndarray) -> InputParts:
        """The input part of every node for the players of ``grids``, as :class:`InputParts`."""
        nodes = input_weights.shape[1]
        if self.name != "ego":
            return InputParts(
                self.static(input_weights, grids),
                self.player(input_weights),
                np.zeros((1, nodes)),
                np.zeros((len(grids), 0), dtype=np.int64),
                np.zeros(0, dtype=np.int64),
                np.zeros((1, 1, 1), dtype=np.int64),
            )
        w = np.vstack([input_weights, np.zeros((1, nodes))])
        cells = [c[grids] for c in self.ego_items]
        return InputParts(
            np.zeros((1, nodes)),
            w[self.ego_index[:, 0, self.border_cells]].sum(axis=1),  # the border in the window, per cell
            w,
            np.concatenate(cells, axis=1),
            np.concatenate([np.full(c.shape[1], layer) for layer, c in enumerate(cells)]),
            self.ego_index,
        )

    def table(self) -> tuple[np.ndarray, np.ndarray]:
        """The world's transition table as the rollout kernel reads it: next grid (-1: the episode
        ends) and the reward in float64, per grid and action (cached)."""
        if not hasattr(self, "_table"):
            nxt, reward, _ = self.world.transitions()
            self._table = (nxt, reward.astype(np.float64))
        return self._table

    def static(self, input_weights: np.ndarray, grids: np.ndarray) -> np.ndarray:
        """Input part of every node from the grid's fixed items, ``(len(grids), nodes)`` (thesis, items, compact)."""
        out = np.broadcast_to(input_weights[self.constant_rows].sum(axis=0), (len(grids), input_weights.shape[1]))
        out = out.copy()
        for rows, value in self.item_rows:
            for col in range(rows.shape[1]):
                out += value * input_weights[rows[grids, col]]
        return out

    def player(self, input_weights: np.ndarray) -> np.ndarray:
        """Input part from the player, indexed by cell, ``(cells, nodes)`` (zero on cells it cannot be)."""
        rows = input_weights[np.maximum(self.player_rows, 0)] * self.player_value
        rows[self.player_rows < 0] = 0.0
        return rows

    def from_obs(self, obs: np.ndarray) -> np.ndarray:
        """Network inputs (float64) from the world's 144-value observations."""
        obs = np.asarray(obs, dtype=np.float64)
        if self.name == "thesis":
            return obs
        if self.name == "items":
            obs = obs.copy()
            obs[:, self.border_rows] = 0.0
            return obs
        c = self.world.spec.cells
        layers = obs.reshape(len(obs), 4, c)
        if self.name == "ego":
            out = np.zeros((len(obs), self.num_inputs + 1))
            index = self.ego_index[layers[:, 0].argmax(axis=1)]  # (n, 3, cells)
            # each input of the window is one cell's of one layer (a plain assignment, not a sum); the cells
            # outside the window all land on the last column, which is dropped
            out[np.arange(len(obs))[:, None, None], index] = layers[:, 1:]
            return out[:, :-1]
        layers = layers[:, :, self.inner]
        return (
            self.PLAYER * layers[:, 0] + self.WALL * layers[:, 1] + self.MINUS * layers[:, 2] + self.PLUS * layers[:, 3]
        )

    def inputs(self, grids: np.ndarray, positions: np.ndarray) -> np.ndarray:
        return self.from_obs(self.world.observe(grids, positions))


def max_returns(world: GridWorld, grids: np.ndarray) -> np.ndarray:
    """The best return of each grid: the plus reached in A*'s number of steps."""
    steps = world.optimal_steps()[grids].astype(np.float64)
    if world.spec.reward == "steps":
        return 11.0 - steps + REWARD_STEP * (steps - 1)
    return REWARD_PLUS + REWARD_STEP * (steps - 1)


def grid_rollout(net: CompiledNet, encoding: Encoding, grids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Greedy episodes of ``net`` on ``grids``: (return, reached plus) per grid (one numba kernel)."""
    world = encoding.world
    grids = np.asarray(grids, dtype=np.int64)
    parts = encoding.parts(net.input_weights, grids)
    nxt, reward = encoding.table()
    return rollout_kernel(
        grids,
        parts.static,
        parts.player,
        parts.item_rows,
        parts.item_cells,
        parts.item_layer,
        parts.item_index,
        world.player,
        net.bias,
        net.response,
        net.act_codes,
        net.link_ptr,
        net.link_src,
        net.link_w,
        net.outputs,
        nxt,
        reward,
        world.spec.reward == "steps",
        world.spec.max_steps,
    )


def numpy_rollout(net: CompiledNet, encoding: Encoding, grids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The same episodes with numpy: all grids step together through the world's step and
    :meth:`CompiledNet.forward` (the kernel's check in the tests)."""
    world = encoding.world
    grids = np.asarray(grids, dtype=np.int64)
    pre = encoding.parts(net.input_weights, grids)
    pos = world.player[grids].copy()
    steps = np.zeros(len(grids), dtype=np.int64)
    returns = np.zeros(len(grids), dtype=np.float64)
    solved = np.zeros(len(grids), dtype=bool)
    alive = np.arange(len(grids))
    while len(alive):
        out = net.forward(pre(alive, pos[alive]))
        actions = np.argmax(out, axis=1)
        new, rewards, terminated, truncated, hit_plus = world.step(grids[alive], pos[alive], actions, steps[alive])
        pos[alive] = new
        steps[alive] += 1
        returns[alive] += rewards
        solved[alive[hit_plus]] = True
        alive = alive[~(terminated | truncated)]
    return returns, solved


def grid_fitness(
    net: CompiledNet, encoding: Encoding, grids: np.ndarray, best_returns: np.ndarray
) -> tuple[float, float]:
    """Thesis 3.4 step 6: the rewards summed over ``grids`` divided by the best possible sum
    (``best_returns``, :func:`max_returns` of the same grids); and the share of grids solved."""
    returns, solved = grid_rollout(net, encoding, grids)
    return float(returns.sum() / best_returns.sum()), float(solved.mean())


def reference_rollout(
    genome, config, encoding: Encoding, grids: np.ndarray
) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int, list[float]]]]:
    """The same episodes as :func:`grid_rollout`, one grid and one step at a time through neat-python's
    ``FeedForwardNetwork.activate`` (as the thesis evaluated, Algorithm 2): the return and whether the
    plus was reached per grid, and the (grid, position, outputs) of every state visited."""
    import neat

    world = encoding.world
    net = neat.nn.FeedForwardNetwork.create(genome, config)
    returns = np.zeros(len(grids))
    solved = np.zeros(len(grids), dtype=bool)
    visited: list[tuple[int, int, list[float]]] = []
    for i, g in enumerate(np.asarray(grids, dtype=np.int64).tolist()):
        one = np.array([g])
        pos, steps = world.player[one].copy(), np.zeros(1, dtype=np.int64)
        while True:
            out = net.activate(encoding.inputs(one, pos)[0].tolist())
            visited.append((g, int(pos[0]), out))
            pos, r, term, trunc, hit = world.step(one, pos, np.array([int(np.argmax(out))]), steps)
            steps += 1
            returns[i] += float(r[0])
            solved[i] |= bool(hit[0])
            if term[0] or trunc[0]:
                break
    return returns, solved, visited
