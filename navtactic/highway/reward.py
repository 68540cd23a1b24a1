"""The tactical reward: progress along the lane above a floor speed, with collisions and leaving the road costing
more than any drive earns.

highway-env's own reward can be farmed with continuous actions (its issues #268, #312, #364, #536,
#647, #653): normalised to [0, 1], it pays 0.73 a step for standing still in the right lane; its
speed term uses the heading in the world frame, so reversing while facing backwards earns it; a
crash step still pays. :class:`TacticalReward` replaces it with named terms, also in
``info["rewards"]``:

- ``progress``: the ego's velocity projected on the direction of its lane, above the floor ``f`` times the
  lane's speed limit, relative to the rest of the limit, clipped to [-1, 1], times the step's share of the
  time limit: ``clip((v - f limit) / ((1 - f) limit), -1, 1) dt / T``. A whole episode at the speed limit
  earns 1.0; at the floor, 0; slower, or against the lane, loses. The floor is the scenario's config key
  ``progress_floor``: 0.6 on the highways, 0.85 on the corridor, whose traffic flows near the limits
  (a scenario file or ``--env-set progress_floor=...`` sets another). On the corridor the episode ends at the
  route's end, so the route's return is its length less the floor speed times the time taken: a faster
  finish earns more, and a drive that does not finish goes on paying for its slowness until the time limit.
- ``collision``: :data:`COLLISION` (-2) once, and the episode ends: a crash costs more than any
  drive can earn (at most 1.0).
- ``offroad``: :data:`OFFROAD` (-2) once, and the episode ends.

The terms' weights are the scenario's config keys of :data:`WEIGHTS` (a cost is paid as its negative), absent
from a config unless set (so a scenario's resolved config, and the training keys of the batch runner, stay as
they were): ``collision_cost`` and ``offroad_cost`` (2 each) and ``progress_weight`` (1, the progress term's
multiplier). They change what a learner is paid, never what an evaluation counts: a collision, leaving the road
and completing the route are read from the simulator's own state (the ego's ``crashed``, ``on_road``, the
corridor's route), not from these terms.

The floor is what makes the return rank driving well: paid from zero speed up, a drive that keeps its lane at
a constant 18 m/s and never looks at traffic (never hit on highway-fast: the cars behind brake for it) earned
84% of IDM+MOBIL's return there, and on the corridor one at 23 m/s finished the A10 route about 15 s after
IDM+MOBIL and earned 73% of its return. With the floors, every constant speed that ignores traffic earns less
than half of IDM+MOBIL's return on highway-fast and on the corridor (results/tactical.md;
tests/highway/test_reward.py).

Every episode is truncated at the scenario's time limit (merge-v0 has none of its own). ``info``
also carries ``forward_speed`` [m/s] and ``progress_m`` (the forward speed times the step's length).

An action of the wrong shape or type, or not finite, is an :class:`~navtactic.errors.ActionError`
(:func:`check_action`; the batched simulator checks its actions the same way), and a step after the
episode ended, before the next reset, an :class:`~navtactic.errors.EpisodeOverError`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import numpy as np

from navtactic.errors import ActionError, EpisodeOverError, NavtacticError

if TYPE_CHECKING:
    from highway_env.envs.common.abstract import AbstractEnv

COLLISION = -2.0
OFFROAD = -2.0
FLOOR = 0.6
"""The highways' ``progress_floor``: the share of the lane's speed limit below which progress costs instead of
paying."""
TERMS = ("progress", "collision", "offroad")
WEIGHTS = {"progress_weight": 1.0, "collision_cost": -COLLISION, "offroad_cost": -OFFROAD}
"""The reward's weights by config key, with their defaults: the progress term's multiplier and the costs of a
collision and of leaving the road (each paid as its negative)."""
EPISODE_OVER = "the episode has ended (or not begun), so reset the environment before the next step."


def progress(forward: float, limit: float, dt: float, duration: float, floor: float) -> float:
    """The progress term of a step of ``dt`` seconds at forward speed ``forward`` on a lane of speed limit ``limit``
    in an episode of ``duration`` seconds with the scenario's ``floor`` (the batched simulator's kernel computes
    the same, operation for operation)."""
    return float(np.clip((forward - floor * limit) / ((1.0 - floor) * limit), -1.0, 1.0)) * dt / duration


def reward_weights(config: dict) -> tuple[float, float, float]:
    """(progress weight, collision cost, offroad cost) of a scenario's ``config`` (:data:`WEIGHTS`' defaults for
    the keys it does not set); a weight that is not a number of at least 0 is a NavtacticError."""
    out = []
    for key, default in WEIGHTS.items():
        value = config.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0:
            raise NavtacticError(f"the reward weight {key} must be a number of at least 0, not {value!r}.")
        out.append(float(value))
    return out[0], out[1], out[2]


def check_action(space: gym.Space, action) -> None:
    """An :class:`~navtactic.errors.ActionError` unless ``action`` is one action of ``space``: for a
    ``Box`` (controls) an array of its shape of finite numbers, for a ``Discrete`` space one integer of
    its range."""
    _check(space, action, ())


def check_actions(space: gym.Space, actions, count: int) -> None:
    """:func:`check_action` for a batch: ``count`` actions of ``space`` in one array."""
    _check(space, actions, (count,))


def _check(space: gym.Space, action, batch: tuple[int, ...]) -> None:
    value = np.asarray(action) if isinstance(action, np.ndarray | list | tuple | int | float | np.generic) else None
    if isinstance(space, gym.spaces.Discrete):
        low, high = int(space.start), int(space.start + space.n - 1)
        ok = (
            value is not None
            and value.shape == batch
            and value.dtype.kind in "iu"
            and bool(((value >= low) & (value <= high)).all())
        )
        if not ok:
            what = f"an array of {batch[0]} integers" if batch else "one integer"
            raise ActionError(
                f"an action here is {what} from {low} to {high} (shape {batch}), not {_describe(action, value, batch)}."
            )
        return
    shape = batch + tuple(cast(tuple[int, ...], space.shape))  # a Box: its shape is set
    ok = value is not None and value.shape == shape and value.dtype.kind in "iuf" and bool(np.isfinite(value).all())
    if not ok:
        raise ActionError(
            f"an action here is an array of shape {shape} of finite numbers, not {_describe(action, value, shape)}."
        )


def _describe(action, value: np.ndarray | None, shape: tuple[int, ...]) -> str:
    """What was given instead of an action of ``shape``, in a few words."""
    if value is None:
        return "None" if action is None else f"a {type(action).__name__}"
    if value.dtype.kind not in "iufb":
        return "strings" if value.dtype.kind in "US" else f"an array of {value.dtype}"
    if value.shape != shape:
        return f"one of shape {value.shape}"
    if value.dtype.kind == "f" and not np.isfinite(value).all():
        return "one with NaN or infinity"
    if value.size > 8:
        return f"values from {value.min()} to {value.max()} ({value.dtype})"
    return f"{value.tolist()} ({value.dtype})"


class TacticalReward(gym.Wrapper):
    """A highway-env environment with the tactical reward (its progress ``floor`` and its ``weights``, as
    :func:`reward_weights` gives them) and a time limit of ``duration`` seconds."""

    def __init__(
        self,
        env: gym.Env,
        duration: float,
        floor: float = FLOOR,
        weights: tuple[float, float, float] = (1.0, -COLLISION, -OFFROAD),
    ) -> None:
        super().__init__(env)
        self.duration = float(duration)
        self.floor = float(floor)
        self.weights = weights
        highway: AbstractEnv = env.unwrapped
        self.max_steps = int(round(duration * highway.config["policy_frequency"]))
        self.steps = 0
        self.over = True
        """The episode has ended (or not begun): no step until the next reset."""

    def reset(self, **kwargs) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.steps = 0
        self.over = False
        info.update(
            rewards=dict.fromkeys(TERMS, 0.0),
            forward_speed=self.forward_speed(),
            lateral_speed=self.lateral_speed(),
            progress_m=0.0,
            offroad=False,
        )
        return obs, info

    def _velocity_and_lane_heading(self) -> tuple[np.ndarray, float]:
        env: AbstractEnv = self.env.unwrapped
        vehicle = env.vehicle
        lane = vehicle.lane
        longitudinal, _ = lane.local_coordinates(vehicle.position)
        return vehicle.velocity, lane.heading_at(longitudinal)

    def forward_speed(self) -> float:
        """The ego's velocity along the direction of its lane [m/s] (negative: against the lane)."""
        velocity, heading = self._velocity_and_lane_heading()
        return float(velocity @ np.array([np.cos(heading), np.sin(heading)]))

    def lateral_speed(self) -> float:
        """The ego's velocity across the direction of its lane [m/s] (positive: to the right)."""
        velocity, heading = self._velocity_and_lane_heading()
        return float(velocity @ np.array([-np.sin(heading), np.cos(heading)]))

    def step(self, action: np.ndarray | int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.over:
            raise EpisodeOverError(EPISODE_OVER)
        check_action(self.action_space, action)
        obs, _, terminated, truncated, info = self.env.step(action)
        env: AbstractEnv = self.env.unwrapped
        vehicle = env.vehicle
        dt = 1.0 / env.config["policy_frequency"]
        forward = self.forward_speed()
        limit = float(vehicle.lane.speed_limit)
        crashed = bool(vehicle.crashed)
        offroad = not vehicle.on_road and not info.get("route_completed", False)  # the corridor's end is no edge
        weight, collision_cost, offroad_cost = self.weights
        rewards = {
            "progress": progress(forward, limit, dt, self.duration, self.floor) * weight,
            "collision": -collision_cost if crashed else 0.0,
            "offroad": -offroad_cost if offroad and not crashed else 0.0,
        }
        self.steps += 1
        info.update(
            rewards=rewards,
            forward_speed=forward,
            lateral_speed=self.lateral_speed(),
            progress_m=forward * dt,
            offroad=offroad,
        )
        terminated = bool(terminated or crashed or offroad)
        truncated = bool(truncated or self.steps >= self.max_steps)
        self.over = terminated or truncated
        return obs, sum(rewards.values()), terminated, truncated, info
