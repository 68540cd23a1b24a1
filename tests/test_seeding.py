"""The one rule for seeds, and the library entry points that take a seed keeping it: NavtacticError, one sentence."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.seeding import MAX_SEED, check_seed

OUT_OF_RANGE = [-1, -49650, MAX_SEED + 1]


@pytest.mark.parametrize("value", [0, 1, MAX_SEED, np.int64(7), np.uint32(MAX_SEED)])
def test_a_whole_number_in_range_is_a_seed(value):
    seed = check_seed(value, "--seed")
    assert seed == value and type(seed) is int


@pytest.mark.parametrize("value", [*OUT_OF_RANGE, np.int64(-3), 1.0, 2.5, "3", None, True])
def test_anything_else_is_one_sentence(value):
    with pytest.raises(NavtacticError) as info:
        check_seed(value, "--split-seed")
    message = str(info.value)
    assert message.startswith("--split-seed must be a whole number from 0 to 2,147,483,647, not ")
    assert message.endswith(".") and "\n" not in message


def test_the_bound_fits_every_consumer():
    """SUMO's --seed is a C int; numpy's legacy seeding (SB3's set_random_seed, numba) takes up to 2**32 - 1."""
    assert MAX_SEED == np.iinfo(np.int32).max
    np.random.RandomState(MAX_SEED)


def sentence(call) -> str:
    with pytest.raises(NavtacticError) as info:
        call()
    message = str(info.value)
    assert "whole number from 0 to 2,147,483,647" in message and "\n" not in message
    return message


@pytest.mark.parametrize("value", OUT_OF_RANGE)
def test_highway_evaluation_refuses_the_seed_block(tmp_path, value):
    from navtactic.highway.drivers import LaneDriver
    from navtactic.highway.evaluation import episode_seeds, evaluate, write_gif

    lane, env = LaneDriver(), "highway-fast"
    sentence(lambda: episode_seeds(20, value))
    sentence(lambda: evaluate(env, lane, episodes=20, seed=value))
    sentence(lambda: write_gif(env, lane, tmp_path / "first.gif", seed=value))
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("value", OUT_OF_RANGE)
def test_training_jobs_refuse_the_seed_before_writing(tmp_path, value):
    from navtactic.grid.job import GridTrainJob
    from navtactic.grid.level import train_grid_policy
    from navtactic.grid.world import GridSpec
    from navtactic.highway.job import HighwayTrainJob
    from navtactic.highway.neat import train_neat
    from navtactic.highway.train import train

    out, small = tmp_path / "out", {"spec": GridSpec(height=4, width=4, walls=0), "train_grids": 2, "test_grids": 1}
    sentence(lambda: train_grid_policy(GridTrainJob(algo="dqn", seed=value, out=out, **small)))
    sentence(lambda: train_grid_policy(GridTrainJob(algo="dqn", seed=0, out=out, split_seed=value, **small)))
    sentence(lambda: train(HighwayTrainJob(algo="sac", env="highway-fast", seed=value, out=out)))
    sentence(lambda: train_neat(HighwayTrainJob(algo="neat", env="highway-fast", seed=value, out=out)))
    assert not out.exists()


@pytest.mark.parametrize("value", OUT_OF_RANGE)
def test_the_grid_split_refuses_the_seed(value):
    from navtactic.grid.world import GridSpec, GridWorld

    world = GridWorld(GridSpec(height=4, width=4, walls=0))
    assert "split seed" in sentence(lambda: world.split(2, 1, value))


@pytest.mark.parametrize("value", OUT_OF_RANGE)
def test_routers_and_the_drive_refuse_the_seed(tmp_path, value):
    from navtactic.nav.graph import load_graph
    from navtactic.nav.qlearning import QRouter
    from navtactic.nav.router import Router
    from navtactic.sumo.drive import drive

    graph = load_graph("detour")
    sentence(lambda: Router(graph, landmarks=2, seed=value))
    sentence(lambda: QRouter(graph, seed=value))
    sentence(lambda: drive("detour", "a", "out", seed=value, out_dir=tmp_path / "drive"))
    assert not (tmp_path / "drive").exists()


@pytest.mark.parametrize("value", OUT_OF_RANGE)
@pytest.mark.parametrize(
    "where,put",
    [
        ("experiments.g.seeds.0", lambda e, v: e["g"].update(seeds=[v])),
        ("experiments.g.policies.dqn.seeds.0", lambda e, v: e["g"]["policies"]["dqn"].update(seeds=[v])),
        ("experiments.g.env.split_seed", lambda e, v: e["g"]["env"].update(split_seed=v)),
        ("experiments.g.eval.seed", lambda e, v: e["g"].update(eval={"seed": v})),
        ("experiments.h.eval.seed", lambda e, v: e["h"].update(eval={"seed": v})),
        ("experiments.n.eval.seed", lambda e, v: e["n"].update(eval={"seed": v})),
    ],
)
def test_scenario_files_keep_the_rule(where, put, value):
    from navtactic.batch.schema import parse_scenario

    data = {
        "name": "s",
        "experiments": {
            "g": {
                "level": "grid",
                "env": {"train_grids": 100, "test_grids": 50},
                "policies": {"dqn": {"algo": "dqn", "budget": 10}},
            },
            "h": {"level": "highway", "policies": {"idm": {"algo": "idm"}}},
            "n": {
                "level": "navigation",
                "env": {"net": "DRT", "from": "a", "to": "b"},
                "policies": {"a": {"algo": "astar"}},
            },
        },
    }
    parse_scenario(copy.deepcopy(data), "s.toml")  # valid as it stands
    put(data["experiments"], value)
    with pytest.raises(NavtacticError) as info:
        parse_scenario(data, "s.toml")
    message = str(info.value)
    assert where in message and str(value) in message and "\n" not in message
