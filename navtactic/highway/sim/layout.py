"""The batched simulator's arrays and constants: highway-env's constants read from its classes, the
columns of the vehicle state and of the lane tables, slot kinds and codes, and how its kernels are
compiled (numba, cached, see :class:`PackageCacheLocator`)."""

from __future__ import annotations

import functools
import hashlib
import re
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Obstacle
from numba import njit
from numba.core import caching

from navtactic.highway import corridor
from navtactic.highway.corridor import CorridorEnv, CorridorVehicle

if TYPE_CHECKING:  # the mixin below is put on numba's locators: checked as one, a plain object at run time
    from numba.core.caching import _CacheLocator as _LocatorBase
else:
    _LocatorBase = object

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
P_TIME_WANTED, P_DISTANCE_WANTED, P_POLITENESS, P_MIN_GAIN, P_TARGET_SHARE = range(5)
NP = 5
"""Columns of a row of IDM+MOBIL's parameters (the simulator's ``idm_params``, row 0 the traffic's, row 1 the
ego's IDM+MOBIL's): IDMVehicle's TIME_WANTED [s], DISTANCE_WANTED [m], POLITENESS and LANE_CHANGE_MIN_ACC_GAIN
[m/s²], and the target speed as a share of the lane's speed limit (the ego's only; the traffic has its own)."""
TRAFFIC_IDM = (TIME_WANTED, DISTANCE_WANTED, POLITENESS, LANE_CHANGE_MIN_ACC_GAIN, 1.0)
"""highway-env's IDMVehicle's parameters as a row of ``idm_params``."""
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


ROAD_ENDS = 1
"""Error flag: a vehicle reached the end of the 10 km road, where highway-env would look for a next lane."""
RNG_SHORT = 2
"""Error flag: a road's draws needed more buffered random numbers than there were."""


# --- compiling the kernels -----------------------------------------------------------------------------------

PACKAGE = Path(__file__).resolve().parent


def sources() -> list[Path]:
    """The files whose code or constants the kernels compile in: the modules of this package that compile
    code (a ``@jit`` or ``@inline`` function, or this one) and :mod:`navtactic.highway.corridor` (the
    corridor's driver constants)."""
    kernels = re.compile(r"^@(jit|inline)\b|\bnjit\(", re.MULTILINE)
    modules = [path for path in sorted(PACKAGE.glob("*.py")) if kernels.search(path.read_text())]
    return [*modules, Path(corridor.__file__).resolve()]


def source_stamp(paths: list[Path]) -> str:
    """A digest of the contents of ``paths`` (re-read only when a file's time or size changes)."""
    digest = hashlib.sha256()
    for path in paths:
        st = path.stat()
        digest.update(path.name.encode() + b"\0" + _file_digest(str(path), st.st_mtime_ns, st.st_size))
    return digest.hexdigest()


@functools.lru_cache(maxsize=64)
def _file_digest(path: str, mtime_ns: int, size: int) -> bytes:
    return hashlib.sha256(Path(path).read_bytes()).digest()


class PackageCacheLocator(_LocatorBase):
    """numba's cache locators for this package's kernels, with the stamp of every file they compile in.

    numba's cache keeps a compiled function until its own source file changes; a kernel here compiles in
    functions and constants of other modules (the kinematics calls the drivers, which call the road's
    geometry), whose changes it would not see. So a kernel's cache entry is stamped with
    :func:`source_stamp` of :func:`sources`: a change to any of them recompiles every kernel.
    """

    @classmethod
    def from_function(cls, py_func: Callable, py_file: str) -> PackageCacheLocator | None:
        if Path(py_file).resolve().parent != PACKAGE:
            return None
        return super().from_function(py_func, py_file)

    def get_source_stamp(self) -> str:
        return source_stamp(sources())


def _locators() -> list[type[PackageCacheLocator]]:
    """:class:`PackageCacheLocator` on each of numba's own file-backed locators, in numba's order (older
    numba versions name them with a leading underscore)."""
    names = ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
    bases = [getattr(caching, name, None) or getattr(caching, f"_{name}", None) for name in names]
    return [type(f"Package{b.__name__}", (PackageCacheLocator, b), {"__module__": __name__}) for b in bases if b]


def _install_locators() -> None:
    impl = caching.CompileResultCacheImpl
    if not any(issubclass(c, PackageCacheLocator) for c in impl._locator_classes):
        impl._locator_classes = [*_locators(), *impl._locator_classes]


_install_locators()

jit = njit(cache=True, error_model="numpy")
inline = njit(cache=True, error_model="numpy", inline="always")
"""numba's compiled functions, with numpy's floating-point errors (a division by zero gives inf, as
highway-env's numpy scalars do, instead of raising)."""
