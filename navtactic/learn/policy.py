"""The grid policy contract and the one place where grid policies are saved and loaded.

A policy folder holds the learner's weights (a torch ``state_dict``, a NEAT genome as JSON, ...) and
the sidecar ``policy.json`` with its kind, grid spec, split, config, seed, versions and metrics.
:func:`load_policy` reads the sidecar and hands the folder to the loader registered for its kind.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Protocol

import numpy as np

from navtactic.artifacts import read_sidecar
from navtactic.errors import NavtacticError
from navtactic.grid.world import GridSpec


class GridPolicy(Protocol):
    """What every grid policy offers: greedy actions for a batch of observations, and saving."""

    kind: str
    spec: GridSpec

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Greedy actions ``(n,)`` for observations ``(n, spec.obs_size)``."""

    def save(self, directory: Path) -> None:
        """Write the policy's own files (weights, genome) into ``directory`` atomically."""


# kind -> "module:function" that loads (directory, sidecar) -> GridPolicy; imported lazily.
LOADERS: dict[str, str] = {
    "dqn": "navtactic.learn.dqn:load",
    "dqn-thesis": "navtactic.learn.dqn:load",
    "neat": "navtactic.learn.neat.train:load",
    "neat-thesis": "navtactic.learn.neat.train:load",
}

# algorithm name -> "module:function" that trains: (GridTrainJob) -> (GridPolicy, info dict).
TRAINERS: dict[str, str] = {
    "dqn": "navtactic.learn.dqn:train_dqn",
    "dqn-thesis": "navtactic.learn.dqn:train_thesis",
    "neat": "navtactic.learn.neat.train:train_neat",
    "neat-thesis": "navtactic.learn.neat.train:train_neat",
}


def resolve(target: str):
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)


def load_policy(directory: str | Path) -> tuple[GridPolicy, dict]:
    """Load the policy in ``directory``; return it with its sidecar."""
    directory = Path(directory)
    sidecar = read_sidecar(directory)
    kind = sidecar["kind"]
    if kind not in LOADERS:
        raise NavtacticError(f"{directory} holds a policy of kind {kind!r}, which is not a grid policy "
                             f"({', '.join(sorted(LOADERS))}).")
    if "grid_spec" not in sidecar:
        raise NavtacticError(f"{directory} is not a grid policy: its sidecar has no grid spec.")
    return resolve(LOADERS[kind])(directory, sidecar), sidecar
