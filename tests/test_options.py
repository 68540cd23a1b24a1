"""Learner options as models: checked in one sentence, kept as given, whole floats as ints."""

from __future__ import annotations

import pytest

from navtactic.errors import OptionError
from navtactic.options import choices


def test_options_keep_numbers_as_given_and_whole_floats_as_ints():
    from navtactic.grid.options import DqnOptions

    resolved = DqnOptions.resolve({"lr": 1, "updates": 30.0}, "dqn")
    assert resolved == {**DqnOptions.defaults(), "lr": 1, "updates": 30}
    assert isinstance(DqnOptions.resolve({"lr": 1}, "dqn")["lr"], int)
    assert isinstance(DqnOptions.resolve({"updates": 30.0}, "dqn")["updates"], int)
    for bad in ({"lr": True}, {"updates": 2.5}, {"lr": float("nan")}, {"hidden": [0]}, {"loss": "l1"}):
        with pytest.raises(OptionError):
            DqnOptions.resolve(bad, "dqn")


def test_a_words_choices_are_readable_and_an_unknown_option_names_the_learners_options():
    from navtactic.grid.options import DqnOptions, HyperNeatOptions

    assert choices(DqnOptions, "loss") == ("huber", "mse") and choices(DqnOptions, "lr") == ()
    assert choices(HyperNeatOptions, "cppn_query") == ("ends", "offset")
    with pytest.raises(OptionError, match=r"dqn does not take the option\(s\) lrr; its options: updates, gamma"):
        DqnOptions.resolve({"lrr": 1}, "dqn")
    with pytest.raises(OptionError, match="dqn option epsilon_start must be at least 0, not -1"):
        DqnOptions.resolve({"epsilon_start": -1}, "dqn")
