"""Drop-in replacements for highway-env's hot parts that give bit-identical results, faster.

highway-env spends most of a step in three places (cProfile of ``navtactic/highway-fast-v0`` with
random actions): the Kinematics observation (two thirds: pandas builds, normalises and clips a
DataFrame every step), the neighbour search of IDM and MOBIL (``Road.neighbour_vehicles`` projects
every vehicle on the lane for each of about 60 queries a step) and, in highway-v0 where every
vehicle checks collisions, the pairwise collision checks of ``Road.step``.

The replacements here keep highway-env's own arithmetic for every figure that decides anything and
use numpy only to skip work that cannot matter:

- :class:`FastKinematicObservation` builds the same rows from the same ``to_dict`` values with
  numpy instead of pandas (the same float64 operations, so the same bits).
- :class:`FastRoad` projects all vehicles on a lane at once (cached until the next ``step``) to
  find the few that can be the nearest ahead or behind, within a margin ``EPS`` far larger than the
  rounding of numpy's vectorised products; only those are measured with highway-env's own
  ``local_coordinates`` and ``on_lane``, in highway-env's order, with its tie rules. Its ``step``
  runs ``handle_collisions`` only for the pairs that can pass highway-env's own distance pre-check.
- :class:`FastRoadNetwork` looks up a vehicle's closest lane (every vehicle, every frame) with a float
  pre-pass over straight lanes and highway-env's ``distance_with_heading`` for the possible closest.
- :class:`FastStraightLane` remembers ``local_coordinates`` of recent positions (a pure function of
  the position's bits), and :func:`fast_class` gives traffic's IDM ``steering_control`` and
  ``acceleration`` without ``np.clip`` on numbers (:class:`FastIDM`).

``config["fast_path"]`` chooses them (:class:`FastPath`); with it off the environment is stock
highway-env's. A test and ``navtactic bench highway`` compare both, step by step, bit for bit.
"""

from __future__ import annotations

import operator
from bisect import bisect_left, bisect_right
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
from highway_env import utils
from highway_env.envs.common.observation import KinematicObservation
from highway_env.road.lane import StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Landmark

if TYPE_CHECKING:  # the mixins below are put on highway-env's classes: checked as those, plain objects at run time
    from highway_env.envs.common.abstract import AbstractEnv as _EnvBase
    from highway_env.vehicle.behavior import IDMVehicle as _IDMBase
else:
    _EnvBase = _IDMBase = object

_LaneKey: TypeAlias = tuple[tuple[int, float], ...]
_LaneHits: TypeAlias = tuple[list[float], list[int], list[int]]

EPS = 1e-6
"""[m] Margin of the numpy pre-selection: a vehicle within it of any threshold is measured exactly
(numpy's vectorised dot products differ from highway-env's scalar ones by about 1e-12 m here)."""


class FastKinematicObservation(KinematicObservation):
    """highway-env's Kinematics observation without pandas: the same values, bit for bit."""

    def observe(self) -> np.ndarray:
        if not self.env.road:
            return np.zeros(self.space().shape)
        rows = [self.observer_vehicle.to_dict()]
        close = self.env.road.close_objects_to(
            self.observer_vehicle,
            self.env.PERCEPTION_DISTANCE,
            count=self.vehicles_count - 1,
            see_behind=self.see_behind,
            sort=self.order == "sorted",
            vehicles_only=not self.include_obstacles,
        )
        if close:
            origin = _Origin(rows[0]) if not self.absolute else None  # the observer's to_dict, once
            rows += [
                v.to_dict(origin, observe_intentions=self.observe_intentions) for v in close[-self.vehicles_count + 1 :]
            ]
        obs = np.array([[row.get(f, np.nan) for f in self.features] for row in rows], dtype=np.float64)
        if self.normalize:
            if not self.features_range:
                self.normalize_obs({})  # sets highway-env's default ranges from the road
            for feature, (low, high) in self.features_range.items():
                if feature in self.features:
                    k = self.features.index(feature)
                    obs[:, k] = -1 + (obs[:, k] - low) * (1 - -1) / (high - low)  # utils.lmap to [-1, 1]
                    if self.clip:
                        obs[:, k] = np.clip(obs[:, k], -1, 1)
        if obs.shape[0] < self.vehicles_count:
            obs = np.concatenate([obs, np.zeros((self.vehicles_count - obs.shape[0], len(self.features)))])
        if self.order == "shuffled":
            self.env.np_random.shuffle(obs[1:])
        return obs.astype(self.space().dtype)


class _Origin:
    """The observer as the origin of the other rows: highway-env's ``to_dict(origin)`` asks the origin
    for its own ``to_dict()`` once per row, the same values each time; this one answers with them."""

    def __init__(self, row: dict) -> None:
        self.row = row

    def to_dict(self) -> dict:
        return self.row


class FastRoad(Road):
    """highway-env's road with a neighbour search and collision checks that skip what cannot matter."""

    _fast_cache: tuple[int, list, np.ndarray, np.ndarray, dict[_LaneKey, _LaneHits]]

    def _objects(self) -> tuple[list, np.ndarray, np.ndarray, dict[_LaneKey, _LaneHits]]:
        """All vehicles and objects in highway-env's order, their positions, which may be neighbours,
        and a per-lane cache of projections; rebuilt after each step or when the lists change."""
        objects = self.vehicles + self.objects
        cache = self.__dict__.get("_fast_cache")
        stamp = self.__dict__.get("_fast_steps", 0)
        if (
            cache is None
            or cache[0] != stamp
            or len(cache[1]) != len(objects)
            or not all(map(operator.is_, cache[1], objects))
        ):
            positions = np.array([o.position for o in objects], dtype=np.float64).reshape(-1, 2)
            landmark = np.array([isinstance(o, Landmark) for o in objects], dtype=bool)
            cache = (stamp, objects, positions, landmark, {})
            self._fast_cache = cache
        return cache[1], cache[2], cache[3], cache[4]

    def _lanes_offsets(self, lane, lane_index) -> list:
        """The lanes to search and their offsets, as highway-env's ``neighbour_vehicles`` builds them."""
        lanes_offsets = [(lane, 0)]
        if self.neighbour_vehicles_connected_lanes:
            _from, _to, _id = lane_index
            for next_lanes in self.network.graph.get(_to, {}).values():
                if _id < len(next_lanes):
                    lanes_offsets.append((next_lanes[_id], lane.length))
                elif next_lanes:
                    lanes_offsets.append((next_lanes[0], lane.length))
            for to_dict in self.network.graph.values():
                if _from in to_dict:
                    prev_lanes = to_dict[_from]
                    if _id < len(prev_lanes):
                        prev_lane = prev_lanes[_id]
                    elif prev_lanes:
                        prev_lane = prev_lanes[0]
                    else:
                        continue
                    lanes_offsets.append((prev_lane, -prev_lane.length))
        return lanes_offsets

    def _on_lanes(self, lanes_offsets: list) -> tuple[list, list[float], list[int], list[int]]:
        """Which objects lie on the search lanes: (all objects, in highway-env's order; the approximate
        positions along the first lane of those on it, sorted; their indices in that order; the indices
        of those too close to a lane's edge to tell), cached until the next step."""
        objects, positions, landmark, cache = self._objects()
        key = tuple((id(search), offset) for search, offset in lanes_offsets)
        if key in cache:
            return objects, *cache[key]
        n = len(objects)
        open_ = ~landmark
        matched = np.zeros(n, dtype=bool)
        unsure = np.zeros(n, dtype=bool)
        along = np.zeros(n)
        for search, offset in lanes_offsets:
            delta = positions - search.start
            long_, lat = delta @ search.direction, np.abs(delta @ search.direction_lateral)
            half = search.width / 2 + 1  # on_lane's margin=1
            low, high = -search.VEHICLE_LENGTH, search.length + search.VEHICLE_LENGTH
            inside = (lat <= half - EPS) & (long_ >= low + EPS) & (long_ < high - EPS)
            near = (lat <= half + EPS) & (long_ >= low - EPS) & (long_ < high + EPS)
            unsure |= open_ & near & ~inside
            hit = open_ & inside
            matched |= hit
            along[hit] = long_[hit] + offset
            open_ &= ~(hit | unsure)
        index = np.flatnonzero(matched)
        order = index[np.argsort(along[index], kind="stable")]
        cache[key] = (along[order].tolist(), order.tolist(), np.flatnonzero(unsure).tolist())
        return objects, *cache[key]

    def neighbour_vehicles(
        self, vehicle: Vehicle, lane_index: tuple[str, str, int] | None = None
    ) -> tuple[Vehicle | None, Vehicle | None]:
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        lane = self.network.get_lane(lane_index)
        lanes_offsets = self._lanes_offsets(lane, lane_index)
        if any(type(search) not in STRAIGHT for search, _ in lanes_offsets):
            return super().neighbour_vehicles(vehicle, lane_index)
        s = lane.local_coordinates(vehicle.position)[0]
        objects, along, order, unsure = self._on_lanes(lanes_offsets)
        # the nearest ahead and behind by the approximate positions, and every tie or near-tie of them
        ahead = bisect_left(along, s + EPS)
        if ahead < len(along) and objects[order[ahead]] is vehicle:
            ahead += 1
        behind = bisect_left(along, s - EPS) - 1
        if behind >= 0 and objects[order[behind]] is vehicle:
            behind -= 1
        upper = bisect_right(along, along[ahead] + 2 * EPS) if ahead < len(along) else len(along)
        lower = bisect_left(along, along[behind] - 2 * EPS) if behind >= 0 else 0
        s_front = s_rear = None
        v_front = v_rear = None
        for i in sorted(order[lower:upper] + unsure):  # highway-env's own loop, on the vehicles that can matter
            v = objects[i]
            if v is vehicle:
                continue
            for search_lane, offset in lanes_offsets:
                s_v, lat_v = search_lane.local_coordinates(v.position)
                if not search_lane.on_lane(v.position, s_v, lat_v, margin=1):
                    continue
                s_v += offset
                if s <= s_v and (s_front is None or s_v <= s_front):
                    s_front = s_v
                    v_front = v
                if s_v < s and (s_rear is None or s_v > s_rear):
                    s_rear = s_v
                    v_rear = v
                break
        return v_front, v_rear

    def step(self, dt: float) -> None:
        for vehicle in self.vehicles:
            vehicle.step(dt)
        self._fast_steps = self.__dict__.get("_fast_steps", 0) + 1
        vehicles, objects = self.vehicles, self.objects
        if not vehicles:
            return
        p = np.array([v.position for v in vehicles], dtype=np.float64).reshape(-1, 2)
        reach = np.array([v.diagonal for v in vehicles]) / 2
        ahead = reach + np.array([v.speed for v in vehicles]) * dt + EPS  # _is_colliding's pre-check, per self
        d = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(-1))
        pairs = np.triu(d <= ahead[:, None] + reach[None, :], k=1)
        if objects:
            q = np.array([o.position for o in objects], dtype=np.float64).reshape(-1, 2)
            reach_o = np.array([o.diagonal for o in objects]) / 2
            near_o = np.sqrt(((p[:, None, :] - q[None, :, :]) ** 2).sum(-1)) <= ahead[:, None] + reach_o[None, :]
        for i in np.flatnonzero(pairs.any(1) | (near_o.any(1) if objects else False)):
            vehicle = vehicles[i]
            for j in np.flatnonzero(pairs[i]):
                vehicle.handle_collisions(vehicles[j], dt)
            if objects:
                for k in np.flatnonzero(near_o[i]):
                    vehicle.handle_collisions(objects[k], dt)


class FastStraightLane(StraightLane):
    """highway-env's straight lane that remembers its ``local_coordinates`` of recent positions: within
    a frame IDM, MOBIL, the steering controller and the neighbour search ask the same lane about the
    same vehicle many times. The answer is a pure function of the position's bits (a lane does not
    move), so the remembered one is the one highway-env would compute."""

    MEMORY = 4096
    _fast_memo: dict[bytes, tuple[float, float]]

    def local_coordinates(self, position: np.ndarray) -> tuple[float, float]:
        if type(position) is not np.ndarray or position.dtype != np.float64 or position.shape != (2,):
            return super().local_coordinates(position)
        key = position.tobytes()
        memo = self.__dict__.get("_fast_memo")
        if memo is None:
            memo = self._fast_memo = {}
        found = memo.get(key)
        if found is None:
            if len(memo) >= self.MEMORY:
                memo.clear()
            found = memo[key] = super().local_coordinates(position)
        return found


STRAIGHT = (StraightLane, FastStraightLane)
"""highway-env's straight lane, as it is or remembering its answers: the geometry the fast path can preselect on."""


class FastRoadNetwork(RoadNetwork):
    """highway-env's road network whose closest-lane lookup (every vehicle, every frame) first measures
    each straight lane with plain float arithmetic, then only the lanes that can be the closest with
    highway-env's own ``distance_with_heading``; the first of the closest in the network's order wins,
    as with ``np.argmin``."""

    def _straight_lanes(self) -> list | None:
        lanes = [lane for to in self.graph.values() for ls in to.values() for lane in ls]
        cache = self.__dict__.get("_fast_lanes")
        if cache is None or len(cache[0]) != len(lanes) or not all(map(operator.is_, cache[0], lanes)):
            rows = None
            if all(type(lane) in STRAIGHT for lane in lanes):
                indices = [(f, t, i) for f, to in self.graph.items() for t, ls in to.items() for i in range(len(ls))]
                rows = [
                    (
                        index,
                        lane,
                        float(lane.start[0]),
                        float(lane.start[1]),
                        float(lane.direction[0]),
                        float(lane.direction[1]),
                        float(lane.direction_lateral[0]),
                        float(lane.direction_lateral[1]),
                        float(lane.length),
                        float(lane.heading),
                    )
                    for index, lane in zip(indices, lanes, strict=True)
                ]
            cache = (lanes, rows)
            self._fast_lanes = cache
        return cache[1]

    def get_closest_lane_index(self, position: np.ndarray, heading: float | None = None) -> tuple[str, str, int]:
        rows = self._straight_lanes()
        if not rows or len(rows) < 3:
            return super().get_closest_lane_index(position, heading)
        px, py = float(position[0]), float(position[1])
        approx = []
        for _, _, sx, sy, dx, dy, lx, ly, length, lane_heading in rows:
            s = (px - sx) * dx + (py - sy) * dy
            d = abs((px - sx) * lx + (py - sy) * ly) + max(s - length, 0.0) + max(-s, 0.0)
            if heading is not None:
                d += abs((heading - lane_heading + np.pi) % (2 * np.pi) - np.pi)
            approx.append(d)
        bound = min(approx) + 2 * EPS
        best, best_index = None, None
        for (index, lane, *_), d in zip(rows, approx, strict=True):
            if d <= bound:
                exact = lane.distance_with_heading(position, heading)
                if best is None or exact < best:
                    best, best_index = exact, index
        if best_index is None:  # NaN in the position or heading: highway-env's own answer
            return super().get_closest_lane_index(position, heading)
        return best_index


def _clip(x, low, high):
    """``np.clip`` of one number: the same value (min and max are exact) without numpy's call overhead."""
    return min(max(x, low), high)


class FastIDM(_IDMBase):
    """The two methods :func:`fast_class` puts on highway-env's ``IDMVehicle`` (or a subclass that keeps
    them): ``steering_control`` and ``acceleration`` line for line, with :func:`_clip` for ``np.clip`` on
    numbers, four to five calls per vehicle and frame that cost more than the arithmetic around them."""

    def steering_control(self, target_lane_index) -> float:
        target_lane = self.road.network.get_lane(target_lane_index)
        lane_coords = target_lane.local_coordinates(self.position)
        lane_next_coords = lane_coords[0] + self.speed * self.TAU_PURSUIT
        lane_future_heading = target_lane.heading_at(lane_next_coords)
        lateral_speed_command = -self.KP_LATERAL * lane_coords[1]
        heading_command = np.arcsin(_clip(lateral_speed_command / utils.not_zero(self.speed), -1, 1))
        heading_ref = lane_future_heading + _clip(heading_command, -np.pi / 4, np.pi / 4)
        heading_rate_command = self.KP_HEADING * utils.wrap_to_pi(heading_ref - self.heading)
        slip_angle = np.arcsin(_clip(self.LENGTH / 2 / utils.not_zero(self.speed) * heading_rate_command, -1, 1))
        steering_angle = np.arctan(2 * np.tan(slip_angle))
        steering_angle = _clip(steering_angle, -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE)
        return float(steering_angle)

    def acceleration(self, ego_vehicle, front_vehicle=None, rear_vehicle=None) -> float:
        if not ego_vehicle or not isinstance(ego_vehicle, Vehicle):
            return 0
        ego_target_speed = getattr(ego_vehicle, "target_speed", 0)
        if ego_vehicle.lane and ego_vehicle.lane.speed_limit is not None:
            ego_target_speed = _clip(ego_target_speed, 0, ego_vehicle.lane.speed_limit)
        acceleration = self.COMFORT_ACC_MAX * (
            1 - np.power(max(ego_vehicle.speed, 0) / abs(utils.not_zero(ego_target_speed)), self.DELTA)
        )
        if front_vehicle:
            d = ego_vehicle.lane_distance_to(front_vehicle)
            acceleration -= self.COMFORT_ACC_MAX * np.power(
                self.desired_gap(ego_vehicle, front_vehicle) / utils.not_zero(d), 2
            )
        return acceleration


_FAST_CLASSES: dict[type, type] = {}


def fast_class(cls: type[Any]) -> type:
    """``cls`` with :class:`FastIDM` on top if it is highway-env's IDM with its own two methods, else ``cls``."""
    if cls not in _FAST_CLASSES:
        plain = (
            issubclass(cls, IDMVehicle)
            and cls.steering_control is ControlledVehicle.steering_control
            and cls.acceleration is IDMVehicle.acceleration
        )
        methods = {
            "steering_control": FastIDM.steering_control,
            "acceleration": FastIDM.acceleration,
            "__module__": cls.__module__,
        }  # one base: a vehicle's class can then be swapped in place
        _FAST_CLASSES[cls] = type(f"Fast{cls.__name__}", (cls,), methods) if plain else cls
    return _FAST_CLASSES[cls]


class FastPath(_EnvBase):
    """Environment mixin: with ``config["fast_path"]`` a Kinematics observation is a
    :class:`FastKinematicObservation`, and after each reset the road, its network, its straight lanes
    and its IDM traffic are the fast versions above; without it, stock highway-env."""

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config["fast_path"] = False
        return config

    def define_spaces(self) -> None:
        super().define_spaces()
        if self.config.get("fast_path") and type(self.observation_type) is KinematicObservation:
            self.observation_type.__class__ = FastKinematicObservation

    def _reset(self) -> None:
        super()._reset()
        self._fast_road()

    def _fast_road(self) -> None:
        """Put the fast versions on the road just built (and its vehicles) if the config asks for them."""
        if self.config.get("fast_path") and type(self.road) is Road:
            self.road.__class__ = FastRoad
            if type(self.road.network) is RoadNetwork:
                self.road.network.__class__ = FastRoadNetwork
            for lanes in (ls for to in self.road.network.graph.values() for ls in to.values()):
                for lane in lanes:
                    if type(lane) is StraightLane:
                        lane.__class__ = FastStraightLane
            for vehicle in self.road.vehicles:
                vehicle.__class__ = fast_class(type(vehicle))


__all__ = [
    "EPS",
    "FastIDM",
    "FastKinematicObservation",
    "FastPath",
    "FastRoad",
    "FastRoadNetwork",
    "FastStraightLane",
    "fast_class",
]
