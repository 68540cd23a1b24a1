"""The batched simulator: :class:`BatchedHighway`, B highway-env roads in arrays, stepped by the kernels."""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle
from numpy.typing import ArrayLike

from navtactic.errors import NavtacticError
from navtactic.highway.corridor import HALF_LENGTH, HALF_OBSTACLE, SIGNAL_START, STOP_ROOM, CorridorEnv
from navtactic.highway.drivers import ego_idm
from navtactic.highway.extras import GAP_SCALE, MIN_GAP, WIDTH, extra_rows, observation_extras
from navtactic.highway.residual import quantized_actions, residual_action, residual_bound
from navtactic.highway.reward import TERMS, check_actions, reward_weights
from navtactic.highway.sim.drivers import idm_commands
from navtactic.highway.sim.layout import (
    ACC,
    CHECKS,
    COMPLETED,
    CRASHED,
    DELTA,
    EGO,
    HAS_IMPACT,
    HEADING,
    IDM,
    IMPACT_X,
    IMPACT_Y,
    KIND,
    LANE,
    LANE_CHANGE_DELAY,
    LANE_LENGTH,
    MAX_SPEED,
    MDP,
    META_CODES,
    MIN_SPEED,
    MISSED,
    NF,
    NI,
    OBSTACLE,
    RNG_SHORT,
    ROAD_END_REFUSED,
    ROAD_END_STAYS,
    SPEED,
    SPEED_LIMIT,
    STEER,
    TARGET_LANE,
    TARGET_SPEED,
    TIMER,
    TRAFFIC_IDM,
    VMAX,
    VMIN,
    X,
    Y,
)
from navtactic.highway.sim.observe import FEATURES, kinematics, lane_gaps, tactical
from navtactic.highway.sim.physics import simulate
from navtactic.highway.sim.road import lane_tables
from navtactic.highway.sim.spawn import draw_corridor, draw_vehicles
from navtactic.highway.sim.spec import spec_for, stock_config
from navtactic.highway.sim.streams import uniform
from navtactic.signals import YELLOW_BRAKE

ROUTE = ("route_completed", "missed_lane", "route_progress")
"""The corridor's info fields (CorridorEnv.step's), in :meth:`BatchedHighway.step`'s info on the corridor."""


def term_dict(rewards: np.ndarray, b: int) -> dict[str, float]:
    """Environment ``b``'s reward terms (the rows of ``info["rewards"]``) by name, as TacticalReward gives them."""
    return {name: float(rewards[b, t]) for t, name in enumerate(TERMS)}


class BatchedHighway:
    """B highway-env highways stepped at once, each with its own random generator.

    ``step`` resets an environment whose episode ended in the same call (its final observation and
    info are returned separately), as SB3's vector environments do.
    """

    def __init__(self, name: str, num_envs: int, overrides: dict | None = None) -> None:
        if num_envs < 1:
            raise NavtacticError(f"the batched simulator needs at least 1 environment, not {num_envs}.")
        from navtactic.highway.scenarios import scenario

        self.scenario = scenario(name)
        self.env_id, self.config = stock_config(name, overrides)
        self.spec = spec_for(self.env_id, self.config)
        self.floor = float(self.config["progress_floor"])
        """The tactical reward's progress floor (navtactic.highway.reward)."""
        self.weights = np.array(reward_weights(self.config), dtype=np.float64)
        """The tactical reward's weights: progress, the collision cost, the off-road cost (reward_weights)."""
        self.residual = residual_bound(self.config)
        """The residual mode's bound (navtactic.highway.residual), None when the mode is off."""
        self.extras = observation_extras(self.config)
        """The observation extras (navtactic.highway.extras), in their row order."""
        ego_row = list(ego_idm(self.config).values())  # EGO_IDM's order, the layout's P_ columns
        self.idm_params = np.array([TRAFFIC_IDM, ego_row], dtype=np.float64)
        """IDM+MOBIL's parameters (navtactic.highway.sim.layout.NP columns): row 0 the traffic's, row 1 the ego's
        IDM+MOBIL's (the baseline ``idm`` and the residual mode's base; the config key ``ego_idm``)."""
        self.num_envs = num_envs
        sp = self.spec
        self._setup_road()
        n = sp.vehicles + len(self.objects)
        self.f = np.zeros((num_envs, n, NF))
        self.k = np.zeros((num_envs, n, NI), dtype=np.int64)
        self.count = np.zeros(num_envs, dtype=np.int64)
        self.ego = np.zeros(num_envs, dtype=np.int64)
        self.time = np.zeros(num_envs)
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.errors = np.zeros(num_envs, dtype=np.int64)
        self.max_steps = int(round(sp.duration * sp.policy_frequency))
        self.dt = 1.0 / sp.simulation_frequency
        self.route = np.zeros((num_envs, 4), dtype=np.int64)
        self.last_lane = np.full(num_envs, -1, dtype=np.int64)
        self.steered = np.zeros(num_envs, dtype=np.bool_)
        """The residual mode: each ego's lane at its last decision (-1: none yet) and whether that decision's
        correction steered, as IDMDriver keeps them."""
        self.idm_base = np.zeros((num_envs, 2), dtype=np.float32)
        self.idm_ready = np.zeros(num_envs, dtype=np.bool_)
        """The residual mode: IDM+MOBIL's action for each ego's coming decision and whether it is computed yet
        (ResidualAction.base: once per decision, at the observation with the extra idm_action, else at the step)."""
        self.bitgens: list[np.random.PCG64 | None] = [None] * num_envs
        self.words = np.zeros((num_envs, max(1024, 20 * n + 256)), dtype=np.uint64)
        """Each environment's next raw 64-bit outputs of its PCG64, drawn into as numpy's Generator would."""
        self.word_pos = np.full(num_envs, self.words.shape[1], dtype=np.int64)
        self.has_uint32 = np.zeros(num_envs, dtype=np.int64)
        self.uint32 = np.zeros(num_envs, dtype=np.uint64)
        self.signal_start = np.zeros(num_envs)
        self.standing = np.zeros((num_envs, len(self.lights)), dtype=np.bool_)
        """The corridor's traffic lights (CorridorEnv's Light): each episode's start time in their programs and
        whether each light's obstacle stands at its stop line."""
        self._setup_observation()
        self._setup_action()

    def _setup_road(self) -> None:
        """The lane tables of the scenario's road (highway-env's own lanes) and its road objects."""
        sp = self.spec
        if not sp.corridor:
            from highway_env.road.road import RoadNetwork

            network = RoadNetwork.straight_road_network(sp.lanes, speed_limit=SPEED_LIMIT)  # HighwayEnv._create_road
            self.lt, self.li, self.lane_rows = lane_tables(network, False, ROAD_END_REFUSED)
            self.objects = np.zeros((0, 3))
            self.lights = []
            self.road_length = LANE_LENGTH
            self.continues = np.zeros((1, 1), dtype=np.int64)
            self.lane_keys = list(self.lane_rows)
            return
        env = CorridorEnv(config={**self.config, "vehicles_count": 0})  # the road as the environment builds it
        network = env.road.network
        self.lt, self.li, self.lane_rows = lane_tables(network, sp.connected, ROAD_END_STAYS)
        rows = env.segments()
        self.seg_first = np.array([self.lane_rows[(f"s{j}", f"s{j + 1}", 0)] for j in range(len(rows))], dtype=np.int64)
        self.seg_lanes = np.array([int(row["lanes"]) for row in rows], dtype=np.int64)
        self.starts, self.ends = np.array(env.starts, dtype=float), np.array(env.ends, dtype=float)
        self.road_length = float(env.length)
        self.continues = np.zeros((len(rows), int(self.seg_lanes.max())), dtype=np.int64)
        for j, continues in enumerate(env.continues):
            for lane in continues:
                if 0 <= lane < self.continues.shape[1]:
                    self.continues[j, lane] = 1
        objects = []
        for o in env.road.objects:
            if type(o).__name__ != "LaneObstacle" or o.heading != 0 or o.speed != 0:
                raise NavtacticError(f"the batched simulator does not model the road object {type(o).__name__}.")
            objects.append((o.position[0], o.position[1], self.lane_rows[o.lane_index]))
        self.objects = np.array(objects, dtype=float).reshape(-1, 3)
        self.lights = [
            (
                next(o for o, obj in enumerate(env.road.objects) if obj is light.obstacle),
                light.stop,
                light.parked,
                light.width,
                light.offset,
                np.array(light.ends),
                light.cycle,
                np.array(light.holds),
            )
            for light in env.lights
        ]
        env.close()
        self.lane_keys = list(self.lane_rows)

    # spaces
    def _setup_observation(self) -> None:
        o = self.spec.observation
        self.features = list(o.get("features", ["presence", "x", "y", "vx", "vy"]))
        self.rows = int(o.get("vehicles_count", 5))
        self.columns = np.array([FEATURES.index(name) for name in self.features], dtype=np.int64)
        ranges = o.get("features_range") or {}
        self.low = np.array([ranges[name][0] if name in ranges else 0.0 for name in self.features], dtype=float)
        self.high = np.array([ranges[name][1] if name in ranges else 0.0 for name in self.features], dtype=float)
        self.scaled = np.array([bool(o.get("normalize", True)) and name in ranges for name in self.features])
        self.clip = bool(o.get("clip", True))
        self.see_behind = bool(o.get("see_behind", False))
        self._obs = np.zeros((self.num_envs, self.rows, len(self.features)))
        self.extra_rows = extra_rows(self.extras)
        """The rows the observation extras append after the Kinematics rows."""

    def _setup_action(self) -> None:
        import gymnasium as gym

        a = self.spec.action
        self.meta_codes, self.target_speeds = None, np.zeros(2)
        if a["type"] == "DiscreteMetaAction":
            from highway_env.envs.common.action import DiscreteMetaAction
            from highway_env.vehicle.controller import MDPVehicle

            longitudinal, lateral = a.get("longitudinal", True), a.get("lateral", True)
            table = (
                DiscreteMetaAction.ACTIONS_ALL
                if longitudinal and lateral
                else DiscreteMetaAction.ACTIONS_LONGI
                if longitudinal
                else DiscreteMetaAction.ACTIONS_LAT
            )
            self.meta_codes = np.array([META_CODES[table[i]] for i in range(len(table))], dtype=np.int64)
            speeds = a.get("target_speeds")
            self.target_speeds = np.array(MDPVehicle.DEFAULT_TARGET_SPEEDS if speeds is None else speeds, dtype=float)
        self.acceleration_range = tuple(a.get("acceleration_range") or (-5, 5.0))
        self.steering_range = tuple(a.get("steering_range") or (-np.pi / 4, np.pi / 4))
        speed_range = a.get("speed_range")
        self.speed_range = (
            (float(speed_range[0]), float(speed_range[1]))
            if speed_range and self.meta_codes is None
            else (MIN_SPEED, MAX_SPEED)
        )  # an MDPVehicle keeps Vehicle's own limits
        self.action_clip = bool(a.get("clip", True))
        box = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.single_action_space: gym.spaces.Discrete | gym.spaces.Box
        if self.meta_codes is not None:
            self.action_table = None
            self.single_action_space = gym.spaces.Discrete(len(self.meta_codes))
        elif a["type"] == "DiscreteAction":
            self.action_table = quantized_actions(int(a.get("actions_per_axis", 3)))
            self.single_action_space = gym.spaces.Discrete(len(self.action_table))
        else:
            self.action_table = None
            self.single_action_space = box
        self.single_observation_space = gym.spaces.Box(
            -np.inf, np.inf, shape=(self.rows + self.extra_rows, len(self.features)), dtype=np.float32
        )

    def meta(self, actions) -> np.ndarray:
        """Each environment's meta-action code (:data:`META_CODES`), or -1 for all when actions are controls
        (``actions`` as :meth:`step` checks them)."""
        if self.meta_codes is None:
            return np.full(self.num_envs, -1, dtype=np.int64)
        index = np.asarray(actions).astype(np.int64).reshape(self.num_envs)
        return self.meta_codes[index]

    def controls(self, actions) -> np.ndarray:
        """(acceleration, steering) of each environment's action, as ContinuousAction.get_action gives them
        (with the action's own dtype: float32 actions are mapped in float32, as highway-env maps them);
        zeros under meta-actions, whose controls the ego's controllers compute at every frame."""
        if self.meta_codes is not None:
            return np.zeros((self.num_envs, 2))
        return self._mapped(self.points(actions))

    def points(self, actions) -> np.ndarray:
        """Each environment's action as a point of [-1, 1]² (a quantized action: its grid point), unclipped."""
        actions = np.asarray(actions)
        if self.action_table is not None:
            actions = self.action_table[actions.astype(np.int64).reshape(self.num_envs)]
        return actions.reshape(self.num_envs, 2)

    def idm_actions(self, active: np.ndarray) -> np.ndarray:
        """IDM+MOBIL's action for each active ego, in the action space's [-1, 1] as IDMDriver gives it (float32;
        zeros for the others); its shadow's lane-change timer runs on by a decision."""
        out = np.zeros((self.num_envs, 2))
        idm_commands(
            self.f,
            self.k,
            self.count,
            self.ego,
            self.lt,
            self.li,
            self.spec.corridor,
            active,
            self.errors,
            self.last_lane,
            self.steered,
            1.0 / self.spec.policy_frequency,
            self.idm_params,
            out,
        )
        for axis, (low, high) in enumerate((self.acceleration_range, self.steering_range)):
            out[:, axis] = -1 + (out[:, axis] - low) * (1 - -1) / (high - low)  # utils.lmap, as Driver.normalised
        return np.clip(out.astype(np.float32), -1.0, 1.0)

    def idm_bases(self, envs: np.ndarray) -> np.ndarray:
        """The residual mode's base for each ego's coming decision (B, 2): IDM+MOBIL's action, computed for those
        of ``envs`` (a mask) that have none yet since their last decision or reset, kept for the others."""
        need = np.asarray(envs, dtype=np.bool_) & ~self.idm_ready
        if need.any():
            self.idm_base[need] = self.idm_actions(need)[need]
            self.idm_ready[need] = True
        return self.idm_base

    def _mapped(self, actions: np.ndarray) -> np.ndarray:
        """Points of [-1, 1]² (B, 2) as (acceleration, steering), clipped and mapped as ContinuousAction does."""
        if self.action_clip:
            actions = np.clip(actions, -1, 1)
        out = np.empty((self.num_envs, 2))
        for axis, (low, high) in enumerate((self.acceleration_range, self.steering_range)):
            out[:, axis] = low + (actions[:, axis] - -1) * (high - low) / (1 - -1)
        return out

    # resets
    def reset(self, seed: int | Sequence[int | None] | None = None) -> np.ndarray:
        """Reset every environment: seeds ``seed + i`` (gymnasium's rule for vector environments), or a
        list of seeds; with None (or a None in the list) an environment goes on with its generator (fresh
        entropy the first time), as a gymnasium environment's ``reset()`` does."""
        if seed is None or isinstance(seed, (int, np.integer)):
            seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise NavtacticError(f"reset needs {self.num_envs} seeds, not {len(seeds)}.")
        self.reset_envs(np.arange(self.num_envs), seeds)  # gymnasium's seeding.np_random: PCG64(SeedSequence(seed))
        return self.observe()

    def _draw(self, envs: np.ndarray) -> None:
        """The next initial state of each of ``envs``, drawn as HighwayEnv._create_vehicles (with
        navtactic's traffic behind the ego), or CorridorEnv._make_vehicles, draws it from the
        environment's generator."""
        sp = self.spec
        need = 5 * sp.vehicles + 64
        envs = np.asarray(envs, dtype=np.int64)
        for b in envs:
            left = self.words.shape[1] - self.word_pos[b]
            if left < need:
                self.words[b, :left] = self.words[b, self.word_pos[b] :]
                bitgen = cast(np.random.PCG64, self.bitgens[b])  # reset_envs gave each env it draws a generator
                self.words[b, left:] = bitgen.random_raw(self.words.shape[1] - left)
                self.word_pos[b] = 0
        initial = -1 if sp.initial_lane_id is None else int(sp.initial_lane_id)
        if sp.corridor:
            draw_corridor(
                self.f,
                self.k,
                self.count,
                self.ego,
                self.words,
                self.word_pos,
                self.has_uint32,
                self.uint32,
                envs,
                self.lt,
                self.li,
                self.starts,
                self.ends,
                self.seg_first,
                self.seg_lanes,
                self.road_length,
                sp.vehicles_count,
                sp.vehicles_behind,
                1 / sp.density,
                sp.ego_spacing,
                initial,
                float(np.exp(-5 / 40 * self.seg_lanes[0])),
                self.speed_range[0],
                self.speed_range[1],
                self.objects,
                self.route,
                self.errors,
            )
        else:
            draw_vehicles(
                self.f,
                self.k,
                self.count,
                self.ego,
                self.words,
                self.word_pos,
                self.has_uint32,
                self.uint32,
                envs,
                self.lt,
                sp.vehicles_count,
                sp.vehicles_behind,
                1 / sp.density,
                sp.ego_spacing,
                initial,
                float(np.exp(-5 / 40 * sp.lanes)),
                sp.traffic_checks_collisions,
                self.speed_range[0],
                self.speed_range[1],
                self.errors,
            )
        if self.lights:  # CorridorEnv._reset: the lights' start time, after the vehicles
            for b in envs:
                self.signal_start[b] = uniform(self.words, self.word_pos, b, self.errors, 0.0, SIGNAL_START)
        if (self.errors[envs] & RNG_SHORT).any():
            raise NavtacticError("the simulator ran out of buffered random numbers while drawing a road.")
        if self.meta_codes is not None:  # the action type's vehicle_class: MDPVehicle(road, position, heading, speed)
            e = self.ego[envs]
            speed = self.f[envs, e, SPEED]
            ts = self.target_speeds
            index = np.clip(np.round((speed - ts[0]) / (ts[-1] - ts[0]) * (ts.size - 1)), 0, ts.size - 1)
            self.f[envs, e, TARGET_SPEED] = ts[index.astype(np.int64)]
            self.k[envs, e, KIND] = MDP
        if self.residual is not None:
            self._reset_shadows(envs)
        self.time[envs] = 0.0
        self.steps[envs] = 0
        self.standing[envs] = False
        self._set_lights(envs)

    def _set_lights(self, envs: np.ndarray) -> None:
        """CorridorEnv._set_lights in ``envs``: each light's obstacle at its stop line or out of the way, for the
        light's state at the environment's decision (the same arithmetic as Light.set)."""
        if not self.lights or not len(envs):
            return
        sp, f = self.spec, self.f
        t = self.signal_start[envs] + self.steps[envs] * (1.0 / sp.policy_frequency)
        first = self.count[envs] - len(self.objects)
        roads = None  # the vehicles of envs, read once a light needs them
        for n, (o, stop, parked, width, offset, ends, cycle, holds) in enumerate(self.lights):
            at = np.fmod(t - offset, cycle)
            at = np.where(at < 0, at + cycle, at)
            hold = holds[np.minimum(np.searchsorted(ends, at, side="right"), len(ends) - 1)]
            standing = self.standing[envs, n] & hold
            need = hold & ~standing
            if need.any():
                if roads is None:
                    roads = f[envs]
                    vehicle = np.arange(f.shape[1])[None, :] < first[:, None]
                    x, y, v = roads[:, :, X], roads[:, :, Y], roads[:, :, SPEED]
                xs, ys = float(stop[0]), float(stop[1])
                near = (
                    vehicle
                    & (np.abs(y - ys) < width)
                    & (x - HALF_LENGTH < xs + HALF_OBSTACLE)
                    & ((xs - HALF_OBSTACLE) - (x + HALF_LENGTH) < v * v / (2 * YELLOW_BRAKE) + STOP_ROOM)
                )
                standing = standing | (need & ~near.any(axis=1))
            self.standing[envs, n] = standing
            at_line = np.where(standing[:, None], stop[None, :], parked[None, :])
            f[envs, first + o, X] = at_line[:, 0]
            f[envs, first + o, Y] = at_line[:, 1]

    def _reset_shadows(self, envs: np.ndarray) -> None:
        """IDMDriver.reset in the ego slots of ``envs``: a fresh IDMVehicle shadow at the ego (its target lane
        the ego's, IDMVehicle's own exponent, its lane-change timer from its position), no last decision."""
        e = self.ego[envs]
        self.k[envs, e, TARGET_LANE] = self.k[envs, e, LANE]
        self.f[envs, e, DELTA] = IDMVehicle.DELTA
        self.f[envs, e, TIMER] = ((self.f[envs, e, X] + self.f[envs, e, Y]) * np.pi) % LANE_CHANGE_DELAY
        self.last_lane[envs] = -1
        self.steered[envs] = False
        self.idm_ready[envs] = False

    def copy_from_env(self, b: int, env) -> None:
        """Copy a highway-env environment's road (its every vehicle's state) into environment b."""
        u = env.unwrapped
        road, ego = u.road, u.vehicle
        if len(road.vehicles) > self.spec.vehicles or len(road.objects) != len(self.objects):
            raise NavtacticError("that road has more vehicles or other objects than the simulator holds.")
        self.f[b] = 0.0
        self.k[b] = 0
        for i, v in enumerate(road.vehicles):
            idm = isinstance(v, IDMVehicle)
            self.f[b, i, [X, Y]] = v.position
            self.f[b, i, HEADING], self.f[b, i, SPEED] = v.heading, v.speed
            self.f[b, i, ACC], self.f[b, i, STEER] = v.action["acceleration"], v.action["steering"]
            self.f[b, i, VMAX], self.f[b, i, VMIN] = v.MAX_SPEED, v.MIN_SPEED
            self.k[b, i, LANE] = self.lane_rows[v.lane_index]
            self.k[b, i, CRASHED], self.k[b, i, CHECKS] = v.crashed, v.check_collisions
            if v.impact is not None:
                self.f[b, i, [IMPACT_X, IMPACT_Y]] = v.impact
                self.k[b, i, HAS_IMPACT] = 1
            if idm:
                self.k[b, i, KIND] = IDM
                self.k[b, i, TARGET_LANE] = self.lane_rows[v.target_lane_index]
                self.f[b, i, TARGET_SPEED], self.f[b, i, TIMER], self.f[b, i, DELTA] = v.target_speed, v.timer, v.DELTA
            elif v is ego and self.meta_codes is not None and isinstance(v, ControlledVehicle):
                self.k[b, i, KIND] = MDP
                self.k[b, i, TARGET_LANE] = self.lane_rows[v.target_lane_index]
                self.f[b, i, TARGET_SPEED] = v.target_speed
                self.ego[b] = i
            elif v is ego and self.meta_codes is None:
                self.k[b, i, KIND] = EGO
                self.f[b, i, VMIN], self.f[b, i, VMAX] = self.speed_range  # as ContinuousAction sets them each act
                self.ego[b] = i
            else:
                raise NavtacticError(f"the simulator does not model a {type(v).__name__} in traffic.")
        for o, obj in enumerate(road.objects):
            i = len(road.vehicles) + o
            self.f[b, i, [X, Y]] = obj.position
            self.k[b, i, LANE], self.k[b, i, KIND], self.k[b, i, CHECKS] = self.lane_rows[obj.lane_index], OBSTACLE, 1
            self.k[b, i, CRASHED] = obj.crashed
        if self.spec.corridor:
            self.route[b] = (u.segment_index, u._last_lane, u.missed_lane, u.route_completed)
        self.count[b] = len(road.vehicles) + len(road.objects)
        if self.residual is not None:  # the residual mode's IDM+MOBIL as a driver reset at this state
            self._reset_shadows(np.array([b]))
        self.time[b] = env.unwrapped.time
        self.steps[b] = getattr(env, "steps", 0)
        if self.lights:
            self.signal_start[b], self.steps[b] = u.signal_start, u.decisions
            self.standing[b] = [light.standing for light in u.lights]
        self.errors[b] = 0

    def lateral_speed(self) -> np.ndarray:
        """Each ego's velocity across its lane [m/s] (TacticalReward.lateral_speed; every lane runs along x)."""
        e = self.f[np.arange(self.num_envs), self.ego]
        return e[:, SPEED] * np.sin(e[:, HEADING])

    def forward_speed(self) -> np.ndarray:
        """Each ego's velocity along its lane [m/s] (TacticalReward.forward_speed)."""
        e = self.f[np.arange(self.num_envs), self.ego]
        return e[:, SPEED] * np.cos(e[:, HEADING]) * 1.0 + e[:, SPEED] * np.sin(e[:, HEADING]) * 0.0

    STATE = (
        "f",
        "k",
        "count",
        "ego",
        "time",
        "steps",
        "words",
        "word_pos",
        "has_uint32",
        "uint32",
        "route",
        "last_lane",
        "steered",
        "idm_base",
        "idm_ready",
        "signal_start",
        "standing",
    )

    OPTIONAL = ("route", "last_lane", "steered", "idm_base", "idm_ready", "signal_start", "standing")
    """State that files written before it existed lack (they hold its initial value)."""

    def save_state(self, path) -> None:
        """Everything that decides the simulator's future (every road, each generator's stream) into an .npz."""
        import json

        arrays = {name: getattr(self, name) for name in self.STATE}
        states = [None if g is None else g.state for g in self.bitgens]
        with open(path, "wb") as out:
            np.savez(out, bitgens=np.array(json.dumps(states, default=int)), **arrays)

    def load_state(self, path) -> None:
        """Put back a :meth:`save_state`; a file of another shape or scenario is a NavtacticError."""
        import json

        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in self.STATE if name not in self.OPTIONAL or name in data.files}
                states = json.loads(str(data["bitgens"]))
        except (OSError, ValueError, KeyError) as exc:
            raise NavtacticError(f"the simulator state {path} cannot be read ({type(exc).__name__}).") from None
        for name, values in arrays.items():
            if getattr(self, name).shape != values.shape:
                raise NavtacticError(f"the simulator state {path} is of another batch or scenario.")
        self.idm_ready[...] = False  # a file without it was saved with no base computed ahead
        for name, values in arrays.items():
            getattr(self, name)[...] = values
        for b, state in enumerate(states):
            if state is None:
                self.bitgens[b] = None
            else:
                self.bitgens[b] = bitgen = np.random.PCG64()
                bitgen.state = state

    # stepping
    def observe(self) -> np.ndarray:
        """Every environment's observation (B, rows, features), float32: the Kinematics rows, then the
        observation extras' (the residual mode's base, computed here with ``idm_action``, is kept for the step)."""
        kinematics(
            self.f,
            self.k,
            self.count,
            self.ego,
            self.lt,
            self.rows,
            self.columns,
            self.scaled,
            self.low,
            self.high,
            self.clip,
            self.see_behind,
            self._obs,
        )
        if not self.extras:
            return self._obs.astype(np.float32)
        extra = np.zeros((self.num_envs, self.extra_rows, len(self.features)))
        row = 0
        if "idm_action" in self.extras:
            extra[:, row, : WIDTH["idm_action"]] = self.idm_bases(np.ones(self.num_envs, dtype=np.bool_))
            row += 1
        if "lane_gaps" in self.extras:
            gaps = np.zeros((self.num_envs, 3, len(self.features)))
            lane_gaps(self.f, self.k, self.count, self.ego, self.lt, self.li, GAP_SCALE, MIN_GAP, gaps)
            extra[:, row : row + 3] = gaps
        return np.concatenate([self._obs, extra], axis=1).astype(np.float32)

    def step(
        self, actions: ArrayLike, autoreset: bool = True, active: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """One policy step of every environment (or of the ``active`` ones; the others stand still):
        (obs, rewards, terminated, truncated, info), where info holds arrays (``rewards`` (B, 3): progress,
        collision, offroad; ``forward_speed``; ``lateral_speed``; ``progress_m``; ``crashed``; ``offroad``; on the
        corridor ``route_completed``, ``missed_lane`` and ``route_progress``) and, with
        ``autoreset``, ``final_obs`` (the last observation of every environment, before the resets of those
        that ended)."""
        check_actions(self.single_action_space, actions, self.num_envs)
        active = np.ones(self.num_envs, dtype=np.bool_) if active is None else np.asarray(active, dtype=np.bool_)
        meta = self.meta(actions)
        if self.residual is None:
            controls = self.controls(actions)
        else:  # ResidualAction's arithmetic
            correction = self.points(actions).astype(np.float32)
            base = np.where(active[:, None], self.idm_bases(active), np.float32(0.0))
            controls = self._mapped(residual_action(base, correction, self.residual))
            self.steered[active] = correction[active, 1] != 0
            self.idm_ready[active] = False  # used: the next decision's base is computed on the road it meets
        self._set_lights(np.flatnonzero(active))  # CorridorEnv.step, before highway-env's step
        sp = self.spec
        self.time[active] += 1 / sp.policy_frequency
        simulate(
            self.f,
            self.k,
            self.count,
            self.ego,
            controls,
            meta,
            self.target_speeds,
            sp.frames,
            self.dt,
            self.lt,
            self.li,
            len(self.objects),
            sp.corridor,
            active,
            self.errors,
            self.idm_params,
        )
        if self.errors.any():
            raise NavtacticError(
                "a vehicle reached the end of the 10 km road, which the batched simulator does not model."
            )
        self.steps[active] += 1
        rewards = np.zeros((self.num_envs, 3))
        forward = np.zeros(self.num_envs)
        crashed = np.zeros(self.num_envs, dtype=np.bool_)
        offroad = np.zeros(self.num_envs, dtype=np.bool_)
        share = np.zeros(self.num_envs)
        tactical(
            self.f,
            self.k,
            self.ego,
            self.lt,
            self.li,
            active,
            1.0 / sp.policy_frequency,
            sp.duration,
            rewards,
            forward,
            crashed,
            offroad,
            sp.corridor,
            self.route,
            self.continues,
            self.road_length,
            share,
            self.floor,
            self.weights,
        )
        obs = self.observe()
        reward = (rewards[:, 0] + rewards[:, 1]) + rewards[:, 2]
        terminated = crashed | offroad
        if sp.corridor:  # CorridorEnv's route ends the episode; its own time limit is the tactical reward's
            completed, missed = self.route[:, COMPLETED] == 1, self.route[:, MISSED] == 1
            terminated = (terminated | completed | missed) & active
            truncated = (self.steps >= self.max_steps) & active
        else:
            truncated = ((self.time >= sp.duration) | (self.steps >= self.max_steps)) & active
        info = {
            "rewards": rewards,
            "forward_speed": forward,
            "lateral_speed": self.lateral_speed(),
            "progress_m": forward * (1.0 / sp.policy_frequency),
            "crashed": crashed,
            "offroad": offroad,
        }
        if sp.corridor:
            info.update(route_completed=completed & active, missed_lane=missed & active, route_progress=share)
        done = terminated | truncated
        if autoreset and done.any():
            info["final_obs"] = obs
            self._draw(np.flatnonzero(done))
            obs = self.observe()
        return obs, reward, terminated, truncated, info

    def reset_envs(self, envs, seeds) -> None:
        """Reset environments ``envs`` with ``seeds`` (None: go on with the environment's generator)."""
        envs = np.asarray(envs, dtype=np.int64)
        for b, s in zip(envs, seeds, strict=True):
            if s is not None or self.bitgens[b] is None:
                self.bitgens[b] = np.random.PCG64(np.random.SeedSequence(s))
                self.word_pos[b] = self.words.shape[1]
                self.has_uint32[b] = 0
        if len(envs):
            self._draw(envs)


__all__ = ["ROUTE", "BatchedHighway", "term_dict"]
