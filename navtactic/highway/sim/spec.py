"""What the batched simulator models: a scenario's resolved config as a :class:`Spec`, or a refusal that
names what it does not model; and the choice of simulator (stock or batched)."""

from __future__ import annotations

from dataclasses import dataclass

from navtactic.errors import NavtacticError
from navtactic.highway.sim.exact import NUMPY_LOOPS
from navtactic.highway.sim.observe import FEATURES


@dataclass(frozen=True)
class Spec:
    """What a batched highway needs of a scenario's resolved config."""

    lanes: int
    vehicles_count: int
    vehicles_behind: int
    density: float
    ego_spacing: float
    initial_lane_id: int | None
    frames: int
    simulation_frequency: float
    policy_frequency: float
    duration: float
    traffic_checks_collisions: bool
    action: dict
    observation: dict
    corridor: bool = False
    """The corridor (``CorridorEnv``): segments of a route, CorridorVehicle traffic, lane ends, the route's end."""
    connected: bool = False
    """The neighbour search adds the connected lanes (``neighbour_vehicles_connected_lanes``)."""

    @property
    def vehicles(self) -> int:
        return self.vehicles_count + 1


MODELLED = {"navtactic/highway-fast-v0": False, "navtactic/highway-v0": True, "navtactic/Corridor-v0": False}
"""The environments the simulator models and whether their traffic checks its own collisions
(highway-fast-v0 and the corridor check only the ego's, highway-v0 every vehicle's)."""
TRAFFIC = {
    "navtactic/highway-fast-v0": "highway_env.vehicle.behavior.IDMVehicle",
    "navtactic/highway-v0": "highway_env.vehicle.behavior.IDMVehicle",
    "navtactic/Corridor-v0": "navtactic.highway.corridor.CorridorVehicle",
}
"""The traffic each environment's simulator models (its default ``other_vehicles_type``)."""


SIMULATORS = ("stock", "batched")
"""Where a learner's episodes run: stock (highway-env, through the fast path) or batched (this simulator)."""


def check_simulator(name: str) -> None:
    """A NavtacticError unless ``name`` is one of :data:`SIMULATORS`."""
    if name not in SIMULATORS:
        raise NavtacticError(f"the simulator is one of {', '.join(SIMULATORS)}, not {name!r}.")


def spec_for(env_id: str, config: dict) -> Spec:
    """The simulator's spec of a scenario's environment and resolved config, or a NavtacticError that
    names what the simulator does not model."""
    if env_id not in MODELLED:
        raise NavtacticError(
            f"the batched simulator models the straight highways and the corridor "
            f"({', '.join(MODELLED)}), not {env_id}."
        )

    def need(ok: bool, what: str) -> None:
        if not ok:
            raise NavtacticError(f"the batched simulator does not model {what}.")

    traffic = TRAFFIC[env_id]
    need(
        config.get("other_vehicles_type", traffic) == traffic,
        f"traffic of type {config.get('other_vehicles_type')} here (only {traffic})",
    )
    need(config.get("controlled_vehicles", 1) == 1, "more than one controlled vehicle")
    need(not config.get("manual_control", False), "manual control")
    action = dict(config["action"])
    need(
        action.get("type") in ("ContinuousAction", "DiscreteAction", "DiscreteMetaAction"),
        f"the action type {action.get('type')} (ContinuousAction, DiscreteAction and DiscreteMetaAction only)",
    )
    if action["type"] == "DiscreteMetaAction":
        speeds = action.get("target_speeds")
        need(speeds is None or len(speeds) >= 2, "meta-actions with fewer than two target speeds")
        if not (action.get("longitudinal", True) or action.get("lateral", True)):
            raise NavtacticError("meta-actions need longitudinal or lateral actions (both are off).")
    else:
        need(not action.get("dynamical", False), "the dynamical (BicycleVehicle) ego")
        need(
            action.get("longitudinal", True) and action.get("lateral", True),
            "actions with only one of acceleration and steering",
        )
    observation = dict(config["observation"])
    need(observation.get("type") == "Kinematics", f"the observation type {observation.get('type')}")
    need(not observation.get("absolute", False), "absolute Kinematics coordinates")
    need(observation.get("order", "sorted") == "sorted", f"the observation order {observation.get('order')}")
    features = observation.get("features", ["presence", "x", "y", "vx", "vy"])
    unknown = [name for name in features if name not in FEATURES]
    need(not unknown, f"the Kinematics features {unknown}")
    if observation.get("normalize", True):
        ranges = observation.get("features_range") or {}
        need(
            set(ranges) >= {"x", "y", "vx", "vy"} & set(features),
            "normalised observations without features_range for x, y, vx and vy",
        )
    simulation, policy = config["simulation_frequency"], config["policy_frequency"]
    frames = int(simulation // policy)
    need(frames >= 1, f"a policy frequency ({policy} Hz) above the simulation frequency ({simulation} Hz)")
    behind = min(int(config.get("vehicles_behind", 0)), int(config["vehicles_count"]))
    if behind < 0:
        raise NavtacticError(f"vehicles_behind must be at least 0, not {config['vehicles_behind']}.")
    corridor = env_id == "navtactic/Corridor-v0"
    if corridor:
        need(not config.get("show_trajectories", False), "recorded trajectories (show_trajectories)")
        need(NUMPY_LOOPS, "the corridor without numpy's own tan, arctan, arcsin and power loops to call")
    return Spec(
        lanes=0 if corridor else int(config["lanes_count"]),
        vehicles_count=int(config["vehicles_count"]),
        vehicles_behind=behind,
        density=float(config["vehicles_density"]),
        ego_spacing=float(config["ego_spacing"]),
        initial_lane_id=config.get("initial_lane_id"),
        frames=frames,
        simulation_frequency=simulation,
        policy_frequency=policy,
        duration=float(config["duration"]),
        traffic_checks_collisions=MODELLED[env_id],
        action=action,
        observation=observation,
        corridor=corridor,
        connected=corridor and bool(config.get("neighbour_vehicles_connected_lanes")),
    )


def stock_config(name: str, overrides: dict | None = None) -> tuple[str, dict]:
    """A scenario's environment id and its whole config: highway-env's defaults under the scenario's."""
    from highway_env import utils

    from navtactic.highway.scenarios import environment_class, resolved_config, scenario

    s = scenario(name)
    config = environment_class(s.env_id).default_config()
    utils.update_config(config, resolved_config(name, overrides))
    return s.env_id, config
