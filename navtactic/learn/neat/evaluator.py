"""The batched NEAT evaluator: a genome compiled once into arrays, run on all grids at once.

A genome becomes a :class:`CompiledNet`: the nodes neat-python's ``FeedForwardNetwork`` would
evaluate (same ``feed_forward_layers`` order, same pruning of nodes the outputs do not need, disabled
links dropped), their bias, response and activation, a dense matrix of input weights and, per layer,
the weights from earlier nodes (also as per-node link lists for the kernel). ``activate`` gives the
same float64 outputs as ``FeedForwardNetwork.activate`` for any batch of inputs (up to summation
order).

On the grid task the inputs are one-hot layers, so the input part of every node is a sum of a few
rows of the input-weight matrix (:class:`Encoding` says which: for the thesis's and the compact
encoding a part fixed per grid plus the player's row, for the egocentric one a part per player cell
plus one row per item). :func:`grid_rollout` plays all grids in one numba kernel
(:mod:`navtactic.learn.neat.kernel`); :func:`numpy_rollout` is the same in numpy, stepping all grids
together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navtactic.grid.world import REWARD_PLUS, REWARD_STEP, GridWorld, border_mask
from navtactic.learn.neat.kernel import ACTIVATION_CODES, rollout_kernel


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
    act_codes: np.ndarray
    """Each node's activation as :data:`kernel.ACTIVATION_CODES`."""
    link_ptr: np.ndarray
    link_src: np.ndarray
    link_w: np.ndarray
    """Each node's links from earlier nodes, compressed by row: node ``j`` reads
    ``link_src[link_ptr[j]:link_ptr[j + 1]]`` with weights ``link_w[...]``."""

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


def feed_forward_layers(
    input_keys: list[int], output_keys: list[int], conns: list[tuple[int, int]]
) -> tuple[list[set[int]], set[int]]:
    """The layers and required nodes of ``neat.graphs.feed_forward_layers``, in linear time.

    neat-python's version rescans every link for every candidate node of every layer (quadratic in
    the links). Same result: the nodes the outputs need (walking back from the outputs to the
    inputs), the required nodes without incoming links ("bias neurons") as a first layer of their
    own, then each node in the layer after its deepest required predecessor.
    """
    inputs = set(input_keys)
    preds: dict[int, list[int]] = {}
    for a, b in conns:
        preds.setdefault(b, []).append(a)
    required = set(output_keys)
    stack = list(output_keys)
    while stack:
        for a in preds.get(stack.pop(), ()):
            if a not in inputs and a not in required:
                required.add(a)
                stack.append(a)
    bias_neurons = {k for k in required if k not in preds}
    # depth: 0 for bias neurons, else 1 + the deepest required predecessor (inputs count 0)
    depth: dict[int, int] = {k: 0 for k in bias_neurons}
    for root in required:
        if root in depth:
            continue
        stack = [root]
        while stack:
            k = stack[-1]
            todo = [a for a in preds[k] if a in required and a not in depth]
            if todo:
                stack.extend(todo)
                continue
            stack.pop()
            if k not in depth:
                depth[k] = 1 + max((depth[a] for a in preds[k] if a in required), default=0)
    top = max(depth.values(), default=0)
    layers: list[set[int]] = [bias_neurons] if bias_neurons else []
    by_depth: list[set[int]] = [set() for _ in range(top)]
    for k, d in depth.items():
        if d:
            by_depth[d - 1].add(k)
    return layers + by_depth, required


def compile_parts(
    num_inputs: int,
    output_keys: list[int],
    nodes: dict[int, tuple[float, float, str, str]],
    links: list[tuple[int, int, float]],
) -> CompiledNet:
    """Compile from plain parts: node key -> (bias, response, activation, aggregation), enabled links."""
    input_keys = [-i - 1 for i in range(num_inputs)]
    layers, required = feed_forward_layers(input_keys, output_keys, [(a, b) for a, b, _ in links])
    order = [k for layer in layers for k in sorted(layer)]
    pos = {k: i for i, k in enumerate(order)}
    n = len(order)
    # links into evaluated nodes from inputs or required nodes (others feed nothing the outputs need)
    kept = [(a, pos[b], w) for a, b, w in links if b in pos and (a < 0 or a in required)]
    src = np.array([a for a, _, _ in kept], dtype=np.int64)
    dst = np.array([b for _, b, _ in kept], dtype=np.int64)
    wts = np.array([w for _, _, w in kept], dtype=np.float64)
    from_input = src < 0
    # outputs that no layer holds keep neat-python's initial value 0.0: model them as constant nodes
    missing = [k for k in output_keys if k not in pos]
    total = n + len(missing)
    input_weights = np.zeros((num_inputs, total), dtype=np.float64)
    np.add.at(input_weights, (-src[from_input] - 1, dst[from_input]), wts[from_input])
    hsrc = np.array([pos[a] for a in src[~from_input].tolist()], dtype=np.int64)
    hdst, hw = dst[~from_input], wts[~from_input]
    bias = np.zeros(total)
    response = np.ones(total)
    compiled_layers: list[Layer] = []
    start = 0
    for layer in layers:
        keys = sorted(layer)
        stop = start + len(keys)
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
        weights = None
        into = (hdst >= start) & (hdst < stop)
        if start and into.any():
            weights = np.zeros((start, stop - start))
            np.add.at(weights, (hsrc[into], hdst[into] - start), hw[into])
            if not weights.any():
                weights = None
        compiled_layers.append(
            Layer(start, stop, weights, [(name, np.asarray(cols)) for name, cols in sorted(acts.items())])
        )
        start = stop
    out_pos = []
    for k in output_keys:
        if k in pos:
            out_pos.append(pos[k])
        else:  # never evaluated by neat-python: its value stays 0.0 (identity of 0 with zero weights)
            out_pos.append(n)
            compiled_layers.append(Layer(n, n + 1, None, [("identity", np.asarray([0]))]))
            bias[n], response[n] = 0.0, 0.0
            order.append(k)
            n += 1
    act_codes = np.zeros(total, dtype=np.int64)
    for layer in compiled_layers:
        for name, cols in layer.groups:
            act_codes[layer.start + cols] = ACTIVATION_CODES[name]
    by_dst = np.argsort(hdst, kind="stable")
    return CompiledNet(
        num_inputs,
        order,
        input_weights,
        bias,
        response,
        compiled_layers,
        np.asarray(out_pos, dtype=np.int64),
        act_codes,
        np.searchsorted(hdst[by_dst], np.arange(total + 1)).astype(np.int64),
        hsrc[by_dst],
        hw[by_dst],
    )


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
    - ``compact``: one value per inner cell, a different number for each item (thesis 5.2).
    - ``ego``: the wall, minus and plus layers seen from the player: a 7x7 window centred on the
      player (offsets -3..3, which reach every inner cell from every inner cell), without the centre
      cell, which always holds the player: 3 x 48 = 144 binary values. Border cells inside the window
      count as walls. A rule learned for one player cell holds on all of them, as with the DQN's
      egocentric view.

    The thesis and compact encodings are a constant part per grid (walls, minus, plus) plus the
    player's part, so the input part of the nodes is ``static[grid] + player_rows[position]``; the
    egocentric one is a part per player cell (the border in the window) plus one weight row per item,
    chosen by the item's offset from the player. :meth:`parts` hides the difference.
    """

    NAMES = ("thesis", "compact", "ego")
    WALL, MINUS, PLUS, PLAYER = -1.0, -0.5, 0.5, 1.0
    """Cell values of the compact encoding (thesis 5.2: "different numbers for the items")."""
    EGO_REACH = 3

    @classmethod
    def input_count(cls, spec, name: str) -> int:
        """Number of network inputs of encoding ``name`` on a grid of ``spec``."""
        side = 2 * cls.EGO_REACH + 1
        return {"thesis": spec.obs_size, "compact": spec.inner_cells, "ego": 3 * (side * side - 1)}[name]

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
        if name == "thesis":
            c = s.cells
            self.constant_rows = c + np.flatnonzero(border_mask(s))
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
        """Input part of every node from the grid's fixed items, ``(len(grids), nodes)`` (thesis, compact)."""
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
        layers = obs.reshape(len(obs), 4, c)
        if self.name == "ego":
            out = np.zeros((len(obs), self.num_inputs + 1))
            rows = np.arange(len(obs))[:, None]
            index = self.ego_index[layers[:, 0].argmax(axis=1)]  # (n, 3, cells)
            for layer in range(3):
                np.add.at(out, (rows, index[:, layer]), layers[:, layer + 1])
            return out[:, :-1]
        layers = layers[:, :, self.inner]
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


def grid_rollout(net: CompiledNet, encoding: Encoding, grids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Greedy episodes of ``net`` on ``grids``: (return, reached plus) per grid (one numba kernel)."""
    world = encoding.world
    grids = np.asarray(grids, dtype=np.int64)
    parts = encoding.parts(net.input_weights, grids)
    nxt, reward = encoding.table()
    return rollout_kernel(
        grids, parts.static, parts.player, parts.item_rows, parts.item_cells, parts.item_layer,
        parts.item_index, world.player, net.bias, net.response, net.act_codes, net.link_ptr, net.link_src,
        net.link_w, net.outputs, nxt, reward, world.spec.reward == "steps", world.spec.max_steps,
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
    net: CompiledNet, encoding: Encoding, grids: np.ndarray, best_returns: np.ndarray
) -> tuple[float, float]:
    """Thesis 3.4 step 6: the rewards summed over ``grids`` divided by the best possible sum
    (``best_returns``, :func:`max_returns` of the same grids); and the share of grids solved."""
    returns, solved = grid_rollout(net, encoding, grids)
    return float(returns.sum() / best_returns.sum()), float(solved.mean())


def reference_rollout(genome, config, encoding: Encoding, grids: np.ndarray):
    """The same episodes as :func:`grid_rollout`, one grid and one step at a time through neat-python's
    ``FeedForwardNetwork.activate`` (as the thesis evaluated, Algorithm 2): the return and whether the
    plus was reached per grid, and the (grid, position, outputs) of every state visited."""
    import neat

    world = encoding.world
    net = neat.nn.FeedForwardNetwork.create(genome, config)
    returns = np.zeros(len(grids))
    solved = np.zeros(len(grids), dtype=bool)
    visited = []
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
