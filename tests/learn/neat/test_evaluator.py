"""The batched NEAT evaluator gives neat-python's outputs, and the fitness of a known genome."""

from __future__ import annotations

import random

import neat
import numpy as np
import pytest

from navtactic.grid.neat import grid_config_path
from navtactic.grid.neat_bench import evolved_population
from navtactic.grid.neat_rollout import (
    Encoding,
    grid_fitness,
    grid_rollout,
    max_returns,
    numpy_rollout,
    reference_rollout,
)
from navtactic.grid.world import REWARD_HIT, REWARD_PLUS, REWARD_STEP, GridWorld
from navtactic.learn.neat.config import load_config
from navtactic.learn.neat.evaluator import ACTIVATIONS, compile_genome, compile_parts, feed_forward_layers
from navtactic.learn.neat.genome import GridGenome
from navtactic.learn.runscope import RunRandom


@pytest.fixture(scope="module")
def world() -> GridWorld:
    return GridWorld()


def random_population(num_inputs: int, seed: int, size: int = 24, generations: int = 10):
    """Genomes grown under random fitness with every activation, biases, and links switched off."""
    config = load_config(
        grid_config_path(),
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
        ff = neat.nn.FeedForwardNetwork.create(g, config)
        ref = np.array([ff.activate(x.tolist()) for x in inputs])
        ours = compile_genome(g, config.genome_config).activate(inputs)
        # absolute 1e-9 for outputs up to 1; beyond, exp/cube/square chains reach 1e9 and float64
        # rounding of a different summation order alone is 1e-16 of that, so the bound scales
        worst = max(worst, float((np.abs(ours - ref) / np.maximum(1.0, np.abs(ref))).max()))
    assert worst <= 1e-9


@pytest.mark.parametrize("encoding", ["thesis", "items", "ego"])
def test_batched_rollout_equals_one_grid_at_a_time(world, encoding):
    enc = Encoding(world, encoding)
    config, genomes = random_population(enc.num_inputs, seed=5, size=12, generations=6)
    config.genome_config.activation_options = ["relu"]
    grids = np.arange(3, len(world), 701)
    for g in genomes[:4]:
        ours, solved = grid_rollout(compile_genome(g, config.genome_config), enc, grids)
        ref, ref_solved, _ = reference_rollout(g, config, enc, grids)
        np.testing.assert_array_equal(ours, ref)
        np.testing.assert_array_equal(solved, ref_solved)


@pytest.mark.parametrize("encoding", Encoding.NAMES)
def test_kernel_rollout_equals_numpy_rollout_with_both_rewards(encoding):
    from navtactic.grid.world import GridSpec

    for reward in ("thesis", "steps"):
        world = GridWorld(GridSpec(reward=reward))
        enc = Encoding(world, encoding)
        config, genomes = random_population(enc.num_inputs, seed=9, size=12, generations=6)
        grids = np.arange(1, len(world), 211)
        for g in genomes[:6]:
            net = compile_genome(g, config.genome_config)
            ours, solved = grid_rollout(net, enc, grids)
            ref, ref_solved = numpy_rollout(net, enc, grids)
            np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)
            np.testing.assert_array_equal(solved, ref_solved)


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


def test_ego_encoding_sees_the_grid_from_the_player(world):
    enc = Encoding(world, "ego")
    assert enc.num_inputs == 144
    per_layer = enc.num_inputs // 3
    w = world.spec.width
    for g in range(0, len(world), 1009):
        x = enc.inputs(np.array([g]), world.player[g : g + 1])[0].reshape(3, per_layer)
        pr, pc = divmod(int(world.player[g]), w)
        for layer, cells in enumerate([world.walls[g], world.minus[g], world.plus[g]]):
            (cell,) = cells
            dr, dc = cell // w - pr, cell % w - pc
            k = (dr + 3) * 7 + (dc + 3)
            k -= k > 24  # the centre (the player's own cell) is left out
            assert x[layer, k] == 1.0
        # the wall layer also holds the border cells in the window; minus and plus one cell each
        border = [
            (r, c)
            for r in range(world.spec.height)
            for c in range(w)
            if r in (0, world.spec.height - 1) or c in (0, w - 1)
        ]
        in_window = sum(abs(r - pr) <= 3 and abs(c - pc) <= 3 for r, c in border)
        assert x[0].sum() == in_window + 1 and x[1].sum() == 1 and x[2].sum() == 1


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
    fitness, solved = grid_fitness(net, enc, grids, max_returns(world, grids))
    assert fitness == pytest.approx(sum(expected) / sum(best), abs=1e-12)
    assert solved == pytest.approx(np.mean([e > 0 for e in expected]))
    assert 0 < solved < 0.5  # going right alone solves only the grids with the plus to the right


def test_one_mutation_per_baby_keeps_weights_when_a_neuron_is_added():
    config = load_config(
        grid_config_path(),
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
    config.genome_config.rng = np.random.default_rng(2)
    with RunRandom(2).active():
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
            child.connections[k].weight != c.weight for k, c in parent.connections.items() if k in child.connections
        )
        assert not (new_node and changed)
        grown += new_node
        reweighted += changed
    assert grown > 0 and reweighted > 0


def test_crossover_inherits_the_fitter_parents_links_gene_by_gene():
    config, genomes = random_population(144, seed=7, size=24, generations=8)
    gc = config.genome_config
    rng = np.random.default_rng(0)
    checked_matching = checked_disjoint = 0
    for _ in range(20):
        a, b = rng.choice(len(genomes), size=2, replace=False)
        p1, p2 = genomes[a], genomes[b]
        p1.fitness, p2.fitness = 1.0, 0.0  # p1 is the fitter parent
        child = GridGenome(0)
        child.configure_crossover(p1, p2, gc)
        assert set(child.connections) == set(p1.connections)
        by_innovation = {c.innovation: c for c in p2.connections.values()}
        for key, gene in child.connections.items():
            g1 = p1.connections[key]
            g2 = by_innovation.get(g1.innovation)
            assert gene.innovation == g1.innovation
            if g2 is None or g2.key != key:
                assert (gene.weight, gene.enabled) == (g1.weight, g1.enabled)
                checked_disjoint += 1
            else:
                assert gene.weight in (g1.weight, g2.weight)
                if g1.enabled and g2.enabled:
                    assert gene.enabled
                checked_matching += 1
        clone = GridGenome(1)
        clone.configure_crossover(p1, p1, gc)
        assert {k: (c.weight, c.enabled) for k, c in clone.connections.items()} == {
            k: (c.weight, c.enabled) for k, c in p1.connections.items()
        }
    assert checked_matching > 100 and checked_disjoint > 10


def test_output_activation_is_fixed_for_the_output_neurons():
    overrides = {
        "NEAT": {"pop_size": "12"},
        "GridGenome": {
            "output_activation": "identity",
            "activation_options": "relu sigmoid",
            "activation_mutate_rate": "0.5",
            "node_add_prob": "0.5",
        },
    }
    config = load_config(grid_config_path(), 144, overrides)
    genomes = evolved_population(config, config.pop_size, seed=4, generations=6)
    outputs = {g.nodes[k].activation for g in genomes for k in range(4)}
    hidden = {n.activation for g in genomes for k, n in g.nodes.items() if k > 3}
    assert outputs == {"identity"} and hidden
    assert "identity" not in hidden
    # and the resolved config keeps it (a resumed run reads the same)
    from navtactic.learn.neat.config import config_text

    assert "output_activation" in config_text(config) and "identity" in config_text(config)
