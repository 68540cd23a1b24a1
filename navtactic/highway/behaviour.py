"""What a policy does on the road, beside how its episodes end: lane changes, overtakes and time headway.

Measured after every decision from the road's state, one function for both simulators
(:func:`step_measures` on arrays; :func:`road_arrays` reads stock highway-env's road into them, the batched
simulator hands its own):

- **lane changes**: the ego's lane differs from its lane at the previous decision, on the same road (a new
  segment of the corridor is no lane change);
- **lane-change share**: the share of decisions after which the ego moves sideways, across its lane, faster
  than :data:`LATERAL_SPEED` (a lane change at highway-env's controller gains about 1 m/s of it);
- **overtakes**: vehicles that were ahead of the ego before the decision and are level with or behind it
  after it (its x, along the road);
- **time headway**: the gap from the ego's front to the rear of the nearest vehicle ahead in its lane, over
  the ego's forward speed, when one is within :data:`HEADWAY_RANGE` and the ego moves faster than
  :data:`MOVING`; its mean over the decisions that have one (none: NaN).

And, for an episode that ends in a collision, who hit whom (:func:`collision_kind`, from the road's state at the
step of the crash, the same arrays from both simulators): the nearest other slot that crashed with the ego is
a road object (``obstacle``: a lane's end, a red light's stop line), or a vehicle that touched the ego end to end
(their centres further apart along the road, in vehicle lengths, than across it, in vehicle widths: ``rear-end``
where it is ahead, the ego ran into it; ``rear-ended`` where it is behind, it ran into the ego), or side to side
(``side, the ego's move`` where the ego moved towards it across the road faster than it moved towards the ego,
else ``side, the other's move``). The lanes of every scenario run along x, so across the road is y.
"""

from __future__ import annotations

import numpy as np

LATERAL_SPEED = 0.5
"""[m/s] Sideways speed across the lane above which the ego counts as changing lanes."""
HEADWAY_RANGE = 100.0
"""[m] A vehicle ahead further than this (the observation's range) gives no headway."""
MOVING = 1.0
"""[m/s] Below this forward speed the ego has no time headway."""
COLLISION_KINDS = ("rear-end", "rear-ended", "side, the ego's move", "side, the other's move", "obstacle")
"""Who hit whom in a collision (:func:`collision_kind`)."""


def collision_kind(
    x: np.ndarray,
    y: np.ndarray,
    heading: np.ndarray,
    speed: np.ndarray,
    crashed: np.ndarray,
    vehicles: int,
    ego: int,
    length: float = 5.0,
    width: float = 2.0,
) -> str:
    """Who hit whom on one road at the step its ego crashed: one of :data:`COLLISION_KINDS` (``unknown`` where no
    other slot crashed). ``x``, ``y``, ``heading``, ``speed`` and ``crashed`` hold each slot's state (vehicles,
    then road objects, no empty slot), the first ``vehicles`` of them vehicles, ``ego`` the ego's slot; ``length``
    and ``width`` a vehicle's (highway-env's 5 m and 2 m)."""
    others = [i for i in range(len(x)) if i != ego and crashed[i]]
    if not others:
        return "unknown"
    other = min(others, key=lambda i: (x[i] - x[ego]) ** 2 + (y[i] - y[ego]) ** 2)
    if other >= vehicles:
        return "obstacle"
    dx, dy = x[other] - x[ego], y[other] - y[ego]
    if abs(dx) / length >= abs(dy) / width:
        return "rear-end" if dx > 0 else "rear-ended"
    towards = np.sign(dy)
    ego_move = towards * speed[ego] * np.sin(heading[ego])
    other_move = -towards * speed[other] * np.sin(heading[other])
    return "side, the ego's move" if ego_move > other_move else "side, the other's move"


def stock_collision_kind(env) -> str:
    """:func:`collision_kind` of stock highway-env's road as it stands."""
    road = env.unwrapped.road
    slots = [*road.vehicles, *road.objects]

    def column(read) -> np.ndarray:
        return np.array([float(read(o)) for o in slots])

    return collision_kind(
        column(lambda o: o.position[0]),
        column(lambda o: o.position[1]),
        column(lambda o: o.heading),
        column(lambda o: getattr(o, "speed", 0.0)),
        column(lambda o: o.crashed),
        len(road.vehicles),
        road.vehicles.index(env.unwrapped.vehicle),
    )


def step_measures(
    x_before: np.ndarray,
    x: np.ndarray,
    lanes: np.ndarray,
    vehicles: np.ndarray,
    ego: np.ndarray,
    length: float,
    forward_speed: np.ndarray,
    lateral_speed: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(overtakes, changing lanes, time headway [s] or NaN) of one decision on each of B roads: ``x_before`` and
    ``x`` (B, N) are the x of every slot before and after it, ``lanes`` (B, N) each slot's lane after it (any
    integer codes), the first ``vehicles`` (B,) slots of a road vehicles (road objects after them, then empty
    slots), ``ego`` (B,) the ego's slot, ``length`` a vehicle's length, the ego's speeds (B,) along and across
    its lane."""
    rows, slots = np.arange(x.shape[0]), np.arange(x.shape[1])[None, :]
    others = (slots < vehicles[:, None]) & (slots != ego[:, None])
    ego_before, ego_x = x_before[rows, ego][:, None], x[rows, ego][:, None]
    overtakes = np.count_nonzero(others & (x_before > ego_before) & (x <= ego_x), axis=1)
    front = others & (lanes == lanes[rows, ego][:, None]) & (x > ego_x)
    nearest = np.where(front, x, np.inf).min(axis=1)
    gap = (nearest - ego_x[:, 0]) - length
    has = np.isfinite(nearest) & (forward_speed > MOVING) & (gap <= HEADWAY_RANGE)
    headway = np.where(has, np.maximum(gap, 0.0) / np.where(has, forward_speed, 1.0), np.nan)
    return overtakes, np.abs(lateral_speed) > LATERAL_SPEED, headway


class Behaviour:
    """The running measures of ``episodes`` episodes; :meth:`add` after each decision, :meth:`figures` at an
    episode's end."""

    def __init__(self, episodes: int) -> None:
        self.lane_changes = np.zeros(episodes, dtype=np.int64)
        self.changing = np.zeros(episodes, dtype=np.int64)
        self.overtakes = np.zeros(episodes, dtype=np.int64)
        self.decisions = np.zeros(episodes, dtype=np.int64)
        self.headway_sum = np.zeros(episodes)
        self.headway_count = np.zeros(episodes, dtype=np.int64)
        self.last_road = np.full(episodes, -1, dtype=np.int64)
        self.last_lane = np.full(episodes, -1, dtype=np.int64)

    def add(self, which: np.ndarray, measures: tuple, roads: np.ndarray, lanes: np.ndarray) -> None:
        """One decision of episodes ``which``: their :func:`step_measures` and the ego's road and lane after it."""
        overtakes, changing, headway = measures
        changed = (self.last_lane[which] >= 0) & (lanes != self.last_lane[which]) & (roads == self.last_road[which])
        self.lane_changes[which] += changed
        self.last_road[which], self.last_lane[which] = roads, lanes
        self.overtakes[which] += overtakes
        self.changing[which] += changing
        self.decisions[which] += 1
        has = ~np.isnan(headway)
        self.headway_sum[which[has]] += headway[has]
        self.headway_count[which[has]] += 1

    def figures(self, i: int) -> dict:
        """Episode ``i``'s ``lane_changes``, ``lane_change_share``, ``overtakes`` and ``mean_headway_s`` (None:
        never a vehicle ahead)."""
        count = int(self.headway_count[i])
        return {
            "lane_changes": int(self.lane_changes[i]),
            "lane_change_share": float(self.changing[i] / self.decisions[i]) if self.decisions[i] else 0.0,
            "overtakes": int(self.overtakes[i]),
            "mean_headway_s": float(self.headway_sum[i] / count) if count else None,
        }


def road_arrays(env) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Stock highway-env's road as :func:`step_measures` reads it, a batch of one: (x, lane codes, vehicles,
    ego slot)."""
    road = env.unwrapped.road
    slots = [*road.vehicles, *road.objects]
    codes: dict = {}
    lanes = np.array([[codes.setdefault(tuple(o.lane_index), len(codes)) for o in slots]], dtype=np.int64)
    x = np.array([[float(o.position[0]) for o in slots]])
    return x, lanes, np.array([len(road.vehicles)]), np.array([road.vehicles.index(env.unwrapped.vehicle)])


__all__ = [
    "COLLISION_KINDS",
    "HEADWAY_RANGE",
    "LATERAL_SPEED",
    "MOVING",
    "Behaviour",
    "collision_kind",
    "road_arrays",
    "stock_collision_kind",
    "step_measures",
]
