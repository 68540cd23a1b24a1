"""The highway scenarios: highway-env environments as plain config dicts, with continuous actions.

A :class:`Scenario` names a registered highway-env environment and the config that makes it a
continuous-control task for the tactical level (the same for every scenario unless it says
otherwise):

- Actions: ``ContinuousAction`` (acceleration, steering), speeds from 0 to 40 m/s (no reversing:
  highway-env's default allows -40 m/s, and 0 is a floor, :class:`~navtactic.highway.envs.ForwardVehicle`),
  at a policy frequency of 5 Hz. At highway-env's default
  1 Hz one steering command holds for a whole second, long enough to cross a lane; at 5 Hz a
  decision lasts 0.2 s, as rl-agents' continuous configs use.
- Steering: ±0.1 rad (highway-env's default is ±π/4; rl-agents' continuous configs use about ±0.1).
  Of ±0.05, ±0.1 and ±0.2 rad it is the smallest with which IDM+MOBIL, driving the ego through the
  action space, kept to the road in every evaluation episode (``benchmarks/tactical_baselines.py``,
  results/tactical.md); more range only lets a learner's random actions leave the road sooner.
- Observation: Kinematics of the ego and the 6 nearest vehicles, ahead and behind, relative to the
  ego, with heading and the offsets to the lane (what continuous steering needs); the ranges are
  fixed, so a feature means the same on every road (highway-env's default range follows the lane
  count of the first road it sees). ``observation_extras`` appends rows to it (IDM+MOBIL's action in the
  residual mode, the gaps ahead and behind in the ego's and its neighbouring lanes): see
  :mod:`navtactic.highway.extras`.
- Traffic: in the highway scenarios a quarter of the vehicles start behind the ego (highway-env
  spawns all of them ahead, its issue #312, so that braking is always safe); see
  :mod:`navtactic.highway.envs`.
- Simulation: highway-env's, through the drop-in fast path of :mod:`navtactic.highway.fast`, which gives
  bit-identical results (``fast_path = False`` runs highway-env's own code).
- The reward is :class:`~navtactic.highway.reward.TacticalReward` (highway-env's own reward is
  replaced; see there), with the scenario's time limit.
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

import gymnasium as gym

from navtactic.errors import NavtacticError
from navtactic.highway.observation import FEATURES, FEATURES_RANGE
from navtactic.highway.reward import FLOOR, reward_weights

if TYPE_CHECKING:
    from highway_env.envs.common.abstract import AbstractEnv

POLICY_FREQUENCY = 5  # [Hz]
DISCOUNT_PER_SECOND = 0.8
"""highway-env's scripts train at 1 Hz with γ = 0.8; at 5 Hz the same horizon is 0.8 ** (1/5) a step."""

COMMON = {
    "action": {
        "type": "ContinuousAction",
        "acceleration_range": [-5.0, 5.0],  # [m/s²]
        "steering_range": [-0.1, 0.1],  # [rad]
        "speed_range": [0.0, 40.0],  # [m/s]
    },
    "policy_frequency": POLICY_FREQUENCY,
    "fast_path": True,
    "progress_floor": FLOOR,  # the tactical reward's floor on the highways
    "observation": {
        "type": "Kinematics",
        "vehicles_count": 7,
        "features": FEATURES,
        "features_range": FEATURES_RANGE,
        "absolute": False,
        "normalize": True,
        "clip": True,
        "see_behind": True,
        "order": "sorted",
    },
}


@dataclass(frozen=True)
class Scenario:
    """A highway-env environment, its config for continuous control, and its time limit."""

    name: str
    env_id: str
    about: str
    duration: float
    """Time limit of an episode [s] (simulated time)."""
    config: dict = field(default_factory=dict)
    """highway-env config on top of :data:`COMMON`."""
    reference_id: str = ""
    """The stock highway-env environment this one is made from (its id, which also names the scenario)."""

    def env_config(self, overrides: dict | None = None) -> dict:
        """The whole highway-env config: :data:`COMMON`, the scenario's own, then ``overrides``."""
        out = copy.deepcopy(COMMON)
        for part in (self.config, {"duration": self.duration}, overrides or {}):
            _update(out, copy.deepcopy(part))
        return out

    @property
    def discount(self) -> float:
        """γ per policy step that keeps highway-env's horizon of γ = 0.8 per second."""
        return self.discount_at(POLICY_FREQUENCY)

    @staticmethod
    def discount_at(frequency: float) -> float:
        """γ per policy step at ``frequency`` decisions a second, for γ = 0.8 per second."""
        return float(DISCOUNT_PER_SECOND ** (1.0 / frequency))


def _update(base: dict, extra: dict) -> None:
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _update(base[key], value)
        else:
            base[key] = value


EXAMPLE_ROUTES: dict[str, dict] = {
    "A10KW": {"net": "A10KW", "from": "290296351", "to": "264308373"},
    "DRT": {"net": "DRT", "from": "143308562#2", "to": "318210389#0"},
}
"""The corridor's example routes: 2.75 km of the A10 motorway ring (3-4 lanes, 27.8 m/s, the default)
and 1.5 km through Berlin-Adlershof (24 edges, 1-3 lanes, 13.9 m/s, lanes that end at junctions)."""

SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "highway-fast",
            "navtactic/highway-fast-v0",
            "highway-env's highway-fast-v0: 3 lanes, 20 vehicles (5 of them behind the ego), 5 Hz simulation",
            duration=30.0,
            config={"vehicles_behind": 5},
            reference_id="highway-fast-v0",
        ),
        Scenario(
            "highway",
            "navtactic/highway-v0",
            "highway-env's highway-v0: 4 lanes, 50 vehicles (12 of them behind the ego), 15 Hz simulation",
            duration=40.0,
            config={"vehicles_behind": 12},
            reference_id="highway-v0",
        ),
        Scenario(
            "exit",
            "exit-v0",
            "highway-env's exit: leave the highway at the exit on the right",
            duration=18.0,
            reference_id="exit-v0",
        ),
        Scenario(
            "corridor",
            "navtactic/Corridor-v0",
            "lanes built from a navigation route on a SUMO network "
            "(--net, --from, --to; by default 2.75 km of the A10 motorway ring, 3-4 lanes); its time limit "
            "is the route at 60% of its speed limits plus 10 s",
            duration=0.0,
            config={"route": EXAMPLE_ROUTES["A10KW"], "progress_floor": 0.85},
        ),
        Scenario(
            "merge",
            "navtactic/merge-continuous-v0",
            "highway-env's merge-v0 (vehicles join from an access ramp), made to accept continuous actions",
            duration=20.0,
            reference_id="merge-v0",
        ),
    )
}


def scenario(name: str) -> Scenario:
    """A scenario by its name or by its highway-env id (``highway-fast`` or ``highway-fast-v0``)."""
    by_id = {i: s for s in SCENARIOS.values() for i in (s.env_id, s.reference_id) if i}
    found = SCENARIOS.get(name) or by_id.get(name)
    if found is None:
        raise NavtacticError(f"unknown highway scenario {name!r}; choose one of {', '.join(SCENARIOS)}.")
    return found


def make_env(name: str, overrides: dict | None = None, render_mode: str | None = None) -> gym.Env:
    """The scenario's environment with the tactical reward and its time limit (what ``gymnasium.make`` of
    the scenario's id gives, see :func:`register`)."""
    from navtactic.highway.extras import ObservationExtras, observation_extras
    from navtactic.highway.residual import ResidualAction, continuous_config, residual_bound
    from navtactic.highway.reward import TacticalReward

    s = scenario(name)
    config = resolved_config(name, overrides)
    bound = residual_bound(config)
    extras = observation_extras(config)
    built = config if bound is None else continuous_config(config)
    if s.env_id in _ours():
        env = environment_class(s.env_id)(config=built, render_mode=render_mode)
    else:  # one of highway-env's own (exit-v0)
        import highway_env  # noqa: F401  (registers highway-env's environments)

        env = gym.make(s.env_id, config=built, render_mode=render_mode)
    if bound is not None:
        quantized = config["action"]["type"] == "DiscreteAction"
        env = ResidualAction(env, bound, int(config["action"].get("actions_per_axis", 3)) if quantized else None)
    if extras:
        env = ObservationExtras(env, extras, env if bound is not None else None)
    return TacticalReward(
        env, duration=config["duration"], floor=config["progress_floor"], weights=reward_weights(config)
    )


def environment_class(env_id: str) -> type[AbstractEnv]:
    """The highway-env environment class of ``env_id``: navtactic's (:data:`navtactic.highway.envs.ENVS`)
    or one of highway-env's own."""
    import importlib

    entry: object = _ours().get(env_id)
    if entry is None:
        import highway_env  # noqa: F401  (registers highway-env's environments)

        entry = gym.registry[env_id].entry_point
    if isinstance(entry, str):
        module, _, attr = entry.partition(":")
        entry = getattr(importlib.import_module(module), attr)
    return cast("type[AbstractEnv]", entry)  # the entry points of these ids are environment classes


def _ours() -> dict[str, str]:
    from navtactic.highway.envs import ENVS

    return ENVS


def register() -> None:
    """Register navtactic's environment ids with gymnasium (``import navtactic.highway`` does): each makes its
    scenario as :func:`make_env` does, ``gymnasium.make(id, config=...)`` with ``config`` as the overrides."""
    for s in SCENARIOS.values():
        if s.env_id.startswith("navtactic/") and s.env_id not in gym.registry:
            gym.register(id=s.env_id, entry_point="navtactic.highway.scenarios:registered", kwargs={"scenario": s.name})


def registered(scenario: str, config: dict | None = None, render_mode: str | None = None) -> gym.Env:
    """The entry point of navtactic's gymnasium ids: :func:`make_env` of ``scenario``, ``config`` its overrides."""
    return make_env(scenario, config, render_mode)


def resolved_config(name: str, overrides: dict | None = None) -> dict:
    """The scenario's whole highway-env config; for the corridor with its route's segments in place of
    the route, and the time limit that route gives (``config["duration"]``, [s]). The corridor's
    segments may also be given instead of a route (``overrides["corridor"]``, ``Segment.to_dict()``
    rows): the same road without the network."""
    s = scenario(name)
    config = s.env_config(overrides)
    floor = config.get("progress_floor")
    if isinstance(floor, bool) or not isinstance(floor, int | float) or not 0 <= floor < 1:
        raise NavtacticError(
            f"progress_floor is a share of the speed limit from 0 up to (not including) 1, not {floor!r}."
        )
    from navtactic.highway.extras import observation_extras
    from navtactic.highway.residual import residual_bound

    reward_weights(config)
    residual_bound(config)
    observation_extras(config)
    if s.name == "corridor":
        route = config.pop("route", None)
        given = (overrides or {}).get("corridor")
        if given is not None and "route" in (overrides or {}):
            raise NavtacticError("the corridor takes a route or its segments (config corridor), not both.")
        if given is not None and not (isinstance(given, list) and given and all(isinstance(g, dict) for g in given)):
            raise NavtacticError("the corridor's segments (config corridor) must be a list of segment tables.")
        segments = [dict(g) for g in given] if given is not None else corridor_segments(route)
        signals = config.get("signals", False)
        if not isinstance(signals, bool):
            raise NavtacticError(
                f"signals turns the route's traffic lights on or off (true or false), not {signals!r}."
            )
        if signals and given is None:
            for row, plan in zip(
                segments, _signals(str(route["net"]), str(route["from"]), str(route["to"])), strict=True
            ):
                row["signal"] = plan
        config["corridor"] = segments
        duration = sum(g["length"] / (0.6 * g["speed_limit"]) for g in segments) + 10.0
        if signals:  # the longest each light may hold the car, once
            from navtactic.signals import worst_wait

            duration += sum(worst_wait(g["signal"]) for g in segments if g.get("signal"))
        config["duration"] = round(duration, 1)
    return config


def corridor_segments(route: dict | None) -> list[dict]:
    """The segments of a route spec ``{"net": NET, "from": EDGE, "to": EDGE}``: A* on the network, then
    :func:`navtactic.nav.corridor.corridor`."""
    if not isinstance(route, dict) or not {"net", "from", "to"} <= set(route):
        raise NavtacticError(
            "the corridor scenario needs a route: --net NET --from EDGE --to EDGE (env config route = {net, from, to})."
        )
    return [dict(s) for s in _corridor(str(route["net"]), str(route["from"]), str(route["to"]))]


@functools.lru_cache(maxsize=8)
def _corridor(net: str, source: str, target: str) -> tuple:
    from navtactic.nav.corridor import corridor
    from navtactic.nav.graph import load_graph
    from navtactic.nav.networks import resolve_network
    from navtactic.nav.router import Router

    graph = load_graph(resolve_network(net))
    route = Router(graph).route(source, target)
    return tuple(tuple(s.to_dict().items()) for s in corridor(graph, route.edges))


@functools.lru_cache(maxsize=8)
def _signals(net: str, source: str, target: str) -> tuple:
    from navtactic.nav.corridor import usable_lanes
    from navtactic.nav.graph import load_graph
    from navtactic.nav.networks import resolve_network
    from navtactic.signals import signal_plans

    path = resolve_network(net)
    graph = load_graph(path)
    segments = [dict(s) for s in _corridor(net, source, target)]
    order = [usable_lanes(graph, graph.edge(s["edge"], "route edge")) for s in segments]
    return tuple(signal_plans(path, segments, order))
