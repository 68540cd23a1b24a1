"""The batched NEAT evaluator gives neat-python's outputs, and the fitness of a known genome."""

from __future__ import annotations

import random

import neat
import numpy as np
import pytest

from navtactic.grid.world import REWARD_HIT, REWARD_PLUS, REWARD_STEP, GridWorld
from navtactic.learn.neat.bench import evolved_population
from navtactic.learn.neat.config import GridGenome, load_config
from navtactic.learn.neat.evaluator import (
    ACTIVATIONS,
    Encoding,
    compile_genome,
    compile_parts,
    grid_fitness,
    grid_rollout,
    max_returns,
    reference_rollout,
)


@pytest.fixture(scope="module")
def world() -> GridWorld:
    return GridWorld()


def random_population(num_inputs: int, seed: int, size: int = 24, generations: int = 10):
    """Genomes grown under random fitness with every activation, biases, and links switched off."""
    config = load_config(
        None,
        num_inputs,
        {
            "NEAT": {"pop_size": str(size)},
            "GridGenome": {
                "num_inputs": str(num_inputs),
                "activation_options": " ".join(sorted(ACTIVATIONS)),
                "activation_default": "random",
                "activation_mutate_rate": "0.3",
                "bias_mutate_rate": "0.5",
                "bias_mutate_power": "0.5",
                "bias_max_value": "2",
                "bias_min_value": "-2",
                "response_init_mean": "1.0",
                "response_init_stdev": "0.1",
                "response_min_value": "-3",
                "response_max_value": "3",
                "response_mutate_rate": "0.2",
                "response_mutate_power": "0.2",
                "node_add_prob": "0.8",
                "conn_add_prob": "0.8",
                "enabled_mutate_rate": "0.05",
            },
        },
    )
    genomes = evolved_population(config, config.pop_size, seed, generations)
    # one genome gets a hidden node that no output needs (neat-python skips it; so must we)
    g = genomes[0]
    orphan = max(g.nodes) + 1
    g.nodes[orphan] = g.create_node(config.genome_config, orphan)
    g.add_connection(config.genome_config, -1, orphan, 0.7, True, innovation=10**6)
    return config, genomes


@pytest.mark.parametrize("encoding", ["thesis", "compact"])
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
        ff = neat.nn.FeedForwardNetwork.create(g, config)
        ref = np.array([ff.activate(x.tolist()) for x in inputs])
        ours = compile_genome(g, config.genome_config).activate(inputs)
        # absolute 1e-9 for outputs up to 1; beyond, exp/cube/square chains reach 1e9 and float64
        # rounding of a different summation order alone is 1e-16 of that, so the bound scales
        worst = max(worst, float((np.abs(ours - ref) / np.maximum(1.0, np.abs(ref))).max()))
    assert worst <= 1e-9


def test_batched_rollout_equals_one_grid_at_a_time(world):
    enc = Encoding(world)
    config, genomes = random_population(enc.num_inputs, seed=5, size=12, generations=6)
    config.genome_config.activation_options = ["relu"]
    grids = np.arange(3, len(world), 701)
    for g in genomes[:4]:
        ours, solved = grid_rollout(compile_genome(g, config.genome_config), enc, grids)
        ref, ref_solved = reference_rollout(g, config, enc, grids)
        np.testing.assert_array_equal(ours, ref)
        np.testing.assert_array_equal(solved, ref_solved)


def walk_right(world: GridWorld, grid: int) -> float:
    """Return of always moving right, walked cell by cell without the world's step function."""
    cell, total = int(world.player[grid]), 0.0
    for _ in range(world.spec.max_steps):
        cell += 1
        if world.plus_mask[grid, cell]:
            return total + REWARD_PLUS
        if world.wall_mask[grid, cell] or world.minus_mask[grid, cell]:
            return total + REWARD_HIT
        total += REWARD_STEP
    return total


def test_fitness_of_a_genome_that_always_goes_right(world):
    enc = Encoding(world)
    # no links; the 'right' output (3) has bias 1, the others 0: argmax is always 'right'
    nodes = {k: (1.0 if k == 3 else 0.0, 1.0, "relu", "sum") for k in range(4)}
    net = compile_parts(enc.num_inputs, [0, 1, 2, 3], nodes, [])
    grids = np.arange(0, len(world), 13)
    expected = [walk_right(world, int(g)) for g in grids]
    best = [REWARD_PLUS + REWARD_STEP * (world.optimal_steps()[g] - 1) for g in grids]
    fitness, solved = grid_fitness(net, enc, grids, float(max_returns(world, grids).sum()))
    assert fitness == pytest.approx(sum(expected) / sum(best), abs=1e-12)
    assert solved == pytest.approx(np.mean([e > 0 for e in expected]))
    assert 0 < solved < 0.5  # going right alone solves only the grids with the plus to the right


def test_one_mutation_per_baby_keeps_weights_when_a_neuron_is_added():
    config = load_config(
        None,
        144,
        {
            "NEAT": {"pop_size": "20"},
            "GridGenome": {"conn_add_prob": "0.0", "node_add_prob": "1.0"},
            "ThesisReproduction": {
                "one_mutation_per_baby": "true",
                "mutate_weights_prob": "1.0",
                "crossover_rate": "0.0",
                "elitism": "0",
            },
        },
    )
    random.seed(2)
    GridGenome.rng = np.random.default_rng(2)
    pop = neat.Population(config)
    parents = dict(pop.population)
    for g in parents.values():
        g.fitness = random.random()
    children = pop.reproduction.reproduce(config, pop.species, config.pop_size, pop.generation)
    grown = reweighted = 0
    for gid, child in children.items():
        parent = parents[pop.reproduction.ancestors[gid][0]]
        new_node = len(child.nodes) > len(parent.nodes)
        changed = any(
            child.connections[k].weight != c.weight
            for k, c in parent.connections.items()
            if k in child.connections
        )
        assert not (new_node and changed)
        grown += new_node
        reweighted += changed
    assert grown > 0 and reweighted > 0
