"""The contract every saved policy of the tactical levels honours.

A policy acts on a batch of observations of its task (or one), saves its own files into a folder, and is
loaded again by its learner's loader in the registry (:func:`navtactic.registry.load_policy`). The folder
holds the learner's weights (a torch ``state_dict``, a NEAT genome as JSON, an SB3 policy's ``state_dict``)
and the sidecar ``policy.json`` (:func:`navtactic.artifacts.write_sidecar`) with its kind, the task it was
trained for (its ``level``: ``grid`` with the grid spec, or ``highway`` with the scenario and its config),
config, seed, versions and metrics; loading checks that the folder fits the sidecar.

Drivers that read the simulator's state instead of an observation (IDM+MOBIL, lane keeping, the reward
audit's scripted policies: :class:`navtactic.highway.drivers.Driver`) are baselines, not saved policies.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Policy(Protocol):
    """Deterministic actions for observations of its task, and saving."""

    kind: str
    """The learner that made it (its name in the registry)."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Actions in the task's action space for a batch of observations (or one)."""
        ...

    def save(self, directory: Path) -> None:
        """Write the policy's own files (weights, genome) into ``directory`` atomically (the sidecar is the
        trainer's, written beside them)."""
        ...
