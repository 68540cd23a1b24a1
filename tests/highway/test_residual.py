"""The residual mode (navtactic.highway.residual): a learner's action as a bounded correction on IDM+MOBIL's.

Stock highway-env's side is recorded in tests/data/highway (tests/highway/golden.py): random corrections under
continuous and quantized actions, on the highway and on the corridor where a lane ends."""

from __future__ import annotations

import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.highway.drivers import IDMDriver
from navtactic.highway.evaluation import evaluate
from navtactic.highway.residual import quantized_actions, residual_action
from navtactic.highway.scenarios import resolved_config
from navtactic.highway.sim.layout import LANE, TARGET_LANE, X, Y
from navtactic.highway.sim.simulator import BatchedHighway
from tests.highway import golden
from tests.highway.sim.test_simulator import _assert_equal_trajectories


@pytest.mark.parametrize(
    "record",
    ["trajectory-highway-fast-residual", "trajectory-quantized-residual", "trajectory-corridor-drop-residual"],
)
def test_corrections_drive_the_batched_simulator_as_stock_highway_env(record):
    r = golden.compare_trajectory(record)
    assert r["steps"] >= 150
    _assert_equal_trajectories(r, golden.RECORDS[record].args["episodes"])


@pytest.mark.parametrize(
    "record",
    [
        "trajectory-highway-fast-idm",
        "trajectory-highway-idm",
        "trajectory-corridor-drop-idm",
        "trajectory-corridor-a10-idm",
        "trajectory-corridor-drt-idm",
    ],
)
def test_no_correction_is_idm_mobil_action_for_action(record):
    """The batched simulator's IDM+MOBIL for the ego gives, step by step, the actions stock IDMDriver gave."""
    data = golden.load(record)
    trajectory, scenario = data["trajectory"], golden.RECORDS[record].scenario
    sim = BatchedHighway(scenario, 1, {**(data["overrides"] or {}), "residual": 1.0})
    sim.reset([int(trajectory["seeds"][0])])
    n, steps = int(trajectory["vehicles"][0]), int(trajectory["lengths"][0])
    for step in range(steps):
        state = sim.f.copy(), sim.k.copy(), sim.last_lane.copy()
        base = sim.idm_actions(np.ones(1, dtype=bool))
        sim.f[...], sim.k[...], sim.last_lane[...] = state
        assert np.abs(base[0] - trajectory["actions"][step]).max() <= 1e-6, step
        sim.step(np.zeros((1, 2), dtype=np.float32), autoreset=False)
        positions = trajectory["position"][step * n : (step + 1) * n]
        assert np.abs(sim.f[0, :n][:, [X, Y]] - positions).max() <= 1e-6, step


def test_a_lane_the_correction_reaches_becomes_idm_mobils_target():
    """Steered into the next lane by its correction, the ego's IDM+MOBIL aims for that lane, not back."""
    sim = BatchedHighway("highway-fast", 4, {"residual": 2.0})
    sim.reset([100, 101, 102, 103])
    envs, ego = np.arange(4), sim.ego
    start = sim.k[envs, ego, LANE].copy()
    push = np.zeros((4, 2), dtype=np.float32)
    push[:, 1] = np.where(start < 2, 1.0, -1.0)  # towards a neighbouring lane
    moved, aimed = np.zeros(4, dtype=bool), np.zeros(4, dtype=bool)
    for _ in range(20):
        reached = moved & ~aimed  # reached another lane at the last step: this decision aims for it
        lanes = sim.k[envs, ego, LANE].copy()
        sim.step(np.where(moved[:, None], 0.0, push).astype(np.float32), autoreset=False)
        assert (sim.k[envs, ego, TARGET_LANE][reached] == lanes[reached]).all()
        aimed |= reached
        moved |= sim.k[envs, ego, LANE] != start
    assert aimed.all()


def test_the_correction_is_bounded_and_clipped():
    base = np.array([[0.5, -0.2], [-1.0, 1.0]], dtype=np.float32)
    out = residual_action(base, np.array([[1.0, 1.0], [-1.0, -1.0]]), 0.3)
    assert out.dtype == np.float32
    assert np.allclose(out, [[0.8, 0.1], [-1.0, 0.7]])
    assert np.array_equal(residual_action(base, np.ones((2, 2)), 2.0), np.ones((2, 2), dtype=np.float32))
    assert quantized_actions(3).shape == (9, 2) and np.array_equal(quantized_actions(3)[4], [0.0, 0.0])


@pytest.mark.parametrize(
    "overrides,words",
    [
        ({"residual": 0}, "above 0"),
        ({"residual": 2.5}, "up to 2"),
        ({"residual": True}, "not True"),
        ({"residual": "half"}, "not 'half'"),
        ({"residual": 0.5, "action": {"type": "DiscreteMetaAction"}}, "not a DiscreteMetaAction"),
        ({"residual": 0.5, "action": {"lateral": False}}, "longitudinal or lateral"),
    ],
)
def test_a_residual_setting_the_mode_cannot_take_is_refused(overrides, words):
    with pytest.raises(NavtacticError, match=words):
        resolved_config("highway-fast", overrides)


def test_idm_mobil_on_the_batched_simulator_drives_as_on_stock_highway_env():
    """The baseline idm evaluated on the batched simulator: the 20 drives stock IDMDriver recorded."""
    drives = golden.load("drives-highway-fast-idm")["drives"]
    rows, _ = evaluate("highway-fast", IDMDriver(), episodes=len(drives), simulator="batched")
    for row, drive in zip(rows, drives, strict=True):
        assert row.steps == len(drive["forward_speed"])
        assert abs(row.mean_speed - float(np.mean(drive["forward_speed"]))) <= 1e-6
        assert (row.collision, row.offroad) == (drive["collision"], drive["offroad"])


def test_a_driver_in_a_residual_scenario_still_drives_whole_actions():
    """IDM+MOBIL evaluated where the scenario sets the residual mode (for its learners) drives as itself."""
    drive = golden.load("drives-highway-fast-idm")["drives"][0]
    (row,), _ = evaluate("highway-fast", IDMDriver(), episodes=1, overrides={"residual": 0.5}, simulator="stock")
    assert row.steps == len(drive["forward_speed"])
    assert row.mean_speed == pytest.approx(float(np.mean(drive["forward_speed"])), abs=1e-9)


def test_a_residual_policy_drives_as_a_residual_wherever_it_is_evaluated():
    from navtactic.highway.evaluation import policy_task

    sidecar = {
        "kind": "ppo-batched",
        "task": {"scenario": "highway-fast", "overrides": {"residual": 0.5, "lanes_count": 4}},
    }
    assert policy_task(sidecar, None) == ("highway-fast", {"residual": 0.5, "lanes_count": 4})
    assert policy_task(sidecar, "corridor") == ("corridor", {"residual": 0.5})  # the road is the corridor's
