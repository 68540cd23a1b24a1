"""The NEAT genome with its links in arrays against neat-python's gene objects: one seed, one run."""

from __future__ import annotations

import neat
import numpy as np
import pytest

import navtactic.learn.neat.config as neat_config
import navtactic.learn.neat.genome as neat_genome
from navtactic.errors import NavtacticError
from navtactic.grid.job import GridTrainJob
from navtactic.grid.neat import grid_evolution
from navtactic.grid.world import GridWorld
from navtactic.learn.neat import genome_io
from navtactic.learn.neat.reproduction import ThesisReproduction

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


def evolve(monkeypatch, tmp_path, genome_type, neat_set: list[str], generations: int = 12):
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
    world = GridWorld(job.spec)
    run = grid_evolution(job, world, *world.split(job.train_grids, job.test_grids, job.split_seed))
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
def test_array_genome_evolves_the_same_populations_as_gene_objects(monkeypatch, tmp_path, neat_set):
    reference = type("GridGenome", (neat_genome.ObjectGenome,), {})  # the config's section name
    objects = evolve(monkeypatch, tmp_path, reference, neat_set)
    arrays = evolve(monkeypatch, tmp_path, neat_genome.GridGenome, neat_set)
    assert arrays == objects
    population = arrays[0]
    assert len(population) == 30 and len(arrays[2]) == 12
    if neat_set:  # the structural settings grew and pruned genomes
        assert max(len(g["nodes"]) for g in population) > 5
        assert len({len(g["connections"]) for g in population}) >= 3
        assert any(not c["enabled"] for g in population for c in g["connections"])


def test_connections_view_is_read_only_and_matches_the_link_table():
    genome = neat_genome.GridGenome(0)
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
    assert neat_genome.enabled_links(genome) == 2 and genome.size() == (0, 2)
    assert genome._creates_cycle(5, 5) and genome._creates_cycle(1, 5) and not genome._creates_cycle(5, 1)
    genome.set_links([-1, 5, 6], [5, 6, 1], [1, 2, 3], np.ones(3), np.ones(3, bool))
    assert genome._creates_cycle(6, 5) and genome._creates_cycle(1, 5) and not genome._creates_cycle(5, 1)


def _config(*neat_set: str):
    from navtactic.learn.neat.config import load_config, shipped_config_path

    overrides: dict[str, dict[str, str]] = {}
    for item in neat_set:
        key, value = item.split("=")
        section, name = key.split(".")
        overrides.setdefault(section, {})[name] = value
    return load_config(shipped_config_path("navtactic.grid", "thesis.cfg"), 144, overrides)


def test_multineat_weight_mutation_perturbs_and_replaces_in_multineats_shares():
    """MultiNEAT's weight mutation (mid-2017): the tail (the newest 5% of links) is mostly replaced, the
    rest perturbed by a uniform step; a severe mutation perturbs 70%, replaces 20% and keeps 10%."""
    c = _config(
        "GridGenome.weight_mutation=multineat", "GridGenome.weight_mutate_rate=1.0", "GridGenome.weight_severe_prob=0.0"
    ).genome_config
    c.rng = np.random.default_rng(1)
    n = 200_000
    perturb, replace = neat_genome.multineat_weight_choice(n, c)
    tail = np.arange(n) > int(0.95 * n)
    assert not (perturb & replace).any()
    assert perturb[~tail].all()
    assert abs(perturb[tail].mean() - 0.2) < 0.01 and abs(replace[tail].mean() - 0.8) < 0.01
    c.weight_mutate_rate = 0.5  # the rest: perturbed with the rate, half of them replaced with 0.1 more
    perturb, replace = neat_genome.multineat_weight_choice(n, c)
    assert abs(perturb[~tail].mean() - 0.5) < 0.01 and abs(replace[~tail].mean() - 0.05) < 0.005
    c.weight_severe_prob = 1.0
    perturb, replace = neat_genome.multineat_weight_choice(n, c)
    assert abs(perturb.mean() - 0.7) < 0.01 and abs(replace.mean() - 0.2) < 0.01
    w = np.full(n, 0.5)  # steps and new weights: RandFloat() - RandFloat(), triangular within the range
    c.weight_severe_prob, c.weight_mutate_rate, c.weight_mutate_power = 0.0, 1.0, 0.25
    out, _ = neat_genome.mutated_links(w.copy(), np.ones(n, bool), c)
    step = out[~tail] - 0.5
    assert np.abs(step).max() <= 0.25 and abs(np.abs(step).mean() - 0.25 / 3) < 0.003
    assert abs((np.abs(out[tail] - 0.5) > 0.25).mean() - 0.8 * 0.75) < 0.02  # the replaced ones leave the step
    new = neat_genome.multineat_weights(c.rng, n, c)
    assert np.abs(new).max() <= 1.0 and abs(np.abs(new).mean() - 1 / 3) < 0.003
    c.weight_mutate_power = 1.0
    genome = neat_genome.GridGenome(0)  # a start genome's weights are drawn the same way
    c.innovation_tracker = neat.innovation.InnovationTracker()
    genome.configure_new(c)
    assert len(genome.w) == 576 and np.abs(genome.w).max() <= 1.0 and abs(genome.w.std() - 6**-0.5) < 0.04


@pytest.mark.parametrize("traits, unchanged", [(0.0, 0), (1e9, 200)])
def test_a_baby_that_draws_a_trait_mutation_stays_as_it_is(traits, unchanged):
    """``mutate_traits_prob`` is a share of MultiNEAT's one-mutation roulette that changes nothing."""
    config = _config(
        "ThesisReproduction.one_mutation_per_baby=true",
        "GridGenome.node_add_prob=0.0",
        "GridGenome.conn_add_prob=0.0",
        f"ThesisReproduction.mutate_traits_prob={traits}",
    )
    gc = config.genome_config
    gc.innovation_tracker = neat.innovation.InnovationTracker()
    reproduction = ThesisReproduction(config.reproduction_config, neat.reporting.ReporterSet(), None)
    parent = neat_genome.GridGenome(0)
    parent.configure_new(gc)
    parent.fitness = 1.0
    same = 0
    for i in range(200):
        child = neat_genome.GridGenome(i + 1)
        child.configure_crossover(parent, parent, gc)
        reproduction.mutate_baby(child, gc)
        same += bool(np.array_equal(child.w, parent.w))
    assert same == unchanged


def test_multineat_species_offspring_follow_the_mean_fitness_raised_to_a_floor():
    """MultiNEAT's offspring counts: a species' share is its mean fitness (non-positive ones raised to
    0.0001) times its age factor, not neat-python's share shifted by the lowest fitness."""
    config = _config(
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


def test_average_mating_gives_matching_links_the_mean_of_the_parents_weights():
    """``weight_average_prob``: that share of crossovers averages matching links (MultiNEAT's average mating);
    links of the fitter parent alone keep their weights; 0 picks each link from one parent."""
    for average, expect in ((1.0, "mean"), (0.0, "either")):
        gc = _config(f"GridGenome.weight_average_prob={average}").genome_config
        gc.innovation_tracker = neat.innovation.InnovationTracker()
        mom, dad = neat_genome.GridGenome(1), neat_genome.GridGenome(2)
        mom.configure_new(gc)
        dad.configure_new(gc)
        mom.fitness, dad.fitness = 1.0, 0.5
        mom._append_gene(type("Gene", (), {"key": (-1, 9), "innovation": 10**6, "weight": 3.0, "enabled": True})())
        child = neat_genome.GridGenome(3)
        child.configure_crossover(mom, dad, gc)
        w = child.w[:576]
        if expect == "mean":
            assert np.allclose(w, (mom.w[:576] + dad.w) / 2)
        else:
            assert np.all((w == mom.w[:576]) | (w == dad.w)) and 100 < (w == dad.w).sum() < 476
        assert child.w[576] == 3.0


def test_multineat_parents_are_the_fittest_of_a_tournament_among_the_best():
    """MultiNEAT's parent selection: the fittest of 5 uniform draws (1 + TournamentSize 4) among the first
    floor(0.2 * 10 + 1) + 1 = 4 of a species of 10; of two members either; the second parent is drawn again
    up to three times while it is the first."""
    import random

    config = _config("ThesisReproduction.parent_selection=multineat", "ThesisReproduction.survival_threshold=0.2")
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


@pytest.mark.parametrize(
    "setting, words",
    [
        ("GridGenome.weight_severe_prob=1.5", "weight_severe_prob must be a probability"),
        ("GridGenome.weight_average_prob=-0.1", "weight_average_prob must be a probability"),
        ("ThesisReproduction.mutate_traits_prob=-1", "mutate_traits_prob must be a number of at least 0"),
        ("ThesisReproduction.tournament_size=-2", "tournament_size must be a number of at least 0"),
        ("ThesisReproduction.species_offspring=fair", "species_offspring must be one of neat-python, multineat"),
        ("ThesisReproduction.parent_selection=roulette", "parent_selection must be one of neat-python, multineat"),
    ],
)
def test_multineat_options_out_of_range_are_refused_at_load(setting, words):
    """The MultiNEAT options' bounds and choices, in one sentence (tests/test_neat_cli.py checks one of them
    through the CLI, exit code 2 and nothing written)."""
    with pytest.raises(NavtacticError, match=words):
        _config(setting)
