"""Loading a NEAT config: our options' bounds and choices are checked when the config is read."""

from __future__ import annotations

import pytest

from navtactic.errors import NavtacticError
from tests.learn.neat.conftest import thesis_config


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
        thesis_config(setting)
