"""The residual mode: a learner acts as a bounded correction on top of IDM+MOBIL's action.

A scenario's config key ``residual`` (a number in (0, 2], or absent) turns it on. Each decision, IDM+MOBIL
(:class:`~navtactic.highway.drivers.IDMDriver`, the baseline ``idm``) picks its action ``base`` in the action
space's [-1, 1] from the road, and the action applied is

    clip(base + residual · correction, -1, 1)

where ``correction`` is the learner's action: a point of [-1, 1]² (``ContinuousAction``), or one of the
quantized grid's points (``DiscreteAction``, whose index the learner picks as it would pick a control). A
correction of 0 drives exactly as IDM+MOBIL; ``residual = 2`` lets a correction reach any action from any
base. The observation, the reward and the episode are the scenario's own: only what an action means changes,
so every learner trains and evaluates in residual mode unchanged, and its policy's sidecar records the key. The
observation extra ``idm_action`` (:mod:`navtactic.highway.extras`) shows the learner the base it corrects.

Stock highway-env gets the mode from :class:`ResidualAction` (a wrapper, built by
:func:`~navtactic.highway.scenarios.make_env`); the batched simulator computes IDM+MOBIL's base for every
ego in its kernels (:func:`navtactic.highway.sim.drivers.idm_commands`) and composes it with
:func:`residual_action`, the same arithmetic, so both give the same drives.
"""

from __future__ import annotations

import itertools
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from navtactic.errors import NavtacticError

KEY = "residual"
MAX_BOUND = 2.0


def residual_bound(config: dict) -> float | None:
    """The config's residual bound (None: the mode is off); a bad value or action type is a NavtacticError."""
    bound = config.get(KEY)
    if bound is None:
        return None
    if isinstance(bound, bool) or not isinstance(bound, int | float) or not 0 < bound <= MAX_BOUND:
        raise NavtacticError(
            f"residual is the bound of a correction on IDM+MOBIL's action, a number above 0 up to {MAX_BOUND:g}, "
            f"not {bound!r}."
        )
    action = config.get("action") or {}
    kind = action.get("type")
    if kind not in ("ContinuousAction", "DiscreteAction"):
        raise NavtacticError(
            f"the residual mode corrects controls (ContinuousAction or DiscreteAction), not a {kind} action."
        )
    if not (action.get("longitudinal", True) and action.get("lateral", True)) or action.get("dynamical", False):
        raise NavtacticError(
            "the residual mode corrects both of IDM+MOBIL's controls on the kinematic ego: an action without "
            "longitudinal or lateral control, or a dynamical one, has no such base."
        )
    return float(bound)


def quantized_actions(per_axis: int) -> np.ndarray:
    """highway-env's ``DiscreteAction`` grid: ``per_axis`` values per axis of [-1, 1]², every combination."""
    box = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    axes = np.linspace(box.low, box.high, per_axis).T
    return np.array(list(itertools.product(*axes)))


def residual_action(base: np.ndarray, correction: np.ndarray, bound: float) -> np.ndarray:
    """``clip(base + bound · correction, -1, 1)`` in float32, for one action or a batch (the residual mode's
    action, the same arithmetic on both simulators)."""
    correction = np.asarray(correction, dtype=np.float32)
    return np.clip(np.asarray(base, dtype=np.float32) + np.float32(bound) * correction, -1.0, 1.0).astype(np.float32)


def continuous_config(config: dict) -> dict:
    """The config of the environment under :class:`ResidualAction`: the action's type is ``ContinuousAction``
    (a quantized action is a correction, mapped by the wrapper), its ranges as they are."""
    action = {k: v for k, v in (config.get("action") or {}).items() if k != "actions_per_axis"}
    return {**config, "action": {**action, "type": "ContinuousAction"}}


class ResidualAction(gym.Wrapper):
    """Stock highway-env in residual mode: the action given is a correction on IDM+MOBIL's, ``bound`` its
    scale; ``per_axis`` (a quantized action) makes the action an index into :func:`quantized_actions`."""

    def __init__(self, env: gym.Env, bound: float, per_axis: int | None = None) -> None:
        from navtactic.highway.drivers import IDMDriver

        super().__init__(env)
        self.bound = float(bound)
        self.table = None if per_axis is None else quantized_actions(per_axis)
        if self.table is not None:
            self.action_space = gym.spaces.Discrete(len(self.table))
        self.driver = IDMDriver()
        self._base: np.ndarray | None = None

    def reset(self, **kwargs) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.restart()
        return obs, info

    def restart(self) -> None:
        """IDM+MOBIL starts afresh from the road as it stands (after a reset, or where a drive placed the ego)."""
        self.driver.reset(self.env)
        self._base = None

    def step(self, action) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        return self.env.step(self.compose(action))

    def base(self) -> np.ndarray:
        """IDM+MOBIL's action for the coming decision, on the road as it is: computed once per decision (a
        decision moves its shadow's lane-change timer on), at the first ask, and kept until :meth:`compose`
        uses it; the ``idm_action`` observation extra asks when the observation is made, which changes
        nothing, since nothing moves between an observation and the next decision."""
        if self._base is None:
            self._base = self.driver.act(np.zeros(0))  # IDMDriver reads the road, not the observation
        return self._base

    def compose(self, action) -> np.ndarray:
        """The action applied for the learner's ``action``: IDM+MOBIL's on the road as it is, corrected."""
        correction = np.asarray(self.table[int(action)] if self.table is not None else action, dtype=np.float32)
        base, self._base = self.base(), None
        self.driver.steered = bool(correction[1] != 0)  # for its next decision
        return residual_action(base, correction, self.bound)


__all__ = ["KEY", "ResidualAction", "continuous_config", "quantized_actions", "residual_action", "residual_bound"]
