"""The options of the grid task's learners, with their defaults (the models the learner registry names)."""

from __future__ import annotations

from typing import Annotated, ClassVar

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

    epochs: Annotated[int, whole(least=1)] = 1
    gamma: Annotated[int | float, number(least=0)] = 0.9
    """Not stated in the thesis; 0.9 is the usual choice for this 10-step task."""
    lr: Annotated[int | float, number(least=0)] = 0.01
    hidden: Annotated[list[int], sizes()] = [150, 200]
    optimizer: Annotated[str, word(*OPTIMIZERS)] = "sgd"
    border: Annotated[bool, flag()] = False
    """The wall layer holds the wall items only (thesis 3.3); true: the border cells too."""
    fit_reset: Annotated[bool, flag()] = False
    """True: the optimiser as tiny-dnn 1.0's fit runs it once per transition (TinyDnnFit)."""
    max_repeats: Annotated[int, whole(least=1)] = 1
    """1: every grid is played once per epoch (4.1.9 uses 5..500)."""
    view: Annotated[str, word(*VIEWS)] = "flat"
    epsilon_start: Annotated[int | float, number(least=0)] = 1.0
    epsilon_floor: Annotated[int | float, number(least=0)] = 0.1
    epsilon_decay: Annotated[str, word("grid", "step")] = "grid"
    """ε falls by 1/len(train) per grid ('grid') or per move ('step', step 10 read literally)."""
    init: Annotated[str, word("xavier", "torch")] = "xavier"
    """tiny-dnn's Xavier-uniform weights and zero biases, or 'torch' (nn.Linear's own)."""
    order: Annotated[str, word("shuffled", "enumeration")] = "shuffled"
    """The training grids in a fresh random order each epoch, or in enumeration order."""
    curve_every: Annotated[int, whole(least=1)] = 250


class DqnOptions(Options):
    """``dqn``: our fast batched DQN (replay of visited states, full backups, a target table)."""

    updates: Annotated[int, whole(least=1)] = 8000
    gamma: Annotated[int | float, number(least=0)] = 0.9
    lr: Annotated[int | float, number(least=0)] = 2e-3
    hidden: Annotated[list[int], sizes()] = [256, 256]
    optimizer: Annotated[str, word(*OPTIMIZERS)] = "adam"
    batch: Annotated[int, whole(least=1)] = 512
    envs: Annotated[int, whole(least=1)] = 2048
    env_steps_per_update: Annotated[int, whole(least=0)] = 1
    target_every: Annotated[int, whole(least=1)] = 200
    epsilon_start: Annotated[int | float, number(least=0)] = 1.0
    epsilon_floor: Annotated[int | float, number(least=0)] = 0.05
    epsilon_fraction: Annotated[int | float, number(least=0)] = 0.4
    eval_every: Annotated[int, whole(least=1)] = 500
    minutes: Annotated[int | float | None, number(above=0, optional=True)] = None
    threads: Annotated[int, whole(least=0)] = 1
    """Small batches: a second thread gains little, and a busy core stalls both."""
    loss: Annotated[str, word(*LOSSES)] = "huber"
    view: Annotated[str, word(*VIEWS)] = "ego"
    priority_alpha: Annotated[int | float, number(least=0)] = 1.0


class GridNeatOptions(NeatOptions):
    """``neat-thesis``: the thesis's NEAT configuration (thesis.cfg) and its 144-input encoding."""

    encoding: Annotated[str, word(*ENCODINGS)] = "items"
    train_sample: Annotated[int, whole(least=0)] = 0
    """Training grids each generation is judged on, drawn afresh each generation (0: all of them)."""

    shipped_config: ClassVar[str] = "thesis.cfg"


class FastNeatOptions(GridNeatOptions):
    """``neat``: our best NEAT setup (fast.cfg, the egocentric encoding, a fresh 1,500 grids a generation)."""

    encoding: Annotated[str, word(*ENCODINGS)] = "ego"
    train_sample: Annotated[int, whole(least=0)] = 1500

    shipped_config: ClassVar[str] = "fast.cfg"


class HyperNeatOptions(FastNeatOptions):
    """``hyperneat``: a CPPN evolved by NEAT paints the weights of a network on the grid's geometry."""

    substrate_hidden: Annotated[int, whole(least=0)] = 0
    """The side of a square hidden sheet (0: the inputs reach the moves directly)."""
    hidden_activation: Annotated[str, word()] = "sigmoid"
    cppn_query: Annotated[str, word(*CPPN_QUERIES)] = "offset"
    express_threshold: Annotated[int | float, number(least=0, below=1)] = 0.2

    shipped_config: ClassVar[str] = "hyperneat.cfg"
