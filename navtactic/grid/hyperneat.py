"""HyperNEAT on the grid (thesis 5.5): a CPPN evolved by NEAT paints the weights of a network laid out on
the grid's geometry.

The substrate is the network the grid is played with: one input neuron per input of an encoding, placed
where its cell lies (the thesis's encoding: the cell's position on the grid, one sheet per layer;
the egocentric one: the cell's offset from the player), optionally a square sheet of hidden neurons,
and the four move neurons at the direction they move to (up (0, -1), down (0, 1), left (-1, 0), right
(1, 0)). The weight of a link from a neuron at (x1, y1) to one at (x2, y2) is the CPPN's output for
(x1, y1, x2, y2, x2 - x1, y2 - y1, d, 1) with d the distance between the two ends (query ``offset``, the
default: a pattern in a link's direction or length is then one CPPN node away rather than a function of
four inputs, which lifts every substrate measured in results/grid-neat.md), or for (x1, y1, x2, y2, 1), as
PUREPLES queries it (query ``ends``): one CPPN output per group
of links (each input layer into the next sheet, the hidden sheet into the moves) and one for the neurons'
biases (queried from (0, 0)). An output below the expression threshold (PUREPLES's 0.2 unless
``express_threshold`` says otherwise) in magnitude expresses no link; above, it is scaled to at most 5
(PUREPLES's maximum weight). So "a wall to the right of the player" is one pattern of the CPPN
rather than one weight per cell.

Everything else is the grid's NEAT: the shared core evolves the CPPNs (neat-python genomes, the
shipped ``hyperneat.cfg``), every generation's CPPNs are queried at once in numpy, and the substrate
networks are played on the grids by the same numba kernel, with the same fitness and figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navtactic.errors import NavtacticError
from navtactic.grid.neat_rollout import Encoding
from navtactic.learn.neat.core import NeatTask
from navtactic.learn.neat.evaluator import ACTIVATIONS, CompiledNet, compile_arrays

QUERIES = {"ends": 5, "offset": 8}
"""The CPPN's inputs for a link: ``ends`` x1, y1, x2, y2 and the constant 1 (PUREPLES's query); ``offset``
adds x2 - x1, y2 - y1 and the distance between the ends before the constant."""
QUERY, THRESHOLD, MAX_WEIGHT = "offset", 0.2, 5.0
MOVES = np.array([(0.0, -1.0), (0.0, 1.0), (-1.0, 0.0), (1.0, 0.0)])
"""Where the output neurons sit: the direction of up, down, left and right (rows grow downwards)."""
# HyperNEAT's own options (defaults in navtactic.grid.neat.ALGOS): substrate_hidden, the side of the square
# hidden sheet (0: the inputs reach the moves directly); hidden_activation, its neurons' activation (the
# moves are linear: the policy is their argmax); cppn_query, the CPPN's inputs (QUERIES); express_threshold.


def express(raw: np.ndarray, threshold: float = THRESHOLD) -> np.ndarray:
    """CPPN outputs as weights: 0 where |raw| <= threshold, else (|raw| - threshold) / (1 - threshold) * 5
    with raw's sign (threshold 0.2: PUREPLES's)."""
    mag = np.abs(raw)
    return np.where(mag > threshold, np.sign(raw) * (mag - threshold) * (MAX_WEIGHT / (1.0 - threshold)), 0.0)


def _unit(value, top: float):
    """Positions 0..top spread over [-1, 1] (a single position sits at 0); numbers or arrays."""
    return value * 0.0 if top <= 0 else 2.0 * value / top - 1.0


@dataclass
class Substrate:
    """Neuron positions: ``inputs`` (layer, x, y) in the encoding's input order, ``hidden`` (x, y), and the
    moves; :meth:`network` queries a CPPN for all links and biases at once."""

    layers: tuple[str, ...]
    inputs: np.ndarray
    hidden: np.ndarray
    activation: str
    query: str = QUERY
    threshold: float = THRESHOLD

    @classmethod
    def of(
        cls,
        encoding: Encoding,
        hidden: int = 0,
        activation: str = "sigmoid",
        query: str = QUERY,
        threshold: float = THRESHOLD,
    ) -> Substrate:
        """The substrate of an encoding of the grid, with a ``hidden`` x ``hidden`` sheet (0: none), the CPPN
        queried with ``query``'s inputs and outputs expressed above ``threshold``."""
        s = encoding.world.spec
        side = max(s.height, s.width)
        if isinstance(hidden, bool) or not isinstance(hidden, int) or not 0 <= hidden <= side + 1:
            raise NavtacticError(
                f"substrate_hidden must be a whole number from 0 to {side + 1} (a sheet no larger "
                f"than the {s.height}x{s.width} grid's view), not {hidden!r}."
            )
        if activation not in ACTIVATIONS:
            raise NavtacticError(
                f"hidden_activation {activation!r} is not an activation; choose from {', '.join(sorted(ACTIVATIONS))}."
            )
        if query not in QUERIES:
            raise NavtacticError(f"cppn_query {query!r} is not a CPPN query; choose from {', '.join(QUERIES)}.")
        if isinstance(threshold, bool) or not isinstance(threshold, int | float) or not 0 <= threshold < 1:
            raise NavtacticError(
                f"express_threshold must be a number from 0 up to (not including) 1, the "
                f"magnitude of a CPPN output in [-1, 1] below which no link is expressed, not "
                f"{threshold!r}."
            )
        if encoding.name == "ego":
            reach = Encoding.EGO_REACH
            offsets = [
                (dr, dc) for dr in range(-reach, reach + 1) for dc in range(-reach, reach + 1) if (dr, dc) != (0, 0)
            ]
            layers: tuple[str, ...] = ("wall", "minus", "plus")
            pos = [(dc / reach, dr / reach) for dr, dc in offsets]
        elif encoding.name in ("thesis", "items"):  # the whole grid, border included
            layers = ("player", "wall", "minus", "plus")
            pos = [(_unit(c % s.width, s.width - 1), _unit(c // s.width, s.height - 1)) for c in range(s.cells)]
        else:  # compact: one value per inner cell
            layers = ("cell",)
            pos = [
                (_unit(c % s.width - 1, s.width - 3), _unit(c // s.width - 1, s.height - 3))
                for c in encoding.inner.tolist()
            ]
        inputs = np.array([(k, x, y) for k in range(len(layers)) for x, y in pos], dtype=float)
        if len(inputs) != encoding.num_inputs:
            raise NavtacticError(
                f"the substrate has {len(inputs)} inputs, but the {encoding.name} encoding of this "
                f"grid has {encoding.num_inputs}."
            )
        grid = _unit(np.arange(hidden, dtype=float), hidden - 1)
        sheet = np.array([(x, y) for y in grid for x in grid], dtype=float).reshape(-1, 2)
        return cls(layers, inputs, sheet, activation, query, float(threshold))

    @property
    def cppn_inputs(self) -> int:
        """The CPPN's input count for this substrate's query."""
        return QUERIES[self.query]

    @property
    def cppn_outputs(self) -> int:
        """One CPPN output per input layer, one for the hidden sheet's links (if any), one for the biases."""
        return len(self.layers) + (1 if len(self.hidden) else 0) + 1

    def queries(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every substrate link as (CPPN inputs, CPPN output it reads, source key, target key); inputs have
        the keys -1 .. -n, the moves 0 .. 3, hidden neurons 4 ...; the biases last, with source key 0."""
        cached = getattr(self, "_queries", None)
        if cached is not None:
            return cached
        n_h = len(self.hidden)
        targets = self.hidden if n_h else MOVES
        target_keys = np.arange(4, 4 + n_h) if n_h else np.arange(4)
        rows, group, src, dst = [], [], [], []
        for i, (layer, x, y) in enumerate(self.inputs):  # each input layer into the next sheet
            for t, (tx, ty) in zip(target_keys, targets, strict=True):
                rows.append((x, y, tx, ty, 1.0))
                group.append(int(layer))
                src.append(-i - 1)
                dst.append(int(t))
        if n_h:  # the hidden sheet into the moves
            for h, (hx, hy) in enumerate(self.hidden):
                for m, (mx, my) in enumerate(MOVES):
                    rows.append((hx, hy, mx, my, 1.0))
                    group.append(len(self.layers))
                    src.append(4 + h)
                    dst.append(m)
        for k, (x, y) in zip(range(4 + n_h), np.vstack([MOVES, self.hidden]), strict=True):  # biases
            rows.append((0.0, 0.0, x, y, 1.0))
            group.append(self.cppn_outputs - 1)
            src.append(0)
            dst.append(k)
        points = np.array(rows)
        if self.query == "offset":  # x2 - x1, y2 - y1 and the distance, before the constant
            delta = points[:, 2:4] - points[:, 0:2]
            points = np.column_stack([points[:, :4], delta, np.hypot(delta[:, 0], delta[:, 1]), points[:, 4]])
        cached = self._queries = (
            points,
            np.array(group),
            np.array(src, dtype=np.int64),
            np.array(dst, dtype=np.int64),
        )
        return cached

    def paint(self, cppn: CompiledNet) -> tuple[dict, np.ndarray, np.ndarray, np.ndarray]:
        """The substrate network a CPPN paints: node parts (key -> bias, response, activation, aggregation)
        and the expressed links (sources, targets, weights)."""
        rows, group, src, dst = self.queries()
        values = express(cppn.activate(rows)[np.arange(len(rows)), group], self.threshold)
        n_nodes = 4 + len(self.hidden)
        bias = values[-n_nodes:]
        nodes = {k: (float(bias[k]), 1.0, "identity" if k < 4 else self.activation, "sum") for k in range(n_nodes)}
        w = values[:-n_nodes]
        keep = w != 0.0
        return nodes, src[:-n_nodes][keep], dst[:-n_nodes][keep], w[keep]

    def network(self, cppn: CompiledNet) -> tuple[CompiledNet, int]:
        """The painted network, compiled for the grid's evaluator, and its number of expressed links."""
        nodes, src, dst, w = self.paint(cppn)
        return compile_arrays(len(self.inputs), [0, 1, 2, 3], nodes, src, dst, w), len(w)

    def genome_dict(self, cppn: CompiledNet, fitness: float | None = None) -> dict:
        """The painted network as a genome dict (``genome.json``), so it loads and plays like a NEAT policy."""
        nodes, src, dst, w = self.paint(cppn)
        return {
            "key": 0,
            "fitness": fitness,
            "nodes": [
                {"key": k, "bias": b, "response": r, "activation": a, "aggregation": g, "time_constant": 1.0}
                for k, (b, r, a, g) in nodes.items()
            ],
            "connections": [
                {"in": a, "out": b, "weight": x, "enabled": True, "innovation": 0}
                for a, b, x in zip(src.tolist(), dst.tolist(), w.tolist(), strict=True)
            ],
            "num_inputs": len(self.inputs),
        }


class HyperNeatTask:
    """A grid task for the NEAT core (:class:`~navtactic.grid.neat.GridNeatTask`) played by the networks that
    the CPPNs paint: the core evolves and compiles CPPNs, ``grid`` judges the substrate networks."""

    def __init__(self, grid: NeatTask, substrate: Substrate) -> None:
        self.grid, self.substrate = grid, substrate
        self.num_inputs, self.num_outputs = substrate.cppn_inputs, substrate.cppn_outputs

    def fitness(self, nets: list[CompiledNet], generation: int) -> list[float]:
        return self.grid.fitness([self.substrate.network(n)[0] for n in nets], generation)

    def judge(self, net: CompiledNet, generation: int, fitness: float) -> tuple[float, dict]:
        painted, links = self.substrate.network(net)
        full, row = self.grid.judge(painted, generation, fitness)
        return full, {**row, "substrate_links": links}

    def close(self) -> None:
        self.grid.close()
