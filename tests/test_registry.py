"""The registry: one list of the levels and their learners, their options models, and loading saved policies."""

from __future__ import annotations

import copy
import json

import pytest

from navtactic import registry
from navtactic.batch.cells import expand
from navtactic.batch.runner import preflight
from navtactic.batch.schema import parse_scenario
from navtactic.errors import NavtacticError, OptionError, PolicyFileError
from navtactic.options import Options, choices


def test_every_level_lists_its_learners_and_the_corridor_shares_the_highways():
    levels = registry.levels()
    assert list(levels)[:4] == ["grid", "highway", "corridor", "navigation"]  # the built-in ones, then any added
    assert registry.names("grid") == ["astar", "dqn", "dqn-thesis", "neat", "neat-thesis", "hyperneat"]
    assert registry.names("highway", "baseline") == ["idm", "lane"]
    assert registry.names("corridor") == registry.names("highway")
    assert registry.names("navigation", "router") == ["astar", "alt", "dijkstra"]
    for lv in levels.values():
        for entry in lv.entries():
            assert entry.level == lv.policy_level
            assert entry.trains == (entry.budget is not None), entry.name  # a learner counts its budget
            assert entry.trains or entry.options.names() == [], entry.name  # baselines take no options
    with pytest.raises(NavtacticError, match="unknown grid algorithm 'sac'"):
        registry.learner("grid", "sac")


def alternative(model: type[Options], key: str):
    """Another valid value for option ``key`` of ``model`` than its default."""
    default = model.defaults()[key]
    if isinstance(default, bool):
        candidates = [not default]
    elif isinstance(default, int | float):
        candidates = [default + 1, default / 2, default * 2]
    elif isinstance(default, list):
        candidates = [[*default, 4]]
    elif isinstance(default, str):
        candidates = [c for c in choices(model, key) if c != default] or ["tanh"]
    else:  # None: the option's own value, or the task's
        candidates = [["NEAT.pop_size=20"], 0.5, 2, 30]
    for candidate in candidates:
        try:
            model.check({key: candidate}, "probe")
        except OptionError:
            continue
        return candidate
    raise AssertionError(f"no alternative value found for {model.__name__}.{key}")


SCENARIO = {
    "name": "k",
    "experiments": {
        "g": {"level": "grid", "seeds": [0], "env": {"train_grids": 100, "test_grids": 50}, "policies": {}},
        "h": {"level": "highway", "seeds": [0], "env": {"simulator": "batched"}, "policies": {}},
        "n": {"level": "navigation", "seeds": [0], "env": {"net": "detour", "from": "a", "to": "out"}, "policies": {}},
    },
}
SKIP = {"neat_config": "a file path: its text, not its name, enters the key", "workers": "refused in a batch"}


@pytest.mark.parametrize(
    ("experiment", "algo"),
    [("g", e.name) for e in registry.learners("grid", "learner")]
    + [("h", e.name) for e in registry.learners("highway", "learner")]
    + [("n", e.name) for e in registry.learners("navigation", "learner")],
)
def test_every_learner_option_enters_the_training_key(experiment, algo):
    """Each option of each learner, given another value than its default, changes the training key (so a changed
    option retrains), and given its default keeps it (so a default written out reuses the policy)."""
    level = {"g": "grid", "h": "highway", "n": "navigation"}[experiment]
    entry = registry.learner(level, algo)
    model = entry.options

    def key(options: dict) -> str:
        data = copy.deepcopy(SCENARIO)
        data["experiments"] = {experiment: data["experiments"][experiment]}
        policy = {"algo": algo, "options": options}
        if entry.budget not in options:  # the budget is the option it counts in, where it is one
            policy["budget"] = 3
        data["experiments"][experiment]["policies"]["p"] = policy
        (cell,) = preflight({"k": ("k.toml", None)}, expand(parse_scenario(data, "k.toml")))
        return cell.train_key

    base = key({})
    missed = []
    for name in model.names():
        if name in SKIP:
            continue
        value = alternative(model, name)
        if key({name: value}) == base and name != entry.budget:
            missed.append((name, value))
        default = model.defaults()[name]
        if default is not None and name != entry.budget:
            assert key({name: default}) == base, name
    assert not missed, f"options that do not enter {algo}'s training key: {missed}"


def test_a_mistyped_or_ill_typed_option_is_refused_when_the_scenario_is_read():
    data = copy.deepcopy(SCENARIO)
    data["experiments"] = {"g": data["experiments"]["g"], "h": data["experiments"]["h"]}
    data["experiments"]["h"]["policies"]["idm"] = {"algo": "idm"}
    data["experiments"]["g"]["policies"]["p"] = {"algo": "dqn", "options": {"lrr": 0.1}}
    with pytest.raises(NavtacticError, match=r"policies.p.options' dqn does not take the option\(s\) lrr"):
        parse_scenario(data, "k.toml")
    data["experiments"]["g"]["policies"]["p"] = {"algo": "dqn", "options": {"hidden": "64"}, "sweep": {}}
    with pytest.raises(NavtacticError, match="dqn option hidden takes a list of positive whole numbers"):
        parse_scenario(data, "k.toml")
    data["experiments"]["g"]["policies"]["p"] = {"algo": "dqn", "sweep": {"options.lr": [0.1, "fast"]}}
    with pytest.raises(NavtacticError, match="sweep.options.lr' dqn option lr takes a number, not 'fast'"):
        parse_scenario(data, "k.toml")
    data["experiments"]["h"]["policies"]["p"] = {"algo": "ppo", "options": {"n_steps": 0}}
    data["experiments"]["g"]["policies"]["p"] = {"algo": "dqn"}
    with pytest.raises(NavtacticError, match="ppo option n_steps must be at least 1, not 0"):
        parse_scenario(data, "k.toml")


def test_loading_refuses_a_folder_of_another_level_or_kind_with_a_type(tmp_path):
    folder = tmp_path / "p"
    folder.mkdir()
    (folder / "policy.json").write_text(json.dumps({"kind": "dqn", "level": "highway"}), encoding="utf-8")
    with pytest.raises(PolicyFileError, match="holds a highway policy, not a grid policy"):
        registry.load_policy(folder, "grid")
    (folder / "policy.json").write_text(json.dumps({"kind": "ghost", "level": "highway"}), encoding="utf-8")
    with pytest.raises(
        PolicyFileError,
        match="kind .ghost., which is not one of sac, td3, ppo, dqn, dqn-meta, ppo-batched, dqn-batched, neat",
    ):
        registry.load_policy(folder)
    (folder / "policy.json").write_text(json.dumps({"kind": "astar", "level": "navigation"}), encoding="utf-8")
    with pytest.raises(PolicyFileError, match="holds no policy of a known level"):
        registry.load_policy(folder)
    with pytest.raises(PolicyFileError, match="does not exist"):
        registry.load_policy(tmp_path / "none")
