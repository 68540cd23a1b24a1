"""``navtactic/Corridor-v0``: highway-env lanes built from a navigation route, one segment per route edge.

The road is made of the route's :class:`~navtactic.nav.corridor.Segment` s laid end to end along x:
each segment has its edge's length, speed limit and lane count. Lanes that continue onto the next
segment line up with the lanes they lead to (the first continuing pair sets the next segment's
lateral offset); a lane that does not continue (a lane drop, or a lane that turns off the route) is
``forbidden`` for lane changes into it and ends at an obstacle, as merge-v0's access ramp does, so
IDM brakes before the end and MOBIL merges away. Neighbours are searched across segment boundaries
(highway-env's ``neighbour_vehicles_connected_lanes``).

With ``config["signals"]`` the route's traffic lights run their programs (segment rows' ``signal``, from
navtactic.signals): while a lane's light says stop, an obstacle stands at the lane's end (:class:`Light`).

Traffic is highway-env's IDM+MOBIL (:class:`CorridorVehicle`: it must leave a lane that ends ahead)
following the corridor; like our highway scenarios, ``vehicles_behind`` of it starts behind the ego.
It collides with the ego and with the lane ends, not with itself (highway-fast-v0 does the same).
An episode ends when the ego reaches the end of the route (``info["route_completed"]``), crashes,
leaves the road, or leaves a segment in a lane that does not continue (``info["missed_lane"]``: it
missed its route), and at the time limit.
"""

from __future__ import annotations

import bisect
import itertools
import math
from typing import TYPE_CHECKING, Any

import numpy as np
from highway_env import utils
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.road.lane import LineType, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle

from navtactic.errors import NavtacticError
from navtactic.highway.envs import ForwardEgo, LaneObstacle
from navtactic.highway.fast import FastPath
from navtactic.signals import STOP, YELLOW, YELLOW_BRAKE

if TYPE_CHECKING:
    from highway_env.envs.common.action import Action


def node(k: int) -> str:
    return f"s{k}"


class CorridorVehicle(IDMVehicle):
    """highway-env's IDM+MOBIL, with one change for lanes that end.

    Each corridor lane knows where it ends if followed along the lanes it continues into
    (``lane.ends_at``, the x of its last obstacle, or infinity for a lane that reaches the end of the
    route). Within ``MERGE_LOOKAHEAD`` of its lane's end a car must change one lane towards the
    nearest lane of its segment that goes on further; MOBIL's incentive is not asked, its safety
    criterion is, for the new follower and for the car itself behind its new leader (each brakes at
    most ``LANE_CHANGE_MAX_BRAKING_IMPOSED``, up to ``MERGE_MAX_BRAKING_IMPOSED`` once the car is
    nearly stopped, as cars queueing at a lane drop merge in turn). A car that keeps to its route's lanes
    (``route_lanes``: the ego's IDM+MOBIL, which knows its route) follows each lane into the lane it goes
    on into (:meth:`follow_road`), leaves a lane that ends as soon as that is safe, wherever the end is,
    and MOBIL never takes it into a lane that ends before its own: MOBIL sees a lane's end only from the
    segment before it, so a free lane that ends 200 m on looks better than a queue in the lane that goes
    on, and the car is caught there (in SUMO at every red light). Elsewhere it is IDM+MOBIL as it is,
    and traffic does not reverse."""

    MERGE_LOOKAHEAD = 150.0  # [m]
    MERGE_MAX_BRAKING_IMPOSED = 4.5  # [m/s²]
    CREEP_SPEED = 2.0  # [m/s]
    CREEP_ROOM = 1.5  # [m] between the car's front and what stands ahead of it in its lane
    MIN_SPEED = 0.0
    """[m/s] Traffic does not reverse (highway-env's vehicles may, down to -40 m/s, when IDM brakes hard)."""
    target_lane_index: tuple[str, str, int]
    timer: float

    route_lanes = False
    """Whether the car keeps to its route's lanes (the ego's IDM+MOBIL,
    :class:`~navtactic.highway.drivers.IDMDriver`); traffic does not."""

    def change_lane_policy(self) -> None:
        _from, _to, here = self.lane_index
        lanes = self.road.network.graph[_from][_to]
        end = getattr(lanes[here], "ends_at", np.inf)
        lookahead = np.inf if self.route_lanes else self.MERGE_LOOKAHEAD
        if not (end < np.inf and end - self.position[0] <= lookahead) or self.lane_index != self.target_lane_index:
            return super().change_lane_policy()
        if not utils.do_every(self.LANE_CHANGE_DELAY, self.timer):
            return
        self.timer = 0
        goals = [i for i, other in enumerate(lanes) if other.ends_at > end]
        if not goals:
            return
        goal = min(goals, key=lambda i: (abs(i - here), i))
        side = (_from, _to, here + (1 if goal > here else -1))  # one lane towards the nearest that goes on
        limit = self.LANE_CHANGE_MAX_BRAKING_IMPOSED if abs(self.speed) >= 1 else self.MERGE_MAX_BRAKING_IMPOSED
        preceding, following = self.road.neighbour_vehicles(self, side)
        if following is not None and self.acceleration(ego_vehicle=following, front_vehicle=self) < -limit:
            return
        if preceding is not None and (
            self.lane_distance_to(preceding) < self.LENGTH
            or self.acceleration(ego_vehicle=self, front_vehicle=preceding) < -limit
        ):
            return
        self.target_lane_index = side

    def follow_road(self) -> None:
        """ControlledVehicle.follow_road; a car that keeps to its route's lanes goes on into the lane of the next
        road closest to its lane's centre. highway-env keeps the lane's index where both roads have as many
        lanes, and on the corridor that lane may be the one beside (a lane ended on one side of the road and
        one began on the other): traffic does so, as highway-env's own vehicles do."""
        if not self.route_lanes:
            return super().follow_road()
        network = self.road.network
        lane = network.get_lane(self.target_lane_index)
        if not lane.after_end(self.position):
            return None
        _, _to, _ = self.target_lane_index
        roads = network.graph.get(_to)
        if not roads:  # the last road: it stays the target, as highway-env's next_lane keeps it
            return None
        next_to = next(iter(roads))  # the corridor's roads have one successor each
        longitudinal, _ = lane.local_coordinates(self.position)
        projected = lane.position(longitudinal, 0)
        lanes = range(len(roads[next_to]))
        self.target_lane_index = (
            _to,
            next_to,
            min(lanes, key=lambda i: network.get_lane((_to, next_to, i)).distance(projected)),
        )
        return None

    def mobil(self, lane_index) -> bool:
        """MOBIL's decision; never into a lane that ends before the car's own for a car that keeps to its route's
        lanes."""
        if self.route_lanes:
            lanes = self.road.network.graph[lane_index[0]][lane_index[1]]
            if getattr(lanes[lane_index[2]], "ends_at", np.inf) < getattr(lanes[self.lane_index[2]], "ends_at", np.inf):
                return False
        return super().mobil(lane_index)

    def act(self, action=None) -> None:
        """IDM+MOBIL's action; a car stopped while it changes out of a lane that ends creeps forward
        (up to ``CREEP_SPEED``, while its own lane has room ahead and the target lane lets it): a car
        only moves sideways while it moves forward, so one that stopped before it could change lanes
        would otherwise stand at the lane's end for good."""
        super().act(action)
        if self.crashed or self.lane_index == self.target_lane_index or self.speed >= self.CREEP_SPEED:
            return
        lane = self.road.network.get_lane(self.lane_index)
        ahead = getattr(lane, "ends_at", np.inf) - self.position[0]
        if ahead > self.MERGE_LOOKAHEAD:
            return
        front, _ = self.road.neighbour_vehicles(self, self.lane_index)
        room = self.lane_distance_to(front) if front is not None else ahead
        if room - self.LENGTH < self.CREEP_ROOM:
            return
        front, rear = self.road.neighbour_vehicles(self, self.target_lane_index)
        target = self.acceleration(ego_vehicle=self, front_vehicle=front, rear_vehicle=rear)
        self.action["acceleration"] = max(self.action["acceleration"], min(target, self.CREEP_SPEED - self.speed))


SIGNAL_START = 3600.0
"""[s] An episode starts at a time drawn in [0, SIGNAL_START) of the lights' programs (the same for all: a route's
lights keep their coordination), so every light may show any of its phases when the car arrives."""
STOP_ROOM = 1.0
"""[m] The room a car that stops for a light keeps before the light's obstacle."""
HALF_LENGTH = 2.5
"""[m] Half a vehicle's length (highway-env's 5 m)."""
HALF_OBSTACLE = 1.0
"""[m] Half a road object's length (highway-env's 2 m)."""
PARKED = 1000.0
"""[m] How far beside its lane a light's obstacle stands while the light lets cars go: out of every neighbour
search, observation and collision check."""


class Light:
    """A traffic light at the end of one corridor lane, as a lane-end obstacle that stands while the light says
    stop. ``plan`` is its junction's signal plan (navtactic.signals), ``states`` its lane's state in each
    phase. At time ``t`` the program is ``(t - offset) mod cycle`` into its cycle (SUMO's rule); in a stop or
    yellow state the obstacle stands at the lane's end once no vehicle within a lane's width of the lane is
    too close to stop before it (navtactic.signals.YELLOW_BRAKE, keeping :data:`STOP_ROOM`) and has not
    cleared it (a car that cannot stop drives on, as through a yellow light), and stands until the light lets
    cars go again."""

    def __init__(self, obstacle, plan: dict, states: str, width: float) -> None:
        self.obstacle = obstacle
        self.stop = np.array(obstacle.position, dtype=float)
        self.parked = self.stop + np.array([0.0, PARKED])
        self.width = float(width)
        self.offset = float(plan["offset"])
        self.ends = list(itertools.accumulate(float(d) for d in plan["durations"]))
        self.cycle = self.ends[-1]
        self.holds = [state in STOP + YELLOW for state in states]
        self.standing = False
        obstacle.position = self.parked.copy()

    def phase(self, t: float) -> int:
        at = math.fmod(t - self.offset, self.cycle)
        if at < 0:
            at += self.cycle
        return min(bisect.bisect_right(self.ends, at), len(self.ends) - 1)

    def set(self, t: float, vehicles) -> None:
        if not self.holds[self.phase(t)]:
            self.standing = False
        elif not self.standing:
            x, y = float(self.stop[0]), float(self.stop[1])
            self.standing = not any(
                abs(v.position[1] - y) < self.width
                and v.position[0] - HALF_LENGTH < x + HALF_OBSTACLE
                and (x - HALF_OBSTACLE) - (v.position[0] + HALF_LENGTH)
                < v.speed * v.speed / (2 * YELLOW_BRAKE) + STOP_ROOM
                for v in vehicles
            )
        self.obstacle.position = (self.stop if self.standing else self.parked).copy()


class CorridorNetwork(RoadNetwork):
    """The corridor's road network, whose closest-lane lookup reads only the segments near a position.

    highway-env's ``get_closest_lane_index`` scans every lane of the network, for every vehicle at
    every step (350 µs with 120 lanes, against 13 µs with 3). The corridor's segments lie end to end
    along x, and a lane's distance to a position is at least how far the position lies before the
    lane's start or past its end, so only segments closer than the best lane found so far can hold a
    closer one. The answer, ties included, is the full scan's (a test compares them).
    """

    def __init__(self) -> None:
        super().__init__()
        self.starts: list[float] = []
        self.ends: list[float] = []

    def add_segment(self, start: float, end: float) -> None:
        """Record that the lanes added from ``node(k)`` to ``node(k + 1)`` (k = segments so far) span [start, end]."""
        self.starts.append(float(start))
        self.ends.append(float(end))

    def get_closest_lane_index(self, position: np.ndarray, heading: float | None = None) -> tuple[str, str, int]:
        if len(self.ends) != len(self.graph):
            return super().get_closest_lane_index(position, heading)
        x, last = float(position[0]), len(self.ends) - 1
        k = min(int(np.searchsorted(self.ends, x, side="left")), last)
        best, found = np.inf, {}
        low = high = k

        def scan(j: int) -> None:
            nonlocal best
            for i, lane in enumerate(self.graph[node(j)][node(j + 1)]):
                d = lane.distance_with_heading(position, heading)
                found[(j, i)] = d
                best = min(best, d)

        def gap(j: int) -> float:
            return max(self.starts[j] - x, 0.0) + max(x - self.ends[j], 0.0)

        scan(k)
        while low > 0 and gap(low - 1) <= best:
            low -= 1
            scan(low)
        while high < last and gap(high + 1) <= best:
            high += 1
            scan(high)
        j, i = min(found, key=lambda key: (found[key], key))  # the first minimum in the network's order
        return node(j), node(j + 1), i


class CorridorEnv(FastPath, ForwardEgo, AbstractEnv):
    """A corridor of segments; ``config["corridor"]`` holds them (``Segment.to_dict()`` rows)."""

    driver_class = CorridorVehicle
    """The model the IDM+MOBIL baseline drives the ego with here."""
    END_MARGIN = 10.0
    """[m] The route is complete this far before the last lane's end: a step at 40 m/s is 8 m, so the
    car cannot overshoot the end of the road (and count as off the road) on the step it arrives."""

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config.update(
            {
                "corridor": None,
                "lane_width": StraightLane.DEFAULT_WIDTH,
                "vehicles_count": 15,
                "vehicles_behind": 4,
                "vehicles_density": 1.0,
                "ego_spacing": 1.5,
                "initial_lane_id": None,
                "other_vehicles_type": "navtactic.highway.corridor.CorridorVehicle",
                "simulation_frequency": 5,
                "policy_frequency": 5,
                "neighbour_vehicles_connected_lanes": True,
                "signals": False,
            }
        )
        return config

    # -- the road -------------------------------------------------------------------------------
    def segments(self) -> list[dict]:
        rows = self.config.get("corridor")
        if not rows:
            raise NavtacticError("the corridor environment needs config['corridor'], the segments of a route.")
        return rows

    def _reset(self) -> None:
        self._make_road()
        self._make_vehicles()
        self.signal_start = float(self.np_random.uniform(0.0, SIGNAL_START)) if self.lights else 0.0
        self.decisions = 0
        self._set_lights()
        self._fast_road()
        self.segment_index = self._segment_of(self.vehicle)
        self._last_lane = int(self.vehicle.lane_index[2])
        self.route_completed = self.missed_lane = False

    def _make_road(self) -> None:
        rows, width = self.segments(), float(self.config["lane_width"])
        net = CorridorNetwork()
        c, s, n = LineType.CONTINUOUS_LINE, LineType.STRIPED, LineType.NONE
        x, offset = 0.0, 0.0
        self.starts, self.ends, self.offsets, self.continues, drops = [], [], [], [], []
        for k, seg in enumerate(rows):
            lanes, length = int(seg["lanes"]), float(seg["length"])
            continues = {int(lane): tuple(to) for lane, to in seg["continues"].items()}
            self.continues.append(continues)
            last = k + 1 == len(rows)
            self.starts.append(x)
            self.offsets.append(offset)
            for i in range(lanes):
                y = offset + i * width
                lines = [c if i == 0 else n, c if i == lanes - 1 else s]
                ends_here = not last and i not in continues
                lane = StraightLane(
                    [x, y],
                    [x + length, y],
                    line_types=lines,
                    width=width,
                    speed_limit=float(seg["speed_limit"]),
                    forbidden=ends_here,
                )
                net.add_lane(node(k), node(k + 1), lane)
                if ends_here:
                    drops.append(lane)
            net.add_segment(x, x + length)
            x += length
            self.ends.append(x)
            if not last:  # the first continuing lane lines up with the lane it leads to
                lane, to = min(continues.items())
                offset += (lane - min(to)) * width
        self.road = Road(
            network=net,
            np_random=self.np_random,
            record_history=self.config["show_trajectories"],
            neighbour_vehicles_connected_lanes=self.config["neighbour_vehicles_connected_lanes"],
        )
        for lane in drops:  # the end of a lane that does not go on
            self.road.objects.append(LaneObstacle(self.road, lane.position(lane.length, 0)))
        self.lights: list[Light] = []
        if self.config["signals"]:
            for k, seg in enumerate(rows):
                for i, states in sorted((seg.get("signal") or {}).get("lanes", {}).items(), key=lambda kv: int(kv[0])):
                    lane = net.graph[node(k)][node(k + 1)][int(i)]
                    obstacle = LaneObstacle(self.road, lane.position(lane.length, 0))
                    self.road.objects.append(obstacle)
                    self.lights.append(Light(obstacle, seg["signal"], states, width))
        for k in reversed(range(len(rows))):  # where each lane ends, followed along the lanes it leads to
            for i, lane in enumerate(net.graph[node(k)][node(k + 1)]):
                if k + 1 == len(rows):
                    lane.ends_at = np.inf
                elif i not in self.continues[k]:
                    lane.ends_at = self.ends[k]
                else:
                    lane.ends_at = max(net.graph[node(k + 1)][node(k + 2)][j].ends_at for j in self.continues[k][i])
        self.length = x

    def _lane_at(self, s: float, lane_id: int | None) -> tuple[tuple[str, str, int], float]:
        """The lane index at corridor position ``s`` (a random lane when ``lane_id`` is None) and the
        position along that lane."""
        k = int(np.searchsorted(self.ends, s, side="right"))
        k = min(k, len(self.ends) - 1)
        lanes = int(self.segments()[k]["lanes"])
        i = int(self.np_random.integers(lanes)) if lane_id is None else min(int(lane_id), lanes - 1)
        return (node(k), node(k + 1), i), s - self.starts[k]

    def _make_vehicles(self) -> None:
        cfg = self.config
        other_type = utils.class_from_path(cfg["other_vehicles_type"])
        count = int(cfg["vehicles_count"])
        behind = min(int(cfg["vehicles_behind"]), count)
        limit0 = float(self.segments()[0]["speed_limit"])

        def gap(speed: float, spacing: float, lanes: int) -> float:
            """highway-env's create_random spacing: (12 + v) m, times ``spacing``, less on more lanes."""
            return spacing * (12 + speed) * np.exp(-5 / 40 * lanes) * self.np_random.uniform(0.9, 1.1)

        speeds = [self.np_random.uniform(0.7, 0.8) * limit0 for _ in range(count)]
        lanes0 = int(self.segments()[0]["lanes"])
        s = 10.0
        positions = []
        for v in speeds[:behind]:
            positions.append(s)
            s += gap(v, 1 / cfg["vehicles_density"], lanes0)
        ego_s = s
        s += gap(25.0, cfg["ego_spacing"], lanes0)
        index, along = self._lane_at(ego_s, cfg["initial_lane_id"])
        lane = self.road.network.get_lane(index)
        ego_speed = min(25.0, 0.9 * lane.speed_limit)
        ego = self.action_type.vehicle_class(self.road, lane.position(along, 0), lane.heading_at(along), ego_speed)
        self.controlled_vehicles = [ego]
        self.road.vehicles.append(ego)
        for v in speeds[behind:]:
            positions.append(s)
            s += gap(v, 1 / cfg["vehicles_density"], lanes0)
        for pos, v in zip(positions, speeds[:behind] + speeds[behind:], strict=True):
            if pos >= self.length - 20:
                continue
            index, along = self._lane_at(pos, None)
            lane = self.road.network.get_lane(index)
            car = other_type(
                self.road,
                lane.position(along, 0),
                lane.heading_at(along),
                min(v, lane.speed_limit),
                target_lane_index=index,
                target_speed=lane.speed_limit,
            )
            car.randomize_behavior()
            car.route = [(node(k), node(k + 1), None) for k in range(int(index[0][1:]), len(self.segments()))]
            car.check_collisions = False  # traffic collides with the ego and the lane ends, not with itself
            self.road.vehicles.append(car)

    # -- the route ------------------------------------------------------------------------------
    def _segment_of(self, vehicle) -> int:
        return int(vehicle.lane_index[0][1:])

    def _set_lights(self) -> None:
        """Each light's obstacle at its stop line or out of the way, for the light's state now (:class:`Light`)."""
        if not self.lights:
            return
        t = self.signal_start + self.decisions * (1.0 / self.config["policy_frequency"])
        for light in self.lights:
            light.set(t, self.road.vehicles)
        self.road.__dict__.pop("_fast_cache", None)  # the fast path's neighbour cache holds the old positions

    def step(self, action: Action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self._set_lights()
        obs, reward, terminated, truncated, info = super().step(action)
        self.decisions += 1
        self.track_route()
        terminated = bool(terminated or self.route_completed or self.missed_lane)
        info.update(
            route_completed=self.route_completed,
            missed_lane=self.missed_lane,
            route_progress=float(min(self.vehicle.position[0], self.length) / self.length),
        )
        return obs, reward, terminated, truncated, info

    def track_route(self) -> None:
        """The route's bookkeeping after the ego moved: the segment it is on, whether it left the last one in a
        lane that does not go on (``missed_lane``), whether it reached the end (``route_completed``)."""
        k = self._segment_of(self.vehicle)
        if k > self.segment_index:
            if self._last_lane not in self.continues[self.segment_index]:
                self.missed_lane = True
            self.segment_index = k
        self._last_lane = int(self.vehicle.lane_index[2])
        if self.vehicle.position[0] >= self.length - self.END_MARGIN:
            self.route_completed = not self.missed_lane

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = super().reset(seed=seed, options=options)
        info.update(route_completed=False, missed_lane=False, route_progress=0.0)
        return obs, info

    def _reward(self, action) -> float:
        return 0.0  # the tactical reward replaces it

    def _rewards(self, action) -> dict[str, float]:
        return {}

    def _is_terminated(self) -> bool:
        return bool(self.vehicle.crashed)

    def _is_truncated(self) -> bool:
        return False
