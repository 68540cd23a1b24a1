"""navtactic learners: the registry as a reader sees it."""

from __future__ import annotations

import json

from navtactic import registry
from tests.conftest import assert_clean_error, run_cli


def test_learners_lists_every_level_learner_and_option_with_its_default():
    proc = run_cli("learners", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout.strip().splitlines()[-1])["learners"]
    assert [(r["level"], r["name"]) for r in rows] == [
        (name, e.name) for name, lv in registry.levels().items() for e in lv.entries()
    ]
    dqn = next(r for r in rows if (r["level"], r["name"]) == ("grid", "dqn"))
    assert (
        dqn["budget"] == "updates" and dqn["options"]["updates"] == 8000 and dqn["choices"]["loss"] == ["huber", "mse"]
    )
    assert "      lr = 0.002" in proc.stdout and "qlearning    learner, budget in epochs" in proc.stdout


def test_learners_of_one_level_and_an_unknown_level():
    proc = run_cli("learners", "navigation", "--json")
    assert {r["level"] for r in json.loads(proc.stdout.strip().splitlines()[-1])["learners"]} == {"navigation"}
    assert_clean_error(run_cli("learners", "roads"), 2, "unknown level 'roads'")
