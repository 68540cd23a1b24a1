"""A tactical policy driving the SUMO ego: SUMO's state seen as the corridor a policy was trained on, the policy's
action driven as in training, the ego placed back in SUMO.

Each decision (SUMO's step is the policy's decision period):

1. The corridor environment the policy drives (:func:`navtactic.highway.scenarios.make_env` of ``corridor``,
   with the policy's own action, observation, decision rate and residual mode, on the route's segments as
   :class:`~navtactic.sumo.frame.RouteFrame` lays them, without traffic of its own) gets SUMO's vehicles near
   the ego (libsumo's context subscription) as highway-env vehicles where the frame puts them.
2. highway-env's own observation of that road is the policy's observation, exactly the features it was trained
   on, with its observation extras (:mod:`navtactic.highway.extras`); IDM+MOBIL's action (the residual mode's
   base, or the ``idm`` baseline) is computed on the same road.
3. The action drives the corridor's ego by highway-env's kinematics (the bicycle model it was trained with) for
   one decision period, and ``moveToXY`` puts SUMO's ego where the frame maps it, with SUMO's angle; SUMO
   reads its speed from the distance moved. SUMO's own driver model never drives the ego (speed mode 0, lane
   change mode 0): the policy alone keeps or loses its lane, and SUMO checks collisions as for any vehicle.

``moveToXY`` rather than SUMO's own controls (``setSpeed`` with ``changeSublane``): SUMO moves a vehicle
sideways at a lateral speed of its own model, not by the heading the policy steered, so the same steering would
drive a different path; placing the pose keeps the policy's meaning exactly, and SUMO's traffic still reacts to
the ego (it follows it, yields to it, collides with it).

The drive ends as a corridor episode does: the route completed, the ego off the road, the ego past the end of
an edge in a lane that does not go on (it missed its route), or a collision (SUMO's check, which counts contact
only, as highway-env does: ``--collision.mingap-factor 0``; or highway-env's box overlap with a SUMO vehicle where
the frame places them). The corridor's own lights are off in a SUMO drive: SUMO's light that tells the ego's lane
to stop stands in the corridor as a standing vehicle at the stop line (:meth:`TacticalEgo._stop_line`; the time
it holds the ego does not count against the time limit), and a policy that does not stop there runs the light
(an event). Vehicles off the route
(crossing a junction on another road) the policy does not see.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navtactic.errors import NavtacticError
from navtactic.signals import STOP, YELLOW, YELLOW_BRAKE

RANGE = 200.0
"""[m] The context subscription's radius: highway-env's perception distance (5 x its 40 m/s maximum speed)."""
HARD_BRAKE = -4.5
"""[m/s²] A deceleration at least this hard is emergency braking (SUMO's default decel of a passenger car)."""
NEAR_MISS_TTC = 1.5
"""[s] Time to collision with the car ahead in the ego's lane below which a close approach is a near miss."""
STOP_LENGTH = 1.0
"""[m] The standing vehicle that stands for a red light's stop line in the corridor."""


@dataclass
class Tally:
    """What one policy drive did, decision by decision."""

    period: float = 0.2
    """[s] One decision."""
    decisions: int = 0
    speed_sum: float = 0.0
    hard_brakes: int = 0
    imposed_brakes: int = 0
    held: float = 0.0
    """[s] Standing (under 1 m/s) while a red light ahead held the ego's lane: not counted against the time limit."""
    end: str = ""
    progress: float = 0.0
    distance: float = 0.0
    """[m] Along the routes driven, in the corridor (junctions included)."""
    behaviour: Any = None
    """Lane changes, their share of the time, overtakes and time headway, as the tactical evaluation measures
    them (:class:`navtactic.highway.behaviour.Behaviour` of one episode)."""
    events: list[dict] = field(default_factory=list)
    """What happened when: lane changes, near misses, red lights run, re-plans and the end, with the time [s], the
    corridor position [m] and SUMO's point."""
    trace: list[tuple] = field(default_factory=list)
    """Per decision: the ego's corridor (x, y, heading) and where SUMO stands it (X, Y)."""
    snapshots: list[dict] = field(default_factory=list)
    """Per decision, for pictures: the ego's SUMO pose and speed, and each vehicle in range (X, Y, angle,
    length, whether the corridor sees it)."""
    lanes: list = field(default_factory=list)
    """The route's lane and junction polylines in SUMO's coordinates (every route driven)."""

    def __post_init__(self) -> None:
        from navtactic.highway.behaviour import Behaviour

        self.behaviour = Behaviour(1)

    def figures(self) -> dict:
        n = max(self.decisions, 1)
        return {
            "end": self.end or "time limit",
            "route_completed": self.end == "route completed",
            "collision": self.end == "collision",
            "offroad": self.end == "off road",
            "missed_lane": self.end == "missed lane",
            "route_progress": round(self.progress, 6),
            "distance": round(self.distance, 3),
            "mean_speed": round(self.speed_sum / n, 4),
            **self.behaviour.figures(0),
            "hard_brakes": self.hard_brakes,
            "imposed_hard_brakes": self.imposed_brakes,
            "near_misses": sum(e["event"] == "near miss" for e in self.events),
            "red_lights": sum(e["event"] == "red light" for e in self.events),
            "light_wait_s": round(self.held, 3),
            "events": self.events,
        }


class TacticalEgo:
    """Drives the SUMO vehicle ``ego`` with ``policy`` (a saved policy's ``act``, or a highway
    :class:`~navtactic.highway.drivers.Driver`), whose task's config keys of
    :data:`~navtactic.highway.evaluation.INTERFACE` are ``interface``: the drive's
    :class:`~navtactic.sumo.drive.Controller` (:func:`navtactic.sumo.drive.drive` calls it)."""

    env: Any
    """The corridor environment the policy drives (its wrappers: the tactical reward, the residual mode)."""
    core: Any
    """The corridor environment under its wrappers (highway-env's attributes, untyped)."""

    def __init__(
        self, policy, interface: dict, seed: int, name: str, ego: str = "ego", start_lane: int | None = None
    ) -> None:
        from navtactic.highway.scenarios import environment_class, scenario

        self.policy, self.interface, self.seed, self.name, self.ego = policy, dict(interface), int(seed), name, ego
        self.start_lane = start_lane
        """The corridor lane the ego starts in (counted from the left; None: the corridor's random lane)."""
        self.tally = Tally()
        corridor = scenario("corridor")
        config = {**environment_class(corridor.env_id).default_config(), **corridor.env_config(self.interface)}
        simulation, decisions = config["simulation_frequency"], config["policy_frequency"]
        if not (isinstance(decisions, int | float) and decisions > 0 and simulation % decisions == 0):
            raise NavtacticError(
                f"the policy decides {decisions} times a second, which does not divide its simulation's "
                f"{simulation} steps a second: SUMO's step cannot be one decision."
            )
        self.period = 1.0 / float(decisions)
        """[s] SUMO's step length: one decision."""
        self.tally.period = self.period

    # -- start ------------------------------------------------------------------------------------
    def start(self, ls, graph, edges: list[str]) -> tuple[int, float, float]:
        """Build the frame on the running SUMO and the corridor environment on it; the ego's SUMO lane index,
        front position on the first edge [m] and speed [m/s] to depart with."""
        self.driven = 0.0
        """[m] Corridor distance driven on the routes before the current one (re-plans)."""
        self.close = False
        self.light, self.last_lane_id = "", ""
        self.waiting = False
        """Whether the ego stood at the last decision while a red light ahead held its lane."""
        self.before: dict | None = None
        self.speeds = (0.0, 0.0)
        self.roads: dict = {}
        order = self._build(ls, graph, edges)
        car = self.core.vehicle
        self.lane = int(car.lane_index[2])
        pose = self._pose()
        if pose is None:
            raise NavtacticError("the corridor's ego starts where the route has no lane in SUMO.")
        self.vars = [ls.VAR_LANE_ID, ls.VAR_LANEPOSITION, ls.VAR_LANEPOSITION_LAT, ls.VAR_ANGLE, ls.VAR_SPEED]
        self.vars += [ls.VAR_LENGTH, ls.VAR_ACCELERATION, ls.VAR_POSITION]
        return order[0][self.lane], pose.pos, float(car.speed)

    def _build(self, ls, graph, edges: list[str]) -> list[list[int]]:
        """The frame and the corridor environment of route ``edges``, the environment reset; each edge's SUMO
        lanes in the corridor's order."""
        from navtactic.highway.evaluation import check_fits
        from navtactic.highway.extras import extras_wrapper
        from navtactic.highway.scenarios import make_env
        from navtactic.nav.corridor import corridor, usable_lanes
        from navtactic.sumo.frame import RouteFrame

        segments = corridor(graph, edges)
        order = [usable_lanes(graph, graph.edge(s.edge, "route edge")) for s in segments]
        self.frame = RouteFrame(ls, segments, order)
        overrides = {
            **self.interface,
            "corridor": self.frame.segments(),
            "vehicles_count": 0,
            "vehicles_behind": 0,
            "signals": False,  # SUMO's own lights stand in the corridor (_stop_line), not the corridor's
            "fast_path": False,  # its caches expect highway-env's own steps; a few vehicles need no speed-up
            "initial_lane_id": self.start_lane,
        }
        self.env = make_env("corridor", overrides)
        check_fits(self.env, self.policy)
        self.env.reset(seed=self.seed)
        self.residual = _residual(self.env)
        self.extras = extras_wrapper(self.env)
        self._drivers()
        self.core = self.env.unwrapped
        self.frame.place(self.core.offsets, float(self.core.config["lane_width"]))
        self.tally.lanes += [p.points.round(2).tolist() for p in self.frame.paths()]
        self.frames = int(self.core.config["simulation_frequency"] // self.core.config["policy_frequency"])
        self.dt = 1.0 / float(self.core.config["simulation_frequency"])
        self.duration = float(self.core.config["duration"])
        """[s] The corridor episode's time limit on this route."""
        return order

    def _drivers(self) -> None:
        """(Re)start the drivers that read the road (the baseline driving, the residual mode's base) from the
        ego as it stands."""
        from navtactic.highway.drivers import Driver

        if isinstance(self.policy, Driver):
            self.policy.reset(self.env)
        if self.residual is not None:
            self.residual.restart()

    def replan(self, ls, graph, edges: list[str]) -> None:
        """Drive on along the new route ``edges``, whose first edge is the one the ego is on (or the one it just
        left, on the junction after it): a new corridor, the ego carried over where it stands, at its speed."""
        old, car = self.frame, self.core.vehicle
        k = self.core.segment_index
        if edges[0] != old.segments_in[k].edge:
            raise NavtacticError(f"a new route must start on the ego's edge {old.segments_in[k].edge}, not {edges[0]}.")
        x = float(car.position[0]) - float(old.starts[k])
        y = float(car.position[1]) - old.offsets[k]
        heading, speed = float(car.heading), float(car.speed)
        self.driven += float(old.starts[k])
        self._build(ls, graph, edges)
        ego = self.core.vehicle
        ego.position = np.array([x, y + self.frame.offsets[0]])
        ego.heading, ego.speed = heading, speed
        ego.on_state_update()
        self.core.segment_index = 0
        self.core._last_lane = self.lane = int(ego.lane_index[2])
        self._drivers()
        self.before = None  # the measures start afresh on the new corridor
        self.note("re-plan", edges=len(edges))

    def attach(self, ls) -> None:
        """Once SUMO has inserted the ego: take it away from SUMO's driver model and subscribe to its
        surroundings."""
        ls.vehicle.setSpeedMode(self.ego, 0)
        ls.vehicle.setLaneChangeMode(self.ego, 0)
        ls.vehicle.subscribeContext(self.ego, ls.CMD_GET_VEHICLE_VARIABLE, RANGE, self.vars)
        ls.vehicle.subscribe(self.ego, [ls.VAR_LANE_ID])

    def _pose(self):
        car = self.core.vehicle
        front = car.position + 0.5 * car.LENGTH * np.array([math.cos(car.heading), math.sin(car.heading)])
        return self.frame.to_sumo(float(front[0]), float(front[1]), float(car.heading), self.lane)

    # -- one decision -------------------------------------------------------------------------------
    def decide(self, ls) -> str:
        """Observe, act, move the ego; the reason the drive ends ('' while it goes on). Call before SUMO's step."""
        from highway_env.vehicle.kinematics import Vehicle

        core, car, t = self.core, self.core.vehicle, self.tally
        road = core.road
        others, keys, seen = [], [self.ego], []
        behind_brakes = 0
        for vid, v in (ls.vehicle.getContextSubscriptionResults(self.ego) or {}).items():
            if vid == self.ego:
                continue
            placed = self.frame.to_corridor(
                v[ls.VAR_LANE_ID], v[ls.VAR_LANEPOSITION], v[ls.VAR_LANEPOSITION_LAT], v[ls.VAR_ANGLE]
            )
            px, py = v[ls.VAR_POSITION]
            seen.append((round(px, 2), round(py, 2), round(v[ls.VAR_ANGLE], 1), v[ls.VAR_LENGTH], placed is not None))
            if placed is None:
                continue
            x, y, heading = placed
            length = float(v[ls.VAR_LENGTH])
            x -= 0.5 * length  # SUMO places a vehicle by its front, highway-env by its centre
            other = Vehicle(road, np.array([x, y]), heading, float(v[ls.VAR_SPEED]))
            other.LENGTH = length
            others.append(other)
            keys.append(vid)
            if x < car.position[0] and abs(y - car.position[1]) < 2.0 and v[ls.VAR_ACCELERATION] <= HARD_BRAKE:
                behind_brakes += 1
        road.vehicles = [car, *others]
        self._measure(keys)
        for other in others:
            car.handle_collisions(other, 0.0)
        if car.crashed:
            return self.end("collision")
        for obstacle in road.objects:  # the end of a lane that does not go on: the car cannot follow its route
            car.handle_collisions(obstacle, 0.0)
        if car.crashed:
            return self.end("missed lane")
        light = ls.vehicle.getNextTLS(self.ego)  # the next light on the route, as it stands before this decision
        stops = self._stop_line(light)
        road.vehicles += stops  # seen by the policy and by IDM+MOBIL, not by the measures and checks
        obs = core.observation_type.observe()
        if self.extras is not None:  # the policy's observation extras, on the same road
            obs = self.extras.observation(obs)
        action = self.policy.act(obs)
        if self.residual is not None:
            action = self.residual.compose(action)
        road.vehicles = road.vehicles[: len(road.vehicles) - len(stops)]
        before = car.speed
        core.action_type.act(action)
        for _ in range(self.frames):  # as highway-env's _simulate moves its ego (road.act, then road.step)
            car.act()  # a controls ego keeps its action; a meta-action ego's controller steers to its target
            car.step(self.dt)
        t.decisions += 1
        self.speeds = (self.env.forward_speed(), self.env.lateral_speed())
        t.speed_sum += self.speeds[0]
        t.imposed_brakes += behind_brakes
        if (car.speed - before) / self.period <= HARD_BRAKE:
            t.hard_brakes += 1
        self._near_miss()
        t.progress = float((self.driven + min(car.position[0], core.length)) / (self.driven + core.length))
        t.distance = self.driven + float(min(car.position[0], core.length))
        if not car.on_road:
            return self.end("off road")
        segment = core.segment_index
        core.track_route()
        lane = int(car.lane_index[2])
        if core.missed_lane:
            return self.end("missed lane")
        if core.segment_index == segment and lane != self.lane:
            self.note("lane change", to=lane)
        self.lane = lane
        if core.route_completed:
            return self.end("route completed")
        pose = self._pose()
        if pose is None:
            return self.end("missed lane")
        self._signals(light, pose)
        ls.vehicle.moveToXY(self.ego, pose.edge, pose.index, pose.x, pose.y, pose.angle, 2)
        t.trace.append((float(car.position[0]), float(car.position[1]), float(car.heading), pose.x, pose.y))
        ego = (round(pose.x, 2), round(pose.y, 2), round(pose.angle, 1), round(car.speed, 2))
        t.snapshots.append({"ego": ego, "others": seen})
        return ""

    def _measure(self, keys: list[str]) -> None:
        """The behaviour measures of the decision that led here (navtactic.highway.behaviour, as the tactical
        evaluation takes them): every vehicle's x before it (SUMO's vehicles by id) and now."""
        from highway_env.vehicle.kinematics import Vehicle

        from navtactic.highway.behaviour import road_arrays, step_measures

        x, lanes, vehicles, ego = road_arrays(self.env)
        keys = keys + [f"object {k}" for k in range(x.shape[1] - len(keys))]
        if self.before is not None:
            x_before = np.array([[self.before.get(key, x[0, j]) for j, key in enumerate(keys)]])
            speeds = np.array([self.speeds[0]]), np.array([self.speeds[1]])
            measures = step_measures(x_before, x, lanes, vehicles, ego, Vehicle.LENGTH, *speeds)
            lane = self.core.vehicle.lane_index
            road = self.roads.setdefault((len(self.tally.lanes), lane[:2]), len(self.roads))
            self.tally.behaviour.add(np.zeros(1, dtype=np.int64), measures, np.array([road]), np.array([lane[2]]))
        self.before = dict(zip(keys, x[0].tolist(), strict=True))

    def _stop_line(self, ahead) -> list:
        """Where the next traffic light on the ego's route tells its lane to stop (navtactic.signals: a stop
        state, or yellow where the ego can stop braking at most ``YELLOW_BRAKE``), within the context
        subscription's range: a standing vehicle on each corridor lane at the light's stop line, so that a red
        light stops the policy and IDM+MOBIL as a standing queue does (a policy that ignores the line runs the
        light, an event). Standing there, the ego waits for the light (``Tally.held``): the corridor's time limit
        does not count it. ``ahead``: libsumo's ``getNextTLS`` of the ego."""
        from highway_env.vehicle.kinematics import Vehicle

        car, core = self.core.vehicle, self.core
        self.waiting = False
        if not ahead or ahead[0][2] > RANGE:
            return []
        state, distance = ahead[0][3], float(ahead[0][2])
        if state not in STOP and not (state in YELLOW and distance >= car.speed**2 / (2 * YELLOW_BRAKE)):
            return []
        x = float(car.position[0]) + 0.5 * car.LENGTH + distance + 0.5 * STOP_LENGTH
        if x >= core.length:
            return []
        stops = []
        (_from, _to, _), along = core._lane_at(x, 0)
        for lane in core.road.network.graph[_from][_to]:
            stop = Vehicle(core.road, lane.position(along, 0), lane.heading_at(along), 0.0)
            stop.LENGTH = STOP_LENGTH
            stops.append(stop)
        if car.speed < 1.0:
            self.waiting = True
            self.tally.held += self.period
        return stops

    def _signals(self, ahead, pose) -> None:
        """A red light run: the ego enters a junction past a traffic light that showed red (or yellow-red) to its
        lane at the last decision (``ahead``: libsumo's ``getNextTLS`` of the ego at this one)."""
        entering = pose.lane.startswith(":") and not self.last_lane_id.startswith(":")
        if entering and self.light in STOP:
            self.note("red light")
        self.last_lane_id = pose.lane
        self.light = ahead[0][3] if ahead and ahead[0][2] < 2 * self.core.vehicle.speed * self.period + 5 else ""

    def _near_miss(self) -> None:
        """A near miss: the time to collision with the car ahead in the ego's lane falls below NEAR_MISS_TTC
        (once for one close approach: it must rise above twice that before the next counts)."""
        car = self.core.vehicle
        front, _ = self.core.road.neighbour_vehicles(car, car.lane_index)
        ttc = math.inf
        if front is not None and car.speed > front.speed:
            gap = car.lane_distance_to(front) - 0.5 * (car.LENGTH + front.LENGTH)
            ttc = max(gap, 0.0) / (car.speed - front.speed)
        if ttc < NEAR_MISS_TTC and not self.close:
            self.note("near miss", ttc=round(ttc, 2))
        self.close = ttc < 2 * NEAR_MISS_TTC

    def collided(self, ls) -> bool:
        """Whether SUMO's last step saw the ego collide (the other car is recorded with the end)."""
        hits = [c for c in ls.simulation.getCollisions() if self.ego in (c.collider, c.victim)]
        if hits:
            other = hits[0].victim if hits[0].collider == self.ego else hits[0].collider
            self.note("sumo collision", other=other, kind=hits[0].type)
        return bool(hits)

    def note(self, what: str, **extra) -> None:
        """Record an event where the ego is: its time, corridor position and SUMO point."""
        car, trace = self.core.vehicle, self.tally.trace
        where = {"X": round(trace[-1][3], 2), "Y": round(trace[-1][4], 2)} if trace else {}
        self.tally.events.append(
            {
                "event": what,
                "t": round(self.tally.decisions * self.period, 3),
                "x": round(float(car.position[0]), 2),
                **where,
                **extra,
            }
        )

    def end(self, why: str) -> str:
        """End the drive for ``why``; returns it."""
        self.tally.end = why
        self.note(why)
        return why


def _residual(env):
    """The residual mode's wrapper of ``env`` (None when the policy drives on its own)."""
    from navtactic.highway.residual import ResidualAction

    while env is not None:
        if isinstance(env, ResidualAction):
            return env
        env = getattr(env, "env", None)
    return None
