"""Navigation level: SUMO networks as flat arrays, exact A*, closures, Q-learning, and the route outputs (a .rou.xml
and a PNG). Routing only: the libsumo drive along a route is the sumo package's (:mod:`navtactic.sumo.drive`)."""
