"""Navigation level: SUMO networks as flat arrays, exact A*, closures, Q-learning and libsumo drives."""
