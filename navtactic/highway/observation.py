"""The tactical observation every highway scenario gives (its config is in :data:`navtactic.highway.scenarios.COMMON`):
highway-env's Kinematics of the ego and its nearest vehicles, with these features and fixed ranges."""

from __future__ import annotations

FEATURES = ["presence", "x", "y", "vx", "vy", "cos_h", "sin_h", "lat_off", "ang_off"]
FEATURES_RANGE = {"x": [-100.0, 100.0], "y": [-16.0, 16.0], "vx": [-40.0, 40.0], "vy": [-40.0, 40.0]}
"""Relative positions [m] and velocities [m/s] mapped to [-1, 1]; lat_off [m] and ang_off [rad] stay raw."""

__all__ = ["FEATURES", "FEATURES_RANGE"]
