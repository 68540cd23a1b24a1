"""The batched highway simulator: B highway-env scenarios stepped at once in numba, with highway-env's dynamics.

:class:`~navtactic.highway.sim.simulator.BatchedHighway` keeps every vehicle of B roads in arrays and steps
them in compiled loops that follow highway-env 1.12's own code line by line, in its order and with its tie
rules. A road is a lane table (:func:`~navtactic.highway.sim.road.lane_tables`, read from highway-env's own
lanes): per lane its segment and index in it, its start, length, width and speed limit, whether it is
forbidden, where it ends if followed, the road ``next_lane`` leads to and the lanes the connected-lanes
neighbour search adds. The straight highways (``highway``, ``highway-fast``) are the one-segment case; the
corridor (``navtactic/Corridor-v0``) is a route's segments laid end to end along x, with lanes that end at a
``LaneObstacle``.

- traffic is highway-env's ``IDMVehicle``: IDM with its randomised exponent, MOBIL lane changes with the
  lane-change timer, politeness and the abort when another vehicle heads for the same lane, the lateral and
  heading controllers of ``ControlledVehicle`` (``follow_road`` onto the next segment's lane), the kinematic
  bicycle model of ``Vehicle``; on the corridor navtactic's ``CorridorVehicle`` on top (the mandatory merge
  towards a lane that goes on within ``MERGE_LOOKAHEAD`` of its lane's end, creeping, ``MIN_SPEED = 0``;
  the ego's IDM+MOBIL keeps to its route's lanes, ``route_lanes``), with neighbours searched across segment
  boundaries;
- the ego is highway-env's ``Vehicle`` driven by ``ContinuousAction`` (or its quantized ``DiscreteAction``),
  with the speed range of the scenario's action config, or its ``MDPVehicle`` driven by
  ``DiscreteMetaAction`` (lane changes and target speeds, tracked by ``ControlledVehicle``'s controllers at
  every frame);
- collisions are highway-env's (the distance pre-check, the rectangle test with the next step's
  displacement, the impact that pushes both vehicles apart, or the vehicle alone off an obstacle), for the
  pairs its ``Road.step`` checks; road objects sit after the vehicles in each road's slots, as in
  ``road.vehicles + road.objects``, so neighbour searches and the observation meet them in highway-env's
  order;
- the observation is the scenario's Kinematics observation (road objects included, as
  ``LaneObstacle.to_dict`` describes them) with its extras (:mod:`navtactic.highway.extras`), and the reward,
  termination and time limit are :class:`~navtactic.highway.reward.TacticalReward`'s with each lane's speed
  limit; on the corridor also
  ``CorridorEnv.step``'s route (``route_completed``, ``missed_lane``, ``route_progress``).

Initial states are drawn as highway-env draws them (``Vehicle.create_random`` and
``IDMVehicle.randomize_behavior``; the corridor's ``CorridorEnv._make_vehicles``): the same draws from the
same PCG64 stream, with ``numpy.random.Generator``'s own algorithms (Lemire's bounded integers, the 53-bit
uniform double) done in numba on the generator's raw 64-bit words. So environment ``i`` reset with seed
``s`` starts where the stock environment reset with seed ``s`` starts, and each environment's later episodes
follow the stock environment's later resets.

The arithmetic is highway-env's, operation for operation, in float64. On the highways numba's ``tan``,
``arctan``, ``arcsin`` and ``pow`` may round the last bit differently from numpy's (which has its own SIMD
loops for them), so positions agree with stock highway-env to within 1e-6 m rather than bit for bit
(``tests/highway/sim/`` and ``navtactic bench highway`` measure it). On the corridor a car standing at a
lane's end with a slightly negative speed steers through an unstable loop that would blow such a bit up to
metres, so its kernel calls numpy's own loops for those four functions
(:data:`~navtactic.highway.sim.exact.NUMPY_LOOPS`). A scenario the simulator does not model is refused
(:func:`~navtactic.highway.sim.spec.spec_for`), never run approximately.

The modules, by concern (none imports one below it in this list):

- :mod:`~navtactic.highway.sim.layout`: highway-env's constants, the columns of the state arrays and lane
  tables, slot kinds and codes, and how the kernels are compiled and cached;
- :mod:`~navtactic.highway.sim.exact`: numpy's own tan, arctan, arcsin and power loops, highway-env's scalar
  helpers;
- :mod:`~navtactic.highway.sim.streams`: numpy ``Generator`` draws on a PCG64's raw words;
- :mod:`~navtactic.highway.sim.road`: the lane tables and the lane geometry;
- :mod:`~navtactic.highway.sim.drivers`: IDM, MOBIL, the corridor's merge and creep, the meta-action ego;
- :mod:`~navtactic.highway.sim.physics`: the kinematics, collisions and the frames of a policy step;
- :mod:`~navtactic.highway.sim.observe`: the Kinematics observation and the tactical reward's terms;
- :mod:`~navtactic.highway.sim.spawn`: initial states, drawn as highway-env draws them;
- :mod:`~navtactic.highway.sim.spec`: what the simulator models of a scenario, and the choice of simulator;
- :mod:`~navtactic.highway.sim.simulator`: :class:`~navtactic.highway.sim.simulator.BatchedHighway`;
- :mod:`~navtactic.highway.sim.vector`: the environments learners use (gymnasium ``VectorEnv``, SB3
  ``VecEnv``, a single ``Env``) and the batched episode runner.
"""
