"""The batched NEAT network: a genome compiled once into arrays, evaluated for a whole batch of inputs.

A genome becomes a :class:`CompiledNet`: the nodes neat-python's ``FeedForwardNetwork`` would
evaluate (same ``feed_forward_layers`` order, same pruning of nodes the outputs do not need, disabled
links dropped), their bias, response and activation, a dense matrix of input weights and, per layer,
the weights from earlier nodes (also as per-node link lists for the kernel). ``activate`` gives the
same float64 outputs as ``FeedForwardNetwork.activate`` for any batch of inputs (up to summation
order).

Both tactical levels use it: the highway's NEAT activates it on batches of observations; the grid's
(:mod:`navtactic.grid.neat_rollout`) feeds the input part of every node from a few rows of the
input-weight matrix and plays all grids in one numba kernel.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


def _clip(z: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return np.minimum(np.maximum(z, lo), hi)


def _inv(z: np.ndarray) -> np.ndarray:
    out = np.zeros_like(z)
    nz = z != 0.0
    np.divide(1.0, z, out=out, where=nz)
    return out


def _safe_exp_minus_one(z: np.ndarray) -> np.ndarray:
    return np.exp(np.minimum(z, 0.0)) - 1.0


ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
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

ACTIVATION_CODES = {
    name: i
    for i, name in enumerate(
        (
            "sigmoid",
            "tanh",
            "sin",
            "gauss",
            "relu",
            "elu",
            "lelu",
            "selu",
            "softplus",
            "identity",
            "clamped",
            "inv",
            "log",
            "exp",
            "abs",
            "hat",
            "square",
            "cube",
        )
    )
}
"""Activation names as integer codes (the grid's numba rollout reads them) (the same 18 as neat-python's built-ins)."""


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
    """Each node's activation as :data:`ACTIVATION_CODES`."""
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
    """Compile a neat-python genome (or anything with ``nodes`` and ``connections`` genes, or with
    :class:`~navtactic.learn.neat.genome.GridGenome`'s link table)."""
    input_keys, output_keys = list(genome_config.input_keys), list(genome_config.output_keys)
    nodes = {k: (n.bias, n.response, n.activation, n.aggregation) for k, n in genome.nodes.items()}
    if hasattr(genome, "link_table"):
        src, dst, _, w, en = genome.link_table()
        return compile_arrays(len(input_keys), output_keys, nodes, src[en], dst[en], w[en])
    return compile_parts(
        len(input_keys),
        output_keys,
        nodes,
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
    return _layers(output_keys, [(a, b) for a, b in conns if a not in inputs], {b for _, b in conns})


def _layers(output_keys: list[int], hidden: list[tuple[int, int]], fed: set[int]):
    """:func:`feed_forward_layers` from the links between neurons (``hidden``) and the set of nodes
    that have any incoming link (``fed``): links from inputs only make a node non-bias and give it a
    depth of at least 1."""
    preds: dict[int, list[int]] = {}
    for a, b in hidden:
        preds.setdefault(b, []).append(a)
    required = set(output_keys)
    stack = list(output_keys)
    while stack:
        for a in preds.get(stack.pop(), ()):
            if a not in required:
                required.add(a)
                stack.append(a)
    bias_neurons = {k for k in required if k not in fed}
    # depth: 0 for bias neurons, else 1 + the deepest required predecessor (inputs count 0)
    depth: dict[int, int] = {k: 0 for k in bias_neurons}
    for root in required:
        if root in depth:
            continue
        stack = [root]
        while stack:
            k = stack[-1]
            todo = [a for a in preds.get(k, ()) if a not in depth]
            if todo:
                stack.extend(todo)
                continue
            stack.pop()
            if k not in depth:
                depth[k] = 1 + max((depth[a] for a in preds.get(k, ())), default=0)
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
    return compile_arrays(
        num_inputs,
        output_keys,
        nodes,
        np.array([a for a, _, _ in links], dtype=np.int64),
        np.array([b for _, b, _ in links], dtype=np.int64),
        np.array([w for _, _, w in links], dtype=np.float64),
    )


def compile_arrays(
    num_inputs: int,
    output_keys: list[int],
    nodes: dict[int, tuple[float, float, str, str]],
    src: np.ndarray,
    dst: np.ndarray,
    w: np.ndarray,
) -> CompiledNet:
    """Compile from node parts and the enabled links as arrays (sources, targets, weights; inputs are
    -1 .. -num_inputs)."""
    neuron = src >= 0
    layers, required = _layers(
        output_keys, list(zip(src[neuron].tolist(), dst[neuron].tolist(), strict=True)), set(np.unique(dst).tolist())
    )
    order = [k for layer in layers for k in sorted(layer)]
    n = len(order)
    top = max([*order, *nodes, *output_keys, int(dst.max(initial=-1)), int(src.max(initial=-1)), 0]) + 1
    posarr = np.full(top, -1, dtype=np.int64)
    posarr[np.asarray(order, dtype=np.int64)] = np.arange(n)
    pos = dict(zip(order, range(n), strict=True))
    needed = np.zeros(top, dtype=bool)
    needed[np.asarray(sorted(required), dtype=np.int64)] = True
    # links into evaluated nodes from inputs or required nodes (others feed nothing the outputs need)
    kept = (posarr[dst] >= 0) & (~neuron | needed[np.maximum(src, 0)])
    src, dst, wts = src[kept], posarr[dst[kept]], w[kept]
    from_input = src < 0
    # outputs that no layer holds keep neat-python's initial value 0.0: model them as constant nodes
    missing = [k for k in output_keys if k not in pos]
    total = n + len(missing)
    input_weights = np.zeros((num_inputs, total), dtype=np.float64)
    np.add.at(input_weights, (-src[from_input] - 1, dst[from_input]), wts[from_input])
    hsrc = posarr[src[~from_input]]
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
                raise ValueError(f"node {k} aggregates with {agg!r}; the batched evaluator supports 'sum' only")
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


def net_from_dict(genome: dict, num_outputs: int = 4) -> CompiledNet:
    """The batched network of a JSON genome (its outputs are nodes 0 .. num_outputs - 1)."""
    num_inputs = genome.get("num_inputs") or max(-c["in"] for c in genome["connections"] if c["in"] < 0)
    return compile_parts(
        num_inputs,
        list(range(num_outputs)),
        {n["key"]: (n["bias"], n["response"], n["activation"], n["aggregation"]) for n in genome["nodes"]},
        [(c["in"], c["out"], c["weight"]) for c in genome["connections"] if c["enabled"]],
    )
