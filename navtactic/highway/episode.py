"""One evaluation episode's row: how it ended and what it earned (stock and batched evaluation give the same rows)."""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Episode:
    """One evaluation episode: how it ended and what it earned."""

    seed: int
    steps: int
    seconds: float
    """Simulated time [s]."""
    episode_return: float
    progress_m: float
    """Distance driven along the lanes [m] (forward speed times step length, summed)."""
    mean_speed: float
    """Mean forward speed along the lane [m/s]."""
    collision: bool
    offroad: bool
    time_limit: bool
    """The episode ran to its time limit (no crash, not off the road, no goal of its own)."""
    route_completed: bool | None = None
    """The corridor: the ego reached the end of its route (None on scenarios without a route)."""
    lane_changes: int | None = None
    """How the ego drove (navtactic.highway.behaviour): its lane changes, ..."""
    lane_change_share: float | None = None
    """... the share of its decisions spent moving across its lane, ..."""
    overtakes: int | None = None
    """... the vehicles it passed, ..."""
    mean_headway_s: float | None = None
    """... and its mean time headway to the vehicle ahead in its lane [s] (None: never one within range).
    None in rows written before these were measured."""
    missed_lane: bool | None = None
    """The corridor: the ego drove on from a lane that does not go on along its route (None on scenarios without a
    route, and in rows written before it was recorded)."""
    collision_kind: str | None = None
    """Who hit whom, for an episode that ended in a collision (navtactic.highway.behaviour.collision_kind; None
    without a collision, and in rows written before it was recorded)."""

    def to_dict(self) -> dict:
        return asdict(self)
