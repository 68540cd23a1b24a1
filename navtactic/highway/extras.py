"""Observation extras: rows appended to the Kinematics observation, alike in both simulators.

A scenario's config key ``observation_extras`` (a list of names; absent or empty: none) appends rows of the
observation's width, zero-padded, after the Kinematics rows, in this order whatever the list's:

- ``idm_action`` (one row, residual mode only): IDM+MOBIL's action for the coming decision in [-1, 1]²,
  ``[acceleration, steering, 0, ...]``: the base the residual mode adds the correction to
  (:mod:`navtactic.highway.residual`).
- ``lane_gaps`` (three rows: the ego's left lane, its own lane, its right lane): ``[exists, gap_ahead,
  closing_ahead, gap_behind, closing_behind, 0, ...]`` for the nearest vehicle ahead and behind in that lane
  (highway-env's ``Road.neighbour_vehicles``, the search IDM and MOBIL use; road objects count, as there).
  A gap is bumper to bumper (the distance along the ego's lane, ``Vehicle.lane_distance_to``, less half of
  each one's length) over 100 m, clipped to [-1, 1], and 1 without a vehicle; a closing rate is an inverse
  time to collision, the closing speed (ahead: the ego's speed less the leader's; behind: the follower's less
  the ego's) over the gap (at least 1 m), clipped to [-1, 1], and 0 without a vehicle. A lane the ego's road
  does not have is a row of zeros.

Stock highway-env gets them from :class:`ObservationExtras` (a wrapper, built by
:func:`~navtactic.highway.scenarios.make_env`); the batched simulator computes the same figures with the
same arithmetic in its kernels (:func:`navtactic.highway.sim.observe.lane_gaps`), so both observations agree.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from navtactic.errors import NavtacticError

KEY = "observation_extras"
EXTRAS = {"idm_action": 1, "lane_gaps": 3}
"""Each extra by name, in the order its rows come, and how many rows it appends."""
WIDTH = {"idm_action": 2, "lane_gaps": 5}
"""The columns each extra's rows fill (the observation must be at least as wide)."""
GAP_SCALE = 100.0
"""[m] The gap that reads 1."""
MIN_GAP = 1.0
"""[m] The least gap a closing speed is divided by."""


def observation_extras(config: dict) -> tuple[str, ...]:
    """The config's extras in their row order (empty: none); a bad value is a NavtacticError."""
    given = config.get(KEY)
    if given is None:
        return ()
    names = ", ".join(EXTRAS)
    if not isinstance(given, list | tuple) or not all(isinstance(name, str) for name in given):
        raise NavtacticError(f'{KEY} is a list of names ({names}) such as ["lane_gaps"], not {given!r}.')
    unknown = [name for name in given if name not in EXTRAS]
    if unknown:
        raise NavtacticError(f"unknown observation extra {unknown[0]!r}; choose from {names}.")
    if len(set(given)) != len(given):
        raise NavtacticError(f"{KEY} names an extra more than once: {list(given)!r}.")
    extras = tuple(name for name in EXTRAS if name in given)
    if "idm_action" in extras and config.get("residual") is None:
        raise NavtacticError(
            "the observation extra idm_action is the residual mode's base, so it needs the residual mode "
            "(config residual)."
        )
    observation = config.get("observation") or {}
    if extras and observation.get("type") != "Kinematics":
        raise NavtacticError(
            f"observation extras are rows of the Kinematics observation, not of a {observation.get('type')} one."
        )
    width = len(observation.get("features", ["presence", "x", "y", "vx", "vy"]))
    need = max((WIDTH[name] for name in extras), default=0)
    if width < need:
        raise NavtacticError(
            f"the observation extras {', '.join(extras)} need rows of at least {need} columns, "
            f"and this observation has {width} features."
        )
    return extras


def extra_rows(extras: tuple[str, ...]) -> int:
    """How many rows ``extras`` append."""
    return sum(EXTRAS[name] for name in extras)


def gap_figures(gap: float, closing: float) -> tuple[float, float]:
    """A neighbour's (gap, closing rate) as the observation holds them, from its gap [m] and closing speed [m/s]
    (the batched simulator's kernel computes the same, operation for operation)."""
    return min(max(gap / GAP_SCALE, -1.0), 1.0), min(max(closing / max(gap, MIN_GAP), -1.0), 1.0)


def lane_gap_rows(env: gym.Env, width: int) -> np.ndarray:
    """The ``lane_gaps`` rows (3, ``width``, float64) of a highway-env environment's ego, on its road as it is."""
    core: Any = env.unwrapped
    ego, road = core.vehicle, core.road
    out = np.zeros((3, width))
    _from, _to, index = ego.lane_index
    lanes = len(road.network.graph[_from][_to])
    for r, j in enumerate((index - 1, index, index + 1)):
        if not 0 <= j < lanes:
            continue
        front, rear = road.neighbour_vehicles(ego, (_from, _to, j))
        out[r, 0] = 1.0
        out[r, 1], out[r, 3] = 1.0, 1.0
        if front is not None:
            gap = ego.lane_distance_to(front) - (ego.LENGTH + front.LENGTH) / 2
            out[r, 1], out[r, 2] = gap_figures(gap, ego.speed - front.speed)
        if rear is not None:
            gap = -ego.lane_distance_to(rear) - (ego.LENGTH + rear.LENGTH) / 2
            out[r, 3], out[r, 4] = gap_figures(gap, rear.speed - ego.speed)
    return out


class ObservationExtras(gym.ObservationWrapper):
    """Stock highway-env with ``extras`` (:func:`observation_extras`) appended to its observation; ``residual``
    is the residual mode's wrapper beneath it (:class:`~navtactic.highway.residual.ResidualAction`), whose base
    the ``idm_action`` row shows."""

    def __init__(self, env: gym.Env, extras: tuple[str, ...], residual: Any = None) -> None:
        super().__init__(env)
        if "idm_action" in extras and residual is None:
            raise NavtacticError("the observation extra idm_action needs the residual mode (config residual).")
        self.extras, self.residual = tuple(extras), residual
        space = env.observation_space
        shape = tuple(space.shape or ())
        self.rows, self.width = shape
        self.observation_space = gym.spaces.Box(
            -np.inf, np.inf, shape=(self.rows + extra_rows(self.extras), self.width), dtype=np.float32
        )

    def observation(self, observation: np.ndarray) -> np.ndarray:
        """The Kinematics rows, then the extras' rows (float32, as the observation is)."""
        rows = []
        if "idm_action" in self.extras:
            row = np.zeros((1, self.width))
            row[0, :2] = self.residual.base()
            rows.append(row)
        if "lane_gaps" in self.extras:
            rows.append(lane_gap_rows(self.env, self.width))
        return np.concatenate([np.asarray(observation, dtype=np.float32), *rows], axis=0).astype(np.float32)


def extras_wrapper(env: gym.Env) -> ObservationExtras | None:
    """The :class:`ObservationExtras` of ``env``'s wrappers (None without extras)."""
    node: Any = env
    while node is not None:
        if isinstance(node, ObservationExtras):
            return node
        node = getattr(node, "env", None)
    return None


__all__ = [
    "EXTRAS",
    "KEY",
    "ObservationExtras",
    "extra_rows",
    "extras_wrapper",
    "gap_figures",
    "lane_gap_rows",
    "observation_extras",
]
