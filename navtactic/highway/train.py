"""Training the SB3 learners on a highway scenario: a step or time budget, checkpoints, resume.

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

The job, its checks and the seeds of its training episodes are every highway learner's
(:mod:`navtactic.highway.job`): a run is a function of its seed and its step count. With
``simulator = "batched"`` (``--sim batched``) the learner trains on ``n_envs`` (default 16) roads of the
batched simulator at once (:mod:`navtactic.highway.sim`): road ``i`` starts from the run's ``i``-th
episode seed and each later episode of it goes on with that road's generator, as a highway-env
environment's ``reset()`` does. ``--minutes`` stops on the clock instead;
the sidecar records the steps it reached, and the same ``--steps`` repeats that run exactly.

A run (:func:`_train`): :func:`_start` makes the roads and the model (:func:`_resume` takes up a
checkpoint), SB3's own loop learns with :func:`_callback` (the curve, :func:`_record`; the clock; a
:func:`_checkpoint` after an episode ends), and :func:`_finish` saves the policy.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, SupportsFloat, cast

import gymnasium as gym
import numpy as np

from navtactic.artifacts import atomic_write_json, read_json
from navtactic.errors import CheckpointError, NavtacticError, PolicyFileError
from navtactic.highway.job import (
    CHECKPOINT,
    EpisodeSeeds,
    HighwayTrainJob,
    check_budget,
    check_out_dir,
    decision_rate,
    episode_seed,
    task_defaults,
    write_run,
)
from navtactic.highway.options import ALGOS, OWN_HYPER, TASK_DEFAULTS, Algo
from navtactic.highway.scenarios import make_env
from navtactic.highway.sim.spec import check_simulator
from navtactic.learn import sb3
from navtactic.learn.progress import TrainingProgress
from navtactic.learn.runscope import RunRandom, torch_run
from navtactic.seeding import check_seed

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecEnv

    from navtactic.highway.sim.sb3_vec import HighwayVecEnv

BATCHED_ENVS = 16
"""Roads a learner trains on at once on the batched simulator, unless ``n_envs`` says otherwise."""


class ScaledReward(gym.RewardWrapper):
    """The learner's reward times ``scale`` (the evaluation's figures stay in the tactical reward's units)."""

    def __init__(self, env: gym.Env, scale: float) -> None:
        super().__init__(env)
        self.scale = float(scale)

    def reward(self, reward: SupportsFloat) -> float:
        return cast(float, reward) * self.scale  # the tactical reward's float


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


def train(job: HighwayTrainJob) -> tuple[HighwayPolicy, dict]:
    """Train ``job``, save the policy and its sidecar into ``job.out``; return it with the summary."""
    check_seed(job.seed, "seed")
    check_budget(job)
    algo, hyper, overrides = resolve_algo(job)
    out = job.folder()
    check_out_dir(out, job.resume, sb3.checkpoint_dir(out / CHECKPOINT) is not None)
    total = job.steps or algo.steps
    random_state = RunRandom(job.seed)
    numpy_outer = np.random.get_state()
    with torch_run(job.seed, job.threads), random_state.active():
        try:
            return _train(job, algo, hyper, overrides, total)
        finally:
            np.random.set_state(numpy_outer)


def _train(job: HighwayTrainJob, algo: Algo, hyper: dict, overrides: dict, total: int) -> tuple[HighwayPolicy, dict]:
    """The run: the roads and the model, a resumed run's state, SB3's own learning loop with :func:`_callback`
    (the curve, the clock, the checkpoints), then the saved policy."""
    run = _start(job, algo, hyper, overrides)
    if job.resume:
        _resume(run, total)
    run.start = time.perf_counter()
    deadline = None if job.minutes is None else job.minutes * 60.0 - run.seconds_before
    run.last_checkpoint = time.perf_counter()
    description = sb3.describe(run.model, algo.sb3, policy_kwargs(algo, hyper))
    with TrainingProgress(job.progress, f"{job.algo} on {job.env}", total, completed=run.done_before) as bar:
        # SB3 counts total_timesteps from the steps already done when it does not reset them
        run.model.learn(
            total_timesteps=total - run.done_before,
            callback=_callback(run, bar, deadline),
            reset_num_timesteps=not job.resume,
            progress_bar=False,
        )
    return _finish(run, hyper, description, overrides, total)


@dataclass
class _Run:
    """An SB3 run under way: its job, the model and its roads, what it has recorded and its clock."""

    job: HighwayTrainJob
    off_policy: bool
    """Whether the learner keeps a replay buffer (and so resumes); PPO's rollouts span episodes."""
    model: BaseAlgorithm
    vec: VecEnv
    """The roads SB3 steps (one highway-env environment, or the batched simulator's)."""
    env: EpisodeSeeds | None
    """highway-env's environment (``--sim stock``; None on the batched simulator)."""
    batched: HighwayVecEnv | None
    """The batched simulator's roads (``--sim batched``; None on highway-env)."""
    scale: float
    """The reward scale: the learner's rewards over it are the tactical reward's."""
    returns: np.ndarray
    """The return of each road's episode under way (tactical units)."""
    curve: list[dict] = field(default_factory=list)
    """One row per training episode: steps so far, seconds, return (tactical units), crash."""
    episodes: int = 0
    done_before: int = 0
    """Steps trained before this process (a resumed run's)."""
    seconds_before: float = 0.0
    """Training seconds before this process."""
    start: float = 0.0
    last_checkpoint: float = 0.0

    @property
    def checkpoint_dir(self) -> Path:
        return self.job.folder() / CHECKPOINT

    def seconds(self) -> float:
        """Its training seconds so far, those before a resume included."""
        return self.seconds_before + time.perf_counter() - self.start


def _start(job: HighwayTrainJob, algo: Algo, hyper: dict, overrides: dict) -> _Run:
    """A fresh run: its roads (highway-env's environment, its episodes seeded by the run, or the batched
    simulator's roads, road ``i`` from the run's ``i``-th episode seed) and the SB3 model on them."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    scale = float(hyper["reward_scale"])
    batched: HighwayVecEnv | None = None
    env: EpisodeSeeds | None = None
    vec: VecEnv
    if job.simulator == "batched":
        from navtactic.highway.sim.vector import sb3_vec_env

        vec = batched = sb3_vec_env(job.env, int(hyper["n_envs"]), overrides, reward_scale=scale)
        batched.seed_each([episode_seed(job.seed, i) for i in range(batched.num_envs)])
    else:
        env = stock = EpisodeSeeds(make_env(job.env, overrides), job.seed)
        vec = DummyVecEnv([lambda: ScaledReward(stock, scale)])
    _check_action_space(job.algo, algo, vec.action_space)
    model = build_model(algo, hyper, vec, job.seed)
    return _Run(job, algo.sb3 != "PPO", model, vec, env, batched, scale, returns=np.zeros(vec.num_envs))


def _resume(run: _Run, total: int) -> None:
    """Take up the run where its checkpoint left it (the model with its replay buffer, the roads, the curve and
    the clock); refused for PPO, for another run's checkpoint, or when the budget is spent."""
    job, model, out = run.job, run.model, run.job.folder()
    if not run.off_policy:
        raise CheckpointError(f"{job.algo} runs cannot be resumed (its rollouts span episodes); start afresh.")
    meta = sb3.load_checkpoint(model, run.checkpoint_dir)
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
    if run.batched is not None:
        found = cast(Path, sb3.checkpoint_dir(run.checkpoint_dir))  # load_checkpoint has found it
        run.batched.resume(found / "simulator.npz")
        run.returns[:] = meta["returns"]
        run.episodes = meta["episodes"]
    elif run.env is not None:
        run.env.index = meta["next_episode"]
    run.curve[:] = meta.get("curve", [])
    run.done_before, run.seconds_before = model.num_timesteps, meta["train_seconds"]
    if run.done_before >= total:
        raise CheckpointError(f"{out} has already trained {run.done_before} of {total} steps.")


def _checkpoint(run: _Run) -> None:
    """Save what :func:`_resume` takes up: the model and its replay buffer, the curve, and where the roads stand
    (the next episode's index on highway-env; the whole simulator and its episodes' returns on the batched one)."""
    job = run.job
    extra = {
        "algo": job.algo,
        "env": job.env,
        "seed": job.seed,
        "simulator": job.simulator,
        "train_seconds": run.seconds(),
        "curve": run.curve,
    }
    files = {}
    if run.batched is not None:
        extra.update(returns=run.returns.tolist(), episodes=run.episodes)
        files["simulator.npz"] = run.batched.sim.save_state
    elif run.env is not None:
        extra["next_episode"] = run.env.index - 1
    sb3.save_checkpoint(run.model, run.checkpoint_dir, extra, files)
    run.last_checkpoint = time.perf_counter()


def _record(run: _Run, rewards: np.ndarray, dones: np.ndarray, infos: list[dict], steps: int) -> np.ndarray:
    """Add a step's rewards (the learner's, scaled) to each road's return in tactical units, and a curve row for
    each episode the step ended (at ``steps`` steps so far); the roads whose episode ended."""
    run.returns[:] += np.asarray(rewards, dtype=float) / run.scale
    ended = np.flatnonzero(dones)
    for i in ended:
        crashed = infos[i]["crashed"]  # the ego's state (highway-env's info, the batched sim's)
        run.curve.append(
            {
                "steps": steps,
                "seconds": round(run.seconds(), 2),
                "return": round(float(run.returns[i]), 5),
                "collision": bool(crashed),
            }
        )
        run.returns[i] = 0.0
        run.episodes += 1
    return ended


def _callback(run: _Run, bar: TrainingProgress, deadline: float | None) -> BaseCallback:
    """SB3's callback of the run: the curve (:func:`_record`), the progress bar, the clock, and checkpoints.
    A checkpoint is due after an episode ends and is written when the next rollout starts: then the last
    transition is stored, the model has trained on it, and (on highway-env) the next episode has begun from its
    own seed, as on resume; on the batched simulator the whole simulator is saved with it."""
    from stable_baselines3.common.callbacks import BaseCallback

    n, every = run.vec.num_envs, run.job.checkpoint_minutes * 60

    class Callback(BaseCallback):
        due = False

        def _on_rollout_start(self) -> None:
            if self.due:
                _checkpoint(run)
                self.due = False

        def _on_step(self) -> bool:
            ended = _record(
                run, self.locals["rewards"], self.locals["dones"], self.locals["infos"], int(self.num_timesteps)
            )
            if len(ended) and run.off_policy and time.perf_counter() - run.last_checkpoint >= every:
                self.due = True
            status = None
            if self.num_timesteps % 50 < n or len(ended):
                recent = [row["return"] for row in run.curve[-20:]]
                status = f"return {np.mean(recent):.2f} (last {len(recent)})" if recent else ""
            bar.advance(status, n)
            return deadline is None or time.perf_counter() - run.start < deadline

    return Callback()


def _finish(run: _Run, hyper: dict, description: dict, overrides: dict, total: int) -> tuple[HighwayPolicy, dict]:
    """Save the policy, its curve and its sidecar; the policy loaded back, and the run's summary."""
    job, out = run.job, run.job.folder()
    train_seconds = run.seconds()
    run.vec.close()
    out.mkdir(parents=True, exist_ok=True)
    HighwayPolicy(job.algo, run.model.policy, description).save(out)
    atomic_write_json(out / "curve.json", run.curve)
    train_episodes = run.episodes if run.env is None else run.env.index
    summary = write_run(
        job, hyper, description, overrides, int(run.model.num_timesteps), train_seconds, train_episodes, total
    )
    return load(out, read_json(out / "policy.json", "model sidecar")), summary
