"""highway-env environments changed for the tactical level: an ego that does not reverse, traffic behind the
ego, continuous merge."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from highway_env import utils
from highway_env.envs.common.action import ContinuousAction, DiscreteAction
from highway_env.envs.highway_env import HighwayEnv, HighwayEnvFast
from highway_env.envs.merge_env import MergeEnv
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Obstacle

from navtactic.highway.fast import FastPath

if TYPE_CHECKING:  # the mixins below are put on highway-env's environments: checked as one, plain objects at run time
    from highway_env.envs.common.abstract import AbstractEnv as _EnvBase
else:
    _EnvBase = object


class LaneObstacle(Obstacle):
    """An obstacle the Kinematics observation can describe in full.

    highway-env's road objects have no lane offsets (``long_off``, ``lat_off``, ``ang_off``) in their
    ``to_dict``, so an observation with those features reads NaN for every obstacle in view (merge-v0's
    end of the ramp, the corridor's lane ends). This one has them, measured as a vehicle's are.
    """

    def to_dict(self, origin_vehicle=None, observe_intentions=True) -> dict:
        d = super().to_dict(origin_vehicle, observe_intentions)
        longitudinal, lateral = self.lane.local_coordinates(self.position)
        d.update(long_off=longitudinal, lat_off=lateral, ang_off=self.lane.local_angle(self.heading, longitudinal))
        return d


class ForwardVehicle(Vehicle):
    """highway-env's ``Vehicle`` whose speed never falls below the low end of its speed range.

    ``ContinuousAction`` gives the ego the action's speed range (0 to 40 m/s in every scenario: no
    reversing), but ``Vehicle.step`` only corrects the acceleration once the speed is already below
    ``MIN_SPEED``: a full brake near a stop ends the step at about -1 m/s, and alternating full brake and
    full throttle then drives the car backwards (12 m in a test) without ending the episode. Here the
    speed after each step is raised back to ``MIN_SPEED``, so a stop is a stop; everything else is
    ``Vehicle.step`` as it is (the batched simulator does the same for its ego).
    """

    speed: float

    def step(self, dt: float) -> None:
        super().step(dt)
        if self.speed < self.MIN_SPEED:
            self.speed = float(self.MIN_SPEED)


class ForwardContinuousAction(ContinuousAction):
    """``ContinuousAction`` driving a :class:`ForwardVehicle` (the dynamical bicycle ego as it is)."""

    @property
    def vehicle_class(self):
        return ForwardVehicle if not self.dynamical else super().vehicle_class


class ForwardDiscreteAction(DiscreteAction):
    """``DiscreteAction`` (quantized controls) driving a :class:`ForwardVehicle`."""

    @property
    def vehicle_class(self):
        return ForwardVehicle if not self.dynamical else super().vehicle_class


FORWARD_ACTIONS = {ContinuousAction: ForwardContinuousAction, DiscreteAction: ForwardDiscreteAction}


class ForwardEgo(_EnvBase):
    """Environment mixin: an ego driven by controls (``ContinuousAction``, ``DiscreteAction``) is a
    :class:`ForwardVehicle`; meta-actions keep highway-env's ``MDPVehicle``."""

    def define_spaces(self) -> None:
        super().define_spaces()
        forward = FORWARD_ACTIONS.get(type(self.action_type))
        if forward is not None:
            self.action_type.__class__ = forward


class _TrafficAround(_EnvBase):
    """Spawns up to ``config["vehicles_behind"]`` of the traffic behind the ego (highway-env issue #312).

    highway-env places the ego first and every other vehicle ahead of the last one, so nothing comes
    from behind and braking, even standing still, is always safe. Here the first ``vehicles_behind``
    vehicles (at most all of them) are placed before the ego, the rest after it, each by highway-env's own
    ``create_random`` (the same lanes, speeds and spacing as stock); with 0 the road is stock
    highway-env's, draw for draw.
    """

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config["vehicles_behind"] = 0
        return config

    def _create_vehicles(self) -> None:
        if self.config["vehicles_behind"] < 0:
            raise ValueError(f"vehicles_behind must be at least 0, not {self.config['vehicles_behind']}.")
        behind = min(int(self.config["vehicles_behind"]), self.config["vehicles_count"])
        if behind == 0:
            return super()._create_vehicles()
        if self.config["controlled_vehicles"] != 1:
            raise ValueError("vehicles_behind needs exactly one controlled vehicle.")
        other_type = utils.class_from_path(self.config["other_vehicles_type"])
        spacing = 1 / self.config["vehicles_density"]

        def spawn_traffic(count: int) -> None:
            for _ in range(count):
                vehicle = other_type.create_random(self.road, spacing=spacing)
                vehicle.randomize_behavior()
                self.road.vehicles.append(vehicle)

        spawn_traffic(behind)
        ego = Vehicle.create_random(
            self.road, speed=25.0, lane_id=self.config["initial_lane_id"], spacing=self.config["ego_spacing"]
        )
        ego = self.action_type.vehicle_class(self.road, ego.position, ego.heading, ego.speed)
        self.controlled_vehicles = [ego]
        self.road.vehicles.append(ego)
        spawn_traffic(self.config["vehicles_count"] - behind)
        self._after_vehicles()

    def _after_vehicles(self) -> None:
        pass


class HighwayAroundEnv(FastPath, ForwardEgo, _TrafficAround, HighwayEnv):
    """highway-v0 with part of the traffic behind the ego."""


class HighwayFastAroundEnv(FastPath, ForwardEgo, _TrafficAround, HighwayEnvFast):
    """highway-fast-v0 with part of the traffic behind the ego (collision checks only for the ego, as stock)."""

    def _after_vehicles(self) -> None:
        for vehicle in self.road.vehicles:
            if vehicle not in self.controlled_vehicles:
                vehicle.check_collisions = False


class ContinuousMergeEnv(FastPath, ForwardEgo, MergeEnv):
    """merge-v0 for continuous actions.

    merge-v0's reward counts a lane change as ``action in [0, 2]`` (a discrete meta-action), which
    raises for an action array already at reset. A continuous action has no lane-change action, so
    that term is 0 here, and the obstacle at the end of the ramp is a :class:`LaneObstacle` (observed
    without NaN); everything else is merge-v0 as it is (the tactical reward replaces its reward).
    """

    def _rewards(self, action) -> dict[str, float]:
        return super()._rewards(None if isinstance(action, np.ndarray) else action)

    def _make_road(self) -> None:
        super()._make_road()
        self.road.objects = [
            LaneObstacle(self.road, o.position, o.heading) if type(o) is Obstacle else o for o in self.road.objects
        ]


ENVS = {
    "navtactic/highway-v0": "navtactic.highway.envs:HighwayAroundEnv",
    "navtactic/highway-fast-v0": "navtactic.highway.envs:HighwayFastAroundEnv",
    "navtactic/merge-continuous-v0": "navtactic.highway.envs:ContinuousMergeEnv",
    "navtactic/Corridor-v0": "navtactic.highway.corridor:CorridorEnv",
}
"""navtactic's environment classes by their gymnasium ids; each id is registered as its scenario
(:func:`navtactic.highway.scenarios.register`), the class with the scenario's config and the tactical reward."""


__all__ = [
    "ENVS",
    "ContinuousMergeEnv",
    "ForwardEgo",
    "ForwardVehicle",
    "HighwayAroundEnv",
    "HighwayFastAroundEnv",
    "LaneObstacle",
]
