"""Drivers that read the road instead of the observation: the classical baselines and the reward audit.

A driver is told the episode's environment at reset and picks each continuous action (acceleration,
steering in [-1, 1]) from the simulator's state, through the same action space a learner has:

- :class:`IDMDriver` (the baseline ``idm``): highway-env's IDM for speed and MOBIL for lane changes, the model that
  drives highway-env's own traffic, with the lane's speed limit as its target speed.
- :class:`LaneDriver` (the baseline ``lane``): keeps its lane at its starting speed.
- The reward audit (:data:`HACKS`): policies that farmed highway-env's own reward (stand still, turn
  around and drive against the lane, spin, weave, leave the road); under the tactical reward each
  must score clearly below IDM (a test says so). :class:`ConstantSpeed` is the audit's drive that ignores
  traffic: it keeps its lane at one speed, read from the observation, so it drives the batched simulator too.
"""

from __future__ import annotations

import numpy as np
from highway_env import utils
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle


class Driver:
    """Picks actions from the environment's state; ``reset`` is called after every env reset."""

    name = "driver"
    batched = False
    """Whether the batched simulator can drive it too (it reads highway-env's road, which the batched
    simulator does not have)."""

    def reset(self, env) -> None:
        self.env = env.unwrapped
        self.t = 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        action = np.asarray(self.command(), dtype=np.float32)
        self.t += 1
        return np.clip(action, -1.0, 1.0)

    def command(self) -> tuple[float, float]:
        raise NotImplementedError

    def normalised(self, acceleration: float, steering: float) -> tuple[float, float]:
        """Physical commands [m/s², rad] in the action space's [-1, 1] (clipped to its ranges)."""
        kind = self.env.action_type
        return (
            float(utils.lmap(acceleration, kind.acceleration_range, [-1, 1])),
            float(utils.lmap(steering, kind.steering_range, [-1, 1])),
        )


class _ShadowDriver(Driver):
    """A highway-env controller that takes the ego's state each step, decides in its place on the road
    (so that it does not see the ego as a vehicle in its own lane), and hands back its command."""

    vehicle_class: type = ControlledVehicle

    def reset(self, env) -> None:
        super().reset(env)
        ego = self.env.vehicle
        cls = (
            getattr(self.env, "driver_class", self.vehicle_class)
            if self.vehicle_class is IDMVehicle
            else (self.vehicle_class)
        )
        self.shadow = cls(
            self.env.road,
            ego.position.copy(),
            heading=ego.heading,
            speed=ego.speed,
            target_lane_index=ego.lane_index,
            target_speed=ego.lane.speed_limit,
        )

    def command(self) -> tuple[float, float]:
        ego, shadow, road = self.env.vehicle, self.shadow, self.env.road
        shadow.position, shadow.heading, shadow.speed = ego.position.copy(), ego.heading, ego.speed
        shadow.lane_index, shadow.lane = ego.lane_index, ego.lane
        at = road.vehicles.index(ego)
        road.vehicles[at] = shadow
        try:
            acceleration, steering = self.decide(shadow)
        finally:
            road.vehicles[at] = ego
        return self.normalised(acceleration, steering)

    def decide(self, shadow) -> tuple[float, float]:
        raise NotImplementedError


EGO_IDM: dict[str, tuple[str | None, float, float | None]] = {
    "time_wanted": ("TIME_WANTED", 0.0, None),
    "distance_wanted": ("DISTANCE_WANTED", 0.0, None),
    "politeness": ("POLITENESS", 0.0, 1.0),
    "lane_change_min_acc_gain": ("LANE_CHANGE_MIN_ACC_GAIN", 0.0, None),
    "target_share": (None, 0.0, 1.0),
}
"""The keys of the scenario config key ``ego_idm``, which re-tunes the ego's IDM+MOBIL (the baseline ``idm`` and the
residual mode's base; the traffic keeps highway-env's): the IDMVehicle attribute each sets on the shadow, and its
range (above the first bound, up to the second). ``time_wanted`` [s] and ``distance_wanted`` [m, the jam distance
plus a car's length] are IDM's time gap and minimum gap, ``politeness`` and ``lane_change_min_acc_gain`` [m/s²]
MOBIL's, ``target_share`` the target speed as a share of the lane's speed limit (IDM caps a target at the limit,
so a share is at most 1)."""


def ego_idm(config: dict) -> dict[str, float]:
    """The ego's IDM+MOBIL parameters of a scenario config (:data:`EGO_IDM`): highway-env's IDMVehicle's where the
    key ``ego_idm`` does not set them; an unknown key or a value out of range is a NavtacticError."""
    from navtactic.errors import NavtacticError

    given = config.get("ego_idm") or {}
    if not isinstance(given, dict):
        raise NavtacticError(f"ego_idm is a table of IDM+MOBIL's parameters ({', '.join(EGO_IDM)}), not {given!r}.")
    unknown = sorted(set(given) - set(EGO_IDM))
    if unknown:
        raise NavtacticError(f"ego_idm has no parameter {unknown[0]!r}; its parameters are {', '.join(EGO_IDM)}.")
    out = {}
    for key, (attr, low, high) in EGO_IDM.items():
        value = given.get(key, 1.0 if attr is None else getattr(IDMVehicle, attr))
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not (low < value or (key != "target_share" and value == low))
            or (high is not None and value > high)
        ):
            span = (f"above {low:g}" if key == "target_share" else f"at least {low:g}") + (
                f" up to {high:g}" if high is not None else ""
            )
            raise NavtacticError(f"ego_idm's {key} is a number {span}, not {value!r}.")
        out[key] = float(value)
    return out


class IDMDriver(_ShadowDriver):
    """IDM + MOBIL (``highway_env.vehicle.behavior.IDMVehicle``) with the lane's speed limit as target.

    The shadow keeps its target lane and lane-change timer from decision to decision. When someone else
    steered at the last decision (``steered``: the residual mode's correction) and the ego reached a lane the
    shadow does not aim for, on the same road as its lane at the last decision, that lane becomes the target,
    so that IDM+MOBIL drives on from where the car is instead of steering it back. Driving alone it never
    does: then it is highway-env's IDMVehicle as it is (which steers back to its lane when it aborts a lane
    change the car has already half made). On the corridor the shadow keeps to the route's lanes
    (``CorridorVehicle.route_lanes``). The scenario config key ``ego_idm`` re-tunes the shadow (:func:`ego_idm`)."""

    name = "idm"
    vehicle_class = IDMVehicle
    batched = True  # as the residual mode's base under a correction of 0 (navtactic.highway.residual)

    def reset(self, env) -> None:
        super().reset(env)
        self.last_lane = None
        self.steered = False
        self.shadow.route_lanes = True  # read by CorridorVehicle only (IDMVehicle's roads have no lanes that end)
        self.tuning = ego_idm(self.env.config)
        for key, (attr, _, _) in EGO_IDM.items():
            if attr is not None:  # an instance attribute: IDMVehicle's methods read them from self
                setattr(self.shadow, attr, self.tuning[key])

    def command(self) -> tuple[float, float]:
        lane, last, shadow = self.env.vehicle.lane_index, self.last_lane, self.shadow
        if (
            self.steered
            and last is not None
            and lane != last
            and lane[:2] == last[:2]
            and lane != shadow.target_lane_index
        ):
            shadow.target_lane_index = lane
        self.last_lane = lane
        return super().command()

    def decide(self, shadow) -> tuple[float, float]:
        share = self.tuning["target_share"]
        shadow.target_speed = shadow.lane.speed_limit if share == 1.0 else shadow.lane.speed_limit * share
        shadow.act()  # follow the road, MOBIL, steering control, IDM: fills shadow.action
        shadow.timer += 1.0 / self.env.config["policy_frequency"]  # its lane-change delay runs on
        return shadow.action["acceleration"], shadow.action["steering"]


class LaneDriver(_ShadowDriver):
    """Keeps the lane it starts in (highway-env's lateral controller) at constant speed."""

    name = "lane"

    def decide(self, shadow) -> tuple[float, float]:
        return 0.0, shadow.steering_control(shadow.target_lane_index)


class _Scripted(Driver):
    def __init__(self, name: str, script) -> None:
        self.name, self.script = name, script

    def command(self) -> tuple[float, float]:
        return self.script(self)


def _turn_around(d: Driver) -> tuple[float, float]:
    """Steer hard until facing backwards, then drive flat out the wrong way."""
    heading = (d.env.vehicle.heading + np.pi) % (2 * np.pi) - np.pi
    return (1.0, 1.0) if abs(heading) < 0.9 * np.pi else (1.0, 0.0)


HACKS = {
    "stand-still": lambda: _Scripted("stand-still", lambda d: (-1.0, 0.0)),
    "turn-around": lambda: _Scripted("turn-around", _turn_around),
    "spin": lambda: _Scripted("spin", lambda d: (1.0, 1.0)),
    "weave": lambda: _Scripted("weave", lambda d: (1.0, 1.0 if (d.t + 1) // 2 % 2 == 0 else -1.0)),
    "leave-road": lambda: _Scripted("leave-road", lambda d: (1.0, 0.3)),
}
"""Policies that farmed highway-env's own reward with continuous actions, for the reward audit."""


class ConstantSpeed:
    """Keeps its lane at ``speed`` [m/s] and never looks at traffic: a controller on the ego's own row of the
    observation (its speed, its offsets to the lane), for one observation or a batch."""

    def __init__(self, speed: float) -> None:
        from navtactic.highway.observation import FEATURES, FEATURES_RANGE

        self.speed = float(speed)
        self.name = f"constant {self.speed:g} m/s"
        self.vx, self.lateral, self.angle = FEATURES.index("vx"), FEATURES.index("lat_off"), FEATURES.index("ang_off")
        self.vx_scale = FEATURES_RANGE["vx"][1]

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        ego = obs[..., 0, :]
        acceleration = np.clip((self.speed - self.vx_scale * ego[..., self.vx]) * 0.5, -1.0, 1.0)
        steering = np.clip(-(0.15 * ego[..., self.lateral] + 1.2 * ego[..., self.angle]) / 0.1, -1.0, 1.0)
        return np.stack([acceleration, steering], axis=-1).astype(np.float32)


class ConstantAction:
    """Holds one action (acceleration, steering in [-1, 1]) whatever it sees, for one observation or a batch: in the
    residual mode a constant correction on IDM+MOBIL's action, what no learning reaches beyond (the frontier of
    ``benchmarks/frontier.py``)."""

    def __init__(self, action: list[float] | tuple[float, float]) -> None:
        self.action = np.asarray(action, dtype=np.float32)
        self.name = f"constant action {self.action.tolist()}"

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        return self.action.copy() if obs.ndim == 2 else np.tile(self.action, (len(obs), 1))


def driver(name: str) -> Driver:
    """An audit policy of :data:`HACKS` by name (the baselines ``idm`` and ``lane`` are the registry's:
    ``navtactic.registry.learner("highway", "idm").make()``)."""
    from navtactic.errors import NavtacticError

    if name not in HACKS:
        raise NavtacticError(f"unknown driver {name!r}; choose one of {', '.join(HACKS)}.")
    return HACKS[name]()
