"""Training the SB3 learners on a highway scenario: one job, a step or time budget, checkpoints, resume.

Every learner sees the scenario's observation and reward; only the action type differs where the
algorithm needs it:

- ``sac``, ``td3``, ``ppo``: the scenario's continuous actions (acceleration, steering).
- ``dqn``: the thesis's MLP-DQN as SB3 ``DQN`` on highway-env's ``DiscreteAction``, the same
  continuous space quantized (``actions_per_axis`` values per axis, 5 by default: 25 actions).
- ``dqn-meta``: highway-env's ``scripts/sb3_highway_dqn.py``, the reference setup its users know, in
  our scenario: SB3 ``DQN`` on ``DiscreteMetaAction`` (lane left/right, faster, slower, idle) at its
  1 Hz (a meta-action is a manoeuvre; ``--env-set policy_frequency=5`` changes it), γ = 0.8, its
  hyperparameters and its budget of 20,000 steps.

The learners see the tactical reward times ``reward_scale`` (by default the steps of an episode, so
that a step at the speed limit pays 1, the scale SB3's defaults are tuned for); every reported
return is in the tactical reward's own units.

Training episodes start from seeds drawn from the run's seed (always below the evaluation seeds of
:mod:`navtactic.highway.evaluation`), one per episode, so a run is a function of its seed and its
step count. With ``simulator = "batched"`` (``--sim batched``) the learner trains on ``n_envs``
(default 16) roads of the batched simulator at once (:mod:`navtactic.highway.sim`): road ``i``
starts from the run's ``i``-th episode seed and each later episode of it goes on with that road's
generator, as a highway-env environment's ``reset()`` does. ``--minutes`` stops on the clock instead;
the sidecar records the steps it reached, and the same ``--steps`` repeats that run exactly.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, SupportsFloat, cast

import gymnasium as gym
import numpy as np

from navtactic.artifacts import atomic_write_json, read_json, write_sidecar
from navtactic.errors import CheckpointError, NavtacticError, PolicyFileError
from navtactic.highway.evaluation import EVAL_SEED_BASE
from navtactic.highway.options import (
    OWN_HYPER,
    TASK_DEFAULTS,
    DqnMetaOptions,
    DqnOptions,
    PpoOptions,
    SacOptions,
    SB3Options,
    Td3Options,
)
from navtactic.highway.scenarios import POLICY_FREQUENCY, make_env, resolved_config, scenario
from navtactic.highway.sim.spec import check_simulator
from navtactic.learn import sb3
from navtactic.learn.progress import TrainingProgress
from navtactic.learn.runscope import RunRandom, torch_run
from navtactic.seeding import check_seed

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.vec_env import VecEnv

    from navtactic.highway.sim.sb3_vec import HighwayVecEnv

CHECKPOINT = "checkpoint"


@dataclass(frozen=True)
class Algo:
    """An SB3 learner: its options (hyperparameters with their defaults, and the SB3 class), its default step
    budget and the action type it needs."""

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
    "sac": Algo(SacOptions, steps=200_000),
    "td3": Algo(Td3Options, steps=200_000),
    "ppo": Algo(PpoOptions, steps=200_000),
    "dqn": Algo(DqnOptions, steps=100_000, action={"type": "DiscreteAction"}),
    "dqn-meta": Algo(DqnMetaOptions, steps=20_000, action={"type": "DiscreteMetaAction"}, env={"policy_frequency": 1}),
}
"""The SB3 learners by name (highway NEAT is :mod:`navtactic.highway.neat`)."""
BATCHED_ENVS = 16
"""Roads a learner trains on at once on the batched simulator, unless ``n_envs`` says otherwise."""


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


class ScaledReward(gym.RewardWrapper):
    """The learner's reward times ``scale`` (the evaluation's figures stay in the tactical reward's units)."""

    def __init__(self, env: gym.Env, scale: float) -> None:
        super().__init__(env)
        self.scale = float(scale)

    def reward(self, reward: SupportsFloat) -> float:
        return cast(float, reward) * self.scale  # the tactical reward's float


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


def resolve_algo(job: HighwayTrainJob) -> tuple[Algo, dict, dict]:
    """The learner, its hyperparameters (the task's defaults under the options) and the env overrides it trains on."""
    if job.algo not in ALGOS:
        raise NavtacticError(f"unknown highway algorithm {job.algo!r}; choose one of {', '.join([*ALGOS, 'neat'])}.")
    algo = ALGOS[job.algo]
    opts = algo.options.resolve(job.options, job.algo)
    overrides = copy.deepcopy(algo.env) | copy.deepcopy(job.overrides)
    frequency = decision_rate(overrides)
    check_simulator(job.simulator)
    task = {**task_defaults(job.env, overrides, frequency), "n_envs": BATCHED_ENVS if job.simulator == "batched" else 1}
    hyper = {k: task[k] if k in TASK_DEFAULTS and opts[k] is None else opts[k] for k in algo.options.hyper_names()}
    if hyper["n_envs"] != 1 and job.simulator != "batched":
        raise NavtacticError("n_envs above 1 needs the batched simulator (--sim batched).")
    action = copy.deepcopy(algo.action)
    if action is not None:
        if "actions_per_axis" in opts:  # dqn's quantized actions
            action["actions_per_axis"] = opts["actions_per_axis"]
        overrides["action"] = {**overrides.get("action", {}), **action}
    return algo, hyper, overrides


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


def _check_action_space(algo_name: str, algo: Algo, space: gym.Space) -> None:
    discrete = algo.sb3 == "DQN"
    if discrete and not isinstance(space, gym.spaces.Discrete):
        raise NavtacticError(f"{algo_name} needs discrete actions; this scenario's action space is {space}.")
    if not discrete and not isinstance(space, gym.spaces.Box):
        raise NavtacticError(f"{algo_name} needs continuous actions; this scenario's action space is {space}.")


def build_model(algo: Algo, hyper: dict, env: gym.Env | VecEnv, seed: int) -> BaseAlgorithm:
    """The SB3 model for ``hyper`` on ``env`` (a gymnasium env or VecEnv)."""
    cls = sb3.algorithm_class("DoubleDQN" if hyper.get("double") else algo.sb3)
    kwargs = {k: v for k, v in hyper.items() if k not in OWN_HYPER}
    if "action_noise_sigma" in hyper:
        from stable_baselines3.common.noise import NormalActionNoise

        n = cast(tuple[int, ...], env.action_space.shape)[0]  # a Box: action noise is for continuous actions
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n), hyper["action_noise_sigma"] * np.ones(n))
    from stable_baselines3.common.logger import Logger

    model = cls(
        "MlpPolicy", env, seed=seed, verbose=0, device="cpu", policy_kwargs=policy_kwargs(algo, hyper), **kwargs
    )
    model.set_logger(Logger(folder=None, output_formats=[]))  # SB3's default makes a folder in /tmp per run
    return model


def policy_kwargs(algo: Algo, hyper: dict) -> dict:
    arch = list(hyper["net_arch"])
    return {"net_arch": {"pi": arch, "vf": arch}} if algo.sb3 == "PPO" else {"net_arch": arch}


class HighwayPolicy:
    """A trained SB3 policy on a highway scenario: deterministic actions for a batch of observations (or one)."""

    def __init__(self, kind: str, policy, description: dict) -> None:
        self.kind, self.policy, self.description = kind, policy, description

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.policy.predict(np.asarray(obs, dtype=np.float32), deterministic=True)[0]

    def save(self, directory: Path) -> None:
        """The policy's weights (its ``state_dict``); the sidecar's ``model`` entry describes how to rebuild it."""
        sb3.save_policy_weights(self.policy, directory)


def load(directory: Path, sidecar: dict) -> HighwayPolicy:
    """Loader of the SB3 kinds: the policy rebuilt from the sidecar's description and the saved weights."""
    description = sidecar.get("model")
    if not isinstance(description, dict):
        raise PolicyFileError(f"{directory}'s sidecar does not describe an SB3 model.")
    return HighwayPolicy(sidecar["kind"], sb3.rebuild_policy(directory, description), description)


def check_out_dir(out: Path, resume: bool, checkpointed: bool | None = None) -> None:
    """A run starts in an empty folder, or resumes from a checkpoint in it (``checkpointed``: whether the
    learner finds one there; by default an SB3 checkpoint)."""
    if resume:
        found = sb3.checkpoint_dir(out / CHECKPOINT) is not None if checkpointed is None else checkpointed
        if not found:
            raise CheckpointError(f"{out} has no checkpoint to resume from.")
    elif out.exists() and any(out.iterdir()):
        raise NavtacticError(f"{out} already holds files; choose a new folder or pass --resume to continue a run.")


def train(job: HighwayTrainJob) -> tuple[HighwayPolicy, dict]:
    """Train ``job``, save the policy and its sidecar into ``job.out``; return it with the summary."""
    check_seed(job.seed, "seed")
    check_budget(job)
    algo, hyper, overrides = resolve_algo(job)
    check_out_dir(job.folder(), job.resume)
    total = job.steps or algo.steps
    random_state = RunRandom(job.seed)
    numpy_outer = np.random.get_state()
    with torch_run(job.seed, job.threads), random_state.active():
        try:
            return _train(job, algo, hyper, overrides, total)
        finally:
            np.random.set_state(numpy_outer)


def _train(job: HighwayTrainJob, algo: Algo, hyper: dict, overrides: dict, total: int):
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv

    out = job.folder()

    off_policy = algo.sb3 != "PPO"
    scale = float(hyper["reward_scale"])
    batched = job.simulator == "batched"
    batched_vec: HighwayVecEnv | None = None
    """The batched simulator's roads (``--sim batched``; None on highway-env)."""
    env: EpisodeSeeds | None = None
    """highway-env's environment (``--sim stock``; None on the batched simulator)."""
    vec: VecEnv
    if batched:
        from navtactic.highway.sim.vector import sb3_vec_env

        vec = batched_vec = sb3_vec_env(job.env, int(hyper["n_envs"]), overrides, reward_scale=scale)
        batched_vec.seed_each([episode_seed(job.seed, i) for i in range(batched_vec.num_envs)])
    else:
        env = stock = EpisodeSeeds(make_env(job.env, overrides), job.seed)
        vec = DummyVecEnv([lambda: ScaledReward(stock, scale)])
    _check_action_space(job.algo, algo, vec.action_space)
    n = vec.num_envs
    model = build_model(algo, hyper, vec, job.seed)
    done_before, seconds_before = 0, 0.0
    curve: list[dict] = []
    """One row per training episode: steps so far, seconds, return (tactical units), crash."""
    returns = np.zeros(n)
    """The return of each road's episode under way (tactical units)."""
    episodes = [0]
    checkpoint_dir = out / CHECKPOINT
    if job.resume:
        if not off_policy:
            raise CheckpointError(f"{job.algo} runs cannot be resumed (its rollouts span episodes); start afresh.")
        meta = sb3.load_checkpoint(model, checkpoint_dir)
        if (
            meta.get("algo") != job.algo
            or meta.get("env") != job.env
            or meta.get("seed") != job.seed
            or meta.get("simulator", "stock") != job.simulator
        ):
            raise CheckpointError(
                f"the checkpoint in {out} is of another run ({meta.get('algo')} on "
                f"{meta.get('env')}, seed {meta.get('seed')}, simulator "
                f"{meta.get('simulator', 'stock')})."
            )
        if batched_vec is not None:
            found = cast(Path, sb3.checkpoint_dir(checkpoint_dir))  # load_checkpoint has found it
            batched_vec.resume(found / "simulator.npz")
            returns[:] = meta["returns"]
            episodes[0] = meta["episodes"]
        elif env is not None:
            env.index = meta["next_episode"]
        curve[:] = meta.get("curve", [])
        done_before, seconds_before = model.num_timesteps, meta["train_seconds"]
        if done_before >= total:
            raise CheckpointError(f"{out} has already trained {done_before} of {total} steps.")
    start = time.perf_counter()
    deadline = None if job.minutes is None else job.minutes * 60.0 - seconds_before
    last_checkpoint = [time.perf_counter()]
    description = sb3.describe(model, algo.sb3, policy_kwargs(algo, hyper))

    def checkpoint() -> None:
        extra = {
            "algo": job.algo,
            "env": job.env,
            "seed": job.seed,
            "simulator": job.simulator,
            "train_seconds": seconds_before + time.perf_counter() - start,
            "curve": curve,
        }
        files = {}
        if batched_vec is not None:
            extra.update(returns=returns.tolist(), episodes=episodes[0])
            files["simulator.npz"] = batched_vec.sim.save_state
        elif env is not None:
            extra["next_episode"] = env.index - 1
        sb3.save_checkpoint(model, checkpoint_dir, extra, files)
        last_checkpoint[0] = time.perf_counter()

    with TrainingProgress(job.progress, f"{job.algo} on {job.env}", total, completed=done_before) as bar:

        class Callback(BaseCallback):
            """Progress, the clock, and checkpoints. A checkpoint is due after an episode ends and is
            written when the next rollout starts: then the last transition is stored, the model has
            trained on it, and (on highway-env) the next episode has begun from its own seed, as on resume;
            on the batched simulator the whole simulator is saved with it."""

            due = False

            def _on_rollout_start(self) -> None:
                if self.due:
                    checkpoint()
                    self.due = False

            def _on_step(self) -> bool:
                returns[:] += np.asarray(self.locals["rewards"], dtype=float) / scale
                ended = np.flatnonzero(self.locals["dones"])
                for i in ended:
                    crashed = self.locals["infos"][i][
                        "crashed"
                    ]  # the ego's state (highway-env's info, the batched sim's)
                    curve.append(
                        {
                            "steps": int(self.num_timesteps),
                            "seconds": round(seconds_before + time.perf_counter() - start, 2),
                            "return": round(float(returns[i]), 5),
                            "collision": bool(crashed),
                        }
                    )
                    returns[i] = 0.0
                    episodes[0] += 1
                overdue = time.perf_counter() - last_checkpoint[0] >= job.checkpoint_minutes * 60
                if len(ended) and off_policy and overdue:
                    self.due = True
                status = None
                if self.num_timesteps % 50 < n or len(ended):
                    recent = [row["return"] for row in curve[-20:]]
                    status = f"return {np.mean(recent):.2f} (last {len(recent)})" if recent else ""
                bar.advance(status, n)
                return deadline is None or time.perf_counter() - start < deadline

        # SB3 counts total_timesteps from the steps already done when it does not reset them
        model.learn(
            total_timesteps=total - done_before,
            callback=Callback(),
            reset_num_timesteps=not job.resume,
            progress_bar=False,
        )
    train_seconds = seconds_before + time.perf_counter() - start
    vec.close()
    out.mkdir(parents=True, exist_ok=True)
    HighwayPolicy(job.algo, model.policy, description).save(out)
    atomic_write_json(out / "curve.json", curve)
    train_episodes = episodes[0] if env is None else env.index
    summary = write_run(
        job, hyper, description, overrides, int(model.num_timesteps), train_seconds, train_episodes, total
    )
    return load(out, read_json(out / "policy.json", "model sidecar")), summary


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
