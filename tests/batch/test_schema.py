"""Scenario files: valid ones load, invalid ones fail with one sentence naming file and key; the loader fuzzed."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from navtactic.batch.schema import Range, load_scenario, parse_scenario
from navtactic.errors import NavtacticError

ROOT = Path(__file__).resolve().parents[2]
VALID = {
    "name": "t",
    "experiments": {
        "g": {
            "level": "grid",
            "seeds": [0, 1],
            "env": {"train_grids": 100, "test_grids": 50},
            "policies": {
                "astar": {"algo": "astar"},
                "dqn": {
                    "algo": "dqn",
                    "budget": 10,
                    "options": {"hidden": [8]},
                    "sweep": {"options": {"lr": [0.001, 0.002]}},
                },
            },
        },
        "h": {
            "level": "highway",
            "env": {"scenario": "merge", "settings": {"vehicles_density": 1.0}},
            "eval": {"episodes": 2},
            "sweep": {"env.settings.vehicles_density": [1.0, 2.0]},
            "policies": {"idm": {"algo": "idm"}, "sac": {"algo": "sac", "budget": 100}},
        },
        "c": {
            "level": "corridor",
            "env": {"net": "A10KW", "from": "290296351", "to": "264308373"},
            "policies": {
                "lane": {"algo": "lane"},
                "sac": {"algo": "sac", "trained_in": {"experiment": "h", "policy": "sac"}},
            },
        },
        "n": {
            "level": "navigation",
            "env": {"net": "DRT", "from": "a", "to": "b", "closures": ["c"]},
            "policies": {
                "astar": {"algo": "astar"},
                "q": {"algo": "qlearning", "budget": 2, "options": {"gamma": 0.9}},
            },
        },
    },
}


def bad(mutate) -> str:
    data = copy.deepcopy(VALID)
    mutate(data)
    with pytest.raises(NavtacticError) as info:
        parse_scenario(data, "s.toml")
    message = str(info.value)
    assert message.startswith("s.toml: ") and message.endswith(".") and "\n" not in message
    return message


def test_valid_scenario_loads_with_defaults_and_flattened_sweeps():
    s = parse_scenario(copy.deepcopy(VALID), "s.toml")
    g, h, c = s.experiments["g"], s.experiments["h"], s.experiments["c"]
    assert (g.level, h.level, c.level) == ("grid", "highway", "corridor")
    assert g.env.train_grids == 100 and g.env.split_seed == 0 and g.eval.split == "test"
    assert g.policies["dqn"].sweep == {"options.lr": [0.001, 0.002]}
    assert h.sweep == {"env.settings.vehicles_density": [1.0, 2.0]} and h.eval.episodes == 2
    assert c.env.from_ == "290296351" and h.seeds == [0, 1, 2]
    assert (c.policies["sac"].trained_in.experiment, c.policies["sac"].trained_in.policy) == ("h", "sac")
    n = s.experiments["n"]
    assert n.env.closures == ["c"] and n.env.metric == "time" and n.eval.random_queries == 0


@pytest.mark.parametrize(
    ("mutate", "words"),
    [
        (
            lambda d: d["experiments"]["g"]["policies"]["dqn"].update(budgett=3),
            ["unknown key", "experiments.g.policies.dqn.budgett"],
        ),
        (
            lambda d: d["experiments"]["g"]["policies"]["dqn"].update(budget="many"),
            ["experiments.g.policies.dqn.budget", "integer", "many"],
        ),
        (lambda d: d["experiments"]["g"].update(level="grids"), ["experiments.g.level", "unknown level", "grids"]),
        (
            lambda d: d["experiments"]["g"]["policies"]["dqn"].update(algo="sac"),
            ["experiments.g.policies.dqn.algo", "sac"],
        ),
        (
            lambda d: d["experiments"]["g"]["policies"]["dqn"].update(sweep={"options.lr": []}),
            ["experiments.g.policies.dqn.sweep.options.lr", "empty"],
        ),
        (
            lambda d: d["experiments"]["g"]["policies"]["dqn"].update(
                sweep={"options.lr": {"start": 1, "stop": 0, "step": 1}}
            ),
            ["experiments.g.policies.dqn.sweep.options.lr", "no value"],
        ),
        (
            lambda d: d["experiments"]["g"]["policies"]["dqn"].update(sweep={"lr": [1]}),
            ["sweep.lr", "not a key to sweep"],
        ),
        (
            lambda d: d["experiments"]["g"]["policies"]["dqn"].update(
                sweep={
                    "options.a": {"start": 1, "stop": 100, "step": 1},
                    "options.b": {"start": 1, "stop": 100, "step": 1},
                }
            ),
            ["experiments.g.policies.dqn", "20,000 runs"],
        ),
        (lambda d: d["experiments"]["h"].update(sweep={"env.density": [1]}), ["experiments.h.sweep.env.density"]),
        (
            lambda d: d["experiments"]["g"]["policies"]["astar"].update(budget=3),
            ["experiments.g.policies.astar.budget", "baseline"],
        ),
        (lambda d: d["experiments"]["g"]["policies"]["dqn"].update(anchor="table-9"), ["anchor", "table-9"]),
        (
            lambda d: d["experiments"]["h"]["env"].update(scenario="autobahn"),
            ["experiments.h.env.scenario", "autobahn"],
        ),
        (lambda d: d["experiments"]["g"].update(seeds=[]), ["experiments.g.seeds"]),
        (lambda d: d.pop("name"), ["'name'", "missing"]),
        (
            lambda d: d["experiments"]["g"]["policies"]["dqn"].update(neat={"A.b": 1}),
            ["experiments.g.policies.dqn.neat"],
        ),
        (
            lambda d: d["experiments"]["n"]["policies"]["q"]["options"].update(alpha=1),
            ["experiments.n.policies.q.options", "alpha"],
        ),
        (lambda d: d["experiments"]["n"]["env"].update(metric="fuel"), ["experiments.n.env.metric", "fuel"]),
        (lambda d: d["experiments"]["n"]["env"].pop("to"), ["experiments.n.env.to", "missing"]),
        (
            lambda d: d["experiments"]["n"]["policies"]["astar"].update(algo="idm"),
            ["experiments.n.policies.astar.algo"],
        ),
        (
            lambda d: d["experiments"]["c"]["policies"]["sac"]["trained_in"].update(experiment="x"),
            ["experiments.c.policies.sac.trained_in.experiment", "'x'"],
        ),
        (
            lambda d: d["experiments"]["c"]["policies"]["sac"]["trained_in"].update(policy="ppo"),
            ["experiments.c.policies.sac.trained_in.policy", "'ppo'"],
        ),
        (
            lambda d: d["experiments"]["c"]["policies"]["sac"].update(
                algo="idm", trained_in={"experiment": "h", "policy": "idm"}
            ),
            ["experiments.c.policies.sac.trained_in.policy", "trains nothing"],
        ),
        (
            lambda d: d["experiments"]["c"]["policies"]["sac"].update(algo="td3"),
            ["experiments.c.policies.sac.algo", "'sac'"],
        ),
        (
            lambda d: d["experiments"]["c"]["policies"]["sac"].update(options={"gamma": 0.9}),
            ["experiments.c.policies.sac.options", "trained_in"],
        ),
        (
            lambda d: d["experiments"]["c"]["policies"]["sac"]["trained_in"].update(experiment="g", policy="dqn"),
            ["experiments.c.policies.sac.trained_in.experiment", "grid"],
        ),
        (
            lambda d: d["experiments"]["g"]["policies"]["dqn"].update(trained_in={"experiment": "h", "policy": "sac"}),
            ["experiments.g.policies.dqn.trained_in", "grid"],
        ),
    ],
)
def test_invalid_scenarios_name_the_key(mutate, words):
    message = bad(mutate)
    for w in words:
        assert w.lower() in message.lower(), (w, message)


def test_file_errors_name_the_file(tmp_path):
    missing = tmp_path / "none.toml"
    with pytest.raises(NavtacticError, match="none.toml does not exist"):
        load_scenario(missing)
    broken = tmp_path / "broken.toml"
    broken.write_text("name = [\n", encoding="utf-8")
    with pytest.raises(NavtacticError, match="broken.toml is not valid TOML"):
        load_scenario(broken)


# -- presets: policy settings shared through `extends` ----------------------------------------------------
PRESETS = """
[presets.base]
budget = 7
options = { checkpoint_every = 8, train_sample = 10 }
neat = { "A.x" = 1, "A.y" = 2 }

[presets.child]
preset = "base"
options = { train_sample = 20 }
neat = { "A.y" = 3 }
"""
USES = """
name = "p"
extends = "presets/p.toml"
[experiments.g]
level = "grid"
seeds = [0]
[experiments.g.policies.own]
algo = "neat"
preset = "child"
options = { checkpoint_every = 16 }
neat = { "A.z" = 4 }
[experiments.g.policies.plain]
algo = "neat"
preset = "base"
"""


def write_presets(tmp_path: Path, scenario: str = USES, presets: str = PRESETS, name: str = "p.toml") -> Path:
    (tmp_path / "presets").mkdir(exist_ok=True)
    (tmp_path / "presets" / name).write_text(presets, encoding="utf-8")
    path = tmp_path / "s.toml"
    path.write_text(scenario, encoding="utf-8")
    return path


def test_a_policy_is_its_preset_deep_merged_with_its_own_keys(tmp_path):
    s = load_scenario(write_presets(tmp_path))
    own, plain = s.experiments["g"].policies["own"], s.experiments["g"].policies["plain"]
    assert own.budget == 7  # from base, through child
    assert own.options == {"checkpoint_every": 16, "train_sample": 20}  # the policy's value wins, key by key
    assert own.neat == {"A.x": 1, "A.y": 3, "A.z": 4}
    assert (plain.budget, plain.options, plain.neat) == (
        7,
        {"checkpoint_every": 8, "train_sample": 10},
        {"A.x": 1, "A.y": 2},
    )
    (tmp_path / "more.toml").write_text("[presets.other]\nbudget = 9\n", encoding="utf-8")
    listed = USES.replace('extends = "presets/p.toml"', 'extends = ["presets/p.toml", "more.toml"]')
    listed = listed.replace('preset = "base"', 'preset = "other"')
    assert load_scenario(write_presets(tmp_path, listed)).experiments["g"].policies["plain"].budget == 9
    (tmp_path / "more.toml").write_text("[presets.base]\nbudget = 9\n", encoding="utf-8")
    with pytest.raises(NavtacticError, match=r"more.toml: key 'presets.base' is also a preset of .*p.toml\.$"):
        load_scenario(write_presets(tmp_path, listed))


@pytest.mark.parametrize(
    ("scenario", "presets", "where", "words"),
    [
        (USES.replace("p.toml", "gone.toml"), PRESETS, "s.toml", ["'extends'", "gone.toml", "not a file"]),
        (USES, "[presets.base\n", "s.toml", ["'extends'", "p.toml", "not valid TOML"]),
        (USES.replace('"presets/p.toml"', "3"), PRESETS, "s.toml", ["'extends'", "not 3"]),
        (USES.replace('"presets/p.toml"', '["presets/p.toml", 3]'), PRESETS, "s.toml", ["'extends'", "3"]),
        (USES.replace('preset = "child"', 'preset = "nephew"'), PRESETS, "s.toml", ["policies.own.preset", "nephew"]),
        (USES.replace('preset = "child"', "preset = 1"), PRESETS, "s.toml", ["policies.own.preset", "needs the name"]),
        (
            USES.replace('extends = "presets/p.toml"\n', ""),
            PRESETS,
            "s.toml",
            ["experiments.g.policies.own.preset", "extends no preset file"],
        ),
        (USES, PRESETS.replace('preset = "base"', 'preset = "child"'), "p.toml", ["presets.child.preset", "cycle"]),
        (USES, PRESETS + '[presets.base2]\npreset = "uncle"\n', "p.toml", ["presets.base2.preset", "uncle"]),
        (USES, PRESETS.replace('preset = "base"', "preset = 2"), "p.toml", ["presets.child.preset", "needs the name"]),
        (USES, PRESETS.replace("budget = 7", "budgett = 7"), "p.toml", ["presets.base.budgett", "not a key"]),
        (USES, PRESETS.replace("budget = 7", 'budget = "many"'), "p.toml", ["presets.base.budget", "integer"]),
        (USES, PRESETS.replace('"A.x" = 1', '"A.x" = [1]'), "p.toml", ["presets.base.neat.A.x"]),
        (USES, 'name = "x"\n' + PRESETS, "p.toml", ["'name'", "preset file"]),
        (USES, "presets = 3\n", "p.toml", ["'presets'", "table"]),
        (USES, "[presets]\nbase = 3\n", "p.toml", ["'presets.base'", "table"]),
    ],
)
def test_bad_presets_are_one_sentence_naming_file_and_key(tmp_path, scenario, presets, where, words):
    with pytest.raises(NavtacticError) as info:
        load_scenario(write_presets(tmp_path, scenario, presets))
    message = str(info.value)
    assert message.split(": key ", 1)[0].endswith(where) and message.endswith(".") and "\n" not in message, message
    for w in words:
        assert w.lower() in message.lower(), (w, message)


def test_a_bad_preset_stops_the_run_before_anything_is_written(tmp_path):
    from tests.conftest import assert_clean_error, run_cli

    path = write_presets(tmp_path, USES.replace('preset = "child"', 'preset = "nephew"'))
    out = tmp_path / "out"
    assert_clean_error(run_cli("run", path, "--out", out), 2, "s.toml", "policies.own.preset", "nephew")
    assert not out.exists()


def test_thesis_sweeps_table_4_16_keeps_the_cells_of_its_committed_batch_record():
    import json

    from navtactic.batch.runner import load_cells, preflight

    scenarios, cells = load_cells([ROOT / "scenarios" / "thesis-sweeps.toml"])
    cells = preflight(scenarios, [c for c in cells if c.experiment == "table-4-16"])
    record = json.loads((ROOT / "results/thesis-sweeps-table-4-16/batch/batch.json").read_text(encoding="utf-8"))
    keys = ("experiment", "policy", "params", "seed", "train_key", "key")
    assert [{k: c.to_dict()[k] for k in keys} for c in cells] == [{k: c[k] for k in keys} for c in record["cells"]]


def test_range_includes_its_stop_and_keeps_whole_numbers():
    assert Range(start=1, stop=3, step=1).values() == [1, 2, 3]
    assert Range(start=0.01, stop=0.03, step=0.01).values() == [0.01, 0.02, 0.03]
    assert Range(start=3, stop=1, step=-1).values() == [3, 2, 1]
    assert Range(start=0.0, stop=0.25, step=0.1).values() == [0.0, 0.1, 0.2]


def test_shipped_scenarios_load():
    """Each shipped file loads as the scenario it writes: its name, its experiments in order with their levels
    and seeds, each experiment's policies in order with their learners (a preset's where the policy names
    none)."""
    files = sorted((ROOT / "scenarios").glob("*.toml"))
    assert files, "no shipped scenarios"
    for f in files:
        raw = tomllib.loads(f.read_text(encoding="utf-8"))
        extends = raw.get("extends", [])
        presets: dict = {}
        for name in [extends] if isinstance(extends, str) else extends:
            presets |= tomllib.loads((f.parent / name).read_text(encoding="utf-8"))["presets"]

        def algo(table: dict, presets: dict = presets) -> str:
            return table["algo"] if "algo" in table else algo(presets[table["preset"]], presets)

        s = load_scenario(f)
        assert s.name == raw["name"] and list(s.experiments) == list(raw["experiments"]), f
        for ename, exp in raw["experiments"].items():
            got = s.experiments[ename]
            assert (got.level, got.seeds) == (exp["level"], exp.get("seeds", [0, 1, 2])), (f, ename)
            assert {p: pol.algo for p, pol in got.policies.items()} == {
                p: algo(pol) for p, pol in exp["policies"].items()
            }, (f, ename)
            assert list(got.policies) == list(exp["policies"]), (f, ename)


# -- fuzzing: whatever the content, the loader gives a Scenario or one NavtacticError sentence ----------------
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 10_000),
    st.floats(allow_nan=True),
    st.text(max_size=8),
    st.sampled_from(["grid", "highway", "corridor", "dqn", "astar", "idm", "options.lr", "env.walls", "budget"]),
)
keys = st.sampled_from(
    [
        "name",
        "experiments",
        "level",
        "policies",
        "algo",
        "budget",
        "options",
        "sweep",
        "env",
        "eval",
        "seeds",
        "start",
        "stop",
        "step",
        "neat",
        "anchor",
        "x",
        "g",
        "episodes",
    ]
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(keys, inner, max_size=4)),
    max_leaves=20,
)


def _check(data) -> None:
    try:
        parse_scenario(data, "fuzz.toml")
    except NavtacticError as exc:
        text = str(exc)
        assert text.startswith("fuzz.toml: ") and "\n" not in text


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(values)
def test_fuzzed_content_never_escapes_as_another_error(data):
    _check(data)


paths = st.lists(
    st.sampled_from(
        [
            "experiments",
            "g",
            "h",
            "policies",
            "dqn",
            "idm",
            "env",
            "sweep",
            "eval",
            "options",
            "budget",
            "level",
            "seeds",
        ]
    ),
    min_size=1,
    max_size=5,
)


@settings(max_examples=150, deadline=None)
@given(paths, values)
def test_fuzzed_mutations_of_a_valid_file(path, value):
    data = copy.deepcopy(VALID)
    node = data
    for key in path[:-1]:
        if not isinstance(node, dict):
            break
        node = node.setdefault(key, {})
    if isinstance(node, dict):
        node[path[-1]] = value
    _check(data)
