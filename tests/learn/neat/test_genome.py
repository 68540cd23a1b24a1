"""The NEAT genome with its links in arrays against neat-python's gene objects (one seed, one run), its
crossover and its mutations."""

from __future__ import annotations

import neat
import numpy as np
import pytest

import navtactic.learn.neat.config as neat_config
from navtactic.grid.job import GridTrainJob
from navtactic.grid.level import GRID
from navtactic.grid.neat import grid_config_path, grid_evolution
from navtactic.grid.neat_bench import evolved_population
from navtactic.learn.neat import genome_io
from navtactic.learn.neat.config import config_text, load_config
from navtactic.learn.neat.genome import (
    GridGenome,
    ObjectGenome,
    enabled_links,
    multineat_weight_choice,
    multineat_weights,
    mutated_links,
)
from tests.learn.neat.conftest import random_population, thesis_config

STRUCTURE = [
    "GridGenome.node_add_prob=0.5",
    "GridGenome.conn_add_prob=0.5",
    "GridGenome.node_delete_prob=0.2",
    "GridGenome.conn_delete_prob=0.2",
    "ThesisReproduction.one_mutation_per_baby=false",
    "GridGenome.enabled_mutate_rate=0.05",
    "GridGenome.activation_options=relu sigmoid tanh",
    "GridGenome.activation_mutate_rate=0.2",
    "GridGenome.bias_mutate_rate=0.3",
    "GridGenome.bias_mutate_power=0.3",
    "GridGenome.bias_max_value=3",
    "GridGenome.bias_min_value=-3",
]
SINGLE = [
    "GridGenome.node_add_prob=0.3",
    "GridGenome.conn_add_prob=0.3",
    "GridGenome.single_structural_mutation=true",
    "GridGenome.node_delete_prob=0.1",
    "GridGenome.conn_delete_prob=0.1",
    "ThesisReproduction.one_mutation_per_baby=false",
    "GridGenome.weight_init_type=gaussian",
    "GridGenome.weight_replace_rate=0.2",
    "GridGenome.enabled_rate_to_true_add=0.1",
]

MULTINEAT = [
    "GridGenome.node_add_prob=0.3",
    "GridGenome.conn_add_prob=0.3",
    "GridGenome.weight_mutation=multineat",
    "GridGenome.weight_mutate_rate=1.0",
    "GridGenome.weight_mutate_power=1.0",
    "GridGenome.weight_average_prob=0.5",
    "ThesisReproduction.mutate_traits_prob=1.0",
    "ThesisReproduction.parent_selection=multineat",
]


def evolve(monkeypatch, tmp_path, world, genome_type, neat_set: list[str], generations: int = 12):
    """A small grid run with ``genome_type``: its population's genes, its species and its curve."""
    monkeypatch.setattr(neat_config, "GENOME_TYPE", genome_type)
    job = GridTrainJob(
        algo="neat",
        seed=3,
        out=tmp_path / genome_type.__module__,
        train_grids=300,
        test_grids=100,
        progress=False,
        options={
            "workers": 1,
            "generations": 10**6,
            "checkpoint_every": 10**6,
            "train_sample": 150,
            "neat_set": ["NEAT.pop_size=30", *neat_set],
        },
    )
    split = world.split(job.train_grids, job.test_grids, job.split_seed)
    run = grid_evolution(job, world, *split, GRID.learner(job.algo).options)
    try:
        for _ in range(generations):
            run.step()
    finally:
        run.close()
    assert isinstance(run.pop.best_genome, genome_type)
    return (
        [genome_io.genome_to_dict(g) for g in run.pop.population.values()],
        {k: sorted(s.members) for k, s in run.pop.species.species.items()},
        [{k: v for k, v in row.items() if k != "seconds"} for row in run.curve],
    )


@pytest.mark.parametrize(
    "neat_set", [[], STRUCTURE, SINGLE, MULTINEAT], ids=["fast.cfg", "structure", "single-structural", "multineat"]
)
def test_array_genome_evolves_the_same_populations_as_gene_objects(monkeypatch, tmp_path, world, neat_set):
    reference = type("GridGenome", (ObjectGenome,), {})  # the config's section name
    objects = evolve(monkeypatch, tmp_path, world, reference, neat_set)
    arrays = evolve(monkeypatch, tmp_path, world, GridGenome, neat_set)
    assert arrays == objects
    population = arrays[0]
    assert len(population) == 30 and len(arrays[2]) == 12
    if neat_set:  # the structural settings grew and pruned genomes
        assert max(len(g["nodes"]) for g in population) > 5
        assert len({len(g["connections"]) for g in population}) >= 3
        assert any(not c["enabled"] for g in population for c in g["connections"])


def test_connections_view_is_read_only_and_matches_the_link_table():
    genome = GridGenome(0)
    genome.set_links([-1, -2, 5], [0, 5, 1], [7, 8, 9], [0.5, -1.0, 2.0], [True, False, True])
    view = genome.connections
    assert [(k, c.innovation, c.weight, c.enabled) for k, c in view.items()] == [
        ((-1, 0), 7, 0.5, True),
        ((-2, 5), 8, -1.0, False),
        ((5, 1), 9, 2.0, True),
    ]
    with pytest.raises(AttributeError):
        view[(-1, 0)].weight = 3.0
    with pytest.raises(TypeError):
        view[(-3, 0)] = view[(-1, 0)]
    assert enabled_links(genome) == 2 and genome.size() == (0, 2)
    assert genome._creates_cycle(5, 5) and genome._creates_cycle(1, 5) and not genome._creates_cycle(5, 1)
    genome.set_links([-1, 5, 6], [5, 6, 1], [1, 2, 3], np.ones(3), np.ones(3, bool))
    assert genome._creates_cycle(6, 5) and genome._creates_cycle(1, 5) and not genome._creates_cycle(5, 1)


def test_multineat_weight_mutation_perturbs_and_replaces_in_multineats_shares():
    """MultiNEAT's weight mutation (mid-2017): the tail (the newest 5% of links) is mostly replaced, the
    rest perturbed by a uniform step; a severe mutation perturbs 70%, replaces 20% and keeps 10%."""
    c = thesis_config(
        "GridGenome.weight_mutation=multineat", "GridGenome.weight_mutate_rate=1.0", "GridGenome.weight_severe_prob=0.0"
    ).genome_config
    c.rng = np.random.default_rng(1)
    n = 200_000
    perturb, replace = multineat_weight_choice(n, c)
    tail = np.arange(n) > int(0.95 * n)
    assert not (perturb & replace).any()
    assert perturb[~tail].all()
    assert abs(perturb[tail].mean() - 0.2) < 0.01 and abs(replace[tail].mean() - 0.8) < 0.01
    c.weight_mutate_rate = 0.5  # the rest: perturbed with the rate, half of them replaced with 0.1 more
    perturb, replace = multineat_weight_choice(n, c)
    assert abs(perturb[~tail].mean() - 0.5) < 0.01 and abs(replace[~tail].mean() - 0.05) < 0.005
    c.weight_severe_prob = 1.0
    perturb, replace = multineat_weight_choice(n, c)
    assert abs(perturb.mean() - 0.7) < 0.01 and abs(replace.mean() - 0.2) < 0.01
    w = np.full(n, 0.5)  # steps and new weights: RandFloat() - RandFloat(), triangular within the range
    c.weight_severe_prob, c.weight_mutate_rate, c.weight_mutate_power = 0.0, 1.0, 0.25
    out, _ = mutated_links(w.copy(), np.ones(n, bool), c)
    step = out[~tail] - 0.5
    assert np.abs(step).max() <= 0.25 and abs(np.abs(step).mean() - 0.25 / 3) < 0.003
    assert abs((np.abs(out[tail] - 0.5) > 0.25).mean() - 0.8 * 0.75) < 0.02  # the replaced ones leave the step
    new = multineat_weights(c.rng, n, c)
    assert np.abs(new).max() <= 1.0 and abs(np.abs(new).mean() - 1 / 3) < 0.003
    c.weight_mutate_power = 1.0
    genome = GridGenome(0)  # a start genome's weights are drawn the same way
    c.innovation_tracker = neat.innovation.InnovationTracker()
    genome.configure_new(c)
    assert len(genome.w) == 576 and np.abs(genome.w).max() <= 1.0 and abs(genome.w.std() - 6**-0.5) < 0.04


def test_average_mating_gives_matching_links_the_mean_of_the_parents_weights():
    """``weight_average_prob``: that share of crossovers averages matching links (MultiNEAT's average mating);
    links of the fitter parent alone keep their weights; 0 picks each link from one parent."""
    for average, expect in ((1.0, "mean"), (0.0, "either")):
        gc = thesis_config(f"GridGenome.weight_average_prob={average}").genome_config
        gc.innovation_tracker = neat.innovation.InnovationTracker()
        mom, dad = GridGenome(1), GridGenome(2)
        mom.configure_new(gc)
        dad.configure_new(gc)
        mom.fitness, dad.fitness = 1.0, 0.5
        mom._append_gene(type("Gene", (), {"key": (-1, 9), "innovation": 10**6, "weight": 3.0, "enabled": True})())
        child = GridGenome(3)
        child.configure_crossover(mom, dad, gc)
        w = child.w[:576]
        if expect == "mean":
            assert np.allclose(w, (mom.w[:576] + dad.w) / 2)
        else:
            assert np.all((w == mom.w[:576]) | (w == dad.w)) and 100 < (w == dad.w).sum() < 476
        assert child.w[576] == 3.0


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
        links1 = p1.connections  # a snapshot: taken once, not once per link
        assert set(child.connections) == set(links1)
        by_innovation = {c.innovation: c for c in p2.connections.values()}
        for key, gene in child.connections.items():
            g1 = links1[key]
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
            k: (c.weight, c.enabled) for k, c in links1.items()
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
    assert "output_activation" in config_text(config) and "identity" in config_text(config)
