"""Helpers of the NEAT core tests: grown populations, neat-python's view of a genome, small grid runs."""

from __future__ import annotations

import copy
import functools
import types
from pathlib import Path

import neat
import numpy as np
import pytest

from navtactic.grid.job import GridTrainJob
from navtactic.grid.level import GRID
from navtactic.grid.neat import grid_config_path, grid_evolution
from navtactic.grid.neat_bench import evolved_population
from navtactic.grid.world import GridWorld
from navtactic.learn.neat import genome_io
from navtactic.learn.neat.config import load_config
from navtactic.learn.neat.core import Evolution
from navtactic.learn.neat.evaluator import ACTIVATIONS


@functools.cache
def _random_population(num_inputs: int, seed: int, size: int, generations: int) -> tuple[neat.Config, list]:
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


def random_population(num_inputs: int, seed: int, size: int = 24, generations: int = 10) -> tuple[neat.Config, list]:
    """Genomes grown under random fitness with every activation, biases, and links switched off.

    The same arguments give the same population (its random numbers come from ``seed`` alone), so it is
    grown once per session; each call gets its own copy of it and of its config, to change as it likes."""
    return copy.deepcopy(_random_population(num_inputs, seed, size, generations))


def thesis_config(*neat_set: str) -> neat.Config:
    """The grid's shipped ``thesis.cfg`` (144 inputs) under ``Section.key=value`` settings."""
    overrides: dict[str, dict[str, str]] = {}
    for item in neat_set:
        key, value = item.split("=")
        section, name = key.split(".")
        overrides.setdefault(section, {})[name] = value
    return load_config(grid_config_path("thesis.cfg"), 144, overrides)


def neat_python_view(genome) -> types.SimpleNamespace:
    """A genome's genes as neat-python's code reads them, for ``FeedForwardNetwork.create``.

    :attr:`GridGenome.connections` is a snapshot made at each access, and ``create`` reads it once per
    link (a quarter of a million snapshots of 600 links for one genome): the same genes, taken once."""
    return types.SimpleNamespace(key=genome.key, nodes=genome.nodes, connections=dict(genome.connections))


def grid_run(world: GridWorld, out: Path, algo: str = "neat-thesis", seed: int = 3, **options) -> Evolution:
    """The NEAT core's run of a small grid job (300 training and 200 test grids, 24 genomes, one process) on
    the session's world; the caller steps and closes it."""
    job = GridTrainJob(
        algo=algo,
        seed=seed,
        out=out,
        train_grids=300,
        test_grids=200,
        progress=False,
        options={"generations": 10**6, "workers": 1, "neat_set": ["NEAT.pop_size=24"], **options},
    )
    split = world.split(job.train_grids, job.test_grids, job.split_seed)
    return grid_evolution(job, world, *split, GRID.learner(job.algo).options)


def evolve(run: Evolution, generations: int) -> Evolution:
    """``run`` after ``generations`` more generations, closed."""
    try:
        for _ in range(generations):
            run.step()
    finally:
        run.close()
    return run


@pytest.fixture(scope="session")
def grown(world, tmp_path_factory) -> tuple[list, object]:
    """The last population of 8 generations of a small neat-thesis run (seed 3), as read back from JSON,
    with a differing activation, aggregation, a disabled link and a genome of few links (numpy's short
    sums), and its genome config."""
    run = evolve(grid_run(world, tmp_path_factory.mktemp("grown") / "run"), 8)
    config = load_config(grid_config_path(), 144, {"NEAT": {"pop_size": "24"}})
    gc = config.genome_config
    genomes = [
        genome_io.genome_from_dict(genome_io.genome_to_dict(g), config.genome_type, gc)
        for g in run.pop.population.values()
    ]
    assert any(len(g.nodes) > 4 for g in genomes) and any(len(g.connections) > 576 for g in genomes)
    genomes[1].nodes[0].activation = "tanh"
    genomes[3].nodes[1].aggregation = "max"
    src, dst, inn, w, en = genomes[2].link_table()
    genomes[2].set_links(src, dst, inn, w, np.r_[False, en[1:]])
    genomes[4].set_links(*(a[:100] for a in genomes[4].link_table()))
    return genomes, gc
