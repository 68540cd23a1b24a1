"""The tactical reward: progress along the lane, no reversing, the time limit, a crash costing more than a
drive earns, and the reward audit (the hacks that farmed highway-env's own reward) against IDM."""

from __future__ import annotations

import numpy as np
import pytest

from navtactic.errors import ActionError, EpisodeOverError, NavtacticError
from navtactic.highway.drivers import HACKS, IDMDriver, LaneDriver, driver
from navtactic.highway.evaluation import evaluate
from navtactic.highway.reward import COLLISION, OFFROAD
from navtactic.highway.scenarios import SCENARIOS, make_env

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def test_full_brake_stops_at_zero_and_standing_costs_a_full_step():
    env = make_env("highway-fast", {"vehicles_count": 1})
    env.reset(seed=1)
    progress, speeds = [], []
    for _ in range(80):
        _, _, terminated, _, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        progress.append(info["rewards"]["progress"])
        speeds.append(env.unwrapped.vehicle.speed)
        assert not terminated
    # braking never turns into reversing: the speed range's 0 m/s is a floor (highway-env's own speed
    # floor is a correction after the step, which let the speed dip one braking step, 1 m/s, below 0)
    assert min(speeds) >= 0.0 and abs(speeds[-1]) < 0.01
    # above the floor (60% of the 30 m/s limit) a step pays; standing still costs the whole step's share
    assert progress[0] > 0 and progress[-1] == pytest.approx(-0.2 / 30.0, rel=1e-9)
    env.close()


def test_progress_is_the_velocity_along_the_lane():
    """Facing backwards at 20 m/s loses progress (highway-env's speed term paid for it); driving
    straight along the lane at the limit earns the full share of the step, at 24 m/s half of it (the floor
    is 60% of the limit)."""
    env = make_env("highway-fast", {"vehicles_count": 1, "lanes_count": 5, "initial_lane_id": 2})
    env.reset(seed=2)
    ego = env.unwrapped.vehicle
    ego.heading, ego.speed = np.pi, 20.0
    _, reward, terminated, _, info = env.step(np.array([0.0, 0.0], dtype=np.float32))
    assert not terminated and info["forward_speed"] == pytest.approx(-20.0, abs=0.5)
    assert info["rewards"]["progress"] == pytest.approx(-0.2 / 30.0, rel=1e-9) and reward < 0
    env.reset(seed=2)
    env.unwrapped.vehicle.heading, env.unwrapped.vehicle.speed = 0.0, 30.0
    _, _, _, _, info = env.step(np.array([0.0, 0.0], dtype=np.float32))
    assert info["rewards"]["progress"] == pytest.approx(0.2 / 30.0, rel=1e-6)
    env.reset(seed=2)
    env.unwrapped.vehicle.heading, env.unwrapped.vehicle.speed = 0.0, 24.0
    _, _, _, _, info = env.step(np.array([0.0, 0.0], dtype=np.float32))
    assert info["rewards"]["progress"] == pytest.approx(0.5 * 0.2 / 30.0, rel=1e-3)
    env.close()


def test_time_limit_is_the_scenarios_duration():
    env = make_env("merge", {"vehicles_count": 0})  # merge-v0 has no time limit of its own
    env.reset(seed=0)
    steps, done = 0, False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        steps += 1
        done = terminated or truncated
    assert truncated and not terminated and steps == SCENARIOS["merge"].duration * 5
    env.close()


def test_a_crash_costs_more_than_a_whole_drive_earns():
    """A full episode at the speed limit earns 1.0; a collision or leaving the road costs 2, so an
    episode that ends in a crash returns less than nothing."""
    env = make_env("highway-fast")
    env.reset(seed=0)
    total, info, terminated = 0.0, {}, False
    while not terminated:  # flat out in its lane: it rear-ends someone
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        total += reward
        assert not truncated
    assert info["rewards"]["collision"] == COLLISION and env.unwrapped.vehicle.crashed
    assert 0 < total - COLLISION <= 1.0 and total < 0
    assert OFFROAD == COLLISION < -1.0
    env.close()


def test_reward_hacks_score_clearly_below_idm():
    """Stand still, turn around, spin, weave, leave the road: each earned highway-env's own reward
    with continuous actions; on the same seeds each scores far below IDM+MOBIL here."""
    _, idm = evaluate("highway-fast", IDMDriver(), episodes=2)
    assert idm["collision_rate"] == 0 and idm["offroad_rate"] == 0 and idm["mean_return"] > 0.2
    for name in HACKS:
        _, hack = evaluate("highway-fast", driver(name), episodes=2)
        assert hack["mean_return"] < 0.5 * idm["mean_return"], (name, hack)
    _, lane = evaluate("highway-fast", LaneDriver(), episodes=2)
    assert lane["mean_return"] < idm["mean_return"]


@pytest.mark.parametrize("simulator", ["stock", "batched"])
def test_leaving_the_road_ends_the_episode_with_its_penalty(simulator):
    """Steering off the right edge of the road: the step that leaves it ends the episode and costs
    OFFROAD once, and is no collision (stock highway-env and the batched simulator alike)."""
    from navtactic.highway.sim.vector import HighwaySimEnv

    overrides = {"initial_lane_id": 2}
    env = make_env("highway-fast", overrides) if simulator == "stock" else HighwaySimEnv("highway-fast", overrides)
    env.reset(seed=0)
    steps = 0
    while steps < 20:
        _, reward, terminated, truncated, info = env.step(np.array([0.0, 1.0], dtype=np.float32))
        steps += 1
        if info["offroad"]:
            break
        assert not terminated and info["rewards"]["offroad"] == 0.0
    assert info["offroad"] and terminated and not truncated and steps > 1
    assert info["rewards"]["offroad"] == OFFROAD and info["rewards"]["collision"] == 0.0
    assert reward == pytest.approx(info["rewards"]["progress"] + OFFROAD)


@pytest.mark.parametrize("simulator", ["stock", "batched"])
def test_braking_and_throttling_at_a_stop_never_reverses(simulator):
    """After a full brake to a stop, full brake and full throttle in turn: the speed range's 0 m/s is a
    floor, so the car stands or creeps forward, never backwards (highway-env corrects the speed only once
    it is below the floor: about -1 m/s each braking step, 12 m backwards over these steps)."""
    from navtactic.highway.sim.layout import SPEED, X
    from navtactic.highway.sim.vector import HighwaySimEnv

    overrides = {"vehicles_count": 1}
    env = make_env("highway-fast", overrides) if simulator == "stock" else HighwaySimEnv("highway-fast", overrides)
    env.reset(seed=1)

    def ego() -> tuple[float, float]:
        if simulator == "stock":
            return float(env.unwrapped.vehicle.position[0]), float(env.unwrapped.vehicle.speed)
        sim = env.sim
        return float(sim.f[0, sim.ego[0], X]), float(sim.f[0, sim.ego[0], SPEED])

    xs, speeds = [], []
    for t in range(140):
        brake = t < 30 or t % 2 == 0
        _, _, terminated, truncated, _ = env.step(np.array([-1.0 if brake else 1.0, 0.0], dtype=np.float32))
        x, speed = ego()
        xs.append(x)
        speeds.append(speed)
        assert not (terminated or truncated)
    assert min(speeds) >= 0.0 and speeds[29] == 0.0
    assert np.all(np.diff(xs) >= 0.0)


def _env(simulator: str, overrides: dict | None = None):
    from navtactic.highway.sim.vector import HighwaySimEnv

    return make_env("highway-fast", overrides) if simulator == "stock" else HighwaySimEnv("highway-fast", overrides)


@pytest.mark.parametrize("simulator", ["stock", "batched"])
@pytest.mark.parametrize(
    "action",
    [np.zeros(3), np.zeros((1, 2)), np.array([np.nan, 0.0]), np.array([0.0, np.inf]), np.array(["a", "b"]), None],
    ids=["three", "batch-of-one", "nan", "inf", "strings", "none"],
)
def test_an_action_of_the_wrong_shape_or_not_finite_is_one_clear_error(simulator, action):
    env = _env(simulator)
    env.reset(seed=0)
    with pytest.raises(ActionError, match=r"of shape \(2,\) of finite numbers") as err:
        env.step(action)
    assert isinstance(err.value, ValueError) and isinstance(err.value, NavtacticError)
    assert str(err.value).count(". ") == 0 and str(err.value).endswith(".")
    env.step(np.zeros(2, dtype=np.float32))  # the environment goes on


@pytest.mark.parametrize("simulator", ["stock", "batched"])
@pytest.mark.parametrize("action", [5, -1, 1.0, np.array([1]), "1"], ids=["5", "-1", "float", "array", "string"])
def test_a_meta_action_out_of_range_or_not_an_integer_is_one_clear_error(simulator, action):
    env = _env(simulator, {"action": {"type": "DiscreteMetaAction"}})
    env.reset(seed=0)
    with pytest.raises(ActionError, match="one integer from 0 to 4"):
        env.step(action)
    env.step(np.int64(1))


def test_the_batched_vector_envs_name_the_shape_of_their_actions():
    from navtactic.highway.sim.vector import HighwayVectorEnv, sb3_vec_env

    vec = HighwayVectorEnv("highway-fast", 4)
    vec.reset(seed=0)
    with pytest.raises(ActionError, match=r"shape \(4, 2\)"):
        vec.step(np.zeros((3, 2), dtype=np.float32))
    with pytest.raises(ActionError, match=r"shape \(4, 2\)"):
        vec.step(np.full((4, 2), np.nan, dtype=np.float32))
    sb3 = sb3_vec_env("highway-fast", 2, {"action": {"type": "DiscreteAction", "actions_per_axis": 3}})
    sb3.reset()
    sb3.step_async(np.array([0, 9]))
    with pytest.raises(ActionError, match=r"an array of 2 integers from 0 to 8 \(shape \(2,\)\)"):
        sb3.step_wait()


@pytest.mark.parametrize("simulator", ["stock", "batched"])
@pytest.mark.parametrize("ending", ["terminated", "truncated"])
def test_a_step_after_the_episode_ended_is_refused_until_reset(simulator, ending):
    """After the step that ends an episode (off the road, or at the time limit) no step pays a reward:
    each is an EpisodeOverError until the next reset."""
    env = _env(simulator, {"initial_lane_id": 2} if ending == "terminated" else {"duration": 1.0})
    with pytest.raises(EpisodeOverError, match="reset"):  # nor before the first reset
        env.step(np.zeros(2, dtype=np.float32))
    action = np.array([0.0, 1.0] if ending == "terminated" else [0.0, 0.0], dtype=np.float32)
    for _ in range(2):
        env.reset(seed=0)
        done = ()
        while not any(done):
            *_, terminated, truncated, _ = env.step(action)
            done = (terminated, truncated)
        assert done == ((True, False) if ending == "terminated" else (False, True))
        for _ in range(2):
            with pytest.raises(EpisodeOverError, match="reset") as err:
                env.step(action)
            assert isinstance(err.value, RuntimeError) and str(err.value).count(". ") == 0


def _priced(drive: dict, config: dict) -> float:
    """The tactical return of a recorded drive, priced step by step with the reward's own progress term."""
    from navtactic.highway.reward import progress

    dt, floor = 1.0 / config["policy_frequency"], config["progress_floor"]
    steps = zip(drive["forward_speed"], drive["speed_limit"], strict=True)
    total = sum(progress(float(v), float(limit), dt, config["duration"], floor) for v, limit in steps)
    return total + (COLLISION if drive["collision"] else 0.0) + (OFFROAD if drive["offroad"] else 0.0)


@pytest.mark.parametrize("name", ["highway-fast", "corridor"])
def test_a_constant_speed_that_ignores_traffic_or_a_crawl_earns_under_half_of_idm(name):
    """A drive that keeps its lane at one speed and never looks at traffic, at any speed, and a crawl at half the
    limit each return less than half of what IDM+MOBIL returns (its drives recorded on stock highway-env and
    priced by the reward; the constant speeds driven on the batched simulator, highway-env's dynamics). Paid from
    zero speed up, 18 m/s on highway-fast returned 84% of IDM+MOBIL's and 23 m/s on the corridor 73%."""
    from navtactic.highway.drivers import ConstantSpeed
    from navtactic.highway.scenarios import resolved_config
    from tests.highway.golden import load

    config = resolved_config(name)
    drives = load(f"drives-{name}-idm")["drives"]
    idm = float(np.mean([_priced(d, config) for d in drives]))
    assert idm > 0.2
    limit = 30.0 if name == "highway-fast" else 27.78
    for speed in [0.5 * limit, 16.0, 18.0, 19.0, 20.0, 21.0, 22.0, 23.0, 24.0, 25.0, 27.0]:
        _, drive = evaluate(name, ConstantSpeed(speed), episodes=40, seed=1, simulator="batched")
        assert drive["mean_return"] < 0.5 * idm, (speed, drive, idm)


@pytest.mark.parametrize("floor", [1.0, -0.1, "0.6", True, None])
def test_a_progress_floor_outside_zero_to_one_is_refused(floor):
    from navtactic.highway.scenarios import resolved_config

    with pytest.raises(NavtacticError, match="progress_floor"):
        resolved_config("highway-fast", {"progress_floor": floor})


@pytest.mark.parametrize("simulator", ["stock", "batched"])
def test_the_reward_weights_price_progress_and_a_crash(simulator):
    """``progress_weight`` multiplies the progress term and ``collision_cost`` is what a crash costs, alike in
    both simulators: a drive flat out into the car ahead returns 3 times its progress less 5."""
    from tests.highway.golden import Steady

    flat_out = Steady([1.0, 0.0])
    (plain,), _ = evaluate("highway-fast", flat_out, 1, simulator=simulator)
    weights = {"collision_cost": 5.0, "progress_weight": 3.0}
    (priced,), _ = evaluate("highway-fast", flat_out, 1, overrides=weights, simulator=simulator)
    assert plain.collision and priced.collision and priced.steps == plain.steps
    assert priced.episode_return == pytest.approx(3.0 * (plain.episode_return - COLLISION) - 5.0, abs=1e-12)


@pytest.mark.parametrize("key", ["collision_cost", "offroad_cost", "progress_weight"])
@pytest.mark.parametrize("value", [-1.0, "2", True, None])
def test_a_reward_weight_below_zero_or_not_a_number_is_refused(key, value):
    from navtactic.highway.scenarios import resolved_config

    with pytest.raises(NavtacticError, match=f"reward weight {key} must be a number of at least 0"):
        resolved_config("highway-fast", {key: value})
