"""The batched NEAT evaluator: a genome compiled once into arrays, run on all grids at once in numpy.

A genome becomes a :class:`CompiledNet`: the nodes neat-python's ``FeedForwardNetwork`` would
evaluate (same ``feed_forward_layers`` order, same pruning of nodes the outputs do not need, disabled
links dropped), their bias, response and activation, a dense matrix of input weights and, per layer,
the weights from earlier nodes. ``activate`` gives the same float64 outputs as
``FeedForwardNetwork.activate`` for any batch of inputs (up to summation order).

On the grid task the inputs are one-hot layers, so the input part of every node is a sum of a few
rows of the input-weight matrix: one row for the player, and rows for walls, minus and plus that do
not change while the player moves. :func:`grid_fitness` adds the static rows once per grid and only
the player's row at each step (:class:`Encoding` knows which rows; the compact 16-value encoding of
thesis 5.2 has the same structure with values other than 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from neat.graphs import feed_forward_layers

from navtactic.grid.world import REWARD_PLUS, REWARD_STEP, GridWorld, border_mask


def _clip(z: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return np.minimum(np.maximum(z, lo), hi)


def _inv(z: np.ndarray) -> np.ndarray:
    out = np.zeros_like(z)
    nz = z != 0.0
    np.divide(1.0, z, out=out, where=nz)
    return out


def _safe_exp_minus_one(z: np.ndarray) -> np.ndarray:
    return np.exp(np.minimum(z, 0.0)) - 1.0


ACTIVATIONS = {
    "sigmoid": lambda z: 1.0 / (1.0 + np.exp(-_clip(5.0 * z, -60.0, 60.0))),
    "tanh": lambda z: np.tanh(_clip(2.5 * z, -60.0, 60.0)),
    "sin": lambda z: np.sin(_clip(5.0 * z, -60.0, 60.0)),
    "gauss": lambda z: np.exp(-5.0 * _clip(z, -3.4, 3.4) ** 2),
    "relu": lambda z: np.where(z > 0.0, z, 0.0),
    "elu": lambda z: np.where(z > 0.0, z, _safe_exp_minus_one(z)),
    "lelu": lambda z: np.where(z > 0.0, z, 0.005 * z),
    "selu": lambda z: np.where(
        z > 0.0,
        1.0507009873554804934193349852946 * z,
        1.0507009873554804934193349852946 * 1.6732632423543772848170429916717 * _safe_exp_minus_one(z),
    ),
    "softplus": lambda z: 0.2 * np.log(1.0 + np.exp(_clip(5.0 * z, -60.0, 60.0))),
    "identity": lambda z: z,
    "clamped": lambda z: _clip(z, -1.0, 1.0),
    "inv": _inv,
    "log": lambda z: np.log(np.maximum(z, 1e-7)),
    "exp": lambda z: np.exp(_clip(z, -60.0, 60.0)),
    "abs": np.abs,
    "hat": lambda z: np.maximum(0.0, 1.0 - np.abs(z)),
    "square": lambda z: z**2,
    "cube": lambda z: z**3,
}
"""Vectorised twins of neat-python's built-in activations (same clamps, same constants)."""


@dataclass
class Layer:
    """Nodes ``start:stop`` of the evaluation order; ``weights`` (start, stop-start) from earlier nodes."""

    start: int
    stop: int
    weights: np.ndarray | None
    groups: list[tuple[str, np.ndarray]]
    """(activation, node positions inside the layer) pairs."""


@dataclass
class CompiledNet:
    """A feed-forward genome as arrays, in neat-python's evaluation order."""

    num_inputs: int
    nodes: list[int]
    """neat-python node keys in evaluation order."""
    input_weights: np.ndarray
    """(num_inputs, len(nodes)) weights from the input pins."""
    bias: np.ndarray
    response: np.ndarray
    layers: list[Layer]
    outputs: np.ndarray
    """Positions of the output nodes in ``nodes``."""

    def forward(self, pre_inputs: np.ndarray) -> np.ndarray:
        """Outputs ``(n, num_outputs)`` given the input part of every node, ``(n, len(nodes))``."""
        n = pre_inputs.shape[0]
        values = np.zeros((n, len(self.nodes)), dtype=np.float64)
        for layer in self.layers:
            pre = pre_inputs[:, layer.start : layer.stop]
            if layer.weights is not None:
                pre = pre + values[:, : layer.start] @ layer.weights
            for name, cols in layer.groups:
                idx = layer.start + cols
                values[:, idx] = ACTIVATIONS[name](self.bias[idx] + self.response[idx] * pre[:, cols])
        return values[:, self.outputs]

    def activate(self, inputs: np.ndarray) -> np.ndarray:
        """Outputs for a batch of raw inputs ``(n, num_inputs)``, as ``FeedForwardNetwork.activate``."""
        return self.forward(np.asarray(inputs, dtype=np.float64) @ self.input_weights)


def compile_genome(genome, genome_config) -> CompiledNet:
    """Compile a neat-python genome (or anything with ``nodes`` and ``connections`` genes)."""
    input_keys, output_keys = list(genome_config.input_keys), list(genome_config.output_keys)
    return compile_parts(
        len(input_keys),
        output_keys,
        {k: (n.bias, n.response, n.activation, n.aggregation) for k, n in genome.nodes.items()},
        [(k[0], k[1], c.weight) for k, c in genome.connections.items() if c.enabled],
    )


def compile_parts(
    num_inputs: int,
    output_keys: list[int],
    nodes: dict[int, tuple[float, float, str, str]],
    links: list[tuple[int, int, float]],
) -> CompiledNet:
    """Compile from plain parts: node key -> (bias, response, activation, aggregation), enabled links."""
    input_keys = [-i - 1 for i in range(num_inputs)]
    conns = [(a, b) for a, b, _ in links]
    layers, required = feed_forward_layers(input_keys, output_keys, conns)
    order = [k for layer in layers for k in sorted(layer)]
    # outputs that no layer holds keep neat-python's initial value 0.0: model them as constant nodes
    pos = {k: i for i, k in enumerate(order)}
    usable = required | set(input_keys)
    incoming: dict[int, list[tuple[int, float]]] = {}
    for a, b, w in links:
        if b in pos and a in usable:
            incoming.setdefault(b, []).append((a, w))
    n = len(order)
    input_weights = np.zeros((num_inputs, n + len(output_keys)), dtype=np.float64)
    bias = np.zeros(n + len(output_keys))
    response = np.ones(n + len(output_keys))
    compiled_layers: list[Layer] = []
    start = 0
    for layer in layers:
        keys = sorted(layer)
        stop = start + len(keys)
        weights = np.zeros((start, stop - start)) if start else None
        acts: dict[str, list[int]] = {}
        for j, k in enumerate(keys):
            b, r, act, agg = nodes[k]
            if agg != "sum":
                raise ValueError(
                    f"node {k} aggregates with {agg!r}; the batched evaluator supports 'sum' only"
                )
            if act not in ACTIVATIONS:
                raise ValueError(f"node {k} has the unknown activation {act!r}")
            bias[start + j], response[start + j] = b, r
            acts.setdefault(act, []).append(j)
            for a, w in incoming.get(k, []):
                if a < 0:
                    input_weights[-a - 1, start + j] += w
                else:
                    weights[pos[a], j] += w
        compiled_layers.append(
            Layer(
                start,
                stop,
                weights if weights is not None and weights.any() else None,
                [(name, np.asarray(cols)) for name, cols in sorted(acts.items())],
            )
        )
        start = stop
    out_pos = []
    for k in output_keys:
        if k in pos:
            out_pos.append(pos[k])
        else:  # never evaluated by neat-python: its value stays 0.0 (identity of 0 with zero weights)
            out_pos.append(n)
            n += 1
            compiled_layers.append(Layer(n - 1, n, None, [("identity", np.asarray([0]))]))
            bias[n - 1], response[n - 1] = 0.0, 0.0
            order.append(k)
    return CompiledNet(
        num_inputs,
        order,
        input_weights[:, :n],
        bias[:n],
        response[:n],
        compiled_layers,
        np.asarray(out_pos, dtype=np.int64),
    )


# -- the grid task --------------------------------------------------------------------------------
class Encoding:
    """How a grid state becomes network inputs: the thesis's 144 one-hot values, or 16 compact values.

    Both are a constant part per grid (walls, minus, plus) plus the player's part, so the input part of
    the nodes is ``static[grid] + player_rows[position]``.
    """

    WALL, MINUS, PLUS, PLAYER = -1.0, -0.5, 0.5, 1.0
    """Cell values of the compact encoding (thesis 5.2: "different numbers for the items")."""

    def __init__(self, world: GridWorld, name: str = "thesis") -> None:
        if name not in ("thesis", "compact"):
            raise ValueError(f"unknown encoding {name!r}")
        self.world, self.name = world, name
        s = world.spec
        inner = np.array([r * s.width + c for r in range(1, s.height - 1) for c in range(1, s.width - 1)])
        self.inner = inner
        self.cell_to_inner = np.full(s.cells, -1, dtype=np.int64)
        self.cell_to_inner[inner] = np.arange(len(inner))
        self.num_inputs = s.obs_size if name == "thesis" else len(inner)
        if name == "thesis":
            c = s.cells
            self.constant_rows = c + np.flatnonzero(border_mask(s))
            self.item_rows = [(c + world.walls, 1.0), (2 * c + world.minus, 1.0), (3 * c + world.plus, 1.0)]
            self.player_rows = np.arange(c)  # indexed by cell
            self.player_value = 1.0
        else:
            self.constant_rows = np.zeros(0, dtype=np.int64)
            self.item_rows = [
                (self.cell_to_inner[world.walls], self.WALL),
                (self.cell_to_inner[world.minus], self.MINUS),
                (self.cell_to_inner[world.plus], self.PLUS),
            ]
            self.player_rows = self.cell_to_inner
            self.player_value = self.PLAYER

    def static(self, input_weights: np.ndarray, grids: np.ndarray) -> np.ndarray:
        """Input part of every node from the grid's fixed items, ``(len(grids), nodes)``."""
        out = np.broadcast_to(
            input_weights[self.constant_rows].sum(axis=0), (len(grids), input_weights.shape[1])
        )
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
        c = self.world.spec.cells
        layers = obs.reshape(len(obs), 4, c)[:, :, self.inner]
        return (
            self.PLAYER * layers[:, 0]
            + self.WALL * layers[:, 1]
            + self.MINUS * layers[:, 2]
            + self.PLUS * layers[:, 3]
        )

    def inputs(self, grids: np.ndarray, positions: np.ndarray) -> np.ndarray:
        return self.from_obs(self.world.observe(grids, positions))


def max_returns(world: GridWorld, grids: np.ndarray) -> np.ndarray:
    """The best return of each grid: the plus reached in A*'s number of steps."""
    steps = world.optimal_steps()[grids].astype(np.float64)
    if world.spec.reward == "steps":
        return 11.0 - steps + REWARD_STEP * (steps - 1)
    return REWARD_PLUS + REWARD_STEP * (steps - 1)


def grid_rollout(
    net: CompiledNet, encoding: Encoding, grids: np.ndarray, static: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Greedy episodes of ``net`` on ``grids``: (return, reached plus) per grid, all grids at once."""
    world = encoding.world
    grids = np.asarray(grids, dtype=np.int64)
    if static is None:
        static = encoding.static(net.input_weights, grids)
    player = encoding.player(net.input_weights)
    pos = world.player[grids].copy()
    steps = np.zeros(len(grids), dtype=np.int64)
    returns = np.zeros(len(grids), dtype=np.float64)
    solved = np.zeros(len(grids), dtype=bool)
    alive = np.arange(len(grids))
    while len(alive):
        out = net.forward(static[alive] + player[pos[alive]])
        actions = np.argmax(out, axis=1)
        new, rewards, terminated, truncated, hit_plus = world.step(
            grids[alive], pos[alive], actions, steps[alive]
        )
        pos[alive] = new
        steps[alive] += 1
        returns[alive] += rewards
        solved[alive[hit_plus]] = True
        alive = alive[~(terminated | truncated)]
    return returns, solved


def grid_fitness(
    net: CompiledNet, encoding: Encoding, grids: np.ndarray, max_total: float
) -> tuple[float, float]:
    """Thesis 3.4 step 6: the rewards summed over ``grids`` divided by the best possible sum; and the
    share of grids solved."""
    returns, solved = grid_rollout(net, encoding, grids)
    return float(returns.sum() / max_total), float(solved.mean())


def reference_rollout(genome, config, encoding: Encoding, grids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The same episodes, one grid and one step at a time through ``FeedForwardNetwork.activate``."""
    import neat

    world = encoding.world
    net = neat.nn.FeedForwardNetwork.create(genome, config)
    returns = np.zeros(len(grids))
    solved = np.zeros(len(grids), dtype=bool)
    for i, g in enumerate(np.asarray(grids, dtype=np.int64)):
        pos, steps = world.player[g : g + 1].copy(), np.zeros(1, dtype=np.int64)
        while True:
            x = encoding.inputs(np.array([g]), pos)[0]
            action = int(np.argmax(net.activate(x.tolist())))
            pos, r, term, trunc, hit = world.step(np.array([g]), pos, np.array([action]), steps)
            steps += 1
            returns[i] += float(r[0])
            if hit[0]:
                solved[i] = True
            if term[0] or trunc[0]:
                break
    return returns, solved
