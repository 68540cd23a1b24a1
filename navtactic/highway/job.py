"""Training a highway policy: the job, its checks, the task's defaults, the seeds of its episodes and the sidecar of
a finished run — the same for every highway learner (the SB3 learners of :mod:`navtactic.highway.train`,
``ppo-batched`` of :mod:`navtactic.highway.ppo`, NEAT of :mod:`navtactic.highway.neat`).

Training episodes start from seeds drawn from the run's seed (:func:`episode_seed`; always below the evaluation
seeds of :mod:`navtactic.highway.evaluation`), one per episode, so a run is a function of its seed and its step
count. A learner on highway-env reads them through :class:`EpisodeSeeds`; on the batched simulator road ``i``
starts from the run's ``i``-th episode seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from navtactic.artifacts import write_sidecar
from navtactic.errors import CheckpointError, NavtacticError
from navtactic.highway.evaluation import EVAL_SEED_BASE
from navtactic.highway.scenarios import POLICY_FREQUENCY, resolved_config, scenario

CHECKPOINT = "checkpoint"
"""The folder in a run's folder that holds its checkpoint (the SB3 learners' and ``ppo-batched``'s)."""


@dataclass
class HighwayTrainJob:
    """One training run: learner, scenario, seed, budget (``steps``: environment steps, or NEAT's
    generations), output folder and options."""

    algo: str
    env: str
    seed: int
    out: Path | None
    """The folder the policy is saved into (None: a job that is only resolved, never trained)."""
    steps: int | None = None
    minutes: float | None = None
    options: dict = field(default_factory=dict)
    overrides: dict = field(default_factory=dict)
    """highway-env config on top of the scenario's (scenario files set traffic density and the like)."""
    simulator: str = "stock"
    """Where the episodes run: ``stock`` (highway-env) or ``batched`` (the batched simulator)."""
    threads: int = 1
    workers: int = 1
    """neat: processes evaluating genomes."""
    progress: bool = True
    resume: bool = False
    checkpoint_minutes: float = 5.0

    def folder(self) -> Path:
        """:attr:`out`, which a job that trains has."""
        if self.out is None:
            raise ValueError("a highway training job needs an output folder")
        return self.out


def check_budget(job: HighwayTrainJob, names: tuple[str, str] = ("--steps", "--minutes")) -> None:
    """Refuse a step or wall-time budget that is not a positive number; ``names`` are the two options as the
    caller wrote them (the command line's flags, a scenario's keys)."""
    for name, value in zip(names, (job.steps, job.minutes), strict=True):
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise NavtacticError(f"{name} must be a number, not {value!r}.")
        if not value > 0:
            raise NavtacticError(f"{name} must be positive, not {value}.")


def check_out_dir(out: Path, resume: bool, checkpointed: bool | None = None) -> None:
    """A run starts in an empty folder, or resumes from a checkpoint in it (``checkpointed``: whether the
    learner finds one there; None: the learner looks for it itself when it resumes, as NEAT's core does)."""
    if resume:
        if checkpointed is False:
            raise CheckpointError(f"{out} has no checkpoint to resume from.")
    elif out.exists() and any(out.iterdir()):
        raise NavtacticError(f"{out} already holds files; choose a new folder or pass --resume to continue a run.")


def decision_rate(overrides: dict) -> float:
    """The decisions a second that ``overrides`` set (the scenarios' 5 Hz unless they say otherwise), refused
    unless a positive number."""
    frequency = overrides.get("policy_frequency", POLICY_FREQUENCY)
    if not isinstance(frequency, int | float) or isinstance(frequency, bool) or frequency <= 0:
        raise NavtacticError(f"policy_frequency must be a positive number, not {frequency!r}.")
    return frequency


def task_defaults(env: str, overrides: dict, frequency: float) -> dict:
    """The options whose default the task sets, for scenario ``env`` with ``overrides`` at ``frequency``
    decisions a second: γ (0.8 a second) and the reward scale (the steps of an episode)."""
    return {
        "gamma": scenario(env).discount_at(frequency),
        "reward_scale": resolved_config(env, overrides)["duration"] * frequency,
    }


def episode_seed(run_seed: int, index: int) -> int:
    """The seed of training episode ``index`` of the run with seed ``run_seed``."""
    return int(np.random.default_rng([int(run_seed), int(index)]).integers(EVAL_SEED_BASE))


class EpisodeSeeds(gym.Wrapper):
    """Every reset starts the next training episode of the run: its seed comes from (run seed, index)."""

    def __init__(self, env: gym.Env, seed: int, start: int = 0) -> None:
        super().__init__(env)
        self.run_seed, self.index = int(seed), int(start)

    def episode_seed(self, index: int) -> int:
        return episode_seed(self.run_seed, index)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        seed = self.episode_seed(self.index)
        self.index += 1
        return self.env.reset(seed=seed, options=options)


def write_run(
    job: HighwayTrainJob,
    config: dict,
    description: dict,
    overrides: dict,
    steps: int,
    seconds: float,
    episodes: int,
    total: int,
) -> dict:
    """The sidecar of a finished highway training in ``job.out`` (its learner's ``config`` and model
    ``description``, the task with ``overrides``, what it trained), and the run's summary."""
    summary = {
        "algo": job.algo,
        "env": job.env,
        "seed": job.seed,
        "out": str(job.out),
        "train_steps": steps,
        "train_seconds": round(seconds, 3),
        "train_episodes": episodes,
        "step_budget": total,
        "minutes": job.minutes,
        "simulator": job.simulator,
    }
    write_sidecar(
        job.folder(),
        kind=job.algo,
        config=config,
        seed=job.seed,
        metrics={},
        extra={
            "level": "highway",
            "task": {"scenario": scenario(job.env).name, "overrides": overrides},
            "model": description,
            "train_steps": steps,
            "train_seconds": summary["train_seconds"],
            "train_episodes": episodes,
            "step_budget": total,
            "minutes": job.minutes,
            "simulator": job.simulator,
        },
    )
    return summary


__all__ = [
    "CHECKPOINT",
    "EpisodeSeeds",
    "HighwayTrainJob",
    "check_budget",
    "check_out_dir",
    "decision_rate",
    "episode_seed",
    "task_defaults",
    "write_run",
]
