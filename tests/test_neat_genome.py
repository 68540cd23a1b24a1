"""The NEAT genome with its links in arrays against neat-python's gene objects: one seed, one run."""

from __future__ import annotations

import numpy as np
import pytest

import navtactic.learn.neat.config as neat_config
from navtactic.grid.job import GridTrainJob
from navtactic.grid.neat import grid_evolution
from navtactic.grid.world import GridWorld
from navtactic.learn.neat import genome_io

STRUCTURE = ["GridGenome.node_add_prob=0.5", "GridGenome.conn_add_prob=0.5", "GridGenome.node_delete_prob=0.2",
             "GridGenome.conn_delete_prob=0.2", "ThesisReproduction.one_mutation_per_baby=false",
             "GridGenome.enabled_mutate_rate=0.05", "GridGenome.activation_options=relu sigmoid tanh",
             "GridGenome.activation_mutate_rate=0.2", "GridGenome.bias_mutate_rate=0.3",
             "GridGenome.bias_mutate_power=0.3", "GridGenome.bias_max_value=3", "GridGenome.bias_min_value=-3"]
SINGLE = ["GridGenome.node_add_prob=0.3", "GridGenome.conn_add_prob=0.3", "GridGenome.single_structural_mutation=true",
          "GridGenome.node_delete_prob=0.1", "GridGenome.conn_delete_prob=0.1",
          "ThesisReproduction.one_mutation_per_baby=false", "GridGenome.weight_init_type=gaussian",
          "GridGenome.weight_replace_rate=0.2", "GridGenome.enabled_rate_to_true_add=0.1"]


def evolve(monkeypatch, tmp_path, genome_type, neat_set: list[str], generations: int = 12):
    """A small grid run with ``genome_type``: its population's genes, its species and its curve."""
    monkeypatch.setattr(neat_config, "GENOME_TYPE", genome_type)
    job = GridTrainJob(algo="neat", seed=3, out=tmp_path / genome_type.__module__, train_grids=300, test_grids=100,
                       progress=False, options={"workers": 1, "generations": 10**6, "checkpoint_every": 10**6,
                                                "train_sample": 150, "neat_set": ["NEAT.pop_size=30", *neat_set]})
    world = GridWorld(job.spec)
    run = grid_evolution(job, world, *world.split(job.train_grids, job.test_grids, job.split_seed))
    try:
        for _ in range(generations):
            run.step()
    finally:
        run.close()
    assert isinstance(run.pop.best_genome, genome_type)
    return ([genome_io.genome_to_dict(g) for g in run.pop.population.values()],
            {k: sorted(s.members) for k, s in run.pop.species.species.items()},
            [{k: v for k, v in row.items() if k != "seconds"} for row in run.curve])


@pytest.mark.parametrize("neat_set", [[], STRUCTURE, SINGLE], ids=["fast.cfg", "structure", "single-structural"])
def test_array_genome_evolves_the_same_populations_as_gene_objects(monkeypatch, tmp_path, neat_set):
    reference = type("GridGenome", (neat_config.ObjectGenome,), {})  # the config's section name
    objects = evolve(monkeypatch, tmp_path, reference, neat_set)
    arrays = evolve(monkeypatch, tmp_path, neat_config.GridGenome, neat_set)
    assert arrays == objects
    population = arrays[0]
    assert len(population) == 30 and len(arrays[2]) == 12
    if neat_set:  # the structural settings grew and pruned genomes
        assert max(len(g["nodes"]) for g in population) > 5
        assert len({len(g["connections"]) for g in population}) > 3
        assert any(not c["enabled"] for g in population for c in g["connections"])


def test_connections_view_is_read_only_and_matches_the_link_table():
    genome = neat_config.GridGenome(0)
    genome.set_links([-1, -2, 5], [0, 5, 1], [7, 8, 9], [0.5, -1.0, 2.0], [True, False, True])
    view = genome.connections
    assert [(k, c.innovation, c.weight, c.enabled) for k, c in view.items()] == [
        ((-1, 0), 7, 0.5, True), ((-2, 5), 8, -1.0, False), ((5, 1), 9, 2.0, True)]
    with pytest.raises(AttributeError):
        view[(-1, 0)].weight = 3.0
    with pytest.raises(TypeError):
        view[(-3, 0)] = view[(-1, 0)]
    assert neat_config.enabled_links(genome) == 2 and genome.size() == (0, 2)
    assert genome._creates_cycle(5, 5) and genome._creates_cycle(1, 5) and not genome._creates_cycle(5, 1)
    genome.set_links([-1, 5, 6], [5, 6, 1], [1, 2, 3], np.ones(3), np.ones(3, bool))
    assert genome._creates_cycle(6, 5) and genome._creates_cycle(1, 5) and not genome._creates_cycle(5, 1)
