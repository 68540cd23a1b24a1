"""The options of the grid task's learners, with their defaults (the models the learner registry names)."""

from __future__ import annotations

from typing import ClassVar

from navtactic.learn.neat.options import NeatOptions
from navtactic.options import Options, flag, number, sizes, whole, word

OPTIMIZERS = ("sgd", "momentum", "adam", "rmsprop", "adagrad")
LOSSES = ("huber", "mse")
VIEWS = ("flat", "ego", "both")
ENCODINGS = ("thesis", "items", "compact", "ego")
"""The grid encodings of NEAT's inputs (navtactic.grid.neat_rollout.Encoding)."""
CPPN_QUERIES = {"ends": 5, "offset": 8}
"""HyperNEAT's CPPN inputs for a link: ``ends`` x1, y1, x2, y2 and the constant 1 (PUREPLES's query); ``offset``
adds x2 - x1, y2 - y1 and the distance between the ends before the constant."""


class DqnThesisOptions(Options):
    """``dqn-thesis``: Algorithm 1 / Figure 3.5 as the thesis writes it."""

    epochs: whole(least=1) = 1
    gamma: number(least=0) = 0.9
    """Not stated in the thesis; 0.9 is the usual choice for this 10-step task."""
    lr: number(least=0) = 0.01
    hidden: sizes() = [150, 200]
    optimizer: word(*OPTIMIZERS) = "sgd"
    border: flag() = False
    """The wall layer holds the wall items only (thesis 3.3); true: the border cells too."""
    fit_reset: flag() = False
    """True: the optimiser as tiny-dnn 1.0's fit runs it once per transition (TinyDnnFit)."""
    max_repeats: whole(least=1) = 1
    """1: every grid is played once per epoch (4.1.9 uses 5..500)."""
    view: word(*VIEWS) = "flat"
    epsilon_start: number(least=0) = 1.0
    epsilon_floor: number(least=0) = 0.1
    epsilon_decay: word("grid", "step") = "grid"
    """ε falls by 1/len(train) per grid ('grid') or per move ('step', step 10 read literally)."""
    init: word("xavier", "torch") = "xavier"
    """tiny-dnn's Xavier-uniform weights and zero biases, or 'torch' (nn.Linear's own)."""
    order: word("shuffled", "enumeration") = "shuffled"
    """The training grids in a fresh random order each epoch, or in enumeration order."""
    curve_every: whole(least=1) = 250


class DqnOptions(Options):
    """``dqn``: our fast batched DQN (replay of visited states, full backups, a target table)."""

    updates: whole(least=1) = 8000
    gamma: number(least=0) = 0.9
    lr: number(least=0) = 2e-3
    hidden: sizes() = [256, 256]
    optimizer: word(*OPTIMIZERS) = "adam"
    batch: whole(least=1) = 512
    envs: whole(least=1) = 2048
    env_steps_per_update: whole(least=0) = 1
    target_every: whole(least=1) = 200
    epsilon_start: number(least=0) = 1.0
    epsilon_floor: number(least=0) = 0.05
    epsilon_fraction: number(least=0) = 0.4
    eval_every: whole(least=1) = 500
    minutes: number(above=0, optional=True) = None
    threads: whole(least=0) = 1
    """Small batches: a second thread gains little, and a busy core stalls both."""
    loss: word(*LOSSES) = "huber"
    view: word(*VIEWS) = "ego"
    priority_alpha: number(least=0) = 1.0


class GridNeatOptions(NeatOptions):
    """``neat-thesis``: the thesis's NEAT configuration (thesis.cfg) and its 144-input encoding."""

    encoding: word(*ENCODINGS) = "items"
    train_sample: whole(least=0) = 0
    """Training grids each generation is judged on, drawn afresh each generation (0: all of them)."""

    shipped_config: ClassVar[str] = "thesis.cfg"


class FastNeatOptions(GridNeatOptions):
    """``neat``: our best NEAT setup (fast.cfg, the egocentric encoding, a fresh 1,500 grids a generation)."""

    encoding: word(*ENCODINGS) = "ego"
    train_sample: whole(least=0) = 1500

    shipped_config: ClassVar[str] = "fast.cfg"


class HyperNeatOptions(FastNeatOptions):
    """``hyperneat``: a CPPN evolved by NEAT paints the weights of a network on the grid's geometry."""

    substrate_hidden: whole(least=0) = 0
    """The side of a square hidden sheet (0: the inputs reach the moves directly)."""
    hidden_activation: word() = "sigmoid"
    cppn_query: word(*CPPN_QUERIES) = "offset"
    express_threshold: number(least=0, below=1) = 0.2

    shipped_config: ClassVar[str] = "hyperneat.cfg"
