"""NEAT reproduction with MultiNEAT's rules: one mutation per baby, trait mutations, offspring counts, parents."""

from __future__ import annotations

import random

import neat
import numpy as np
import pytest

from navtactic.grid.neat import grid_config_path
from navtactic.learn.neat.config import load_config
from navtactic.learn.neat.genome import GridGenome
from navtactic.learn.neat.reproduction import ThesisReproduction
from navtactic.learn.runscope import RunRandom
from tests.learn.neat.conftest import thesis_config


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
        links = child.connections  # a snapshot: taken once, not twice per link
        changed = any(links[k].weight != c.weight for k, c in parent.connections.items() if k in links)
        assert not (new_node and changed)
        grown += new_node
        reweighted += changed
    assert grown > 0 and reweighted > 0


@pytest.mark.parametrize("traits, unchanged", [(0.0, 0), (1e9, 200)])
def test_a_baby_that_draws_a_trait_mutation_stays_as_it_is(traits, unchanged):
    """``mutate_traits_prob`` is a share of MultiNEAT's one-mutation roulette that changes nothing."""
    config = thesis_config(
        "ThesisReproduction.one_mutation_per_baby=true",
        "GridGenome.node_add_prob=0.0",
        "GridGenome.conn_add_prob=0.0",
        f"ThesisReproduction.mutate_traits_prob={traits}",
    )
    gc = config.genome_config
    gc.innovation_tracker = neat.innovation.InnovationTracker()
    reproduction = ThesisReproduction(config.reproduction_config, neat.reporting.ReporterSet(), None)
    parent = GridGenome(0)
    parent.configure_new(gc)
    parent.fitness = 1.0
    same = 0
    for i in range(200):
        child = GridGenome(i + 1)
        child.configure_crossover(parent, parent, gc)
        reproduction.mutate_baby(child, gc)
        same += bool(np.array_equal(child.w, parent.w))
    assert same == unchanged


def test_multineat_species_offspring_follow_the_mean_fitness_raised_to_a_floor():
    """MultiNEAT's offspring counts: a species' share is its mean fitness (non-positive ones raised to
    0.0001) times its age factor, not neat-python's share shifted by the lowest fitness."""
    config = thesis_config(
        "ThesisReproduction.species_offspring=multineat",
        "ThesisReproduction.young_age_threshold=5",
        "ThesisReproduction.young_age_fitness_boost=2.0",
        "ThesisReproduction.old_age_threshold=30",
    )
    reproduction = ThesisReproduction(config.reproduction_config, neat.reporting.ReporterSet(), None)
    member = type("Member", (), {})

    def species(created, *fitness):
        s = neat.species.Species(0, created)
        s.members = {}
        for i, f in enumerate(fitness):
            s.members[i] = member()
            s.members[i].fitness = f
        return s

    groups = [species(0, -1.0, -3.0), species(0, 0.5, 0.5), species(0, 0.3, 0.2, 0.25, 0.25), species(8, 0.1, 0.15)]
    assert reproduction.multineat_spawn(groups, 10, 100, 2) == [2, 50, 25, 25]  # the last is young: 0.125 x 2
    assert [round(s.adjusted_fitness, 6) for s in groups] == [0.0001, 0.5, 0.25, 0.25]


def test_multineat_parents_are_the_fittest_of_a_tournament_among_the_best():
    """MultiNEAT's parent selection: the fittest of 5 uniform draws (1 + TournamentSize 4) among the first
    floor(0.2 * 10 + 1) + 1 = 4 of a species of 10; of two members either; the second parent is drawn again
    up to three times while it is the first."""
    config = thesis_config("ThesisReproduction.parent_selection=multineat", "ThesisReproduction.survival_threshold=0.2")
    reproduction = ThesisReproduction(config.reproduction_config, neat.reporting.ReporterSet(), None)
    member = type("Member", (), {})
    ranked = []
    for i in range(10):
        ranked.append((100 + i, member()))
        ranked[-1][1].fitness = 1.0 - i / 10
    random.seed(5)
    draws = 40_000
    counts = np.bincount([reproduction.multineat_parent(ranked)[0] - 100 for _ in range(draws)], minlength=10)
    expect = [1 - 0.75**5, 0.75**5 - 0.5**5, 0.5**5 - 0.25**5, 0.25**5]
    assert counts[4:].sum() == 0
    assert np.allclose(counts[:4] / draws, expect, atol=0.006)
    same = sum(reproduction.multineat_mate(ranked, 100)[0] == 100 for _ in range(draws)) / draws
    assert abs(same - expect[0] ** 4) < 0.01  # the champion mates with itself a third of the time
    pair = np.bincount([reproduction.multineat_parent(ranked[:2])[0] - 100 for _ in range(draws)])
    assert abs(pair[0] / draws - 0.5) < 0.01
    assert reproduction.multineat_parent(ranked[3:4])[0] == 103
    reproduction.reproduction_config.tournament_size = 0  # no tournament: uniform among the first four
    counts = np.bincount([reproduction.multineat_parent(ranked)[0] - 100 for _ in range(draws)], minlength=10)
    assert counts[4:].sum() == 0 and np.allclose(counts[:4] / draws, 0.25, atol=0.01)
