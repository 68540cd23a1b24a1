"""navtactic/Corridor-v0 built from a route: segments laid end to end, lanes that end are forbidden and
blocked, the route is completed or missed, SB3's env checker passes, and bad routes are one sentence."""

from __future__ import annotations

import numpy as np
import pytest

from navtactic.highway.drivers import IDMDriver, LaneDriver
from navtactic.highway.evaluation import evaluate, run_episode
from navtactic.highway.scenarios import make_env
from tests.conftest import assert_clean_error, run_cli

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning", "ignore::UserWarning")

DROP = {"route": {"net": "corridor-drop", "from": "ab", "to": "cd"}}


def test_the_road_follows_the_route_segments():
    env = make_env("corridor", DROP | {"vehicles_count": 0})
    env.reset(seed=0)
    u = env.unwrapped
    graph = u.road.network.graph
    assert [len(graph[f"s{k}"][f"s{k + 1}"]) for k in range(3)] == [3, 3, 2]
    lengths = [s["length"] for s in u.config["corridor"]]
    assert u.length == pytest.approx(sum(lengths))
    # bc's lanes 1 and 2 go on as cd's 0 and 1: cd sits one lane width to the right
    assert u.offsets == [0.0, 0.0, 4.0]
    forbidden = {(k, i) for k in range(3) for i, lane in enumerate(graph[f"s{k}"][f"s{k + 1}"]) if lane.forbidden}
    assert forbidden == {(1, 0)}  # only bc's left lane ends
    (obstacle,) = u.road.objects
    end = graph["s1"]["s2"][0].position(lengths[1], 0)
    assert np.allclose(obstacle.position, end)
    # the time limit: the route at 60% of its speed limits, plus 10 s
    expected = sum(s["length"] / (0.6 * s["speed_limit"]) for s in u.config["corridor"]) + 10
    assert u.config["duration"] == pytest.approx(expected, abs=0.1)


def test_idm_completes_a_route_without_lane_drops():
    rows, summary = evaluate(
        "corridor", IDMDriver(), episodes=2, overrides={"route": {"net": "corridor-drop", "from": "ab", "to": "bc"}}
    )
    assert summary["route_completion_rate"] == 1.0 and summary["collision_rate"] == 0.0
    assert all(r.route_completed and not r.time_limit for r in rows)


def test_the_egos_idm_mobil_keeps_to_the_lanes_that_go_on():
    """The ego's IDM+MOBIL leaves a lane that ends as soon as it can (traffic's would stay until it sees the end or
    is within MERGE_LOOKAHEAD of it), and once out does not go back into it."""
    from navtactic.highway.corridor import CorridorVehicle

    def drive(as_traffic: bool) -> tuple[list[int], list[float], float]:
        env = make_env("corridor", DROP | {"vehicles_count": 0, "initial_lane_id": 0})
        obs, _ = env.reset(seed=0)
        u = env.unwrapped
        driver = IDMDriver()
        driver.reset(env)
        if as_traffic:
            driver.shadow.route_lanes = False
        lanes, xs = [], []
        while True:
            obs, _, terminated, truncated, info = env.step(driver.act(obs))
            assert not (terminated or truncated) and not info["missed_lane"]
            if u.vehicle.lane_index[0] not in ("s0", "s1"):  # past bc, where its left lane ends
                return lanes, xs, u.road.network.graph["s1"]["s2"][0].ends_at
            lanes.append(u.vehicle.lane_index[2])
            xs.append(u.vehicle.position[0])

    lanes, xs, end = drive(as_traffic=False)
    assert end - xs[0] > CorridorVehicle.MERGE_LOOKAHEAD + 50  # the end is far off at the start
    left = next(i for i, lane in enumerate(lanes) if lane != 0)
    assert end - xs[left] > CorridorVehicle.MERGE_LOOKAHEAD and 0 not in lanes[left:]
    as_traffic, xs_traffic, _ = drive(as_traffic=True)
    later = next(i for i, lane in enumerate(as_traffic) if lane != 0)
    assert xs_traffic[later] > xs[left] + 50


def test_the_egos_idm_mobil_goes_on_into_the_lane_its_lane_becomes():
    """On DRT, 143308549#4's lane of index 1 goes on as the next edge's index 0, and the next edge has a new lane
    beside it (index 1): the same count of lanes. At the end of the lane the ego's IDM+MOBIL targets the lane it
    goes on into; traffic, as highway-env's vehicles, the same index."""
    from navtactic.highway.corridor import CorridorVehicle
    from tests.highway import golden

    drt = golden.load("trajectory-corridor-drt-idm")["overrides"]  # DRT's segments, without reading the network
    env = make_env("corridor", {**drt, "vehicles_count": 0})
    env.reset(seed=0)
    u = env.unwrapped
    graph = u.road.network.graph
    k = next(k for k, s in enumerate(u.config["corridor"]) if s["edge"] == "143308549#4")
    here, after = graph[f"s{k}"][f"s{k + 1}"], graph[f"s{k + 1}"][f"s{k + 2}"]
    assert len(here) == len(after) == 2 and here[1].start[1] == after[0].start[1] != after[1].start[1]
    turned = []
    for route_lanes in (True, False):
        car = CorridorVehicle(u.road, here[1].position(here[1].length + 1.0, 0), 0.0, 10.0, (f"s{k}", f"s{k + 1}", 1))
        car.route_lanes = route_lanes
        car.follow_road()
        turned.append(car.target_lane_index)
    assert turned == [(f"s{k + 1}", f"s{k + 2}", 0), (f"s{k + 1}", f"s{k + 2}", 1)]


def test_leaving_a_segment_in_a_lane_that_ends_misses_the_route():
    env = make_env("corridor", DROP | {"vehicles_count": 0, "initial_lane_id": 0})
    lane = LaneDriver()
    obs, _ = env.reset(seed=1)
    env.unwrapped.road.objects.clear()  # no obstacle: the car drives out of bc's left lane
    lane.reset(env)
    done, info = False, {}
    while not done:
        obs, _, terminated, truncated, info = env.step(lane.act(obs))
        done = terminated or truncated
    assert info["missed_lane"] and not info["route_completed"]
    assert env.unwrapped.vehicle.lane_index[0] == "s2"
    with_obstacle = run_episode(env, LaneDriver(), seed=1)  # the lane keeper runs into the lane's end
    assert with_obstacle.collision and with_obstacle.route_completed is False


def test_the_default_corridor_is_a_stretch_of_the_a10_ring():
    env = make_env("corridor", {"vehicles_count": 0})
    env.reset(seed=0)
    segments = env.unwrapped.config["corridor"]
    assert len(segments) == 6 and 2700 < env.unwrapped.length < 2800
    assert [s["lanes"] for s in segments] == [3, 4, 3, 4, 3, 3]


def test_the_drt_example_route_is_a_street_with_lanes_that_end():
    from navtactic.highway.scenarios import EXAMPLE_ROUTES

    env = make_env("corridor", {"route": EXAMPLE_ROUTES["DRT"], "vehicles_count": 0})
    env.reset(seed=0)
    u = env.unwrapped
    lanes = [s["lanes"] for s in u.config["corridor"]]
    assert len(lanes) == 24 and lanes[0] == 1 and lanes[-1] == 3 and 1450 < u.length < 1550
    assert len(u.road.objects) >= 1  # at least one lane ends before the route does


def test_sb3_check_env_accepts_the_corridor():
    from stable_baselines3.common.env_checker import check_env

    check_env(make_env("corridor", DROP), warn=False)


@pytest.mark.parametrize(
    "args,words",
    [
        (["--env", "corridor", "--net", "corridor-drop", "--from", "ab"], ["all of --net, --from and --to"]),
        (["--env", "corridor", "--net", "corridor-drop", "--from", "ab", "--to", "zz"], ["zz", "not an edge"]),
        (["--env", "corridor", "--net", "corridor-drop", "--from", "bc", "--to", "cx"], ["cx", "may not be used"]),
    ],
)
def test_bad_corridor_routes_are_one_sentence(args, words):
    assert_clean_error(run_cli("tactical", "eval", "--baseline", "idm", *args, "--episodes", "1"), 2, *words)


def test_arriving_at_the_end_of_the_route_is_not_leaving_the_road():
    """The step that completes the route may carry the car past the last lane's end; that is no
    off-road penalty."""
    env = make_env("corridor", {"route": {"net": "corridor-drop", "from": "ab", "to": "bc"}, "vehicles_count": 0})
    env.reset(seed=0)
    ego = env.unwrapped.vehicle
    ego.position = np.array([env.unwrapped.length - 1.0, ego.position[1]])
    ego.speed = 35.0  # 7 m in the step: 6 m past the end, beyond the lane's slack of one car length
    _, reward, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert info["route_completed"] and terminated
    assert not info["offroad"] and info["rewards"]["offroad"] == 0.0 and reward > 0


@pytest.mark.parametrize("road", ["A10KW", "corridor-drop"])
def test_the_closest_lane_lookup_equals_highway_envs_full_scan(road):
    from highway_env.road.road import RoadNetwork

    from tests.highway import golden

    a10 = {"corridor": golden.load("resets-corridor-a10")["overrides"]["corridor"]}  # the A10 route's 6 segments
    env = make_env("corridor", {"vehicles_count": 0} | (a10 if road == "A10KW" else DROP))
    env.reset(seed=0)
    net = env.unwrapped.road.network
    rng = np.random.default_rng(0)
    boundaries = np.array(net.ends)
    xs = np.concatenate([rng.uniform(-50, net.ends[-1] + 50, 3000), boundaries, boundaries - 1e-9])
    ys = np.concatenate([rng.uniform(-12, 24, 3000), rng.uniform(-4, 16, 2 * len(boundaries))])
    for x, y in zip(xs, ys, strict=True):
        for heading in (None, float(rng.uniform(-np.pi, np.pi))):
            position = np.array([x, y])
            assert net.get_closest_lane_index(position, heading) == RoadNetwork.get_closest_lane_index(
                net, position, heading
            ), (x, y, heading)


def test_each_lane_knows_where_it_ends_along_the_lanes_it_leads_to():
    env = make_env("corridor", DROP | {"vehicles_count": 0})
    env.reset(seed=0)
    u = env.unwrapped
    graph = u.road.network.graph
    ends = [[lane.ends_at for lane in graph[f"s{k}"][f"s{k + 1}"]] for k in range(3)]
    # ab's lanes lead on into bc's; bc's left lane ends; cd is the end of the route
    assert ends[1] == [u.ends[1], np.inf, np.inf] and ends[2] == [np.inf, np.inf]
    assert ends[0] == [u.ends[1], np.inf, np.inf]


@pytest.mark.parametrize("speed, before_end", [(15.0, 120.0), (0.0, 8.5)], ids=["approaching", "stopped"])
def test_traffic_leaves_a_lane_that_ends(speed, before_end):
    from navtactic.highway.corridor import CorridorVehicle

    env = make_env("corridor", DROP | {"vehicles_count": 0})
    env.reset(seed=0)
    u = env.unwrapped
    lane = u.road.network.graph["s1"]["s2"][0]
    car = CorridorVehicle(
        u.road,
        lane.position(lane.length - before_end, 0),
        lane.heading_at(0),
        speed,
        target_lane_index=("s1", "s2", 0),
        target_speed=20.0,
    )
    car.route = [("s1", "s2", None), ("s2", "s3", None)]
    u.road.vehicles = [car]
    for _ in range(150):
        u.road.act()
        u.road.step(0.2)
    assert not car.crashed and car.lane_index[0] == "s2" and car.speed > 10
