"""The fast path equals highway-env's own code bit for bit: the neighbour search on hand-made roads full
of ties and vehicles on lane edges, and whole random-action runs of every scenario (observations,
rewards, terminations, every vehicle's position, speed, heading, lane and crash; highway-env's side of
the whole runs is recorded in tests/data/highway, the ``_live`` test runs it)."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Landmark, Obstacle

from navtactic.highway.bench import compare_paths
from navtactic.highway.fast import FastKinematicObservation, FastRoad
from navtactic.highway.scenarios import make_env
from tests.highway import golden

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning", "ignore::UserWarning")

DROP = golden.DROP


def crowded(road: Road, rng: np.random.Generator, count: int) -> None:
    """Vehicles at random, on the same spot as another (ties), exactly on a lane's edge for on_lane,
    just past a lane's start; an obstacle and a landmark."""
    lanes = [lane for to in road.network.graph.values() for ls in to.values() for lane in ls]
    for k in range(count):
        lane = lanes[int(rng.integers(len(lanes)))]
        kind = k % 4
        if kind == 0 or not road.vehicles:
            along, lateral = rng.uniform(-10, lane.length + 10), rng.uniform(-5, 5)
            position = lane.position(along, lateral)
        elif kind == 1:  # a tie with an earlier vehicle
            position = road.vehicles[int(rng.integers(len(road.vehicles)))].position.copy()
        elif kind == 2:  # on the edge of on_lane's margin
            position = lane.position(rng.uniform(0, lane.length), lane.width / 2 + 1)
        else:  # at the lane's start less a vehicle length
            position = lane.position(-lane.VEHICLE_LENGTH, rng.uniform(-2, 2))
        road.vehicles.append(Vehicle(road, position, heading=float(rng.uniform(-0.3, 0.3)), speed=20.0))
    road.objects.append(Obstacle(road, lanes[0].position(50.0, 0.0)))
    road.objects.append(Landmark(road, lanes[-1].position(60.0, 0.0)))


@pytest.mark.parametrize("connected", [False, True])
def test_the_neighbour_search_equals_highway_envs_on_crowded_roads(connected):
    rng = np.random.default_rng(3)
    network = RoadNetwork.straight_road_network(3, length=200.0, nodes_str=("a", "b"))
    RoadNetwork.straight_road_network(3, start=200.0, length=150.0, nodes_str=("b", "c"), net=network)
    for trial in range(20):
        road = Road(network=network, np_random=rng, neighbour_vehicles_connected_lanes=connected)
        crowded(road, rng, 40)
        fast = Road(network=network, np_random=rng, neighbour_vehicles_connected_lanes=connected)
        fast.__class__ = FastRoad
        fast.vehicles, fast.objects = road.vehicles, road.objects
        lanes = [(f, t, i) for f, to in network.graph.items() for t, ls in to.items() for i in range(len(ls))]
        for vehicle in road.vehicles:
            for lane_index in [None, *lanes]:
                expected = Road.neighbour_vehicles(road, vehicle, lane_index)
                assert fast.neighbour_vehicles(vehicle, lane_index) == expected, (trial, lane_index)


@pytest.mark.parametrize(
    "record", ["paths-highway-fast", "paths-highway", "paths-corridor-drop", "paths-corridor-a10", "paths-merge"]
)
def test_whole_runs_equal_stock_highway_env_bit_for_bit(record):
    """The fast path against highway-env's own code on the same random actions, two episodes of 120 steps
    (highway-env's side recorded in tests/data/highway)."""
    result = golden.compare_paths(record)
    assert result["steps"] == 240
    assert result["first_difference_at_step"] is None and result["max_position_diff_m"] == 0.0


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, overrides",
    [("highway-fast", {}), ("highway", {"vehicles_count": 30}), ("corridor", DROP), ("corridor", {}), ("merge", {})],
    ids=["highway-fast", "highway", "corridor-drop", "corridor-A10KW", "merge"],
)
def test_whole_runs_equal_stock_highway_env_bit_for_bit_live(name, overrides):
    result = compare_paths(name, seeds=2, steps=120, overrides=overrides)
    assert result["steps"] == 240
    assert result["first_difference_at_step"] is None and result["max_position_diff_m"] == 0.0


def test_the_flag_chooses_the_path():
    on, off = (make_env("highway-fast", {"fast_path": flag}) for flag in (True, False))
    for env in (on, off):
        env.reset(seed=0)
    assert type(on.unwrapped.road) is FastRoad and type(on.unwrapped.observation_type) is FastKinematicObservation
    assert type(off.unwrapped.road) is Road and type(off.unwrapped.observation_type) is not FastKinematicObservation


def test_the_closest_lane_lookup_equals_highway_envs_ties_included():
    from navtactic.highway.fast import FastRoadNetwork

    network = RoadNetwork.straight_road_network(4, length=300.0, nodes_str=("a", "b"))
    RoadNetwork.straight_road_network(4, start=300.0, length=200.0, nodes_str=("b", "c"), net=network)
    fast = RoadNetwork.straight_road_network(4, length=300.0, nodes_str=("a", "b"))
    RoadNetwork.straight_road_network(4, start=300.0, length=200.0, nodes_str=("b", "c"), net=fast)
    fast.__class__ = FastRoadNetwork
    rng = np.random.default_rng(0)
    xs = np.concatenate([rng.uniform(-30, 530, 2000), [0.0, 300.0, 500.0] * 20])
    ys = np.concatenate([rng.uniform(-6, 18, 2000), np.repeat([2.0, 6.0, 10.0, -2.0], 15)])  # between lanes: ties
    for x, y in zip(xs, ys, strict=True):
        for heading in (None, 0.0, float(rng.uniform(-np.pi, np.pi))):
            position = np.array([x, y])
            assert fast.get_closest_lane_index(position, heading) == RoadNetwork.get_closest_lane_index(
                network, position, heading
            ), (x, y, heading)
