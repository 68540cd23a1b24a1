"""The thesis's reported figures for the grid task, quoted beside ours in reports and curves.

Nothing here is used by a learner; reports and plots name each figure as the thesis's.
"""

from __future__ import annotations

from typing import TypedDict


class DqnFinalRun(TypedDict):
    """The record of :data:`DQN_FINAL`."""

    test: float
    optimal: float
    time: str
    run: str


class NeatFinalRun(TypedDict):
    """The record of :data:`NEAT_FINAL`."""

    test: float
    generations: int
    time: str


DQN_DEFAULT = {"mean": 0.8376, "std": 0.0277, "runs": 100, "seconds": 100.88}
"""4.1.1: 100 runs of the default configuration (one epoch of 7,500 grids), test result value."""
DQN_EPOCHS = {1: 86.08, 2: 95.12, 3: 96.92, 4: 97.20, 5: 98.12}
"""Table 4.1: test result value in % of one run after each of five epochs (the network kept between them)."""
DQN_ONE_LAYER = {10: 47.12, 20: 69.36, 50: 69.80, 100: 81.32, 150: 81.80, 200: 83.16, 500: 87.32, 1000: 80.76}
"""Table 4.5: test result value in % of one run (one epoch) per neuron count of a single hidden layer."""
DQN_UNSOLVED_IN_TRAINING = 4371
"""Table 4.11: grids left unsolved during the default configuration's training epoch."""
DQN_OPTIMIZERS = {"sgd": 85.68, "rmsprop": 23.00, "adagrad": 17.64, "adam": 24.36, "momentum": 84.16}
"""Table 4.3: test result value in % of one run per tiny-dnn optimiser (grad_dec is gradient descent)."""
DQN_ADAM = DQN_OPTIMIZERS["adam"] / 100
"""Table 4.3: tiny-dnn's adam optimiser in place of gradient descent, test result value."""
DQN_ALPHAS = {
    1.0: 31.88,
    0.1: 9.08,
    0.02: 68.48,
    0.011: 79.56,
    0.01: 85.24,
    0.009: 88.28,
    0.008: 87.80,
    0.007: 88.28,
    0.006: 81.92,
    0.005: 83.88,
}
"""Table 4.4: test result value in % of one run per learning rate (alpha) of gradient descent."""
DQN_FINAL: DqnFinalRun = {"test": 0.9848, "optimal": 0.9952, "time": "22:55 min", "run": "R1001"}
"""Table 4.13: the final MLP run (10 epochs, up to five repeats), on the 2,500 test grids."""

NEAT_FINAL: NeatFinalRun = {"test": 0.6996, "generations": 10_000, "time": "9 d 22 h"}
"""Table 4.24, combination 1-2-3: the final NEAT run on the 2,500 test grids."""
NEAT_SWEEPS = {
    "4.16": [45.08, 43.08, 48.72, 58.16, 58.68, 66.28, 62.64, 57.24],
    "4.17": [43.08, 47.80, 53.84, 46.44],
    "4.18": [46.72, 49.08, 53.48, 60.04, 56.40],
    "4.19": [44.44, 44.24, 49.08, 47.80, 53.44, 45.24],
}
"""Tables 4.16-4.19: test result value in % of one run per parameter value after 1,000 generations."""

FINAL_RESULT: dict[str, tuple[float, str]] = {
    "dqn": (DQN_FINAL["test"], "thesis R1001"),
    "neat": (NEAT_FINAL["test"], "thesis final run"),
    "hyperneat": (NEAT_FINAL["test"], "thesis's final NEAT run"),
}
"""The thesis's final test result of each learner family (``dqn``, ``dqn-thesis``: dqn), for curves; HyperNEAT,
which the thesis proposes (5.5) but did not run, is set beside its NEAT."""


def final_result(algo: str) -> tuple[float, str] | None:
    """(result value, label) of the thesis's final run of the learner family of ``algo``, if any."""
    return FINAL_RESULT.get(algo.split("-")[0])
