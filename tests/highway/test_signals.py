"""Traffic lights in the corridor (``signals``): the network's programs along a route, SUMO's timing rule, a light's
obstacle that stands while it says stop (not for a car too close to stop), a car that waits and goes, and the
batched simulator running the same lights as stock highway-env."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.highway.drivers import IDMDriver
from navtactic.highway.scenarios import make_env, resolved_config
from navtactic.highway.sim.layout import SPEED, X
from navtactic.highway.sim.simulator import BatchedHighway
from tests.highway import golden

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning", "ignore::UserWarning")
warnings.filterwarnings("ignore", category=DeprecationWarning)

PLAN = {"tls": "j", "offset": 0.0, "durations": [20.0, 3.0, 40.0], "lanes": {"0": "Gyr", "1": "Gyr", "2": "Gyr"}}
"""A light at the end of the drop network's first edge (x = 410.13 m): 20 s go, 3 s yellow, 40 s stop."""
LINE = 410.13


def _overrides(plan: dict = PLAN, **extra) -> dict:
    rows = resolved_config("corridor", golden.DROP)["corridor"]
    rows[0]["signal"] = plan
    return {"corridor": rows, "signals": True, "vehicles_count": 0, "initial_lane_id": 1, **extra}


def _env(start: float, plan: dict = PLAN, **extra):
    env = make_env("corridor", _overrides(plan, **extra))
    env.reset(seed=1)
    u = env.unwrapped
    u.signal_start = start
    u._set_lights()
    return env, u


def test_the_routes_lights_come_from_the_networks_programs():
    """DRT's route: a light at the end of 10 of its edges. 945142211's program as the network file has it (77 s
    go, 3 s yellow, 10 s stop for the route's lanes); joinedS_0's actuated phases that let the route wait (22 s
    each in the file) last their minimum (1 s, 5 s), its route's green its 22 s."""
    segments = resolved_config("corridor", {"route": golden.DRT, "signals": True})["corridor"]
    lit = [k for k, s in enumerate(segments) if s.get("signal")]
    assert lit == [2, 5, 8, 13, 14, 16, 17, 19, 20, 21]
    plan = segments[5]["signal"]
    assert segments[5]["edge"] == "143308542#4" and plan["tls"] == "945142211"
    assert plan["durations"] == [77.0, 3.0, 5.0, 5.0] and plan["lanes"] == {"0": "Gyrr", "1": "Gyrr"}
    plan = segments[14]["signal"]
    assert segments[14]["edge"] == "143308552#1" and plan["tls"] == "joinedS_0"
    assert plan["durations"] == [22.0, 5.0, 3.0, 1.0, 5.0, 3.0, 5.0, 5.0, 3.0]
    assert plan["lanes"] == {"0": "GGyrrrrrr", "1": "GGyrrrrrr"}
    off = resolved_config("corridor", {"route": golden.DRT})
    on = resolved_config("corridor", {"route": golden.DRT, "signals": True})
    assert not any("signal" in s for s in off["corridor"])
    waits = [16, 13, 25, 38, 25, 51, 51, 13, 39, 13]  # each light's stop and yellow phases, once
    assert on["duration"] == pytest.approx(off["duration"] + sum(waits), abs=0.11)


def test_a_light_runs_its_program_from_its_offset_as_sumo_does():
    env, u = _env(0.0, {**PLAN, "offset": 5.0})
    light = u.lights[0]
    assert [light.phase(t) for t in (0.0, 4.9, 5.0, 24.9, 25.0, 27.9, 28.0, 67.9, 68.0)] == [2, 2, 0, 0, 1, 1, 2, 2, 0]
    assert len(u.lights) == 3  # one a lane of the segment


def test_a_red_light_stands_at_the_stop_line_and_a_green_one_is_out_of_the_way():
    env, u = _env(30.0)  # red
    assert all(light.standing for light in u.lights)
    np.testing.assert_array_equal(u.lights[1].obstacle.position, [LINE, 4.0])
    u.signal_start = 10.0  # green
    u._set_lights()
    assert not any(light.standing for light in u.lights)
    assert u.lights[1].obstacle.position[1] == 4.0 + 1000.0


def test_a_light_turning_yellow_lets_a_car_too_close_to_stop_drive_on():
    env, u = _env(10.0)
    car = u.vehicle
    car.position, car.speed = np.array([LINE - 20.0, 4.0]), 20.0  # needs 44 m to stop at 4.5 m/s²
    u.signal_start = 20.5  # yellow
    u._set_lights()
    assert not u.lights[1].standing and u.lights[0].standing and u.lights[2].standing  # only its own lane
    car.position = np.array([LINE - 100.0, 4.0])
    u._set_lights()
    assert u.lights[1].standing
    car.position = np.array([LINE - 20.0, 4.0])  # a light that stands stays until it says go
    u._set_lights()
    assert u.lights[1].standing


def test_a_light_does_not_turn_red_onto_a_car_at_its_line():
    """A car that stands (or creeps) within a metre of where the light's obstacle would stand keeps the lane's
    light from standing on it: the obstacle would touch it, a crash no driver could avoid. The batched simulator
    decides alike."""
    env, u = _env(10.0)
    car = u.vehicle
    sim = BatchedHighway("corridor", 1, _overrides())
    sim.reset([1])
    u.signal_start = 30.0  # stop
    cases = ((LINE - 1.0 - 0.5, 0.0, False), (LINE - 1.0 - 0.5, 2.0, False), (LINE - 4.0, 0.0, True))
    for front, speed, standing in cases:
        u.lights[1].standing = False
        car.position, car.speed = np.array([front - 2.5, 4.0]), speed
        sim.copy_from_env(0, env)
        u._set_lights()
        sim._set_lights(np.array([0]))
        assert u.lights[1].standing == standing == sim.standing[0, 1], (front, speed)


def test_a_light_that_changes_is_seen_at_once_by_the_neighbour_search():
    """The fast path caches where every object stands until the next step: a light set between steps is news."""
    env, u = _env(10.0)  # go
    car = u.vehicle
    assert u.road.neighbour_vehicles(car, car.lane_index)[0] is None
    u.signal_start = 30.0  # stop
    u._set_lights()
    assert u.road.neighbour_vehicles(car, car.lane_index)[0] is u.lights[1].obstacle


def _drive(env, steps: int):
    driver = IDMDriver()
    driver.reset(env)
    obs, xs, speeds, info = None, [], [], {}
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(driver.act(obs))
        xs.append(float(env.unwrapped.vehicle.position[0]))
        speeds.append(float(env.unwrapped.vehicle.speed))
        if terminated or truncated:
            break
    return np.array(xs), np.array(speeds), info


def test_a_car_waits_at_a_red_light_and_goes_when_it_turns_green():
    """Red for the first 40 s: IDM+MOBIL stops before the light's obstacle, stands, and goes on at green."""
    env, u = _env(23.0)
    xs, speeds, info = _drive(env, 5 * 120)
    red = slice(0, 5 * 40)
    assert xs[red].max() < LINE - 1.0 - 2.5  # behind the obstacle's back
    assert (speeds[5 * 25 : 5 * 40] < 0.1).all()  # it stood
    assert xs[-1] > LINE and info["route_completed"] and not u.vehicle.crashed


def test_without_signals_the_plans_do_nothing():
    env = make_env("corridor", {**_overrides(), "signals": False})
    env.reset(seed=1)
    assert env.unwrapped.lights == []
    xs, speeds, info = _drive(env, 5 * 40)
    assert speeds.min() > 5.0 and xs[-1] > LINE


def test_signals_must_be_true_or_false():
    with pytest.raises(NavtacticError, match="signals turns the route's traffic lights on or off"):
        resolved_config("corridor", {**golden.DROP, "signals": "yes"})


def test_the_batched_simulator_runs_the_same_lights():
    """A stock road with the light about to turn red copied into the batched simulator: both stop the ego at
    the same place and let it go at the same step, with the same IDM+MOBIL actions."""
    env, u = _env(17.0)  # 3 s of go left, then yellow and red
    sim = BatchedHighway("corridor", 1, _overrides())
    sim.reset([1])
    sim.copy_from_env(0, env)
    driver = IDMDriver()
    driver.reset(env)
    obs, stood = None, 0
    for _ in range(5 * 60):
        action = driver.act(obs)
        obs, _, terminated, _, _ = env.step(action)
        sim.step(np.asarray(action, dtype=np.float32)[None], autoreset=False)
        assert sim.f[0, sim.ego[0], X] == u.vehicle.position[0]
        assert sim.f[0, sim.ego[0], SPEED] == u.vehicle.speed
        assert list(sim.standing[0]) == [light.standing for light in u.lights]
        stood += int(sim.standing[0, 1])
        if terminated:
            break
    assert stood > 5 * 30 and u.vehicle.position[0] > LINE
