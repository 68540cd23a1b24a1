"""A batched highway simulator: B highway-env scenarios stepped at once in numba, with highway-env's dynamics.

:class:`BatchedHighway` keeps every vehicle of B roads in arrays and steps them in compiled loops that
follow highway-env 1.12's own code line by line, in its order and with its tie rules. A road is a lane
table (:func:`lane_tables`, read from highway-env's own lanes): per lane its segment and index in it, its
start, length, width and speed limit, whether it is forbidden, where it ends if followed, the road
``next_lane`` leads to and the lanes the connected-lanes neighbour search adds. The straight highways
(``highway``, ``highway-fast``) are the one-segment case; the corridor (``navtactic/Corridor-v0``) is a
route's segments laid end to end along x, with lanes that end at a ``LaneObstacle``.

- traffic is highway-env's ``IDMVehicle``: IDM with its randomised exponent, MOBIL lane changes with the
  lane-change timer, politeness and the abort when another vehicle heads for the same lane, the lateral
  and heading controllers of ``ControlledVehicle`` (``follow_road`` onto the next segment's lane), the
  kinematic bicycle model of ``Vehicle``; on the corridor navtactic's ``CorridorVehicle`` on top (the
  mandatory merge towards a lane that goes on within ``MERGE_LOOKAHEAD`` of its lane's end, creeping,
  ``MIN_SPEED = 0``), with neighbours searched across segment boundaries;
- the ego is highway-env's ``Vehicle`` driven by ``ContinuousAction`` (or its quantized
  ``DiscreteAction``), with the speed range of the scenario's action config, or its ``MDPVehicle``
  driven by ``DiscreteMetaAction`` (lane changes and target speeds, tracked by ``ControlledVehicle``'s
  controllers at every frame);
- collisions are highway-env's (the distance pre-check, the rectangle test with the next step's
  displacement, the impact that pushes both vehicles apart, or the vehicle alone off an obstacle), for
  the pairs its ``Road.step`` checks; road objects sit after the vehicles in each road's slots, as in
  ``road.vehicles + road.objects``, so neighbour searches and the observation meet them in
  highway-env's order;
- the observation is the scenario's Kinematics observation (road objects included, as
  ``LaneObstacle.to_dict`` describes them), and the reward, termination and time limit are
  :class:`~navtactic.highway.reward.TacticalReward`'s with each lane's speed limit; on the corridor
  also ``CorridorEnv.step``'s route (``route_completed``, ``missed_lane``, ``route_progress``).

Initial states are drawn as highway-env draws them (``Vehicle.create_random`` and
``IDMVehicle.randomize_behavior``; the corridor's ``CorridorEnv._make_vehicles``): the same draws from the
same PCG64 stream, with ``numpy.random.Generator``'s own algorithms (Lemire's bounded integers, the
53-bit uniform double) done in numba on the generator's raw 64-bit words. So environment ``i`` reset
with seed ``s`` starts where the stock environment reset with seed ``s`` starts, and each environment's
later episodes follow the stock environment's later resets.

The arithmetic is highway-env's, operation for operation, in float64. On the highways numba's ``tan``,
``arctan``, ``arcsin`` and ``pow`` may round the last bit differently from numpy's (which has its own
SIMD loops for them), so positions agree with stock highway-env to within 1e-6 m rather than bit for
bit (``tests/highway/test_batched.py`` and ``navtactic bench highway`` measure it). On the corridor a
car standing at a lane's end with a slightly negative speed steers through an unstable loop that
would blow such a bit up to metres, so its kernel calls numpy's own loops for those four functions
(:data:`NUMPY_LOOPS`). A scenario the simulator does not model is refused (:func:`spec_for`), never
run approximately.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Obstacle
from numba import njit

from navtactic.errors import NavtacticError
from navtactic.highway.corridor import CorridorEnv, CorridorVehicle

# highway-env's constants, read from its classes so that they are its own.
LENGTH = float(Vehicle.LENGTH)
WIDTH = float(Vehicle.WIDTH)
DIAGONAL = float(np.sqrt(Vehicle.LENGTH**2 + Vehicle.WIDTH**2))
MAX_SPEED = float(Vehicle.MAX_SPEED)
MIN_SPEED = float(Vehicle.MIN_SPEED)
LANE_WIDTH = float(AbstractLane.DEFAULT_WIDTH)
LANE_LENGTH = 10000.0  # RoadNetwork.straight_road_network's default, which highway-env's highway uses
VEHICLE_LENGTH = float(AbstractLane.VEHICLE_LENGTH)
SPEED_LIMIT = 30.0  # HighwayEnv._create_road
ACC_MAX = float(IDMVehicle.ACC_MAX)
COMFORT_ACC_MAX = float(IDMVehicle.COMFORT_ACC_MAX)
COMFORT_ACC_MIN = float(IDMVehicle.COMFORT_ACC_MIN)
DISTANCE_WANTED = float(IDMVehicle.DISTANCE_WANTED)
TIME_WANTED = float(IDMVehicle.TIME_WANTED)
POLITENESS = float(IDMVehicle.POLITENESS)
LANE_CHANGE_MIN_ACC_GAIN = float(IDMVehicle.LANE_CHANGE_MIN_ACC_GAIN)
LANE_CHANGE_MAX_BRAKING_IMPOSED = float(IDMVehicle.LANE_CHANGE_MAX_BRAKING_IMPOSED)
LANE_CHANGE_DELAY = float(IDMVehicle.LANE_CHANGE_DELAY)
KP_HEADING = float(ControlledVehicle.KP_HEADING)
KP_LATERAL = float(ControlledVehicle.KP_LATERAL)
MAX_STEERING_ANGLE = float(ControlledVehicle.MAX_STEERING_ANGLE)
KP_A = float(ControlledVehicle.KP_A)
PERCEPTION_DISTANCE = 5.0 * MAX_SPEED  # AbstractEnv.PERCEPTION_DISTANCE
PI = float(np.pi)
DELTA_LOW, DELTA_HIGH = (float(d) for d in IDMVehicle.DELTA_RANGE)

# Columns of the float state (B, N, NF) and the integer state (B, N, NI).
X, Y, HEADING, SPEED, TARGET_SPEED, TIMER, DELTA, ACC, STEER, IMPACT_X, IMPACT_Y, VMAX, VMIN = range(13)
NF = 13
LANE, TARGET_LANE, KIND, CRASHED, CHECKS, HAS_IMPACT = range(6)
NI = 6
L_Y, L_X, L_LENGTH, L_LIMIT, L_WIDTH, L_ENDS_AT = range(6)
NLF = 6
L_SEGMENT, L_INDEX, L_FIRST, L_COUNT, L_FORBIDDEN, L_NEXT, L_SEARCH_NEXT, L_SEARCH_PREV = range(8)
ROAD_END_STAYS, ROAD_END_REFUSED = -1, -2
"""``L_NEXT`` of a lane on the last road: highway-env keeps following it (``next_lane`` finds no next
road), or the simulator refuses to go on (the error flag :data:`ROAD_ENDS`)."""
NLI = 8
"""Columns of the lane tables: per lane (in the network's order, which is highway-env's order of the
closest-lane search) its start (y and x), length, speed limit, width and where it ends if followed
(floats); its segment, index in the segment, the segment's first lane and lane count, whether it is
forbidden, the first lane of the road ``RoadNetwork.next_lane`` leads to from it (or one of the two
codes below), and the next and previous lanes the connected-lanes neighbour search adds (-1: none)
(integers)."""
NONE, EGO, IDM, MDP, OBSTACLE = 0, 1, 2, 3, 4
"""Slot kinds: an empty slot, the ego (highway-env's ``Vehicle``), traffic (``IDMVehicle``, or the
corridor's ``CorridorVehicle`` where the road has lanes that end), the ego driven by meta-actions
(``MDPVehicle``), a road object (navtactic's ``LaneObstacle``, after every vehicle as in ``road.objects``)."""
OBJECT_LENGTH = float(Obstacle.LENGTH)
OBJECT_WIDTH = float(Obstacle.WIDTH)
OBJECT_DIAGONAL = float(np.sqrt(Obstacle.LENGTH**2 + Obstacle.WIDTH**2))
MERGE_LOOKAHEAD = float(CorridorVehicle.MERGE_LOOKAHEAD)
MERGE_MAX_BRAKING_IMPOSED = float(CorridorVehicle.MERGE_MAX_BRAKING_IMPOSED)
CREEP_SPEED = float(CorridorVehicle.CREEP_SPEED)
CREEP_ROOM = float(CorridorVehicle.CREEP_ROOM)
CORRIDOR_MIN_SPEED = float(CorridorVehicle.MIN_SPEED)
END_MARGIN = float(CorridorEnv.END_MARGIN)
SEGMENT, LAST_LANE, MISSED, COMPLETED = range(4)
"""Columns of the route state (B, 4) of the corridor's ego (``CorridorEnv``'s ``segment_index``,
``_last_lane``, ``missed_lane``, ``route_completed``)."""
LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = range(5)
"""The meta-actions' codes (``DiscreteMetaAction.ACTIONS_ALL``'s indices); -1: a continuous action."""
META_CODES = {"LANE_LEFT": LANE_LEFT, "IDLE": IDLE, "LANE_RIGHT": LANE_RIGHT, "FASTER": FASTER, "SLOWER": SLOWER}

FEATURES = (
    "presence",
    "x",
    "y",
    "vx",
    "vy",
    "heading",
    "cos_h",
    "sin_h",
    "cos_d",
    "sin_d",
    "long_off",
    "lat_off",
    "ang_off",
)
"""The Kinematics features the simulator computes (``Vehicle.to_dict``), in this column order."""

ROAD_ENDS = 1
"""Error flag: a vehicle reached the end of the 10 km road, where highway-env would look for a next lane."""
RNG_SHORT = 2
"""Error flag: a road's draws needed more buffered random numbers than there were."""


_jit = njit(cache=True, error_model="numpy")
_inline = njit(cache=True, error_model="numpy", inline="always")
"""numba's compiled functions, with numpy's floating-point errors (a division by zero gives inf, as
highway-env's numpy scalars do, instead of raising)."""


# --- numpy's own tan, arctan, arcsin and power ------------------------------------------------------------
#
# numpy computes these four with its own (SIMD) loops, which may round the last bit differently from the
# C library that numba's np.tan & co. call. Mostly that is noise well under 1e-6 m; but a corridor car
# standing at a lane's end with a slightly negative speed steers through an unstable loop that doubles
# such a difference every step or so. So the corridor calls numpy's own loops (the ufunc's 'd' loop,
# registered as a symbol that the compiled code links to, so cached kernels find it in every process).


def _ufunc_loop(ufunc: np.ufunc, codes: str) -> int:
    """The address of ``ufunc``'s inner loop for the type codes (PyUFuncObject's public layout)."""
    import ctypes

    base = id(ufunc)
    functions = ctypes.c_void_p.from_address(base + 32).value
    ntypes = ctypes.c_int.from_address(base + 48).value
    types = ctypes.string_at(ctypes.c_void_p.from_address(base + 64).value, ntypes * ufunc.nargs)
    want = bytes(np.dtype(c).num for c in codes)
    index = [types[i * ufunc.nargs : (i + 1) * ufunc.nargs] for i in range(ntypes)].index(want)
    return int(ctypes.c_void_p.from_address(functions + 8 * index).value)


def _numpy_intrinsic(symbol: str, nin: int):
    """A numba intrinsic calling the numpy loop registered as ``symbol`` on ``nin`` float64 numbers."""
    from llvmlite import ir
    from numba.core import cgutils, types
    from numba.extending import intrinsic

    def codegen(context, builder, signature, args):
        i8p, intp, double = ir.IntType(8).as_pointer(), ir.IntType(64), ir.DoubleType()
        loop = cgutils.get_or_insert_function(
            builder.module,
            ir.FunctionType(ir.VoidType(), [i8p.as_pointer(), intp.as_pointer(), intp.as_pointer(), i8p]),
            symbol,
        )
        values = cgutils.alloca_once(builder, double, size=nin + 1)
        pointers = cgutils.alloca_once(builder, i8p, size=nin + 1)
        steps = cgutils.alloca_once(builder, intp, size=nin + 1)
        dims = cgutils.alloca_once(builder, intp)
        for j in range(nin + 1):
            if j < nin:
                builder.store(args[j], builder.gep(values, [ir.Constant(intp, j)]))
            builder.store(
                builder.bitcast(builder.gep(values, [ir.Constant(intp, j)]), i8p),
                builder.gep(pointers, [ir.Constant(intp, j)]),
            )
            builder.store(ir.Constant(intp, 8), builder.gep(steps, [ir.Constant(intp, j)]))
        builder.store(ir.Constant(intp, 1), dims)
        builder.call(loop, [pointers, dims, steps, ir.Constant(i8p, None)])
        return builder.load(builder.gep(values, [ir.Constant(intp, nin)]))

    if nin == 1:

        def call(typingctx, x):
            return types.float64(types.float64), codegen
    else:

        def call(typingctx, x, y):
            return types.float64(types.float64, types.float64), codegen

    call.__name__ = symbol
    return intrinsic(call)


def _register_numpy_loops() -> bool:
    """Register numpy's loops for the intrinsics; False (and the corridor is refused) if numpy's layout
    is not the expected one or the loops do not give numpy's own results."""
    import ctypes

    from llvmlite import binding

    loop_type = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
    sample = np.random.default_rng(0).uniform(0.01, 0.99, (2, 64))
    try:
        for name, ufunc, codes in (
            ("tan", np.tan, "dd"),
            ("arctan", np.arctan, "dd"),
            ("arcsin", np.arcsin, "dd"),
            ("power", np.power, "ddd"),
        ):
            address = _ufunc_loop(ufunc, codes)
            arrays = [np.ascontiguousarray(sample[j]) for j in range(ufunc.nin)] + [np.empty(64)]
            pointers = (ctypes.c_void_p * len(arrays))(*[a.ctypes.data for a in arrays])
            dims, steps = (ctypes.c_ssize_t * 1)(64), (ctypes.c_ssize_t * len(arrays))(*[8] * len(arrays))
            loop_type(address)(ctypes.addressof(pointers), ctypes.addressof(dims), ctypes.addressof(steps), None)
            if not np.array_equal(arrays[-1], ufunc(*arrays[:-1])):
                return False
            binding.add_symbol(f"navtactic_numpy_{name}", address)
    except (ValueError, OSError, TypeError):
        return False
    return True


NUMPY_LOOPS = _register_numpy_loops()
"""Whether numpy's own tan, arctan, arcsin and power loops are there for the corridor's kernels."""
_np_tan = _numpy_intrinsic("navtactic_numpy_tan", 1)
_np_arctan = _numpy_intrinsic("navtactic_numpy_arctan", 1)
_np_arcsin = _numpy_intrinsic("navtactic_numpy_arcsin", 1)
_np_power = _numpy_intrinsic("navtactic_numpy_power", 2)


# --- highway-env's helpers -------------------------------------------------------------------------------


@_inline
def _tan(x: float, exact: bool) -> float:
    return _np_tan(x) if exact else np.tan(x)


@_inline
def _arctan(x: float, exact: bool) -> float:
    return _np_arctan(x) if exact else np.arctan(x)


@_inline
def _arcsin(x: float, exact: bool) -> float:
    return _np_arcsin(x) if exact else np.arcsin(x)


@_inline
def _power(x: float, y: float, exact: bool) -> float:
    return _np_power(x, y) if exact else np.power(x, y)


@_inline
def _not_zero(x: float) -> float:
    if abs(x) > 1e-2:
        return x
    if x >= 0:
        return 1e-2
    return -1e-2


@_inline
def _wrap_to_pi(x: float) -> float:
    return ((x + PI) % (2 * PI)) - PI


@_inline
def _clip(x: float, low: float, high: float) -> float:
    return min(max(x, low), high)


@_inline
def _closest_lane(x: float, y: float, heading: float, lt) -> int:
    """RoadNetwork.get_closest_lane_index: the first lane (in the network's order) of least
    distance_with_heading; every lane is straight along x (heading 0)."""
    best, best_d = 0, np.inf
    angle = abs(_wrap_to_pi(heading - 0.0))
    for q in range(lt.shape[0]):
        s = x - lt[q, L_X]
        r = y - lt[q, L_Y]
        d = abs(r) + max(s - lt[q, L_LENGTH], 0.0) + max(0.0 - s, 0.0) + 1.0 * angle
        if d < best_d:
            best, best_d = q, d
    return best


# --- IDM and MOBIL (highway_env.vehicle.behavior.IDMVehicle) ---------------------------------------------


@_inline
def _on_lane(f, b, v, lt, q, margin):
    """StraightLane.on_lane(vehicle v's position, margin) and v's longitudinal coordinate on lane q."""
    s_v = f[b, v, X] - lt[q, L_X]
    lat_v = f[b, v, Y] - lt[q, L_Y]
    return (
        abs(lat_v) <= lt[q, L_WIDTH] / 2 + margin and -VEHICLE_LENGTH <= s_v < lt[q, L_LENGTH] + VEHICLE_LENGTH
    ), s_v


@_inline
def _neighbours(f, k, b, n, i, lane, lt, li):
    """Road.neighbour_vehicles(vehicle i, lane): the nearest vehicle ahead (s <= s_v, the last of equals)
    and behind (s_v < s, the first of equals) among those on the lane with a 1 m margin, or (with
    connected lanes) on the lane's next or previous lane, measured from the lane's start."""
    x0, y0 = lt[lane, L_X], lt[lane, L_Y]
    half, high = lt[lane, L_WIDTH] / 2 + 1, lt[lane, L_LENGTH] + VEHICLE_LENGTH
    s = f[b, i, X] - x0
    front, rear = -1, -1
    s_front, s_rear = 0.0, 0.0
    after, before = li[lane, L_SEARCH_NEXT], li[lane, L_SEARCH_PREV]
    if after < 0 and before < 0:
        for v in range(n):
            if v == i:
                continue
            s_v = f[b, v, X] - x0
            if not (abs(f[b, v, Y] - y0) <= half and -VEHICLE_LENGTH <= s_v < high):
                continue
            if s <= s_v and (front < 0 or s_v <= s_front):
                front, s_front = v, s_v
            if s_v < s and (rear < 0 or s_v > s_rear):
                rear, s_rear = v, s_v
        return front, rear
    for v in range(n):
        if v == i:
            continue
        s_v = f[b, v, X] - x0
        on = abs(f[b, v, Y] - y0) <= half and -VEHICLE_LENGTH <= s_v < high
        if not on and after >= 0:
            on, s_v = _on_lane(f, b, v, lt, after, 1.0)
            s_v += lt[lane, L_LENGTH]
        if not on and before >= 0:
            on, s_v = _on_lane(f, b, v, lt, before, 1.0)
            s_v += -lt[before, L_LENGTH]
        if not on:
            continue
        if s <= s_v and (front < 0 or s_v <= s_front):
            front, s_front = v, s_v
        if s_v < s and (rear < 0 or s_v > s_rear):
            rear, s_rear = v, s_v
    return front, rear


@_inline
def _lane_distance(f, k, b, i, v, lt):
    """Vehicle.lane_distance_to: v's longitudinal coordinate less i's, both on i's lane."""
    x0 = lt[k[b, i, LANE], L_X]
    return (f[b, v, X] - x0) - (f[b, i, X] - x0)


@_inline
def _desired_gap(f, b, j, k_):
    """IDMVehicle.desired_gap(ego j, front k_), velocities projected on j's direction."""
    cj, sj = np.cos(f[b, j, HEADING]), np.sin(f[b, j, HEADING])
    ck, sk = np.cos(f[b, k_, HEADING]), np.sin(f[b, k_, HEADING])
    vj, vk = f[b, j, SPEED], f[b, k_, SPEED]
    dv = (vj * cj - vk * ck) * cj + (vj * sj - vk * sk) * sj
    ab = -COMFORT_ACC_MAX * COMFORT_ACC_MIN
    return DISTANCE_WANTED + vj * TIME_WANTED + vj * dv / (2 * np.sqrt(ab))


@_inline
def _acceleration(f, k, b, i, j, front, lt, exact):
    """IDMVehicle.acceleration as vehicle i computes it (its DELTA) for vehicle j behind ``front`` (-1: None)."""
    if j < 0:
        return 0.0
    kind = k[b, j, KIND]
    if kind == OBSTACLE:  # a road object is no Vehicle
        return 0.0
    controlled = kind == IDM or kind == MDP
    target = f[b, j, TARGET_SPEED] if controlled else 0.0  # a plain Vehicle has no target speed
    target = _clip(target, 0.0, lt[k[b, j, LANE], L_LIMIT])
    acceleration = COMFORT_ACC_MAX * (
        1 - _power(max(f[b, j, SPEED], 0.0) / abs(_not_zero(target)), f[b, i, DELTA], exact)
    )
    if front >= 0:
        d = _lane_distance(f, k, b, j, front, lt)
        ratio = _desired_gap(f, b, j, front) / _not_zero(d)
        acceleration -= COMFORT_ACC_MAX * (_np_power(ratio, 2.0) if exact else np.power(ratio, 2))
    return acceleration


@_jit
def _mobil(f, k, b, n, i, lane, lt, li, exact):
    new_preceding, new_following = _neighbours(f, k, b, n, i, lane, lt, li)
    new_following_a = _acceleration(f, k, b, i, new_following, new_preceding, lt, exact)
    new_following_pred_a = _acceleration(f, k, b, i, new_following, i, lt, exact)
    if new_following_pred_a < -LANE_CHANGE_MAX_BRAKING_IMPOSED:
        return False
    old_preceding, old_following = _neighbours(f, k, b, n, i, k[b, i, LANE], lt, li)
    self_pred_a = _acceleration(f, k, b, i, i, new_preceding, lt, exact)
    self_a = _acceleration(f, k, b, i, i, old_preceding, lt, exact)
    old_following_a = _acceleration(f, k, b, i, old_following, i, lt, exact)
    old_following_pred_a = _acceleration(f, k, b, i, old_following, old_preceding, lt, exact)
    jerk = (
        self_pred_a
        - self_a
        + POLITENESS * (new_following_pred_a - new_following_a + old_following_pred_a - old_following_a)
    )
    return not jerk < LANE_CHANGE_MIN_ACC_GAIN


@_inline
def _merge_policy(f, k, b, n, i, lt, li, exact):
    """CorridorVehicle.change_lane_policy within MERGE_LOOKAHEAD of its lane's end: one lane towards the
    nearest lane of its road that goes on further, if that is safe for the new follower and for itself."""
    if not LANE_CHANGE_DELAY < f[b, i, TIMER]:
        return
    f[b, i, TIMER] = 0.0
    lane = k[b, i, LANE]
    end = lt[lane, L_ENDS_AT]
    here, first, lanes = li[lane, L_INDEX], li[lane, L_FIRST], li[lane, L_COUNT]
    goal = -1
    for g in range(lanes):  # min(goals, key=(abs(i - here), i))
        if lt[first + g, L_ENDS_AT] > end and (goal < 0 or abs(g - here) < abs(goal - here)):
            goal = g
    if goal < 0:
        return
    side = first + here + (1 if goal > here else -1)
    limit = LANE_CHANGE_MAX_BRAKING_IMPOSED if abs(f[b, i, SPEED]) >= 1 else MERGE_MAX_BRAKING_IMPOSED
    preceding, following = _neighbours(f, k, b, n, i, side, lt, li)
    if following >= 0 and _acceleration(f, k, b, i, following, i, lt, exact) < -limit:
        return
    if preceding >= 0 and (
        _lane_distance(f, k, b, i, preceding, lt) < LENGTH
        or _acceleration(f, k, b, i, i, preceding, lt, exact) < -limit
    ):
        return
    k[b, i, TARGET_LANE] = side


@_inline
def _change_lane_policy(f, k, b, n, i, lt, li, corridor, exact):
    lane, target = k[b, i, LANE], k[b, i, TARGET_LANE]
    if corridor and lane == target and not lt[lane, L_ENDS_AT] - f[b, i, X] > MERGE_LOOKAHEAD:
        _merge_policy(f, k, b, n, i, lt, li, exact)
        return
    if lane != target:
        if li[lane, L_SEGMENT] != li[target, L_SEGMENT]:  # on another road than its target: no abort
            return
        for v in range(n):
            if (
                v != i
                and k[b, v, LANE] != target
                and (k[b, v, KIND] == IDM or k[b, v, KIND] == MDP)
                and k[b, v, TARGET_LANE] == target
            ):
                d = _lane_distance(f, k, b, i, v, lt)
                d_star = _desired_gap(f, b, i, v)
                if 0 < d < d_star:
                    k[b, i, TARGET_LANE] = lane
                    break
        return
    if not LANE_CHANGE_DELAY < f[b, i, TIMER]:
        return
    f[b, i, TIMER] = 0.0
    index, first, lanes = li[lane, L_INDEX], li[lane, L_FIRST], li[lane, L_COUNT]
    for side in range(2):  # RoadNetwork.side_lanes: the lane to the left, then to the right
        candidate = index - 1 if side == 0 else index + 1
        if candidate < 0 or candidate > lanes - 1:
            continue
        candidate += first
        if not _reachable(f, b, i, candidate, lt, li):
            continue
        if abs(f[b, i, SPEED]) < 1:
            continue
        if _mobil(f, k, b, n, i, candidate, lt, li, exact):
            k[b, i, TARGET_LANE] = candidate


@_inline
def _steering_control(f, b, i, target_lane, lt, exact):
    """ControlledVehicle.steering_control towards the centre of ``target_lane`` (heading 0 everywhere)."""
    lateral = f[b, i, Y] - lt[target_lane, L_Y]
    speed = f[b, i, SPEED]
    lateral_speed_command = -KP_LATERAL * lateral
    heading_command = _arcsin(_clip(lateral_speed_command / _not_zero(speed), -1.0, 1.0), exact)
    heading_ref = 0.0 + _clip(heading_command, -PI / 4, PI / 4)
    heading_rate_command = KP_HEADING * _wrap_to_pi(heading_ref - f[b, i, HEADING])
    slip_angle = _arcsin(_clip(LENGTH / 2 / _not_zero(speed) * heading_rate_command, -1.0, 1.0), exact)
    steering_angle = _arctan(2 * _tan(slip_angle, exact), exact)
    return _clip(steering_angle, -MAX_STEERING_ANGLE, MAX_STEERING_ANGLE)


@_jit
def _next_lane(f, k, b, i, lt, li, errors):
    """RoadNetwork.next_lane from vehicle i's target lane, which it has come to the end of: on the next
    road (the road's one successor, which every route here follows) the same index if that road has as
    many lanes, else the first of its lanes closest to the vehicle's position projected on the lane's
    centre (none: the error flag, or the lane stays the target)."""
    target = k[b, i, TARGET_LANE]
    first = li[target, L_NEXT]
    if first == ROAD_END_REFUSED:
        errors[b] |= ROAD_ENDS
        return
    if first < 0:
        return
    count = li[first, L_COUNT]
    if count == li[target, L_COUNT]:
        k[b, i, TARGET_LANE] = first + li[target, L_INDEX]
        return
    s = f[b, i, X] - lt[target, L_X]
    px = (lt[target, L_X] + s * 1.0) + 0.0 * -0.0  # lane.position(long, 0)
    py = (lt[target, L_Y] + s * 0.0) + 0.0 * 1.0
    best, best_d = first, np.inf
    for q in range(first, first + count):
        sq, rq = px - lt[q, L_X], py - lt[q, L_Y]
        d = abs(rq) + max(sq - lt[q, L_LENGTH], 0.0) + max(0.0 - sq, 0.0)  # StraightLane.distance
        if d < best_d:
            best, best_d = q, d
    k[b, i, TARGET_LANE] = best


@_inline
def _follow_road(f, k, b, i, lt, li, errors):
    """ControlledVehicle.follow_road: past the end of its target lane (StraightLane.after_end) a vehicle
    targets the next lane."""
    target = k[b, i, TARGET_LANE]
    if f[b, i, X] - lt[target, L_X] > lt[target, L_LENGTH] - VEHICLE_LENGTH / 2:
        _next_lane(f, k, b, i, lt, li, errors)


@_jit
def _creep(f, k, b, n, i, lt, li, exact):
    """CorridorVehicle.act's addition: a car nearly stopped while it changes out of a lane that ends
    creeps forward while its lane has room ahead and the target lane lets it."""
    lane, target, speed = k[b, i, LANE], k[b, i, TARGET_LANE], f[b, i, SPEED]
    ahead = lt[lane, L_ENDS_AT] - f[b, i, X]
    if ahead > MERGE_LOOKAHEAD:
        return
    front, _ = _neighbours(f, k, b, n, i, lane, lt, li)
    room = _lane_distance(f, k, b, i, front, lt) if front >= 0 else ahead
    if room - LENGTH < CREEP_ROOM:
        return
    front, _ = _neighbours(f, k, b, n, i, target, lt, li)
    acceleration = _acceleration(f, k, b, i, i, front, lt, exact)
    f[b, i, ACC] = max(f[b, i, ACC], min(acceleration, CREEP_SPEED - speed))


@_inline
def _idm_act(f, k, b, n, i, lt, li, corridor, exact, errors):
    if k[b, i, CRASHED]:
        return
    _follow_road(f, k, b, i, lt, li, errors)
    _change_lane_policy(f, k, b, n, i, lt, li, corridor, exact)
    steering = _clip(
        _steering_control(f, b, i, k[b, i, TARGET_LANE], lt, exact), -MAX_STEERING_ANGLE, MAX_STEERING_ANGLE
    )
    front, _ = _neighbours(f, k, b, n, i, k[b, i, LANE], lt, li)
    acceleration = _acceleration(f, k, b, i, i, front, lt, exact)
    if k[b, i, LANE] != k[b, i, TARGET_LANE]:
        front, _ = _neighbours(f, k, b, n, i, k[b, i, TARGET_LANE], lt, li)
        target_acceleration = _acceleration(f, k, b, i, i, front, lt, exact)
        if target_acceleration < acceleration:
            acceleration = target_acceleration
    f[b, i, STEER] = steering
    f[b, i, ACC] = _clip(acceleration, -ACC_MAX, ACC_MAX)
    if corridor and k[b, i, LANE] != k[b, i, TARGET_LANE] and f[b, i, SPEED] < CREEP_SPEED:
        _creep(f, k, b, n, i, lt, li, exact)


@_inline
def _reachable(f, b, i, lane, lt, li):
    """StraightLane.is_reachable_from(vehicle i's position): never for a forbidden lane."""
    if li[lane, L_FORBIDDEN]:
        return False
    s, lat = f[b, i, X] - lt[lane, L_X], f[b, i, Y] - lt[lane, L_Y]
    return abs(lat) <= 2 * lt[lane, L_WIDTH] and 0 <= s < lt[lane, L_LENGTH] + VEHICLE_LENGTH


# --- the ego under meta-actions (highway_env.vehicle.controller.MDPVehicle) ----------------------------------


@_inline
def _speed_to_index(speed, speeds):
    x = (speed - speeds[0]) / (speeds[-1] - speeds[0])
    return int(_clip(np.rint(x * (speeds.size - 1)), 0, speeds.size - 1))


@_jit
def _meta_act(f, k, b, i, code, speeds, lt, li):
    """MDPVehicle.act(meta-action): a new target speed from the current speed, or a new target lane."""
    if code == FASTER or code == SLOWER:
        index = _speed_to_index(f[b, i, SPEED], speeds) + (1 if code == FASTER else -1)
        f[b, i, TARGET_SPEED] = speeds[min(max(index, 0), speeds.size - 1)]
    elif code == LANE_LEFT or code == LANE_RIGHT:
        target = k[b, i, TARGET_LANE]
        index = min(max(li[target, L_INDEX] + (1 if code == LANE_RIGHT else -1), 0), li[target, L_COUNT] - 1)
        lane = li[target, L_FIRST] + index
        if _reachable(f, b, i, lane, lt, li):
            k[b, i, TARGET_LANE] = lane


@_jit
def _mdp_act(f, k, b, i, lt, li, exact, errors):
    """ControlledVehicle.act(): follow the target lane's centre at the target speed."""
    _follow_road(f, k, b, i, lt, li, errors)
    f[b, i, STEER] = _clip(
        _steering_control(f, b, i, k[b, i, TARGET_LANE], lt, exact), -MAX_STEERING_ANGLE, MAX_STEERING_ANGLE
    )
    f[b, i, ACC] = KP_A * (f[b, i, TARGET_SPEED] - f[b, i, SPEED])


# --- kinematics and collisions (Vehicle.step, RoadObject.handle_collisions) ------------------------------


@_inline
def _vehicle_step(f, k, b, i, dt, lt, exact):
    if k[b, i, KIND] == IDM:
        f[b, i, TIMER] += dt
    speed = f[b, i, SPEED]
    if k[b, i, CRASHED]:
        f[b, i, STEER] = 0.0
        f[b, i, ACC] = -1.0 * speed
    if speed > f[b, i, VMAX]:
        limit = 1.0 * (f[b, i, VMAX] - speed)
        if limit < f[b, i, ACC]:
            f[b, i, ACC] = limit
    elif speed < f[b, i, VMIN]:
        limit = 1.0 * (f[b, i, VMIN] - speed)
        if limit > f[b, i, ACC]:
            f[b, i, ACC] = limit
    heading = f[b, i, HEADING]
    beta = _arctan(1 / 2 * _tan(f[b, i, STEER], exact), exact)
    f[b, i, X] += speed * np.cos(heading + beta) * dt
    f[b, i, Y] += speed * np.sin(heading + beta) * dt
    if k[b, i, HAS_IMPACT]:
        f[b, i, X] += f[b, i, IMPACT_X]
        f[b, i, Y] += f[b, i, IMPACT_Y]
        k[b, i, CRASHED] = 1
        k[b, i, HAS_IMPACT] = 0
    f[b, i, HEADING] = heading + speed * np.sin(beta) / (LENGTH / 2) * dt
    f[b, i, SPEED] = speed + f[b, i, ACC] * dt
    k[b, i, LANE] = _closest_lane(f[b, i, X], f[b, i, Y], f[b, i, HEADING], lt)


@_jit
def _polygon(f, k, b, i, out):
    """RoadObject.polygon: the rectangle's corners (closed: the first again at the end)."""
    c, s = np.cos(f[b, i, HEADING]), np.sin(f[b, i, HEADING])
    length, width = (OBJECT_LENGTH, OBJECT_WIDTH) if k[b, i, KIND] == OBSTACLE else (LENGTH, WIDTH)
    for p in range(4):
        px = -length / 2 if p < 2 else length / 2
        py = -width / 2 if p == 0 or p == 3 else width / 2
        out[p, 0] = c * px + -s * py + f[b, i, X]
        out[p, 1] = s * px + c * py + f[b, i, Y]
    out[4, 0], out[4, 1] = out[0, 0], out[0, 1]


@_jit
def _project(polygon, ax, ay):
    low = high = polygon[0, 0] * ax + polygon[0, 1] * ay
    for p in range(1, 5):
        projected = polygon[p, 0] * ax + polygon[p, 1] * ay
        if projected < low:
            low = projected
        if projected > high:
            high = projected
    return low, high


@_jit
def _interval_distance(min_a, max_a, min_b, max_b):
    return min_b - max_a if min_a < min_b else min_a - max_b


@_jit
def _polygons_intersecting(a, b_, dax, day, dbx, dby):
    """utils.are_polygons_intersecting: (intersecting, will intersect, translation x, translation y)."""
    intersecting = will_intersect = True
    min_distance = np.inf
    tax, tay = 0.0, 0.0
    cax = (((a[0, 0] + a[1, 0]) + a[2, 0]) + a[3, 0]) / 4
    cay = (((a[0, 1] + a[1, 1]) + a[2, 1]) + a[3, 1]) / 4
    cbx = (((b_[0, 0] + b_[1, 0]) + b_[2, 0]) + b_[3, 0]) / 4
    cby = (((b_[0, 1] + b_[1, 1]) + b_[2, 1]) + b_[3, 1]) / 4
    for which in range(2):
        polygon = a if which == 0 else b_
        for e in range(4):
            nx = -polygon[e + 1, 1] + polygon[e, 1]
            ny = polygon[e + 1, 0] - polygon[e, 0]
            norm = np.sqrt(nx * nx + ny * ny)
            nx, ny = nx / norm, ny / norm
            min_a, max_a = _project(a, nx, ny)
            min_b, max_b = _project(b_, nx, ny)
            if _interval_distance(min_a, max_a, min_b, max_b) > 0:
                intersecting = False
            velocity_projection = nx * (dax - dbx) + ny * (day - dby)
            if velocity_projection < 0:
                min_a += velocity_projection
            else:
                max_a += velocity_projection
            distance = _interval_distance(min_a, max_a, min_b, max_b)
            if distance > 0:
                will_intersect = False
            if not intersecting and not will_intersect:
                break
            if abs(distance) < min_distance:
                min_distance = abs(distance)
                if (cax - cbx) * nx + (cay - cby) * ny > 0:
                    tax, tay = nx, ny
                else:
                    tax, tay = -nx, -ny
    return intersecting, will_intersect, min_distance * tax, min_distance * tay


@_jit
def _handle_collisions(f, k, b, i, j, dt, pa, pb):
    """RoadObject.handle_collisions of i with j, past its checks of who checks and of the distance (in
    :func:`_simulate`)."""
    _polygon(f, k, b, i, pa)
    _polygon(f, k, b, j, pb)
    si, sj = f[b, i, SPEED], f[b, j, SPEED]
    intersecting, will_intersect, tx, ty = _polygons_intersecting(
        pa,
        pb,
        si * np.cos(f[b, i, HEADING]) * dt,
        si * np.sin(f[b, i, HEADING]) * dt,
        sj * np.cos(f[b, j, HEADING]) * dt,
        sj * np.sin(f[b, j, HEADING]) * dt,
    )
    if will_intersect:
        if k[b, j, KIND] == OBSTACLE:  # the vehicle takes the whole push
            f[b, i, IMPACT_X], f[b, i, IMPACT_Y] = tx, ty
            k[b, i, HAS_IMPACT] = 1
        else:
            f[b, i, IMPACT_X], f[b, i, IMPACT_Y] = tx / 2, ty / 2
            f[b, j, IMPACT_X], f[b, j, IMPACT_Y] = -tx / 2, -ty / 2
            k[b, i, HAS_IMPACT] = k[b, j, HAS_IMPACT] = 1
    if intersecting:
        k[b, i, CRASHED] = k[b, j, CRASHED] = 1


@_inline
def _simulate_roads(
    f, k, count, ego, actions, meta, speeds, frames, dt, lt, li, objects, corridor, exact, active, errors
):
    """AbstractEnv._simulate for every active environment: the ego's action at the first frame (the
    controls ``actions``, or the meta-action ``meta`` with the target ``speeds``), then ``frames`` times
    Road.act and Road.step; the last ``objects`` slots of each road are its road objects. ``exact``
    calls numpy's own loops for tan & co (both constants in each of the two kernels below)."""
    pa = np.empty((5, 2))
    pb = np.empty((5, 2))
    checkers = np.empty(f.shape[1], dtype=np.int64)
    for b in range(f.shape[0]):
        if not active[b]:
            continue
        n, e = count[b], ego[b]
        nv = n - objects
        if meta[b] >= 0:
            _follow_road(f, k, b, e, lt, li, errors)
            _meta_act(f, k, b, e, meta[b], speeds, lt, li)
        else:
            f[b, e, ACC] = actions[b, 0]
            f[b, e, STEER] = actions[b, 1]
        for _ in range(frames):
            for i in range(nv):
                if k[b, i, KIND] == IDM:
                    _idm_act(f, k, b, n, i, lt, li, corridor, exact, errors)
                elif k[b, i, KIND] == MDP:
                    _mdp_act(f, k, b, i, lt, li, exact, errors)
            for i in range(nv):
                _vehicle_step(f, k, b, i, dt, lt, exact)
            checking = 0  # the slots that check collisions, in order: the only partners of those that do not
            for j in range(n):
                if k[b, j, CHECKS]:
                    checkers[checking] = j
                    checking += 1
            for i in range(nv):  # each vehicle with the vehicles after it, then with the road objects
                checks = k[b, i, CHECKS] != 0
                first = 0
                while first < checking and checkers[first] <= i:
                    first += 1
                for q in range(i + 1 if checks else first, n if checks else checking):
                    j = q if checks else checkers[q]
                    dx, dy = f[b, j, X] - f[b, i, X], f[b, j, Y] - f[b, i, Y]
                    reach = (DIAGONAL + (OBJECT_DIAGONAL if j >= nv else DIAGONAL)) / 2  # j >= nv: an object
                    if np.sqrt(dx * dx + dy * dy) > reach + f[b, i, SPEED] * dt:
                        continue
                    _handle_collisions(f, k, b, i, j, dt, pa, pb)


@_jit
def _simulate(f, k, count, ego, actions, meta, speeds, frames, dt, lt, li, objects, active, errors):
    """:func:`_simulate_roads` for the highways: IDMVehicle traffic, numba's tan & co."""
    _simulate_roads(f, k, count, ego, actions, meta, speeds, frames, dt, lt, li, objects, False, False, active, errors)


@_jit
def _simulate_corridor(f, k, count, ego, actions, meta, speeds, frames, dt, lt, li, objects, active, errors):
    """:func:`_simulate_roads` for the corridor: CorridorVehicle traffic, numpy's own tan & co."""
    _simulate_roads(f, k, count, ego, actions, meta, speeds, frames, dt, lt, li, objects, True, True, active, errors)


# --- the Kinematics observation (KinematicObservation.observe) -------------------------------------------


@_jit
def _row(f, k, b, v, lt, out):
    """Vehicle.to_dict of vehicle v in FEATURES' order."""
    h, speed = f[b, v, HEADING], f[b, v, SPEED]
    c, s = np.cos(h), np.sin(h)
    out[0] = 1.0
    out[1] = f[b, v, X]
    out[2] = f[b, v, Y]
    out[3] = speed * c
    out[4] = speed * s
    out[5] = h
    if k[b, v, KIND] == OBSTACLE:  # RoadObject.to_dict: no velocity, no heading (NaN in the observation)
        out[3] = out[4] = 0.0
        out[5] = np.nan
    out[6] = c
    out[7] = s
    out[8] = 0.0
    out[9] = 0.0
    out[10] = f[b, v, X] - lt[k[b, v, LANE], L_X]
    out[11] = f[b, v, Y] - lt[k[b, v, LANE], L_Y]
    out[12] = _wrap_to_pi(h - 0.0)


@_jit
def _observe(f, k, count, ego, lt, rows, columns, scaled, low, high, clip, see_behind, out):
    """The Kinematics observation of every environment's ego into ``out`` (B, rows, len(columns))."""
    full = np.empty(len(FEATURES))
    origin = np.empty(len(FEATURES))
    keys = np.empty(count.max() if count.size else 0)
    order = np.empty(count.max() if count.size else 0, dtype=np.int64)
    for b in range(f.shape[0]):
        n, e = count[b], ego[b]
        out[b] = 0.0
        _row(f, k, b, e, lt, origin)
        for c in range(len(columns)):
            out[b, 0, c] = origin[columns[c]]
        m = 0
        for v in range(n):  # close_objects_to: within the perception distance, then sorted (stable)
            if v == e:
                continue
            dx, dy = f[b, v, X] - f[b, e, X], f[b, v, Y] - f[b, e, Y]
            if not np.sqrt(dx * dx + dy * dy) < PERCEPTION_DISTANCE:
                continue
            along = _lane_distance(f, k, b, e, v, lt)
            if (not see_behind or k[b, v, KIND] == OBSTACLE) and not -2 * LENGTH < along:
                continue
            key = abs(along)
            p = m
            while p > 0 and keys[p - 1] > key:
                keys[p], order[p] = keys[p - 1], order[p - 1]
                p -= 1
            keys[p], order[p] = key, v
            m += 1
        for r in range(min(m, rows - 1)):
            _row(f, k, b, order[r], lt, full)
            for q in range(1, 5):
                full[q] -= origin[q]
            for c in range(len(columns)):
                out[b, r + 1, c] = full[columns[c]]
        for r in range(min(m, rows - 1) + 1):
            for c in range(len(columns)):
                if scaled[c]:
                    value = -1 + (out[b, r, c] - low[c]) * (1 - -1) / (high[c] - low[c])
                    out[b, r, c] = _clip(value, -1.0, 1.0) if clip else value


@_jit
def _tactical(
    f,
    k,
    ego,
    lt,
    li,
    active,
    dt,
    duration,
    rewards,
    forward,
    crashed,
    offroad,
    corridor,
    route,
    continues,
    length,
    progress_share,
):
    """TacticalReward's terms for every active environment's ego; on the corridor first CorridorEnv.step's
    route bookkeeping (``route``, with ``continues[segment, index]``: that lane goes on to the next
    segment) and its share of the route driven into ``progress_share``."""
    for b in range(f.shape[0]):
        if not active[b]:
            continue
        e = ego[b]
        lane = k[b, e, LANE]
        if corridor:
            segment = li[lane, L_SEGMENT]
            if segment > route[b, SEGMENT]:
                last = route[b, LAST_LANE]
                if not (last < continues.shape[1] and continues[route[b, SEGMENT], last]):
                    route[b, MISSED] = 1
                route[b, SEGMENT] = segment
            route[b, LAST_LANE] = li[lane, L_INDEX]
            if f[b, e, X] >= length - END_MARGIN:
                route[b, COMPLETED] = not route[b, MISSED]
            progress_share[b] = min(f[b, e, X], length) / length
        speed, h = f[b, e, SPEED], f[b, e, HEADING]
        forward[b] = speed * np.cos(h) * 1.0 + speed * np.sin(h) * 0.0
        on, _ = _on_lane(f, b, e, lt, lane, 0.0)
        crashed[b] = k[b, e, CRASHED] != 0
        offroad[b] = not on and not (corridor and route[b, COMPLETED])
        progress = _clip(forward[b] / lt[lane, L_LIMIT], -1.0, 1.0) * dt / duration
        rewards[b, 0] = progress
        rewards[b, 1] = -2.0 if crashed[b] else 0.0
        rewards[b, 2] = -2.0 if offroad[b] and not crashed[b] else 0.0


# --- initial states (Vehicle.create_random with numpy's Generator, draw for draw) -------------------------

MASK32 = np.uint64(0xFFFFFFFF)


@_jit
def _next64(words, pos, b, errors):
    if pos[b] >= words.shape[1]:
        errors[b] |= RNG_SHORT
        return np.uint64(0)
    w = words[b, pos[b]]
    pos[b] += 1
    return w


@_jit
def _uniform(words, pos, b, errors, low, high):
    """Generator.uniform(low, high): low + (high - low) * next_double (PCG64's 53-bit double)."""
    return low + (high - low) * ((_next64(words, pos, b, errors) >> np.uint64(11)) * (1.0 / 9007199254740992.0))


@_jit
def _next_uint32(words, pos, has32, u32, b, errors):
    if has32[b]:
        has32[b] = 0
        return u32[b]
    w = _next64(words, pos, b, errors)
    has32[b] = 1
    u32[b] = w >> np.uint64(32)
    return w & MASK32


@_jit
def _integers(words, pos, has32, u32, b, errors, n):
    """Generator.integers(0, n) (and Generator.choice(n)) for 1 <= n < 2**32: Lemire's bounded 32-bit draw."""
    rng = np.uint64(n - 1)
    if rng == 0:
        return 0
    excl = rng + np.uint64(1)
    m = _next_uint32(words, pos, has32, u32, b, errors) * excl
    leftover = m & MASK32
    if leftover < excl:
        threshold = (MASK32 - rng) % excl
        while leftover < threshold:
            m = _next_uint32(words, pos, has32, u32, b, errors) * excl
            leftover = m & MASK32
    return np.int64(m >> np.uint64(32))


@_jit
def _create(
    f, k, words, pos, has32, u32, b, i, errors, kind, speed, lane_id, spacing, lt, exp_lanes, checks, vmin, vmax
):
    """Vehicle.create_random as vehicle i on the one road of a one-segment network (its _from and _to
    draws take no numbers: one node each)."""
    lanes = lt.shape[0]
    lane = lane_id if lane_id >= 0 else _integers(words, pos, has32, u32, b, errors, lanes)
    limit = lt[lane, L_LIMIT]
    if speed < 0:
        speed = _uniform(words, pos, b, errors, 0.7 * limit, 0.8 * limit)
    default_spacing = 12 + 1.0 * speed
    offset = spacing * default_spacing * exp_lanes
    if i > 0:
        x0 = f[b, 0, X] - lt[lane, L_X]
        for v in range(1, i):
            if f[b, v, X] - lt[lane, L_X] > x0:
                x0 = f[b, v, X] - lt[lane, L_X]
    else:
        x0 = 3 * offset
    x0 += offset * _uniform(words, pos, b, errors, 0.9, 1.1)
    x = (lt[lane, L_X] + x0 * 1.0) + 0.0 * -0.0
    y = (lt[lane, L_Y] + x0 * 0.0) + 0.0 * 1.0
    f[b, i, X], f[b, i, Y], f[b, i, SPEED] = x, y, speed
    k[b, i, LANE] = k[b, i, TARGET_LANE] = _closest_lane(x, y, 0.0, lt)
    k[b, i, KIND] = kind
    k[b, i, CHECKS] = checks
    f[b, i, VMIN], f[b, i, VMAX] = vmin, vmax
    if kind == IDM:
        f[b, i, TARGET_SPEED] = speed
        f[b, i, TIMER] = ((x0 + y) * PI) % LANE_CHANGE_DELAY
        f[b, i, DELTA] = _uniform(words, pos, b, errors, DELTA_LOW, DELTA_HIGH)  # randomize_behavior


@_jit
def _draw_vehicles(
    f,
    k,
    count,
    ego,
    words,
    pos,
    has32,
    u32,
    envs,
    lt,
    vehicles_count,
    behind,
    spacing,
    ego_spacing,
    initial_lane,
    exp_lanes,
    traffic_checks,
    ego_vmin,
    ego_vmax,
    errors,
):
    for b in envs:
        f[b] = 0.0
        k[b] = 0
        errors[b] = 0
        i = 0
        for _ in range(behind):
            _create(
                f,
                k,
                words,
                pos,
                has32,
                u32,
                b,
                i,
                errors,
                IDM,
                -1.0,
                -1,
                spacing,
                lt,
                exp_lanes,
                traffic_checks,
                MIN_SPEED,
                MAX_SPEED,
            )
            i += 1
        _create(
            f,
            k,
            words,
            pos,
            has32,
            u32,
            b,
            i,
            errors,
            EGO,
            25.0,
            initial_lane,
            ego_spacing,
            lt,
            exp_lanes,
            1,
            ego_vmin,
            ego_vmax,
        )
        ego[b] = i
        i += 1
        for _ in range(vehicles_count - behind):
            _create(
                f,
                k,
                words,
                pos,
                has32,
                u32,
                b,
                i,
                errors,
                IDM,
                -1.0,
                -1,
                spacing,
                lt,
                exp_lanes,
                traffic_checks,
                MIN_SPEED,
                MAX_SPEED,
            )
            i += 1
        count[b] = i


@_jit
def _lane_at(words, pos, has32, u32, b, errors, starts, ends, first, lanes, s, lane_id):
    """CorridorEnv._lane_at: the lane (a random one when ``lane_id`` < 0) of the segment at corridor
    position s, and the position along it."""
    segment = min(np.searchsorted(ends, s, side="right"), ends.size - 1)
    count = lanes[segment]
    index = _integers(words, pos, has32, u32, b, errors, count) if lane_id < 0 else min(lane_id, count - 1)
    return first[segment] + index, s - starts[segment]


@_jit
def _place(f, k, b, i, lt, lane, along):
    """A vehicle at lane.position(along, 0) with the lane's heading (0), on its closest lane."""
    x = (lt[lane, L_X] + along * 1.0) + 0.0 * -0.0
    y = (lt[lane, L_Y] + along * 0.0) + 0.0 * 1.0
    f[b, i, X], f[b, i, Y], f[b, i, HEADING] = x, y, 0.0
    k[b, i, LANE] = _closest_lane(x, y, 0.0, lt)


@_jit
def _draw_corridor(
    f,
    k,
    count,
    ego,
    words,
    pos,
    has32,
    u32,
    envs,
    lt,
    li,
    starts,
    ends,
    first,
    lanes,
    length,
    vehicles_count,
    behind,
    spacing,
    ego_spacing,
    initial_lane,
    exp_lanes,
    ego_vmin,
    ego_vmax,
    objects,
    route,
    errors,
):
    """CorridorEnv._make_vehicles draw for draw: the speeds, the gaps (``behind`` of the traffic before the
    ego), the ego's lane, then each car's lane and IDM exponent; the road objects after the vehicles."""
    limit0 = lt[first[0], L_LIMIT]
    speeds = np.empty(vehicles_count)
    positions = np.empty(vehicles_count)
    for b in envs:
        f[b] = 0.0
        k[b] = 0
        errors[b] = 0
        for v in range(vehicles_count):
            speeds[v] = _uniform(words, pos, b, errors, 0.7, 0.8) * limit0
        s = 10.0
        for v in range(behind):
            positions[v] = s
            s += spacing * (12 + speeds[v]) * exp_lanes * _uniform(words, pos, b, errors, 0.9, 1.1)
        ego_s = s
        s += ego_spacing * (12 + 25.0) * exp_lanes * _uniform(words, pos, b, errors, 0.9, 1.1)
        lane, along = _lane_at(words, pos, has32, u32, b, errors, starts, ends, first, lanes, ego_s, initial_lane)
        _place(f, k, b, 0, lt, lane, along)
        f[b, 0, SPEED] = min(25.0, 0.9 * lt[lane, L_LIMIT])
        f[b, 0, VMIN], f[b, 0, VMAX] = ego_vmin, ego_vmax
        k[b, 0, TARGET_LANE] = k[b, 0, LANE]
        k[b, 0, KIND], k[b, 0, CHECKS] = EGO, 1
        ego[b] = 0
        for v in range(behind, vehicles_count):
            positions[v] = s
            s += spacing * (12 + speeds[v]) * exp_lanes * _uniform(words, pos, b, errors, 0.9, 1.1)
        i = 1
        for v in range(vehicles_count):
            if positions[v] >= length - 20:
                continue
            lane, along = _lane_at(words, pos, has32, u32, b, errors, starts, ends, first, lanes, positions[v], -1)
            _place(f, k, b, i, lt, lane, along)
            limit = lt[lane, L_LIMIT]
            f[b, i, SPEED] = min(speeds[v], limit)
            f[b, i, TARGET_SPEED] = limit
            k[b, i, TARGET_LANE] = lane
            f[b, i, TIMER] = ((f[b, i, X] + f[b, i, Y]) * PI) % LANE_CHANGE_DELAY
            f[b, i, DELTA] = _uniform(words, pos, b, errors, DELTA_LOW, DELTA_HIGH)  # randomize_behavior
            f[b, i, VMIN], f[b, i, VMAX] = CORRIDOR_MIN_SPEED, MAX_SPEED
            k[b, i, KIND], k[b, i, CHECKS] = IDM, 0
            i += 1
        for o in range(objects.shape[0]):
            f[b, i + o, X], f[b, i + o, Y] = objects[o, 0], objects[o, 1]
            k[b, i + o, LANE] = np.int64(objects[o, 2])
            k[b, i + o, KIND], k[b, i + o, CHECKS] = OBSTACLE, 1
        count[b] = i + objects.shape[0]
        route[b, SEGMENT], route[b, LAST_LANE] = li[k[b, 0, LANE], L_SEGMENT], li[k[b, 0, LANE], L_INDEX]
        route[b, MISSED] = route[b, COMPLETED] = 0


# --- the scenario: what the simulator models --------------------------------------------------------------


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
    import gymnasium as gym

    from navtactic.highway.envs import register
    from navtactic.highway.scenarios import resolved_config, scenario

    s = scenario(name)
    register()
    entry = gym.registry[s.env_id].entry_point
    if isinstance(entry, str):
        import importlib

        module, _, attr = entry.partition(":")
        entry = getattr(importlib.import_module(module), attr)
    config = entry.default_config()
    from highway_env import utils

    utils.update_config(config, resolved_config(name, overrides))
    return s.env_id, config


# --- the lane table -----------------------------------------------------------------------------------------


def lane_tables(network, connected: bool, road_end: int) -> tuple[np.ndarray, np.ndarray, dict]:
    """The float and integer lane tables (columns ``L_*``) of a highway-env road network whose roads are
    straight lanes along x laid one after the other (each road's one successor is the next road), read
    from its own lanes so that every figure is highway-env's; and each lane index's row. ``connected``:
    the neighbour search adds the connected lanes (``neighbour_vehicles_connected_lanes``); ``road_end``:
    :data:`ROAD_END_STAYS` or :data:`ROAD_END_REFUSED` for the lanes of the last road."""
    from highway_env.road.lane import StraightLane

    roads = [(_from, _to) for _from, to in network.graph.items() for _to in to]
    rows: dict = {}
    first: dict = {}
    for _from, _to in roads:
        first[(_from, _to)] = len(rows)
        for i, lane in enumerate(network.graph[_from][_to]):
            if (
                not isinstance(lane, StraightLane)
                or lane.direction[0] != 1.0
                or lane.direction[1] != 0.0
                or lane.direction_lateral[0] != 0.0
                or lane.direction_lateral[1] != 1.0
            ):
                raise NavtacticError("the batched simulator models straight lanes along x only.")
            rows[(_from, _to, i)] = len(rows)
    lt = np.zeros((len(rows), NLF))
    li = np.zeros((len(rows), NLI), dtype=np.int64)
    for r, (_from, _to) in enumerate(roads):
        lanes = network.graph[_from][_to]
        successors = list(network.graph.get(_to, {}))
        if len(successors) > 1:
            raise NavtacticError("the batched simulator models roads with one successor each.")
        predecessors = [(f_, _from) for f_, to in network.graph.items() if _from in to]
        for i, lane in enumerate(lanes):
            q = rows[(_from, _to, i)]
            limit = np.nan if lane.speed_limit is None else lane.speed_limit
            lt[q] = (lane.start[1], lane.start[0], lane.length, limit, lane.width, getattr(lane, "ends_at", np.inf))
            li[q, L_SEGMENT], li[q, L_INDEX], li[q, L_FIRST], li[q, L_COUNT] = r, i, first[(_from, _to)], len(lanes)
            li[q, L_FORBIDDEN] = bool(lane.forbidden)
            li[q, L_NEXT] = first[(_to, successors[0])] if successors else road_end
            li[q, L_SEARCH_NEXT] = li[q, L_SEARCH_PREV] = -1
            if connected:
                for road in [(_to, t) for t in successors]:
                    n = len(network.graph[road[0]][road[1]])
                    if n:
                        li[q, L_SEARCH_NEXT] = first[road] + (i if i < n else 0)
                for road in predecessors:
                    n = len(network.graph[road[0]][road[1]])
                    if n:
                        li[q, L_SEARCH_PREV] = first[road] + (i if i < n else 0)
                if len(predecessors) > 1:
                    raise NavtacticError("the batched simulator models roads with one predecessor each.")
    if np.isnan(lt[:, L_LIMIT]).any():
        raise NavtacticError("the batched simulator models lanes with speed limits only.")
    return lt, li, rows


# --- the simulator -----------------------------------------------------------------------------------------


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
        self.bitgens: list[np.random.PCG64 | None] = [None] * num_envs
        self.words = np.zeros((num_envs, max(1024, 20 * n + 256)), dtype=np.uint64)
        """Each environment's next raw 64-bit outputs of its PCG64, drawn into as numpy's Generator would."""
        self.word_pos = np.full(num_envs, self.words.shape[1], dtype=np.int64)
        self.has_uint32 = np.zeros(num_envs, dtype=np.int64)
        self.uint32 = np.zeros(num_envs, dtype=np.uint64)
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
        if self.meta_codes is not None:
            self.action_table = None
            self.single_action_space = gym.spaces.Discrete(len(self.meta_codes))
        elif a["type"] == "DiscreteAction":
            per_axis = int(a.get("actions_per_axis", 3))
            axes = np.linspace(box.low, box.high, per_axis).T
            self.action_table = np.array(list(itertools.product(*axes)))
            self.single_action_space = gym.spaces.Discrete(per_axis**2)
        else:
            self.action_table = None
            self.single_action_space = box
        self.single_observation_space = gym.spaces.Box(
            -np.inf, np.inf, shape=(self.rows, len(self.features)), dtype=np.float32
        )

    def meta(self, actions) -> np.ndarray:
        """Each environment's meta-action code (:data:`META_CODES`), or -1 for all when actions are controls."""
        if self.meta_codes is None:
            return np.full(self.num_envs, -1, dtype=np.int64)
        index = np.asarray(actions).astype(np.int64).reshape(self.num_envs)
        if ((index < 0) | (index >= len(self.meta_codes))).any():
            raise NavtacticError(
                f"meta-actions are 0 to {len(self.meta_codes) - 1}, not {index.min()} to {index.max()}."
            )
        return self.meta_codes[index]

    def controls(self, actions) -> np.ndarray:
        """(acceleration, steering) of each environment's action, as ContinuousAction.get_action gives them
        (with the action's own dtype: float32 actions are mapped in float32, as highway-env maps them);
        zeros under meta-actions, whose controls the ego's controllers compute at every frame."""
        if self.meta_codes is not None:
            return np.zeros((self.num_envs, 2))
        actions = np.asarray(actions)
        if self.action_table is not None:
            actions = self.action_table[actions.astype(np.int64).reshape(self.num_envs)]
        actions = actions.reshape(self.num_envs, 2)
        if not np.all(np.isfinite(actions)):
            raise NavtacticError("continuous actions must be finite (got NaN or infinity).")
        if self.action_clip:
            actions = np.clip(actions, -1, 1)
        out = np.empty((self.num_envs, 2))
        for axis, (low, high) in enumerate((self.acceleration_range, self.steering_range)):
            out[:, axis] = low + (actions[:, axis] - -1) * (high - low) / (1 - -1)
        return out

    # resets
    def reset(self, seed: int | list[int] | None = None) -> np.ndarray:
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
                self.words[b, left:] = self.bitgens[b].random_raw(self.words.shape[1] - left)
                self.word_pos[b] = 0
        initial = -1 if sp.initial_lane_id is None else int(sp.initial_lane_id)
        if sp.corridor:
            _draw_corridor(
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
            _draw_vehicles(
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
        if (self.errors[envs] & RNG_SHORT).any():
            raise NavtacticError("the simulator ran out of buffered random numbers while drawing a road.")
        if self.meta_codes is not None:  # the action type's vehicle_class: MDPVehicle(road, position, heading, speed)
            e = self.ego[envs]
            speed = self.f[envs, e, SPEED]
            ts = self.target_speeds
            index = np.clip(np.round((speed - ts[0]) / (ts[-1] - ts[0]) * (ts.size - 1)), 0, ts.size - 1)
            self.f[envs, e, TARGET_SPEED] = ts[index.astype(np.int64)]
            self.k[envs, e, KIND] = MDP
        self.time[envs] = 0.0
        self.steps[envs] = 0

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
        self.time[b] = env.unwrapped.time
        self.steps[b] = getattr(env, "steps", 0)
        self.errors[b] = 0

    def forward_speed(self) -> np.ndarray:
        """Each ego's velocity along its lane [m/s] (TacticalReward.forward_speed)."""
        e = self.f[np.arange(self.num_envs), self.ego]
        return e[:, SPEED] * np.cos(e[:, HEADING]) * 1.0 + e[:, SPEED] * np.sin(e[:, HEADING]) * 0.0

    STATE = ("f", "k", "count", "ego", "time", "steps", "words", "word_pos", "has_uint32", "uint32", "route")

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
                arrays = {name: data[name] for name in self.STATE if name != "route" or name in data.files}
                states = json.loads(str(data["bitgens"]))
        except (OSError, ValueError, KeyError) as exc:
            raise NavtacticError(f"the simulator state {path} cannot be read ({type(exc).__name__}).") from None
        for name, values in arrays.items():
            if getattr(self, name).shape != values.shape:
                raise NavtacticError(f"the simulator state {path} is of another batch or scenario.")
        for name, values in arrays.items():
            getattr(self, name)[...] = values
        for b, state in enumerate(states):
            if state is None:
                self.bitgens[b] = None
            else:
                self.bitgens[b] = np.random.PCG64()
                self.bitgens[b].state = state

    # stepping
    def observe(self) -> np.ndarray:
        _observe(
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
        return self._obs.astype(np.float32)

    def step(self, actions, autoreset: bool = True, active: np.ndarray | None = None):
        """One policy step of every environment (or of the ``active`` ones; the others stand still):
        (obs, rewards, terminated, truncated, info), where info holds arrays (``rewards`` (B, 3): progress,
        collision, offroad; ``forward_speed``; ``progress_m``; ``crashed``; ``offroad``; on the corridor
        ``route_completed``, ``missed_lane`` and ``route_progress``) and, with
        ``autoreset``, ``final_obs`` (the last observation of every environment, before the resets of those
        that ended)."""
        controls, meta = self.controls(actions), self.meta(actions)
        active = np.ones(self.num_envs, dtype=np.bool_) if active is None else np.asarray(active, dtype=np.bool_)
        sp = self.spec
        self.time[active] += 1 / sp.policy_frequency
        simulate = _simulate_corridor if sp.corridor else _simulate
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
            active,
            self.errors,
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
        _tactical(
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


__all__ = [
    "BatchedHighway",
    "FEATURES",
    "MODELLED",
    "SIMULATORS",
    "Spec",
    "check_simulator",
    "spec_for",
    "stock_config",
]
