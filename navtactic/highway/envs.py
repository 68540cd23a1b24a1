"""highway-env environments that need a change to take continuous actions."""

from __future__ import annotations

import numpy as np
from highway_env.envs.merge_env import MergeEnv


class ContinuousMergeEnv(MergeEnv):
    """merge-v0 for continuous actions.

    merge-v0's reward counts a lane change as ``action in [0, 2]`` (a discrete meta-action), which
    raises for an action array already at reset. A continuous action has no lane-change action, so
    that term is 0 here; everything else is merge-v0 as it is (the tactical reward replaces its reward).
    """

    def _rewards(self, action) -> dict[str, float]:
        return super()._rewards(None if isinstance(action, np.ndarray) else action)
