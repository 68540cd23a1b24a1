"""The options of the highway learners, with their defaults (the models the learner registry names).

The SB3 learners' hyperparameters are their SB3 keyword arguments; ``net_arch`` the hidden layers of their
networks; ``gamma``, ``reward_scale`` and ``n_envs`` default to what the task gives (None here): γ = 0.8 a
second at the scenario's decision rate, the steps of an episode (so a step at the speed limit pays 1, the
scale SB3's defaults are tuned for), and 16 roads on the batched simulator (1 on stock highway-env).
``minutes`` is the trainer's wall-time budget (a scenario's ``options.minutes``; the command line's
``--minutes``).

:data:`ALGOS` lists the SB3 learners once: the registry's entries (:mod:`navtactic.highway.level`) and their
trainer (:mod:`navtactic.highway.train`) are both made from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, ClassVar

from navtactic.learn.neat.options import NeatOptions
from navtactic.options import Options, number, sizes, whole, word

TASK_DEFAULTS = ("gamma", "reward_scale", "n_envs")
"""Options whose default (None) the task sets: see the module's docstring."""
NOT_HYPER = ("actions_per_axis", "minutes")
"""Options that are not SB3 hyperparameters: the action space's resolution, the trainer's clock."""
OWN_HYPER = ("net_arch", "action_noise_sigma", "reward_scale", "n_envs", "double")
"""Hyperparameters that the trainer applies itself rather than passing to the SB3 class."""


class SB3Options(Options):
    """What every SB3 learner takes besides its algorithm's hyperparameters."""

    net_arch: Annotated[list[int], sizes()] = [256, 256]
    gamma: Annotated[int | float | None, number(least=0, most=1, optional=True)] = None
    reward_scale: Annotated[int | float | None, number(above=0, optional=True)] = None
    n_envs: Annotated[int | None, whole(least=1, optional=True)] = None
    minutes: Annotated[int | float | None, number(above=0, optional=True)] = None

    sb3: ClassVar[str] = ""
    """The stable-baselines3 class."""

    @classmethod
    def hyper_names(cls) -> list[str]:
        """The options that are the learner's hyperparameters (all but :data:`NOT_HYPER`)."""
        return [k for k in cls.model_fields if k not in NOT_HYPER]


class _OffPolicy(SB3Options):
    learning_rate: Annotated[int | float, number(above=0)] = 3e-4
    buffer_size: Annotated[int, whole(least=1)] = 200_000
    learning_starts: Annotated[int, whole(least=0)] = 1000
    batch_size: Annotated[int, whole(least=1)] = 256
    tau: Annotated[int | float, number(above=0, most=1)] = 0.005
    train_freq: Annotated[int, whole(least=1)] = 1
    gradient_steps: Annotated[int, whole(least=-1)] = 1
    """SB3's gradient steps after each rollout (-1: as many as the rollout's environment steps)."""


class SacOptions(_OffPolicy):
    net_arch: Annotated[list[int], sizes()] = [128, 128]
    sb3: ClassVar[str] = "SAC"


class Td3Options(_OffPolicy):
    net_arch: Annotated[list[int], sizes()] = [128, 128]
    action_noise_sigma: Annotated[int | float, number(least=0)] = 0.1
    sb3: ClassVar[str] = "TD3"


class PpoOptions(SB3Options):
    learning_rate: Annotated[int | float, number(above=0)] = 3e-4
    n_steps: Annotated[int, whole(least=1)] = 1024
    batch_size: Annotated[int, whole(least=1)] = 64
    n_epochs: Annotated[int, whole(least=1)] = 10
    gae_lambda: Annotated[int | float, number(least=0, most=1)] = 0.95
    clip_range: Annotated[int | float, number(above=0)] = 0.2
    ent_coef: Annotated[int | float, number(least=0)] = 0.0
    sb3: ClassVar[str] = "PPO"


class PpoBatchedOptions(Options):
    """``ppo-batched`` (:mod:`navtactic.highway.ppo`): PPO on ``n_envs`` roads of the batched simulator at once, a
    rollout of ``n_steps`` steps of each (``n_envs × n_steps`` transitions an update) in minibatches of
    ``batch_size``. ``gamma`` and ``reward_scale`` default to the task's, as the SB3 learners'."""

    n_envs: Annotated[int, whole(least=1)] = 512
    n_steps: Annotated[int, whole(least=1)] = 64
    batch_size: Annotated[int, whole(least=2)] = 8192
    n_epochs: Annotated[int, whole(least=1)] = 4
    learning_rate: Annotated[int | float, number(above=0)] = 3e-4
    gamma: Annotated[int | float | None, number(least=0, most=1, optional=True)] = None
    gae_lambda: Annotated[int | float, number(least=0, most=1)] = 0.95
    clip_range: Annotated[int | float, number(above=0)] = 0.2
    ent_coef: Annotated[int | float, number(least=0)] = 0.0
    vf_coef: Annotated[int | float, number(least=0)] = 0.5
    max_grad_norm: Annotated[int | float, number(above=0)] = 0.5
    log_std_init: Annotated[int | float, number()] = -0.5
    normalize_reward: bool = False
    """Divide the learner's rewards by the running standard deviation of its discounted returns (SB3's
    ``VecNormalize``), so a crash's penalty does not swamp the value network's targets."""
    steer_cost: Annotated[int | float, number(least=0)] = 0.0
    """A training cost on steering: each decision's reward, in units of a step at the speed limit, less
    ``steer_cost`` times the action's steering magnitude (in the residual mode: the correction's), so that a
    policy steers only where it pays. The evaluation figures do not see it."""
    incident_target: Annotated[int | float | None, number(above=0, optional=True)] = None
    """A constrained learner: the incidents per 1,000 km (collisions and off-road ends) that a Lagrange multiplier
    holds the training to. Each incident costs the learner the multiplier (in units of a whole episode at the speed
    limit) beside the reward's own cost; after each rollout the multiplier grows by ``lagrange_lr`` times the
    running incident rate over the target, less 1 (it shrinks below the target, never under 0). None: off."""
    lagrange_lr: Annotated[int | float, number(above=0)] = 0.05
    """How fast the multiplier follows the incident rate (see ``incident_target``)."""
    headway_cost: Annotated[int | float, number(least=0)] = 0.0
    """A training cost on following close, a dense signal where a collision is a rare one: each decision's reward
    (in units of a step at the speed limit) less ``headway_cost`` times the share by which the ego's time headway to
    the vehicle ahead in its lane falls short of ``headway_target`` (0 at the target or beyond, 1 bumper to bumper;
    navtactic.highway.behaviour.step_measures' headway). The evaluation figures do not see it."""
    headway_target: Annotated[int | float, number(above=0)] = 1.0
    """[s] The time headway under which ``headway_cost`` is charged."""
    net_arch: Annotated[list[int], sizes()] = [64, 64]
    encoder: Annotated[str, word("mlp", "attention", "deepsets")] = "mlp"
    """How the network reads the observation (:mod:`navtactic.highway.encoders`): ``mlp``, the flattened rows;
    ``attention``, the ego's embedding attending to every vehicle's (rl-agents' ego-attention); ``deepsets``, the
    other vehicles' embeddings averaged; the last two do not depend on the order of the other vehicles' rows. The
    observation extras' rows go beside them into ``net_arch``'s layers."""
    reward_scale: Annotated[int | float | None, number(above=0, optional=True)] = None
    minutes: Annotated[int | float | None, number(above=0, optional=True)] = None
    later: ClassVar[tuple[str, ...]] = (
        "steer_cost",
        "incident_target",
        "lagrange_lr",
        "headway_cost",
        "headway_target",
        "encoder",
    )


class DqnBatchedOptions(Options):
    """``dqn-batched`` (:mod:`navtactic.highway.dqn`): the thesis's MLP-DQN on ``n_envs`` roads of the batched
    simulator at once, ``gradient_steps`` minibatches of ``batch_size`` each step of every road (so a transition is
    sampled ``gradient_steps × batch_size / n_envs`` times on average), on the continuous space quantized to
    ``actions_per_axis`` values per axis. ``target_update_interval``, ``learning_starts`` and ``exploration_steps``
    count environment steps, as SB3's; ``gamma`` and ``reward_scale`` default to the task's, as the SB3 learners'."""

    n_envs: Annotated[int, whole(least=1)] = 256
    actions_per_axis: Annotated[int, whole(least=2)] = 5
    net_arch: Annotated[list[int], sizes()] = [256, 256]
    encoder: Annotated[str, word("mlp", "attention", "deepsets")] = "mlp"
    """How the network reads the observation (:mod:`navtactic.highway.encoders`): ``mlp``, the flattened rows;
    ``attention``, the ego's embedding attending to every vehicle's (rl-agents' ego-attention); ``deepsets``, the
    other vehicles' embeddings averaged; the last two do not depend on the order of the other vehicles' rows. The
    observation extras' rows go beside them into ``net_arch``'s layers."""
    learning_rate: Annotated[int | float, number(above=0)] = 5e-4
    buffer_size: Annotated[int, whole(least=1)] = 1_000_000
    batch_size: Annotated[int, whole(least=1)] = 256
    gradient_steps: Annotated[int, whole(least=1)] = 1
    learning_starts: Annotated[int, whole(least=0)] = 20_000
    target_update_interval: Annotated[int, whole(least=1)] = 10_000
    exploration_steps: Annotated[int, whole(least=0)] = 2_000_000
    """Environment steps over which ε falls from 1 to ``exploration_final_eps`` (a count of steps, not a share of
    the budget, so that a longer budget resumed from a finished run explores as one run)."""
    exploration_final_eps: Annotated[int | float, number(least=0, most=1)] = 0.05
    max_grad_norm: Annotated[int | float, number(above=0)] = 10.0
    n_steps: Annotated[int, whole(least=1)] = 1
    """n-step returns: the target sums ``n_steps`` discounted rewards before it bootstraps."""
    double: bool = False
    """Double DQN: the online network picks the next action, the target network values it."""
    gamma: Annotated[int | float | None, number(least=0, most=1, optional=True)] = None
    reward_scale: Annotated[int | float | None, number(above=0, optional=True)] = None
    minutes: Annotated[int | float | None, number(above=0, optional=True)] = None
    later: ClassVar[tuple[str, ...]] = ("encoder",)


class _Dqn(SB3Options):
    learning_rate: Annotated[int | float, number(above=0)] = 5e-4
    buffer_size: Annotated[int, whole(least=1)] = 15_000
    batch_size: Annotated[int, whole(least=1)] = 32
    train_freq: Annotated[int, whole(least=1)] = 1
    gradient_steps: Annotated[int, whole(least=-1)] = 1
    exploration_fraction: Annotated[int | float, number(least=0, most=1)] = 0.7
    sb3: ClassVar[str] = "DQN"


class DqnOptions(_Dqn):
    """The thesis's MLP-DQN on the continuous space quantized: ``actions_per_axis`` values per axis."""

    learning_starts: Annotated[int, whole(least=0)] = 1000
    target_update_interval: Annotated[int, whole(least=1)] = 250
    actions_per_axis: Annotated[int, whole(least=2)] = 5
    n_steps: Annotated[int, whole(least=1)] = 1
    """n-step returns (SB3's ``n_steps``): the target sums ``n_steps`` discounted rewards before it bootstraps."""
    double: bool = False
    """Double DQN (van Hasselt et al. 2016): the online network picks the next action, the target network
    values it (:class:`navtactic.learn.sb3.DoubleDQN`)."""
    later: ClassVar[tuple[str, ...]] = ("n_steps", "double")


class DqnMetaOptions(_Dqn):
    """highway-env's scripts/sb3_highway_dqn.py: meta-actions at 1 Hz."""

    learning_starts: Annotated[int, whole(least=0)] = 200
    target_update_interval: Annotated[int, whole(least=1)] = 50


class HighwayNeatOptions(NeatOptions):
    """NEAT on the highway: the flattened Kinematics observation in, two tanh outputs as the action."""

    generations: Annotated[int, whole(least=1)] = 1000
    """A cap: ``minutes`` usually stops the run."""
    workers: Annotated[int, whole(least=1)] = 1
    episodes: Annotated[int, whole(least=1)] = 3
    """Training episodes a genome drives each generation (the same for every genome of a generation)."""
    validation_episodes: Annotated[int, whole(least=1)] = 10
    """Fixed episodes the generation's best is judged on."""
    progress_weight: Annotated[int | float, number(above=0)] = 1.0
    """The progress term's weight in the fitness (the collision and off-road penalties stay)."""

    shipped_config: ClassVar[str] = "neat.cfg"


@dataclass(frozen=True)
class Algo:
    """An SB3 learner: what the registry says of it, its options (hyperparameters with their defaults, and the
    SB3 class), its default step budget and the action type it needs."""

    about: str
    options: type[SB3Options]
    steps: int
    action: dict | None = None
    """highway-env action config replacing the scenario's continuous one (None: keep it)."""
    env: dict = field(default_factory=dict)
    """highway-env config the learner needs on top of the scenario's (before the job's own overrides)."""

    @property
    def sb3(self) -> str:
        return self.options.sb3


ALGOS = {
    "sac": Algo("SB3's SAC, continuous actions", SacOptions, steps=200_000),
    "td3": Algo("SB3's TD3, continuous actions", Td3Options, steps=200_000),
    "ppo": Algo("SB3's PPO, continuous actions", PpoOptions, steps=200_000),
    "dqn": Algo(
        "the thesis's MLP-DQN (SB3's DQN) on the continuous space quantized",
        DqnOptions,
        steps=100_000,
        action={"type": "DiscreteAction"},
    ),
    "dqn-meta": Algo(
        "SB3's DQN on highway-env's meta-actions at 1 Hz, as highway-env's own script",
        DqnMetaOptions,
        steps=20_000,
        action={"type": "DiscreteMetaAction"},
        env={"policy_frequency": 1},
    ),
}
"""The SB3 learners by name, in the registry's order (highway NEAT is :mod:`navtactic.highway.neat`,
``ppo-batched`` :mod:`navtactic.highway.ppo`)."""
