"""The observation extras (navtactic.highway.extras): IDM+MOBIL's action and the lane gaps, appended to the
Kinematics observation alike by stock highway-env and the batched simulator, changing no drive."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.highway.residual import ResidualAction
from navtactic.highway.scenarios import make_env, resolved_config
from navtactic.highway.sim.layout import X, Y
from navtactic.highway.sim.simulator import BatchedHighway
from tests.conftest import assert_clean_error, run_cli
from tests.highway import golden

warnings.filterwarnings("ignore", category=DeprecationWarning)

RESIDUAL = {"residual": 0.5}
ROWS = 7
"""highway-fast's Kinematics rows; the extras' rows come after them."""


def overrides(*extras: str) -> dict:
    return {**(RESIDUAL if "idm_action" in extras else {}), "observation_extras": list(extras)}


def residual_of(env) -> ResidualAction:
    while not isinstance(env, ResidualAction):
        env = env.env
    return env


@pytest.mark.parametrize(
    "name,extras,road",
    [
        ("highway-fast", ("idm_action",), {}),
        ("highway-fast", ("lane_gaps",), {}),
        ("highway-fast", ("idm_action", "lane_gaps"), {}),
        ("corridor", ("idm_action", "lane_gaps"), golden.DROP),  # lanes that end, neighbours across segments
    ],
)
def test_stock_and_batched_observations_are_equal_bit_for_bit(name, extras, road):
    """Random corrections (or actions) on the same seeds: the same observations, extras included, the same
    rewards and ends; with autoreset, the final observation and the next episode's first one too."""
    config = {**road, **overrides(*extras), "duration": 6}  # 30 steps (the corridor's: its route's)
    env = make_env(name, config)
    sim = BatchedHighway(name, 1, golden.replay_overrides(name, config))
    rows = ROWS + (1 if "idm_action" in extras else 0) + (3 if "lane_gaps" in extras else 0)
    assert env.observation_space.shape == sim.single_observation_space.shape == (rows, 9)
    obs, _ = env.reset(seed=7)
    ours = sim.reset([7])[0]
    rng = np.random.default_rng(7)
    ended, compared = 0, 0
    while compared < 40 or not ended and compared < 400:
        np.testing.assert_array_equal(ours, obs)
        compared += 1
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        obs, reward, terminated, truncated, _ = env.step(action)
        got, sim_reward, sim_terminated, sim_truncated, info = sim.step(action[None])
        assert (sim_reward[0], sim_terminated[0], sim_truncated[0]) == (reward, terminated, truncated)
        ours = got[0]
        if terminated or truncated:
            np.testing.assert_array_equal(info["final_obs"][0], obs)
            obs, _ = env.reset()  # the next episode goes on with the generator, as the simulator's autoreset does
            ended += 1
    assert ended >= 1 and np.abs(ours[ROWS:]).max() > 0


def _drive(config: dict, steps: int = 60, envs: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """The egos' positions and rewards after each of ``steps`` random corrections (seeded), autoreset on."""
    sim = BatchedHighway("highway-fast", envs, config)
    sim.reset(40)
    rng = np.random.default_rng(40)
    positions, rewards = [], []
    for _ in range(steps):
        _, reward, _, _, _ = sim.step(rng.uniform(-1, 1, (envs, 2)).astype(np.float32))
        positions.append(sim.f[np.arange(envs), sim.ego][:, [X, Y]].copy())
        rewards.append(reward)
    return np.array(positions), np.array(rewards)


def test_the_idm_action_extra_changes_no_drive_on_the_batched_simulator():
    plain = _drive({**RESIDUAL, "duration": 8})  # 40 steps an episode: resets within the drive
    seen = _drive({**overrides("idm_action", "lane_gaps"), "duration": 8})
    np.testing.assert_array_equal(seen[0], plain[0])
    np.testing.assert_array_equal(seen[1], plain[1])


def test_the_idm_action_extra_changes_no_drive_on_stock_highway_env():
    drives = []
    for config in (RESIDUAL, overrides("idm_action")):
        env = make_env("highway-fast", config)
        env.reset(seed=3)
        rng = np.random.default_rng(3)
        positions = []
        for _ in range(30):
            _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            positions.append(env.unwrapped.vehicle.position.copy())
            if terminated or truncated:
                break
        drives.append(np.array(positions))
    assert len(drives[0]) >= 10
    np.testing.assert_array_equal(drives[1], drives[0])


def test_the_idm_action_row_is_the_action_a_zero_correction_applies():
    """Stock: the row is what ResidualAction composes at the next decision. Batched: the row is what
    ``idm_actions`` gives at that state (a simulator without the extra computes it there) and what the step
    applies."""
    env = make_env("highway-fast", overrides("idm_action"))
    residual = residual_of(env)
    applied: list[np.ndarray] = []
    compose = residual.compose
    residual.compose = lambda action: applied.append(compose(action)) or applied[-1]  # type: ignore[method-assign]
    obs, _ = env.reset(seed=5)
    rows = []
    for _ in range(25):
        rows.append(obs[ROWS, :2].copy())
        obs, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        if terminated or truncated:
            break
    np.testing.assert_array_equal(np.array(applied), np.array(rows))
    assert np.abs(np.array(rows)).max() > 0 and (obs[ROWS, 2:] == 0).all()

    sim = BatchedHighway("highway-fast", 2, overrides("idm_action"))
    twin = BatchedHighway("highway-fast", 2, RESIDUAL)
    seen = sim.reset(5)
    twin.reset(5)
    points: list[np.ndarray] = []
    mapped = sim._mapped
    sim._mapped = lambda actions: points.append(actions.copy()) or mapped(actions)  # type: ignore[method-assign]
    for _ in range(25):
        state = twin.f.copy(), twin.k.copy(), twin.last_lane.copy()
        base = twin.idm_actions(np.ones(2, dtype=bool))
        twin.f[...], twin.k[...], twin.last_lane[...] = state
        np.testing.assert_array_equal(seen[:, ROWS, :2], base)
        zero = np.zeros((2, 2), dtype=np.float32)
        seen, *_ = sim.step(zero, autoreset=False)
        twin.step(zero, autoreset=False)
        np.testing.assert_array_equal(points[-1], base)


def _nearest(vehicles, ego, lane: int, ahead: bool):
    """The nearest vehicle ahead (at or past the ego's x) or behind in lane ``lane``, by the vehicles' lanes."""
    x = ego.position[0]
    near = [v for v in vehicles if v is not ego and v.lane_index[2] == lane and (v.position[0] >= x) == ahead]
    return min(near, key=lambda v: abs(v.position[0] - x), default=None)


@pytest.mark.parametrize(
    "config,met",
    [({}, ["no lane", "car ahead", "car behind"]), ({"vehicles_count": 3, "vehicles_behind": 0}, ["none behind"])],
)
def test_the_lane_gaps_after_a_reset_are_the_gaps_on_stock_highway_envs_road(config, met):
    """Each lane's row measured from the road directly (after a reset every car is centred in its lane): the
    bumper-to-bumper gap over 100 m and the closing speed over the gap, 1 and 0 without a car, zeros for a lane
    the road does not have."""
    env = make_env("highway-fast", {**config, "observation_extras": ["lane_gaps"]})
    cases = {"no lane": 0, "car ahead": 0, "car behind": 0, "none behind": 0}
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        core = env.unwrapped
        ego, vehicles = core.vehicle, core.road.vehicles
        index = ego.lane_index[2]
        for r, lane in enumerate((index - 1, index, index + 1)):
            row = obs[ROWS + r]
            if not 0 <= lane < 3:
                assert (row == 0).all()
                cases["no lane"] += 1
                continue
            expected = [1.0, 1.0, 0.0, 1.0, 0.0]
            for v, side in ((_nearest(vehicles, ego, lane, True), 1), (_nearest(vehicles, ego, lane, False), 3)):
                if v is None:
                    cases["none behind"] += side == 3
                    continue
                gap = abs(v.position[0] - ego.position[0]) - 5.0  # both cars 5 m long
                closing = ego.speed - v.speed if side == 1 else v.speed - ego.speed
                expected[side] = float(np.clip(gap / 100, -1, 1))
                expected[side + 1] = float(np.clip(closing / max(gap, 1.0), -1, 1))
                cases["car ahead" if side == 1 else "car behind"] += 1
            np.testing.assert_allclose(row[:5], expected, rtol=0, atol=1e-6)
            assert (row[5:] == 0).all()
    assert all(cases[case] > 0 for case in met), cases


@pytest.mark.parametrize(
    "config,words",
    [
        ({"observation_extras": ["idm_action"]}, ["idm_action", "residual mode"]),
        ({**RESIDUAL, "observation_extras": ["speed"]}, ["unknown observation extra", "'speed'", "lane_gaps"]),
        ({"observation_extras": "lane_gaps"}, ["list of names", "'lane_gaps'"]),
        ({"observation_extras": ["lane_gaps", "lane_gaps"]}, ["more than once"]),
        (
            {"observation_extras": ["lane_gaps"], "observation": {"features": ["presence", "x", "y", "vx"]}},
            ["at least 5 columns", "4 features"],
        ),
        ({"observation_extras": ["lane_gaps"], "observation": {"type": "OccupancyGrid"}}, ["Kinematics"]),
    ],
)
def test_bad_extras_are_refused_in_one_sentence(config, words):
    with pytest.raises(NavtacticError) as err:
        resolved_config("highway-fast", config)
    message = str(err.value)
    assert all(w in message for w in words), message
    assert message.endswith(".") and message.count(". ") == 0


def test_no_extras_leave_the_observation_as_it_was():
    for config in ({}, {"observation_extras": []}, {**RESIDUAL, "observation_extras": []}):
        env, sim = make_env("highway-fast", config), BatchedHighway("highway-fast", 1, config)
        assert env.observation_space.shape == sim.single_observation_space.shape == (ROWS, 9)
        beneath = residual_of(env) if "residual" in config else env.unwrapped
        assert env.env is beneath  # no wrapper of the extras


@pytest.mark.parametrize(
    "value,words",
    [('["idm_action"]', ["idm_action", "residual"]), ('["gaps"]', ["unknown observation extra", "gaps"])],
)
def test_the_cli_refuses_bad_extras_with_exit_code_2(tmp_path, value, words):
    args = ["tactical", "train", "--algo", "ppo-batched", "--env", "highway-fast", "--sim", "batched"]
    proc = run_cli(*args, "--steps", "8", "--env-set", f"observation_extras={value}", "--out", str(tmp_path / "run"))
    assert_clean_error(proc, 2, *words)


def _ppo_job(out, steps: int, resume: bool = False):
    from navtactic.highway.job import HighwayTrainJob

    return HighwayTrainJob(
        algo="ppo-batched",
        env="highway-fast",
        seed=1,
        out=out,
        steps=steps,
        options={"n_envs": 4, "n_steps": 8, "batch_size": 16, "n_epochs": 1, "net_arch": [8]},
        overrides=overrides("idm_action", "lane_gaps"),
        progress=False,
        simulator="batched",
        resume=resume,
    )


def test_a_simulator_state_saved_with_the_bases_computed_ahead_goes_on_as_the_simulator_does(tmp_path):
    """The observation computed the coming decision's bases (a decision of IDM+MOBIL's shadow): a checkpoint
    keeps them, so a simulator that loads it and observes again steps on exactly as the one that saved it."""
    config = overrides("idm_action")
    rng = np.random.default_rng(2)
    corrections = rng.uniform(-1, 1, (30, 3, 2)).astype(np.float32)
    saved = BatchedHighway("highway-fast", 3, config)
    saved.reset(2)
    for c in corrections[:10]:
        saved.step(c)
    saved.save_state(tmp_path / "state.npz")
    loaded = BatchedHighway("highway-fast", 3, config)
    loaded.load_state(tmp_path / "state.npz")
    np.testing.assert_array_equal(loaded.observe(), saved.observe())
    for c in corrections[10:]:
        a, b = saved.step(c), loaded.step(c)
        np.testing.assert_array_equal(b[0], a[0])
    np.testing.assert_array_equal(loaded.f, saved.f)


def test_a_policy_trained_with_extras_is_evaluated_with_them(tmp_path):
    """ppo-batched trains an update with both extras; its sidecar keeps them, and its evaluation (stock and
    batched) builds the environment with them, observations of 11 rows."""
    from navtactic.highway.evaluation import evaluate, policy_task
    from navtactic.highway.ppo import train
    from navtactic.registry import load_policy

    _, summary = train(_ppo_job(tmp_path / "run", 32))
    assert summary["train_steps"] == 32
    sidecar = json.loads((tmp_path / "run" / "policy.json").read_text())
    assert sidecar["model"]["observation_space"]["shape"] == [ROWS + 4, 9]
    policy, sidecar = load_policy(tmp_path / "run", "highway")
    scenario, task = policy_task(sidecar, None)
    assert task["observation_extras"] == ["idm_action", "lane_gaps"]
    assert policy_task(sidecar, "highway")[1]["observation_extras"] == ["idm_action", "lane_gaps"]
    for simulator in ("stock", "batched"):
        rows, _ = evaluate(scenario, policy, episodes=1, overrides={**task, "duration": 2}, simulator=simulator)
        assert 1 <= rows[0].steps <= 10


@pytest.mark.slow  # a training and a SUMO drive in a process of its own (about 20 s); .ci/run runs it
def test_a_policy_trained_with_extras_drives_in_sumo_with_them(tmp_path):
    """The drive appends the extras' rows to highway-env's observation of the road it places SUMO's cars on."""
    from navtactic.highway.ppo import train
    from navtactic.nav.networks import resolve_network

    train(_ppo_job(tmp_path / "run", 32))
    net = str(resolve_network("detour"))
    drive = run_cli("drive", net, "--from", "a", "--to", "out", "--policy", str(tmp_path / "run"), "--json", fresh=True)
    assert drive.returncode == 0, drive.stderr
    assert json.loads(drive.stdout.strip().splitlines()[-1])["tactical"]["distance"] > 0
