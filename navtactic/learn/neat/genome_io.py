"""JSON formats of the NEAT learner: a genome (what ``grid eval`` loads) and a whole-run checkpoint.

Both are plain JSON, so loading them cannot run code (neat-python's own checkpoints are pickles).

Genome (``genome.json``)::

    {"format": "navtactic-neat-genome", "version": 1, "num_inputs": 144, "output_keys": [0, 1, 2, 3],
     "encoding": "thesis", "fitness": 0.83,
     "nodes": [{"key": 0, "bias": 0.0, "response": 5.2, "activation": "relu", "aggregation": "sum",
                "time_constant": 1.0}, ...],
     "connections": [{"in": -1, "out": 0, "weight": 0.4, "enabled": true, "innovation": 1}, ...]}

Input pins have the keys -1 .. -num_inputs (neat-python's convention), outputs 0 .. 3.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from navtactic.artifacts import atomic_write_json, read_json
from navtactic.errors import NavtacticError

if TYPE_CHECKING:
    import neat

GENOME_FORMAT = "navtactic-neat-genome"
CHECKPOINT_FORMAT = "navtactic-neat-checkpoint"
VERSION = 1


def genome_to_dict(genome) -> dict[str, Any]:
    """The genes of a neat-python genome as JSON-ready lists, in the genome's own order (evolution
    draws random numbers gene by gene, so a resumed run needs the same order), floats exact."""
    return {
        "key": genome.key,
        "fitness": genome.fitness,
        "nodes": [
            {
                "key": k,
                "bias": n.bias,
                "response": n.response,
                "activation": n.activation,
                "aggregation": n.aggregation,
                "time_constant": n.time_constant,
            }
            for k, n in genome.nodes.items()
        ],
        "connections": [
            {"in": a, "out": b, "weight": w, "enabled": e, "innovation": i} for a, b, i, w, e in _links(genome)
        ],
    }


def _links(genome) -> list[tuple]:
    """(in, out, innovation, weight, enabled) of each link in gene order, as Python numbers."""
    if hasattr(genome, "link_table"):
        return list(zip(*(a.tolist() for a in genome.link_table()), strict=True))
    return [(k[0], k[1], c.innovation, c.weight, bool(c.enabled)) for k, c in genome.connections.items()]


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{what} is not a finite number")
    return float(value)


def _int(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{what} is not an integer")
    return value


def check_genes(data: dict, num_inputs: int, output_keys: list[int]) -> None:
    """Raise ValueError naming the first gene that does not fit a feed-forward grid network."""
    from navtactic.learn.neat.evaluator import ACTIVATIONS

    keys = set()
    for n in data["nodes"]:
        k = _int(n["key"], "a node key")
        if k < 0:
            raise ValueError(f"node key {k} is negative (reserved for inputs)")
        keys.add(k)
        _number(n["bias"], f"node {k} bias")
        _number(n["response"], f"node {k} response")
        _number(n.get("time_constant", 1.0), f"node {k} time constant")
        if n["activation"] not in ACTIVATIONS:
            raise ValueError(f"node {k} has the unknown activation {n['activation']!r}")
        if n["aggregation"] != "sum":
            raise ValueError(f"node {k} aggregates with {n['aggregation']!r}, not 'sum'")
    missing = [k for k in output_keys if k not in keys]
    if missing:
        raise ValueError(f"output node(s) {missing} are missing")
    for c in data["connections"]:
        a, b = _int(c["in"], "a link source"), _int(c["out"], "a link target")
        if not (-num_inputs <= a < 0 or a in keys) or b not in keys:
            raise ValueError(f"link {a}->{b} names a node that does not exist")
        _number(c["weight"], f"link {a}->{b} weight")
        if not isinstance(c["enabled"], bool):
            raise ValueError(f"link {a}->{b} 'enabled' is not true/false")
        _int(c.get("innovation", 0), f"link {a}->{b} innovation")


def genome_from_dict(
    data: dict, genome_type: type[neat.DefaultGenome], genome_config: neat.genome.DefaultGenomeConfig
) -> neat.DefaultGenome:
    """Rebuild a neat-python genome from :func:`genome_to_dict` output (for checkpoints)."""
    g = genome_type(data["key"])
    g.fitness = data.get("fitness")
    for n in data["nodes"]:
        ng = genome_config.node_gene_type(n["key"])
        ng.bias, ng.response = n["bias"], n["response"]
        ng.activation, ng.aggregation = n["activation"], n["aggregation"]
        ng.time_constant = n.get("time_constant", 1.0)
        g.nodes[n["key"]] = ng
    links = data["connections"]
    if hasattr(g, "set_links"):
        g.set_links(*(np.array([c[k] for c in links]) for k in ("in", "out", "innovation", "weight", "enabled")))
        return g
    for c in links:
        cg = genome_config.connection_gene_type((c["in"], c["out"]), innovation=c["innovation"])
        cg.weight, cg.enabled = c["weight"], c["enabled"]
        g.connections[cg.key] = cg
    return g


def save_genome_file(path: Path, genome: dict[str, Any], num_inputs: int, encoding: str, num_outputs: int = 4) -> None:
    """Write a genome (:func:`genome_to_dict` output) as a genome file, atomically; ``encoding`` names
    how observations become its inputs (a grid encoding, or ``kinematics`` on the highway)."""
    atomic_write_json(
        path,
        {
            **genome,
            "format": GENOME_FORMAT,
            "version": VERSION,
            "num_inputs": num_inputs,
            "output_keys": list(range(num_outputs)),
            "encoding": encoding,
        },
    )


def load_genome_file(path: Path, num_outputs: int, encodings: tuple[str, ...]) -> dict:
    """Read and check a genome file of a task with ``num_outputs`` outputs and one of ``encodings``;
    anything foreign or corrupt is one NavtacticError sentence."""
    data = read_json(path, "NEAT genome")
    if not isinstance(data, dict) or data.get("format") != GENOME_FORMAT:
        raise NavtacticError(f"{path} is not a navtactic NEAT genome (no format {GENOME_FORMAT!r}).")
    if data.get("version") != VERSION:
        raise NavtacticError(
            f"{path} is a NEAT genome of version {data.get('version')!r}; this navtactic reads version {VERSION}."
        )
    try:
        num_inputs = _int(data["num_inputs"], "num_inputs")
        output_keys = [_int(k, "an output key") for k in data["output_keys"]]
        if output_keys != list(range(num_outputs)):
            raise ValueError(f"the outputs are not the task's {num_outputs} outputs 0..{num_outputs - 1}")
        if data.get("encoding") not in encodings:
            raise ValueError(f"unknown encoding {data.get('encoding')!r}")
        check_genes(data, num_inputs, output_keys)
    except (KeyError, TypeError, ValueError) as exc:
        what = f"misses {exc}" if isinstance(exc, KeyError) else str(exc)
        raise NavtacticError(f"NEAT genome {path} is corrupt: {what}.") from None
    return data
