"""The policy contract of both tactical levels and the one place where policies are saved and loaded.

A policy folder holds the learner's weights (a torch ``state_dict``, a NEAT genome as JSON, ...) and
the sidecar ``policy.json`` with its kind, the task it was trained for (its ``level``: ``grid`` with
the grid spec, or ``highway`` with the scenario and its config), config, seed, versions and metrics.
:func:`load_policy` reads the sidecar and hands the folder to the loader registered for its level
and kind.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Protocol

import numpy as np

from navtactic.artifacts import read_sidecar
from navtactic.errors import NavtacticError


class Policy(Protocol):
    """What every policy offers: deterministic actions for observations of its task, and saving."""

    kind: str

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Actions in the task's action space for a batch of observations (or one)."""

    def save(self, directory: Path) -> None:
        """Write the policy's own files (weights, genome) into ``directory`` atomically."""


# (level, kind) -> "module:function" that loads (directory, sidecar) -> Policy; imported lazily.
LOADERS: dict[tuple[str, str], str] = {
    ("grid", "dqn"): "navtactic.grid.dqn:load",
    ("grid", "dqn-thesis"): "navtactic.grid.dqn:load",
    ("grid", "neat"): "navtactic.grid.neat:load",
    ("grid", "neat-thesis"): "navtactic.grid.neat:load",
    ("grid", "hyperneat"): "navtactic.grid.neat:load",
    **{("highway", kind): "navtactic.highway.train:load" for kind in ("sac", "td3", "ppo", "dqn", "dqn-meta")},
    ("highway", "neat"): "navtactic.highway.neat:load",
}
LEVELS = ("grid", "highway")


def resolve(target: str):
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)


def level_of(sidecar: dict) -> str | None:
    """The level a sidecar's policy was trained for (grid sidecars before levels had only a grid spec)."""
    return sidecar.get("level") or ("grid" if "grid_spec" in sidecar else None)


def load_policy(directory: str | Path, level: str | None = None) -> tuple[Policy, dict]:
    """Load the policy in ``directory`` (refused unless it is of ``level``, when given) with its sidecar."""
    directory = Path(directory)
    sidecar = read_sidecar(directory)
    found, kind = level_of(sidecar), sidecar["kind"]
    if found not in LEVELS:
        what = f"is not a {level} policy" if level else "holds no policy of a known level"
        raise NavtacticError(
            f"{directory} {what}: its sidecar names neither a grid spec nor a level ({', '.join(LEVELS)})."
        )
    if level is not None and found != level:
        raise NavtacticError(f"{directory} holds a {found} policy, not a {level} policy.")
    if (found, kind) not in LOADERS:
        kinds = sorted(k for lv, k in LOADERS if lv == found)
        raise NavtacticError(
            f"{directory} holds a {found} policy of kind {kind!r}, which is not one of {', '.join(kinds)}."
        )
    return resolve(LOADERS[found, kind])(directory, sidecar), sidecar
