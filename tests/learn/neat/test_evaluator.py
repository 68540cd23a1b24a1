"""The batched NEAT evaluator gives neat-python's outputs and layers."""

from __future__ import annotations

import neat
import numpy as np
import pytest

from navtactic.grid.neat_rollout import Encoding
from navtactic.learn.neat.evaluator import ACTIVATIONS, compile_genome, feed_forward_layers
from tests.learn.neat.conftest import neat_python_view, random_population


@pytest.mark.parametrize("encoding", Encoding.NAMES)
def test_batched_outputs_equal_feed_forward_network(world, encoding):
    enc = Encoding(world, encoding)
    config, genomes = random_population(enc.num_inputs, seed=11)
    assert any(k > 3 for g in genomes for k in g.nodes), "no hidden nodes"
    assert any(not c.enabled for g in genomes for c in g.connections.values()), "no disabled links"
    seen = {n.activation for g in genomes for n in g.nodes.values()}
    assert len(seen) >= len(ACTIVATIONS) - 3, seen
    grids = np.arange(0, len(world), 397)
    rng = np.random.default_rng(0)
    pos = world.player[grids]
    inputs = np.concatenate([enc.inputs(grids, pos), rng.uniform(0, 1, size=(20, enc.num_inputs))])
    worst = 0.0
    for g in genomes:
        ff = neat.nn.FeedForwardNetwork.create(neat_python_view(g), config)
        ref = np.array([ff.activate(x.tolist()) for x in inputs])
        ours = compile_genome(g, config.genome_config).activate(inputs)
        # absolute 1e-9 for outputs up to 1; beyond, exp/cube/square chains reach 1e9 and float64
        # rounding of a different summation order alone is 1e-16 of that, so the bound scales
        worst = max(worst, float((np.abs(ours - ref) / np.maximum(1.0, np.abs(ref))).max()))
    assert worst <= 1e-9


def test_feed_forward_layers_equal_neat_python():
    config, genomes = random_population(144, seed=3, size=24, generations=10)
    gc = config.genome_config
    for g in genomes:
        conns = [k for k, c in g.connections.items() if c.enabled]
        ours = feed_forward_layers(gc.input_keys, gc.output_keys, conns)
        assert ours == neat.graphs.feed_forward_layers(gc.input_keys, gc.output_keys, conns)
    assert any(
        len(feed_forward_layers(gc.input_keys, gc.output_keys, [k for k, c in g.connections.items() if c.enabled])[0])
        > 2
        for g in genomes
    ), "no genome deeper than two layers"
