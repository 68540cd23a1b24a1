"""Sweep expansion into cells, and cache keys that change exactly when an input changes."""

from __future__ import annotations

import copy

import pytest

from navtactic.batch.cells import digest, expand, unique
from navtactic.batch.schema import parse_scenario
from navtactic.errors import NavtacticError, ScenarioError

BASE = {
    "name": "k",
    "experiments": {
        "g": {
            "level": "grid",
            "seeds": [0, 1],
            "env": {"train_grids": 100, "test_grids": 50},
            "policies": {
                "astar": {"algo": "astar"},
                "dqn": {"algo": "dqn", "budget": 10, "options": {"hidden": [8, 8], "lr": 0.01}},
            },
        },
        "h": {
            "level": "highway",
            "seeds": [3],
            "env": {"settings": {"vehicles_density": 1.0}},
            "eval": {"episodes": 2},
            "policies": {"idm": {"algo": "idm"}, "sac": {"algo": "sac", "budget": 100}},
        },
    },
}


def cells_of(data: dict):
    return expand(parse_scenario(copy.deepcopy(data), "k.toml"))


def only(data: dict, experiment: str, policy: str):
    return [c for c in cells_of(data) if c.experiment == experiment and c.policy == policy]


def test_cells_per_seed_and_baselines_once():
    cells = cells_of(BASE)
    assert [(c.experiment, c.policy, c.seed) for c in cells] == [
        ("g", "astar", None),
        ("g", "dqn", 0),
        ("g", "dqn", 1),
        ("h", "idm", None),
        ("h", "sac", 3),
    ]
    dqn = cells[1]
    assert dqn.train["options"] == {"hidden": [8, 8], "lr": 0.01, "updates": 10}  # the budget is dqn's updates
    assert cells[4].train["steps"] == 100 and cells[4].train["overrides"] == {"vehicles_density": 1.0}
    assert len({c.key for c in cells}) == len(cells)


def test_sweeps_expand_into_the_cartesian_product():
    data = copy.deepcopy(BASE)
    g = data["experiments"]["g"]
    g["policies"]["dqn"]["sweep"] = {
        "options.lr": [0.1, 0.2, 0.3],
        "options.hidden.0": {"start": 4, "stop": 8, "step": 4},
    }
    dqn = only(data, "g", "dqn")
    assert len(dqn) == 3 * 2 * 2
    combos = {(c.params["options.lr"], c.params["options.hidden.0"], c.seed) for c in dqn}
    assert combos == {(lr, h, s) for lr in (0.1, 0.2, 0.3) for h in (4, 8) for s in (0, 1)}
    first = next(c for c in dqn if c.params == {"options.lr": 0.2, "options.hidden.0": 8})
    assert first.train["options"]["hidden"] == [8, 8] and first.train["options"]["lr"] == 0.2
    # an experiment's sweep multiplies every policy, baselines too
    data["experiments"]["h"]["sweep"] = {"env": {"settings": {"vehicles_density": [1.0, 2.0]}}}
    idm = only(data, "h", "idm")
    assert [c.evaluation["baseline"]["overrides"] for c in idm] == [
        {"vehicles_density": 1.0},
        {"vehicles_density": 2.0},
    ]
    assert len(only(data, "h", "sac")) == 2


def test_neat_values_and_budget_sweep():
    data = copy.deepcopy(BASE)
    data["experiments"]["g"]["policies"]["neat"] = {
        "algo": "neat-thesis",
        "budget": 5,
        "neat": {"GridGenome.node_add_prob": 0.03},
        "sweep": {"neat.GridGenome.node_add_prob": [0.1, 0.5], "budget": [5, 7]},
    }
    neat = only(data, "g", "neat")
    assert len(neat) == 2 * 2 * 2
    sets = {(tuple(c.train["options"]["neat_set"]), c.train["options"]["generations"]) for c in neat}
    assert sets == {((f"GridGenome.node_add_prob={p}",), g) for p in (0.1, 0.5) for g in (5, 7)}


def test_a_sweep_index_beyond_the_list_is_refused():
    data = copy.deepcopy(BASE)
    data["experiments"]["g"]["policies"]["dqn"]["sweep"] = {"options.hidden.5": [4]}
    with pytest.raises(NavtacticError, match="hidden.5"):
        cells_of(data)


def _keys(data: dict, experiment: str = "g", policy: str = "dqn", seed: int = 0) -> tuple[str, str]:
    cell = next(c for c in only(data, experiment, policy) if c.seed == seed)
    return cell.train_key, cell.key


CHANGES = [
    ("option", lambda d: d["experiments"]["g"]["policies"]["dqn"]["options"].update(lr=0.02)),
    ("new option", lambda d: d["experiments"]["g"]["policies"]["dqn"]["options"].update(gamma=0.5)),
    ("budget", lambda d: d["experiments"]["g"]["policies"]["dqn"].update(budget=11)),
    ("algo", lambda d: d["experiments"]["g"]["policies"]["dqn"].update(algo="dqn-thesis", budget=None)),
    ("hidden", lambda d: d["experiments"]["g"]["policies"]["dqn"]["options"].update(hidden=[8, 9])),
    ("grid env", lambda d: d["experiments"]["g"]["env"].update(walls=2)),
    ("split", lambda d: d["experiments"]["g"]["env"].update(split_seed=1)),
    ("train grids", lambda d: d["experiments"]["g"]["env"].update(train_grids=101)),
]


@pytest.mark.parametrize(("what", "change"), CHANGES, ids=[c[0] for c in CHANGES])
def test_a_training_input_changes_both_keys(what, change):
    data = copy.deepcopy(BASE)
    change(data)
    before, after = _keys(BASE), _keys(data)
    assert after[0] != before[0] and after[1] != before[1], what


def test_seed_changes_keys_and_evaluation_changes_only_the_cell_key():
    assert _keys(BASE, seed=0)[0] != _keys(BASE, seed=1)[0]
    for change in (
        lambda d: d["experiments"]["g"].update(eval={"split": "all"}),
        lambda d: d["experiments"]["g"].update(eval={"episodes": 20}),
        lambda d: d["experiments"]["g"].update(eval={"episodes": 20, "seed": 1}),
    ):
        data = copy.deepcopy(BASE)
        change(data)
        train, cell = _keys(data)
        assert train == _keys(BASE)[0] and cell != _keys(BASE)[1]
    data = copy.deepcopy(BASE)
    data["experiments"]["h"]["eval"]["episodes"] = 3
    assert _keys(data, "h", "sac", 3)[0] == _keys(BASE, "h", "sac", 3)[0]
    assert _keys(data, "h", "sac", 3)[1] != _keys(BASE, "h", "sac", 3)[1]


def test_unrelated_changes_keep_the_keys():
    data = copy.deepcopy(BASE)
    data["experiments"]["g"]["policies"]["dqn"]["options"] = {"lr": 0.01, "hidden": [8, 8]}  # another order
    data["experiments"]["g"]["policies"]["other"] = {"algo": "dqn", "budget": 3}  # another policy
    data["experiments"]["g"]["description"] = "changed"
    data["experiments"]["h"]["policies"]["sac"]["budget"] = 200  # another experiment
    data["experiments"]["g"]["policies"]["dqn"]["anchor"] = "thesis-4.1.1"  # quoted figures only
    assert _keys(data) == _keys(BASE)
    assert _keys(data, seed=1) == _keys(BASE, seed=1)


def test_baseline_keys_follow_their_environment_and_evaluation():
    def idm(data):
        return next(c for c in cells_of(data) if c.policy == "idm").key

    data = copy.deepcopy(BASE)
    data["experiments"]["h"]["env"]["settings"]["vehicles_density"] = 2.0
    assert idm(data) != idm(BASE)
    data = copy.deepcopy(BASE)
    data["experiments"]["h"]["seeds"] = [7]
    assert idm(data) == idm(BASE)


def test_identical_policies_under_two_names_run_once():
    data = copy.deepcopy(BASE)
    data["experiments"]["g"]["policies"]["twin"] = copy.deepcopy(data["experiments"]["g"]["policies"]["dqn"])
    cells = cells_of(data)
    assert len(unique(cells)) == len(cells) - 2


def test_digest_is_order_independent_and_typed():
    assert digest({"a": 1, "b": [1, 2]}) == digest({"b": [1, 2], "a": 1})
    assert digest({"a": 1}) != digest({"a": 2}) and digest({"a": [1, 2]}) != digest({"a": [2, 1]})


def test_learners_and_idm_use_the_experiments_simulator_and_the_lane_keeper_drives_stock_highway_env():
    data = copy.deepcopy(BASE)
    data["experiments"]["h"]["policies"]["lane"] = {"algo": "lane"}
    data["experiments"]["h"]["env"]["simulator"] = "batched"
    (idm,), (sac,), (lane,) = only(data, "h", "idm"), only(data, "h", "sac"), only(data, "h", "lane")
    assert sac.train["simulator"] == "batched"
    assert idm.evaluation["baseline"]["simulator"] == "batched"  # IDM+MOBIL drives the batched simulator too
    assert lane.evaluation["baseline"]["simulator"] == "stock"  # the lane keeper reads highway-env's road
    stock = copy.deepcopy(data)
    stock["experiments"]["h"]["env"]["simulator"] = "stock"
    assert lane.key == only(stock, "h", "lane")[0].key  # so the simulator setting does not change its cell
    assert idm.key != only(stock, "h", "idm")[0].key


def patch_default(monkeypatch, model, key: str, value) -> None:
    """Change one default of a learner's options model for the test (as a release that changes it would)."""
    defaults = {**model.defaults(), key: value}
    monkeypatch.setattr(model, "defaults", classmethod(lambda cls: dict(defaults)))


def _resolved_keys(data: dict) -> dict:
    from navtactic.batch.runner import preflight

    cells = preflight({"k": ("k.toml", None)}, cells_of(data))
    return {(c.experiment, c.policy, c.seed): c.train_key for c in cells if c.train is not None}


def test_a_changed_learner_default_changes_the_training_key(monkeypatch):
    """The runner's preflight resolves each learner's defaults into its training inputs: a default that
    changes retrains a cached policy, as a changed option does, the other learners keep their keys, and
    a default given explicitly keeps the key."""
    from navtactic.grid.options import DqnThesisOptions
    from navtactic.highway.options import SacOptions

    data = copy.deepcopy(BASE)
    data["experiments"]["g"]["policies"]["thesis"] = {"algo": "dqn-thesis", "budget": 1}
    before = _resolved_keys(data)
    assert _resolved_keys(data) == before
    patch_default(monkeypatch, DqnThesisOptions, "gamma", 0.95)
    after = _resolved_keys(data)
    assert {k for k in before if before[k] != after[k]} == {("g", "thesis", 0), ("g", "thesis", 1)}
    patch_default(monkeypatch, SacOptions, "learning_rate", 1e-3)
    assert _resolved_keys(data)[("h", "sac", 3)] != before[("h", "sac", 3)]
    monkeypatch.undo()
    assert _resolved_keys(data) == before
    data["experiments"]["g"]["policies"]["thesis"]["options"] = {"gamma": 0.9}  # the default, given
    assert _resolved_keys(data) == before
    data["experiments"]["g"]["policies"]["thesis"]["options"] = {"gamma": 0.8}
    assert _resolved_keys(data)[("g", "thesis", 0)] != before[("g", "thesis", 0)]


def test_a_policy_trained_in_another_experiment_is_evaluated_in_this_ones_environment():
    data = copy.deepcopy(BASE)
    data["experiments"]["c"] = {
        "level": "corridor",
        "env": {"settings": {"vehicles_density": 2.0}},
        "eval": {"episodes": 4},
        "policies": {"sac": {"algo": "sac", "trained_in": {"experiment": "h", "policy": "sac"}}},
    }
    source, there = only(data, "h", "sac"), only(data, "c", "sac")
    assert [c.seed for c in there] == [c.seed for c in source] == [3]
    assert there[0].train == source[0].train and there[0].train_key == source[0].train_key  # trained once
    assert there[0].key != source[0].key and there[0].level == "corridor"
    env = there[0].evaluation["env"]
    assert env["scenario"] == "corridor" and env["overrides"]["vehicles_density"] == 2.0
    assert env["overrides"]["route"]["net"] == "A10KW" and there[0].evaluation["episodes"] == 4
    assert "env" not in source[0].evaluation


def test_minutes_is_the_highway_trainers_clock_and_part_of_the_training_key():
    """``options.minutes`` of a highway learner becomes its trainer's wall-time budget (not a learner option)
    and changes the training key as any other option does; a budget that is not a positive number is refused
    before anything trains."""
    from navtactic.highway.level import highway_job

    data = copy.deepcopy(BASE)
    before = _resolved_keys(data)
    sac = data["experiments"]["h"]["policies"]["sac"]
    sac["options"] = {"minutes": 30}
    thirty = _resolved_keys(data)
    assert thirty[("h", "sac", 3)] != before[("h", "sac", 3)]
    assert {k for k in before if before[k] != thirty[k]} == {("h", "sac", 3)}
    sac["options"] = {"minutes": 20}
    assert _resolved_keys(data)[("h", "sac", 3)] not in (before[("h", "sac", 3)], thirty[("h", "sac", 3)])
    (cell,) = only(data, "h", "sac")
    job = highway_job(cell.train, None)
    assert job.minutes == 20 and "minutes" not in job.options
    data["experiments"]["h"]["policies"]["neat"] = {"algo": "neat", "budget": 2, "options": {"minutes": 5}}
    (cell,) = only(data, "h", "neat")
    assert highway_job(cell.train, None).minutes == 5
    for bad, why in (
        (0, "must be above 0"),
        (-1.5, "must be above 0"),
        ("30", "takes a number"),
        (True, "takes a number"),
    ):
        sac["options"] = {"minutes": bad}
        with pytest.raises(ScenarioError, match=f"policies.sac.options' sac option minutes {why}"):
            cells_of(data)
